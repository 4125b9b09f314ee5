#!/usr/bin/env bash
# Strategy 3 of a study (effective_model/enabled, issue 39) on the user's path: a small
# uncorrelated_heterogeneity study (2 mm lattice, Weibull K with m = 50 and m = 0.5, N = 4, 100
# and 4000 m/s) run with the switch on:
#  1. effective_model.csv has one calibrated row per random case, finite fitted values, and a
#     chi2 no larger than at the start (a trust-region fit never ends worse than it starts);
#  2. three_strategies.csv compares the calibration set, the independent check set and the other
#     speed, for the four observables; effective_histories.csv holds the three histories;
#     report.md has the Strategy 3 section with the costs;
#  3. the same study on 2 MPI ranks (every calibration run decomposed over both) gives the same
#     fitted values and the same table of the three strategies, digit for digit;
#     and the report gives the lattice long-wave speed under both neighbour-volume conventions
#     (full volumes faster than the reduce-only partial volumes);
#     a rerun into the same folder keeps the calibrations (the same values, none repeated);
#  4. a calibration speed that is not one of study/speeds is refused naming the parameter, and a
#     split that leaves a set with fewer than 2 realizations is reported as not calibrated,
#     naming effective_model/calibration_fraction.
#  5. the impact workflow runs with solver/micromodulus_exponent = 1 and refuses it with lps.
# mpirun as root needs OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 (set below).
# Args: BIN_DIR WORK_DIR MPIEXEC
set -euo pipefail
BIN=$1 WORK=$2 MPIEXEC=${3:-mpirun}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
PY=${PERISCALE_PYTHON:-/usr/bin/python3}
UH=$BIN/uncorrelated_heterogeneity
rm -rf "$WORK"
mkdir -p "$WORK"
ARGS=(--set discretization/spacing=2e-3 --set study/cases=weibull_K_m50,weibull_K_m0.5
  --set study/realizations=4 --set study/speeds=100,4000 --set study/end_times=16e-6,6e-6
  --set output/plots=false --set effective_model/enabled=true
  --set effective_model/max_iterations=3)
fail() {
  echo "FAIL: $*" >&2
  exit 1
}

"$UH" "${ARGS[@]}" --output "$WORK/one" 2>"$WORK/one.log" || fail "study: $(tail -3 "$WORK/one.log")"
"$PY" - "$WORK/one" <<'PYEOF' || fail "outputs of one rank"
import csv, math, sys
d = sys.argv[1]
fits = list(csv.DictReader(open(f"{d}/effective_model.csv")))
assert sorted(r["case"] for r in fits) == ["weibull_K_m0.5", "weibull_K_m50"], fits
for r in fits:
    for k in ("stiffness_scale", "micromodulus_exponent", "critical_stretch_scale", "chi2"):
        assert math.isfinite(float(r[k])), (r["case"], k, r[k])
    assert float(r["chi2"]) <= float(r["chi2_start"]), (r["case"], r["chi2"], r["chi2_start"])
    assert int(r["evaluations"]) >= 4, r
three = list(csv.DictReader(open(f"{d}/three_strategies.csv")))
for case in ("weibull_K_m0.5", "weibull_K_m50"):
    sets = {(r["set"], r["impact_speed_m_s"]) for r in three if r["case"] == case}
    assert sets == {("calibration set", "100"), ("check set", "100"), ("other speed", "4000")}, sets
    obs = {r["observable"] for r in three if r["case"] == case}
    assert len(obs) == 4, obs
    for r in three:
        if r["case"] == case and r["observable"] == "history_rms_m_s":
            assert math.isfinite(float(r["effective"])) and math.isfinite(float(r["naive"])), r
hist = list(csv.DictReader(open(f"{d}/effective_histories.csv")))
assert len(hist) > 100 and all(math.isfinite(float(r["effective_vx_m_s"])) for r in hist)
md = open(f"{d}/report.md").read()
assert "## Strategy 3: effective nonlocal model" in md
assert "Cost at 100 m/s: Strategy 1 4 runs" in md, "no cost line"
# both neighbour-volume conventions' lattice speeds (issue 39): full volumes (none) carry more
# stiffness than the reduce-only partial volumes (linear), so their long-wave speed is higher
import re
m = re.search(r"long-wave speed of the homogeneous column: \*\*([0-9.e+]+) m/s\*\* with this "
              r"study's neighbour volumes \(`discretization/partial_volume = linear`\), "
              r"([0-9.e+]+) m/s with `none`", md)
assert m, "no lattice speed line for both conventions"
assert float(m.group(2)) > float(m.group(1)) > 3000., m.groups()
print("one rank: ok")
PYEOF

# a rerun into the same folder keeps the finished calibrations (a resumed study does not repeat
# them): the same fitted values, and the log says so
cp "$WORK/one/effective_model.csv" "$WORK/first_fit.csv"
"$UH" "${ARGS[@]}" --output "$WORK/one" 2>"$WORK/rerun.log" || fail "rerun: $(tail -3 "$WORK/rerun.log")"
[ "$(grep -c 'kept from an earlier run' "$WORK/rerun.log")" = 2 ] || fail "rerun calibrated again"
"$PY" - "$WORK/first_fit.csv" "$WORK/one/effective_model.csv" <<'PYEOF' || fail "kept fit differs"
import csv, sys
a = list(csv.DictReader(open(sys.argv[1])))
b = list(csv.DictReader(open(sys.argv[2])))
for x, y in zip(a, b):
    for k in ("stiffness_scale", "micromodulus_exponent", "critical_stretch_scale", "chi2",
              "evaluations", "stiffness_scale_se"):
        assert x[k] == y[k], (k, x[k], y[k])
print("rerun: calibrations kept")
PYEOF

# 3. two ranks: the same fit and the same comparison
"$MPIEXEC" --oversubscribe -np 2 "$UH" "${ARGS[@]}" --output "$WORK/two" 2>"$WORK/two.log" ||
  fail "2 ranks: $(tail -3 "$WORK/two.log")"
"$PY" - "$WORK/one" "$WORK/two" <<'PYEOF' || fail "2 ranks differ from 1"
import csv, sys
a, b = sys.argv[1], sys.argv[2]
timing = {"calibration_seconds", "seconds_per_realization", "naive_seconds"}
ra = list(csv.DictReader(open(f"{a}/../first_fit.csv")))  # the one-rank fit (not the rerun)
rb = list(csv.DictReader(open(f"{b}/effective_model.csv")))
assert len(ra) == len(rb)
for x, y in zip(ra, rb):
    for k in x:
        if k not in timing:
            assert x[k] == y[k], (k, x[k], y[k])
assert open(f"{a}/three_strategies.csv").read() == open(f"{b}/three_strategies.csv").read()
print("two ranks: same fit and table")
PYEOF

# 4. bad input
if "$UH" "${ARGS[@]}" --set effective_model/calibration_speed=50 --output "$WORK/bad" \
  2>"$WORK/bad.log"; then fail "calibration_speed 50 accepted"; fi
grep -q "effective_model/calibration_speed" "$WORK/bad.log" || fail "error does not name the parameter: $(cat "$WORK/bad.log")"
"$UH" "${ARGS[@]}" --set effective_model/calibration_fraction=0.25 --set study/cases=weibull_K_m50 \
  --output "$WORK/split" 2>"$WORK/split.log" || fail "split study: $(tail -3 "$WORK/split.log")"
grep -q "Not calibrated: .*effective_model/calibration_fraction" "$WORK/split/report.md" ||
  grep -A2 "Not calibrated" "$WORK/split/report.md" | grep -q "calibration_fraction" ||
  fail "a one-realization set is not reported: $(grep -A3 'Strategy 3' "$WORK/split/report.md")"
# 5. the profile on the user's path: the impact workflow runs a few steps with
# solver/micromodulus_exponent set, and refuses it with the state-based model, naming it
"$BIN/impact" --set discretization/spacing=2e-3 --set solver/end_time=8e-6 \
  --set solver/micromodulus_exponent=1 --set output/plots=false --output "$WORK/profile" \
  2>"$WORK/profile.log" || fail "impact with a micromodulus profile: $(tail -3 "$WORK/profile.log")"
[ -s "$WORK/profile/report.md" ] || fail "impact with a profile wrote no report"
if "$BIN/impact" --set solver/bond_model=lps --set solver/micromodulus_exponent=1 \
  --output "$WORK/profile_lps" 2>"$WORK/profile_lps.log"; then fail "lps with a profile accepted"; fi
grep -q "solver/micromodulus_exponent" "$WORK/profile_lps.log" || fail "lps refusal names nothing"
echo "effective model checks: ok"
