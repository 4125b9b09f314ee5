#!/bin/bash
# Every XDMF a small run of each workflow writes, opened with ParaView's XDMF3 and legacy
# readers and compared node by node with its HDF5 data (paraview_check.py); the pipeline's bound
# fields must lie inside the impact column of the same run. Skipped (77) without pvpython.
# Usage: check_paraview.sh BIN_DIR WORK_DIR
set -u
bin=$1 work=$2
here=$(cd "$(dirname "$0")" && pwd)
command -v pvpython > /dev/null || { echo "pvpython not found (apt-get install paraview python3-paraview): skipped"; exit 77; }
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
export OMP_NUM_THREADS=2
run() { "$@" > /dev/null 2> err.log || { echo "FAIL: $* (rc $?)"; cat err.log; exit 1; }; }
run "$bin/random_fields" --set lattice/dim=2 --set lattice/nx=24 --set lattice/ny=16 --set ensemble/n_realizations=2 --set correlation/correlation_length=0.004 \
    --set output/plots=false --output rf2
run "$bin/random_fields" --set lattice/dim=3 --set lattice/nx=8 --set lattice/ny=6 --set lattice/nz=4 --set ensemble/n_realizations=2 --set correlation/alpha=2 \
    --set correlation/correlation_length=0.002 --set embedding/allow_approximation=true \
    --set output/plots=false --output rf3
run "$bin/impact" --set discretization/spacing=2e-3 --set solver/end_time=4e-6 \
    --set geometry/column_size=0.02,0.01,0.01 --set geometry/impactor_size=0.004,0.01,0.01 \
    --set output/times=1e-6,4e-6 --set output/plots=false --output impact
run "$bin/pipeline" --set discretization/spacing=2e-3 --set geometry/column_size=0.02,0.01,0.01 \
    --set geometry/impactor_size=0.004,0.01,0.01 --set microstructure/voxels_per_grain=1 \
    --set window/sizes=2e-3 --set study/realizations=2 --set study/end_times=4e-6 \
    --set output/plots=false --output pipeline
run "$bin/uncorrelated_heterogeneity" --set discretization/spacing=2e-3 --set study/speeds=100 \
    --set study/end_times=4e-6 --set study/realizations=2 \
    --set study/cases=homogeneous,weibull_K_m0.5 --set output/plots=false --output study
files=$(find rf2 rf3 impact pipeline study -name '*.xdmf' | sort)
[ -n "$files" ] || { echo "FAIL: no XDMF written"; exit 1; }
# the pipeline's bound fields and the impact snapshots of the same column (same geometry)
bf=$(find pipeline -name 'bound_fields_*.xdmf' | sort | head -1)
[ -n "$bf" ] || { echo "FAIL: no bound-field XDMF in the pipeline output"; exit 1; }
overlap=(--overlap "$bf" impact/snapshots.xdmf 2e-3)
echo "$files"
# renders need a display: Debian's ParaView aborts without one, so under xvfb-run where it exists
# (-n: a server number of this process, so that two runs at once do not race for :99). A server
# that does not come up (xvfb-run then runs the command anyway: "bad X server connection") is
# retried on another number, up to 3 times; Xvfb's own messages go to xvfb.err. A failure that
# is not on the X side fails at once.
have_xvfb=0
command -v xvfb-run > /dev/null && have_xvfb=1
[ $have_xvfb = 1 ] || echo "xvfb-run not found (apt-get install xvfb xauth): no renders"
render=()
[ $have_xvfb = 1 ] && render=(--render "$work/renders")
for attempt in 1 2 3; do
  xvfb=()
  [ $have_xvfb = 1 ] && xvfb=(xvfb-run -a -n $((100 + ($$ + 211 * attempt) % 800)) -e "$work/xvfb.err"
                             -s "-screen 0 1024x768x24")
  "${xvfb[@]}" pvpython "$here/paraview_check.py" $files "${overlap[@]}" "${render[@]}" \
    > "$work/pvpython.log" 2>&1
  rc=$?
  grep -v "^$\|Deprecat\|vtkXdmfReader\|HDF5-DIAG" "$work/pvpython.log"
  [ $rc = 0 ] && exit 0
  # only a failure on the X side is retried (the connection, or a crash inside Xlib)
  grep -q "bad X server connection\|XSync\|XOpenDisplay" "$work/pvpython.log" || exit $rc
  echo "attempt $attempt: the X server did not come up (xvfb.err below); retrying"
  cat "$work/xvfb.err" 2> /dev/null
done
exit $rc
