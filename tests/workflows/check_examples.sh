#!/bin/bash
# Every example parameter file (examples/*.prm) is read by the workflow its header names
# ("#   build/bin/<workflow> examples/<file>"): keys, patterns and values must be accepted.
# Usage: check_examples.sh BIN_DIR EXAMPLES_DIR
set -u
bin=$1 dir=$2 n=0 ns=0
for f in "$dir"/*.prm; do
  wf=$(grep -o 'build/bin/[a-z_]*' "$f" | head -1 | sed 's|build/bin/||')
  [ -n "$wf" ] && [ -x "$bin/$wf" ] || { echo "FAIL: $f names no workflow"; exit 1; }
  grep -q "examples/$(basename "$f")" "$f" || { echo "FAIL: $f: its command names another file"; exit 1; }
  "$bin/$wf" "$f" --print-parameters prm > /dev/null 2> err.txt ||
    { echo "FAIL: $wf rejects $f:"; cat err.txt; exit 1; }
  n=$((n + 1))
done
rm -f err.txt
# batch scripts: valid bash, and every workflow and example file they name exists
for f in "$dir"/slurm/*.sbatch; do
  bash -n "$f" || { echo "FAIL: $f is not valid bash"; exit 1; }
  for wf in $(grep -o 'build/bin/[a-z_]*' "$f" | sed 's|build/bin/||'); do
    [ -x "$bin/$wf" ] || { echo "FAIL: $f names a missing workflow $wf"; exit 1; }
  done
  for ex in $(grep -o 'examples/[A-Za-z0-9_.-]*\.prm' "$f"); do
    [ -f "$dir/$(basename "$ex")" ] || { echo "FAIL: $f names a missing example $ex"; exit 1; }
  done
  ns=$((ns + 1))
done
[ "$n" -ge 16 ] && [ "$ns" -ge 3 ] || { echo "FAIL: only $n example files"; exit 1; }
echo "examples: $n parameter files and $ns batch scripts checked; files read by their workflows: ok"
