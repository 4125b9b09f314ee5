#!/bin/bash
# Hardening, second pass (one ctest per mode). Each check reproduces an item of the issue that
# failed before its fix.
#   plot_paths   every workflow that launches a plotting script, into an output folder whose
#                name holds quotes, $(...), backticks, spaces and a newline: nothing in it is
#                run by a shell (no PWNED file), and the figures are made in that folder
#   cli          --set with an empty key, include of a non-parameter file, a huge thread count,
#                JSON arrays, a derived time step, output times past end_time, a huge pixel size
#   no_wave      a study in which no realization detects a wave says so (never "0 ± 0"); its
#                report shows every spall criterion of table.csv with the same counts
#   stale_files  a reused output folder: an earlier run's files are named, not passed off as
#                this run's (run_files.txt)
# Usage: check_hardening.sh MODE BIN_DIR WORK_DIR
set -u
mode=$1 bin=$2 work=$3
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
py=/usr/bin/python3
fail() { echo "FAIL: $*"; exit 1; }
export OMP_NUM_THREADS=2
CRASH='Segmentation|Aborted|core dumped|terminate called|Stacktrace'

# expect_error LOG PATTERN CMD...: rc 1, one "error:" line matching PATTERN, no crash
expect_error() {
  local log=$1 pattern=$2
  shift 2
  "$@" >"$log.out" 2>"$log"
  local rc=$?
  [[ $rc -eq 1 ]] || fail "$* : rc $rc (expected 1): $(tail -3 "$log")"
  grep -Eq "$CRASH" "$log" && fail "$* : crash output: $(tail -3 "$log")"
  grep -q "error:" "$log" || fail "$* : no error line"
  grep -Eq "$pattern" "$log" || fail "$* : the error does not say '$pattern': $(cat "$log")"
  return 0
}

case $mode in
plot_paths)
  "$py" -c "import matplotlib, h5py" 2>/dev/null || { echo "matplotlib/h5py missing: skipped"; exit 77; }
  nasty=$'o\'$(touch PWNED1)\'`touch PWNED2`"$(touch PWNED3)" sp ace\nline'
  run() { # name, then the command without --output
    local name=$1
    shift
    local out="$work/$name $nasty"
    "$@" --output "$out" >"$work/$name.log" 2>&1 || fail "$name: rc $? $(tail -3 "$work/$name.log")"
    grep -q "warning.*\(plot\|figure\)" "$work/$name.log" && fail "$name: figures failed: $(grep warning "$work/$name.log")"
    [[ -n $(find "$out" -maxdepth 1 -name '*.png' | head -1) ]] || fail "$name: no figure in the output folder"
  }
  run rf "$bin/random_fields" --set lattice/dim=2 --set lattice/nx=24 --set lattice/ny=16 \
    --set ensemble/n_realizations=2 --set correlation/correlation_length=0.004
  run impact "$bin/impact" --set discretization/spacing=2e-3 --set solver/end_time=4e-6 \
    --set geometry/column_size=0.02,0.01,0.01 --set geometry/impactor_size=0.004,0.01,0.01 \
    --set output/times=4e-6
  run bounds "$bin/bounds_convergence" --set study/deltas=1,2 --set study/realizations=2
  run perm "$bin/permeability_bounds" --set study/deltas=1,2 --set study/realizations=3
  run fs "$bin/finite_strain_bounds" --set study/deltas=1,2 --set study/realizations=2
  run study "$bin/uncorrelated_heterogeneity" --set discretization/spacing=2e-3 \
    --set study/speeds=100 --set study/end_times=6e-6 --set study/realizations=2 \
    --set study/cases=homogeneous,weibull_K_m0.5
  run pipeline "$bin/pipeline" --set discretization/spacing=2e-3 \
    --set geometry/column_size=0.02,0.01,0.01 --set geometry/impactor_size=0.004,0.01,0.01 \
    --set microstructure/voxels_per_grain=1 --set window/sizes=2e-3 --set study/realizations=2 \
    --set study/end_times=4e-6
  found=$(find / -xdev -name 'PWNED[0-9]' 2>/dev/null | head -3)
  [[ -z $found ]] || fail "a shell ran part of the output path: $found"
  echo "plot paths: 7 workflows with quotes, \$(), backticks, spaces and a newline in --output: figures made, nothing executed"
  ;;
cli)
  for w in random_fields bounds_convergence permeability_bounds finite_strain_bounds pipeline impact \
           uncorrelated_heterogeneity density_random_field timestep_stability; do
    expect_error $w.empty "the key is empty" "$bin/$w" --set =5 --output o_$w
    expect_error $w.slash "the key is empty" "$bin/$w" --set discretization//spacing=1 --output o_$w
  done
  # include of a file that is not a parameter file: named, its content never shown
  printf 'include /etc/passwd\n' >inc.prm
  expect_error inc "include /etc/passwd: not a parameter file" "$bin/impact" inc.prm --output o_inc
  grep -q "root:" inc && fail "the error shows the included file's content: $(cat inc)"
  # the same for a main parameter file that is not one (given by mistake)
  cp /etc/passwd passwd.prm
  expect_error main "passwd.prm: not a parameter file: its line 1" "$bin/impact" passwd.prm --output o_main
  grep -q "root:" main && fail "the error shows the parameter file's content: $(cat main)"
  printf 'subsection solver\n  set end_time = \\\n 5e-6\nend\n' >continued.prm # a continued line
  "$bin/impact" continued.prm --print-parameters prm | tr -s ' ' | grep -q "set end_time = 5e-6" ||
    fail "a continued line was not read"
  printf 'subsection solver\n  set end_time = 5e-6\nend\n' >part.prm
  printf 'include part.prm\n' >inc_ok.prm
  "$bin/impact" inc_ok.prm --print-parameters prm | tr -s ' ' | grep -q "set end_time = 5e-6" ||
    fail "a parameter file's include was not applied"
  # thread counts: bounded by the machine, said in --help
  for w in impact density_random_field; do
    expect_error $w.threads "solver/threads|threads" "$bin/$w" --set solver/threads=100000 --output o_$w
  done
  "$bin/impact" --help | grep -q "at most the logical CPUs of this machine ($(nproc) here)" ||
    fail "--help does not say the thread bound"
  # JSON arrays: a list takes one, a scalar names itself, a top-level array says what is expected
  printf '{"output": {"times": [1e-6, 4e-6]}, "solver": {"end_time": 4e-6}}\n' >list.json
  "$bin/impact" list.json --print-parameters prm | tr -s ' ' | grep -q "set times = 1e-6, 4e-6" ||
    fail "a JSON array for a list parameter was not applied"
  printf '{"solver": {\n  "end_time": [1e-6, 2e-6]}}\n' >scalar.json
  expect_error scalar "end_time" "$bin/impact" scalar.json --output o_scalar
  grep -q "entry <>" scalar && fail "the JSON error names no parameter: $(cat scalar)"
  printf '[1, 2]\n' >top.json
  expect_error top "one object .* at the top level .*starts with '\['" "$bin/impact" top.json --output o_top
  printf '{"output": {"times": [[1e-6]]}}\n' >nested.json
  expect_error nested "line 1: parameter 'output/times'.*nested JSON array" "$bin/impact" nested.json --output o_nested
  # a derived time step names the parameter the user set
  expect_error safety "solver/safety_factor = 1e-300 \[--set" "$bin/impact" --set solver/safety_factor=1e-300 --output o_sf
  expect_error density "column/density = 1e-300 \[--set" "$bin/impact" --set column/density=1e-300 --output o_rho
  # output times past end_time: what --help says is what happens
  "$bin/impact" --help | grep -q "one you set is an error" || fail "--help does not say a set time past end_time is an error"
  expect_error times "output/times" "$bin/impact" --set output/times=1e-3 --set solver/end_time=5e-6 --output o_times
  expect_error pixel "microstructure/pixel_size.*\[1e-12, 1\]" "$bin/permeability_bounds" --set microstructure/pixel_size=1e300 --output o_px
  # A user's first hour, item 4: a misspelt name gets the nearest declared one; --help shows
  # the range the run enforces
  expect_error spacng "unknown parameter 'discretization/spacng'; did you mean 'discretization/spacing'\?" \
    "$bin/impact" --set discretization/spacng=1e-3 --output o_spacng
  "$bin/impact" --help | grep -A2 "Mass density" | grep -q "allowed: \[Double 0...100000" ||
    fail "--help does not show the density range the run enforces"
  echo "cli: empty keys in 9 workflows, include of /etc/passwd, threads=100000, JSON arrays, derived time step, output times, pixel size: clear errors"
  ;;
no_wave)
  # every realization ends before the front reaches the fitted part of the column
  "$bin/density_random_field" --set discretization/spacing=2e-3 --set study/speeds=100 \
    --set study/end_times=1e-6 --set study/realizations=2 \
    --set study/cases=homogeneous,density_correlated --set output/plots=false --output nw >nw.log 2>&1 ||
    fail "study rc $?: $(tail -3 nw.log)"
  grep -q "no wave detected" nw/report.md || fail "report.md does not say 'no wave detected'"
  grep -Eq "\| 0 ± 0|0 \(SD 0\)" nw/report.md && fail "report.md gives a 0 m/s wave speed"
  "$py" - nw <<'PY' || fail "table.csv or summary.json gives a number for an undetected wave"
import csv, json, math, sys
d = sys.argv[1]
for row in csv.DictReader(open(f"{d}/table.csv")):
    assert row["wave_speed_n"] == "0", row
    assert math.isnan(float(row["wave_speed_mean_m_s"])), row["wave_speed_mean_m_s"]
s = json.load(open(f"{d}/summary.json"))
def walk(o):
    if isinstance(o, dict):
        if "wave_speed_mean_m_s" in o:
            assert o["wave_speed_mean_m_s"] is None, o["wave_speed_mean_m_s"]
            assert o["wave_speed_n"] == 0
        for v in o.values(): walk(v)
    elif isinstance(o, list):
        for v in o: walk(v)
walk(s)
PY
  # A user's first hour, item 3: the report shows every spall criterion table.csv holds, with
  # the same counts (it showed connectivity spall only)
  "$py" - nw <<'PY' || fail "report.md and table.csv disagree on the spall criteria"
import csv, sys
d = sys.argv[1]
md = open(f"{d}/report.md", encoding="utf-8").read().splitlines()
header = next(l for l in md if l.startswith("| case | N | wave speed"))
for col in ("spall: connectivity", "spall: damage plane", "spall: rear ejection"):
    assert col in header, (col, header)
for row in csv.DictReader(open(f"{d}/table.csv")):
    n = int(row["realizations"])
    line = next(l for l in md if l.startswith(f"| {row['label']} | {n}"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    for cell, key in zip(cells[6:9], ("spall_fraction", "spall_damage_plane_fraction",
                                      "rear_ejection_fraction")):
        k = round(float(row[key]) * n)
        assert cell.startswith(f"{k}/{n}"), (row["label"], key, cell)
    naive = cells[9]
    if row["naive_spall"] != "":
        want = " / ".join("yes" if row[c] == "1" else "no"
                          for c in ("naive_spall", "naive_spall_damage_plane", "naive_rear_ejection"))
        assert naive == want, (naive, want)
PY
  echo "no wave: report says 'no wave detected', table.csv NaN with wave_speed_n 0, summary.json null; every spall criterion of table.csv in report.md with the same counts"
  ;;
stale_files)
  small=(--set discretization/spacing=2e-3 --set solver/end_time=4e-6
         --set geometry/column_size=0.02,0.01,0.01 --set geometry/impactor_size=0.004,0.01,0.01
         --set output/plots=false)
  "$bin/impact" "${small[@]}" --set output/times=1e-6,2e-6,4e-6 --output out >first.log 2>&1 || fail "first run"
  [[ -e out/snapshot_002.h5 ]] || fail "the first run wrote no third snapshot"
  grep -q "this run did not write" first.log && fail "a fresh folder was said to hold an earlier run's files"
  sleep 3 # older than this run's start by more than the 2 s clock tolerance
  "$bin/impact" "${small[@]}" --set output/times=4e-6 --output out >second.log 2>&1 || fail "second run"
  grep -q "warning: out holds 2 file(s) this run did not write, left by an earlier run: snapshot_001.h5, snapshot_002.h5" second.log ||
    fail "no warning naming the earlier run's snapshots: $(grep warning second.log)"
  grep -qx "# snapshot_002.h5" out/run_files.txt || fail "run_files.txt does not mark snapshot_002.h5 as another run's"
  grep -qx "snapshot_000.h5" out/run_files.txt || fail "run_files.txt does not list this run's snapshot"
  grep -qx "summary.json" out/run_files.txt || fail "run_files.txt does not list summary.json"
  # a resumed run's snapshots from before the kill are its own: no warning
  "$bin/impact" "${small[@]}" --set output/times=1e-6,4e-6 --set output/checkpoint_interval=2 \
    --set debug/sigkill_after_step=10 --output resumed >/dev/null 2>&1
  [[ -e resumed/snapshot_000.h5 && ! -e resumed/summary.json ]] || fail "the killed run left no early snapshot"
  sleep 3
  "$bin/impact" "${small[@]}" --set output/times=1e-6,4e-6 --set output/checkpoint_interval=2 \
    --set debug/sigkill_after_step=10 --output resumed >resumed.log 2>&1 || fail "resumed run"
  grep -q "this run did not write" resumed.log && fail "a resumed run's own early snapshot was called an earlier run's: $(grep warning resumed.log)"
  grep -qx "snapshot_000.h5" resumed/run_files.txt || fail "run_files.txt of the resumed run lacks snapshot_000.h5"
  echo "stale files: the earlier run's 2 snapshots named in a warning and in run_files.txt; a resumed run's early snapshot counted as its own"
  ;;
*) fail "unknown mode $mode" ;;
esac
