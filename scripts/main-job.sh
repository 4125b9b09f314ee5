#!/usr/bin/env bash
# The main job: installs dependencies, builds, and runs the main workflow on its built-in default.
# Until the end-to-end pipeline exists (issue 6) the main job is the Fig. 3 random-field workflow.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/bin/random_fields --output results/random_fields "$@"
