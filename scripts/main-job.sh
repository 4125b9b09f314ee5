#!/usr/bin/env bash
# The main job: installs dependencies, builds, and runs the mesoscale-to-impact pipeline on its
# built-in default (granite-like microstructure, 1 mm lattice, 2 mm windows, 3 realizations).
# Extra arguments go to the pipeline (e.g. a parameter file for a full-resolution study).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
./build/bin/pipeline --output results/pipeline "$@"
