#!/usr/bin/env bash
# The study workflows on a problem file (issue 35): their cases applied to one body of a
# user-defined specimen (study/body), study/speeds given to its loading (study/loading).
#  1. uncorrelated_heterogeneity on tests/workflows/problems/study_plate.prm (a sphere on a held
#     plate; every case of the workflow: perturbed nodes, Weibull K and s0 fields, joints)
#     writes the case x measure table, a report and one ensemble folder per case;
#  2. the same study on 2 MPI ranks, and split into realization ranges 0:2 and 2:3 plus a
#     gather, give table.csv equal to the one job's in every column but the timing;
#  3. independent of the study code path: the impact workflow's own ensemble of the same
#     problem with the plate's critical stretch posed in the file as the same Weibull field
#     (m = 0.5, scale = mean / Gamma(3)) gives the same ensemble.csv byte for byte as the
#     study's weibull_s0_m0.5 case;
#  4. density_random_field, timestep_stability and the pipeline (windows tiling the plate) run
#     their cases on the same file;
#  5. bad input is refused naming the entry: no study/loading, an unknown study/body, a
#     loading that is a fixed support, study/body on the paper's problem, a body with
#     heterogeneity of its own, problem/seed in a study, effective_model/enabled.
# Args: BIN_DIR WORK_DIR MPIEXEC PROBLEM_DIR
set -euo pipefail
BIN=$1 WORK=$2 MPIEXEC=${3:-mpirun} PROBLEMS=$4
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
PRM=$PROBLEMS/study_plate.prm
UH=$BIN/uncorrelated_heterogeneity
rm -rf "$WORK"
mkdir -p "$WORK"
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
CASES=(--set study/cases=all) # every case of the workflow on the plate
# every column of table.csv but seconds_per_realization (the last)
table() { grep -v '^#' "$1/table.csv" | sed 's/,[^,]*$//'; }

# 1. one job
"$UH" "$PRM" "${CASES[@]}" --output "$WORK/one" 2>"$WORK/one.log" ||
  fail "one job: $(tail -3 "$WORK/one.log")"
for f in table.csv report.md summary.json parameters.prm \
  cases/weibull_s0_m0.5_v300/ensemble_summary.csv cases/weibull_s0_m0.5_v300/ensemble.csv \
  cases/weibull_s0_m0.5_v300/ensemble_load_time.csv cases/weibull_s0_m0.5_v300/naive.h5 \
  cases/homogeneous_v300/realizations/r00000.h5; do
  [ -s "$WORK/one/$f" ] || fail "one job did not write $f"
done
[ ! -e "$WORK/one/cases/homogeneous_v300/realizations/r00001.h5" ] ||
  fail "a deterministic case ran more than once"
n=$(table "$WORK/one" | grep -c '^weibull_s0_m0.5,"Weibull s0, m = 0.5",300,')
[ "$n" -ge 10 ] || fail "weibull_s0_m0.5 has $n measure rows in table.csv"
grep -q "hold_peak_reaction_N" "$WORK/one/table.csv" || fail "no reaction measure in table.csv"
grep -q "on a problem of your own" "$WORK/one/report.md" || fail "report.md does not say so"
# the realizations differ and the naive run is not one of them
/usr/bin/python3 - "$WORK/one" <<'PY' || fail "ensemble statistics"
import csv, math, sys
d = sys.argv[1]
rows = [r for r in csv.reader(l for l in open(d + "/cases/weibull_s0_m0.5_v300/ensemble.csv")
                               if not l.startswith("#"))]
head, body = rows[0], rows[1:]
col = head.index("plate_broken_bonds")
real = [float(r[col]) for r in body if r[0] != "-1"]
naive = [float(r[col]) for r in body if r[0] == "-1"]
assert len(real) == 3 and len(naive) == 1, (len(real), len(naive))
assert len(set(real)) == 3, real
# the summary's mean and Student-t half-width from the rows (t(0.975, 2) = 4.303)
m = sum(real) / 3
sd = math.sqrt(sum((x - m) ** 2 for x in real) / 2)
for r in csv.reader(l for l in open(d + "/table.csv") if not l.startswith("#")):
    if r[0] == "weibull_s0_m0.5" and r[3] == "plate_broken_bonds":
        assert abs(float(r[6]) - m) <= 1e-9 * max(1, abs(m)), (r[6], m)
        assert abs(float(r[9]) - 4.302652729911275 * sd / math.sqrt(3)) <= 1e-6 * max(1, sd), r
        assert float(r[10]) == naive[0]
        break
else:
    raise SystemExit("no plate_broken_bonds row")
PY

# 2. two ranks; ranges and a gather
"$MPIEXEC" --oversubscribe -np 2 "$UH" "$PRM" "${CASES[@]}" --output "$WORK/two" \
  2>"$WORK/two.log" || fail "2 ranks: $(tail -3 "$WORK/two.log")"
diff <(table "$WORK/one") <(table "$WORK/two") >/dev/null || fail "2 ranks differ from 1"
"$UH" "$PRM" "${CASES[@]}" --set study/stage=run --set study/realization_range=0:2 \
  --output "$WORK/split" 2>"$WORK/r1.log" || fail "range 0:2: $(tail -3 "$WORK/r1.log")"
[ ! -e "$WORK/split/table.csv" ] || fail "a run stage wrote the table"
"$UH" "$PRM" "${CASES[@]}" --set study/stage=run --set study/realization_range=2:3 \
  --output "$WORK/split" 2>"$WORK/r2.log" || fail "range 2:3: $(tail -3 "$WORK/r2.log")"
"$UH" "$PRM" "${CASES[@]}" --set study/stage=gather --output "$WORK/split" 2>"$WORK/g.log" ||
  fail "gather: $(tail -3 "$WORK/g.log")"
diff <(table "$WORK/one") <(table "$WORK/split") >/dev/null || fail "ranges + gather differ"

# 3. the impact workflow's ensemble of the same field, posed in the problem file
FIELD='subsection body: plate
  set random_property = critical_stretch
  subsection marginal
    set distribution  = weibull
    set weibull_shape = 0.5
    set weibull_scale = 0.000128
    set correlated    = false
  end
end'
{
  awk '/^subsection study$/{skip=1} skip{if ($0 == "end") skip=0; next} {print}' "$PRM"
  printf '%s\n' 'subsection ensemble' '  set realizations = 3' 'end' 'subsection solver' \
    '  set end_time = 8e-6' 'end' 'subsection output' '  set times = 4e-6, 8e-6' \
    '  set energy_interval = 100' 'end' 'subsection problem' '  set seed = 7' 'end'
  echo "$FIELD"
} >"$WORK/impact_plate.prm"
{
  cat "$PRM"
  echo "$FIELD"
} >"$WORK/own_field.prm"
"$BIN/impact" "$WORK/impact_plate.prm" --output "$WORK/impact" 2>"$WORK/impact.log" ||
  fail "impact ensemble: $(tail -3 "$WORK/impact.log")"
cmp "$WORK/impact/ensemble.csv" "$WORK/one/cases/weibull_s0_m0.5_v300/ensemble.csv" ||
  fail "the study's weibull_s0_m0.5 ensemble differs from the impact workflow's"

# 4. the other studies
"$BIN/density_random_field" "$PRM" --set study/cases=all \
  --set study/realizations=2 --output "$WORK/density" 2>"$WORK/density.log" ||
  fail "density_random_field: $(tail -3 "$WORK/density.log")"
grep -q '^density_correlated,' "$WORK/density/table.csv" || fail "density table"
"$BIN/timestep_stability" "$PRM" --set study/end_times=2e-6 --output "$WORK/timestep" \
  2>"$WORK/timestep.log" || fail "timestep_stability: $(tail -3 "$WORK/timestep.log")"
[ "$(grep -v '^#' "$WORK/timestep/table.csv" | cut -d, -f1 | sort -u | wc -l)" -ge 3 ] ||
  fail "timestep table"
# the pipeline: its windows tile the plate's lattice, its bound fields are the plate's cases
"$BIN/pipeline" "$PRM" --set study/realizations=2 --output "$WORK/pipeline" \
  2>"$WORK/pipeline.log" || fail "pipeline: $(tail -3 "$WORK/pipeline.log")"
grep -q '^bound_Kd_L2mm,' "$WORK/pipeline/table.csv" || fail "pipeline table"
grep -q '^## Window stage' "$WORK/pipeline/report.md" || fail "pipeline report"

# 5. errors naming the entry
expect_error() { # NAME PATTERN ARGS...
  local name=$1 pattern=$2
  shift 2
  if "$@" --output "$WORK/err_$name" >"$WORK/err_$name.log" 2>&1; then
    fail "$name: accepted"
  fi
  grep -q -- "$pattern" "$WORK/err_$name.log" || fail "$name: $(tail -2 "$WORK/err_$name.log")"
  [ ! -e "$WORK/err_$name/table.csv" ] || fail "$name: wrote a table"
}
expect_error no_loading "study/loading" "$UH" "$PRM" --set study/loading=
expect_error unknown_body "study/body" "$UH" "$PRM" --set study/body=disc
expect_error fixed_loading "study/loading" "$UH" "$PRM" --set study/loading=hold
expect_error paper_body "study/body" "$UH" --set study/body=plate
expect_error own_field "study/body" "$UH" "$WORK/own_field.prm"
expect_error seed "problem/seed" "$UH" "$PRM" --set problem/seed=3
expect_error effective "effective_model/enabled" "$UH" "$PRM" --set effective_model/enabled=true
echo "study on a problem file: OK"
