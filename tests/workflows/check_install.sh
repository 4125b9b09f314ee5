#!/bin/bash
# Installed tree (issue 14): `cmake --install` of this build, then a separate project finds it
# with find_package(periscale), builds against periscale::peridynamics and runs; the installed
# workflows find their data (share/periscale) relative to themselves.
# Usage: check_install.sh BUILD_DIR CONSUMER_SOURCE WORK_DIR
set -eu
build=$1 consumer=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" > "$work/install.log"
for f in lib/cmake/periscale/periscaleConfig.cmake lib/cmake/periscale/periscaleTargets.cmake \
         include/periscale/peridynamics/impact_run.h bin/impact bin/uncorrelated_heterogeneity \
         share/periscale/reference-values.csv share/periscale/scripts/plot_study.py \
         share/periscale/scripts/periscale/__init__.py share/periscale/scripts/periscale/figures.py \
         share/doc/periscale/LICENSE; do
  [ -e "$work/prefix/$f" ] || { echo "FAIL: $f not installed"; exit 1; }
done
cmake -S "$consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$work/prefix" \
      -DCMAKE_BUILD_TYPE=Release > "$work/configure.log"
cmake --build "$work/consumer" -j2 > "$work/build.log"
"$work/consumer/consumer"
# the installed study finds the installed reference table (not the source tree's)
"$work/prefix/bin/uncorrelated_heterogeneity" --print-parameters prm > /dev/null
out=$(cd "$work" && PERISCALE_DATA_DIR= "$work/prefix/bin/impact" --set discretization/spacing=2e-3 \
      --set solver/end_time=2e-6 --set output/plots=false --output "$work/impact_out" 2>&1)
grep -q '"paper_wave_speed_m_s": 5334' "$work/impact_out/summary.json" ||
  { echo "FAIL: installed impact did not find the paper's value"; echo "$out"; exit 1; }
# the installed Python package reads the installed impact's outputs
PYTHONPATH="$work/prefix/share/periscale/scripts" /usr/bin/python3 -c "
import periscale, sys
run = periscale.Run(sys.argv[1])
s = run.snapshots()
assert run.summary['workflow'] == 'impact' and s and s[-1]['velocity'].units == 'm/s', s
" "$work/impact_out" || { echo "FAIL: the installed Python package does not read the run"; exit 1; }
echo "installed tree: find_package(periscale) consumer built and ran; data found: ok"
