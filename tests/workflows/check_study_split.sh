#!/usr/bin/env bash
# A study split into jobs (issue 13): realization ranges run as separate jobs into one folder,
# at the same time, then a gather. Checked against the same study run as one job:
#  1. two range jobs running concurrently into one folder (one of them on 2 MPI ranks) both
#     succeed (each takes its own lock) and write only realization files;
#  2. a gather after only the first range reports the missing runs by name;
#  3. after both ranges, the gathered table.csv equals the one-job table.csv in every column but
#     the timing, and ensemble.h5 holds the same wave speeds and realization indices;
#  4. a "rebuild" (the git revision recorded in a realization file changed) does not recompute
#     anything, and the report says the runs come from two revisions;
#  5. a gather with a realization range is rejected naming the parameter;
#  6. ranks sharing each run (study/ranks_per_realization = 2: one run decomposed over 2 ranks,
#     on 2 ranks as one group and on 4 as two groups) give the one-job table.csv and ensemble.h5
#     wave speeds exactly (the decomposition is bit-identical); 3 ranks in groups of 2 are
#     rejected naming the parameter.
# Args: BIN_DIR WORK_DIR MPIEXEC
set -euo pipefail
BIN=$1 WORK=$2 MPIEXEC=${3:-mpirun}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
PY=${PERISCALE_PYTHON:-/usr/bin/python3}
UH=$BIN/uncorrelated_heterogeneity
rm -rf "$WORK"
mkdir -p "$WORK"
ARGS=(--set discretization/spacing=2e-3 --set study/cases=homogeneous,weibull_K_m0.5
  --set study/realizations=4 --set study/speeds=100 --set study/end_times=20e-6
  --set output/plots=false)
fail() {
  echo "FAIL: $*" >&2
  exit 1
}

"$UH" "${ARGS[@]}" --output "$WORK/one" 2>"$WORK/one.log" || fail "one-job study: $(tail -3 "$WORK/one.log")"

# 1. two ranges at once, one folder
"$UH" "${ARGS[@]}" --set study/stage=run --set study/realization_range=0:2 \
  --output "$WORK/split" 2>"$WORK/r1.log" &
p1=$!
"$MPIEXEC" --oversubscribe -np 2 "$UH" "${ARGS[@]}" --set study/stage=run \
  --set study/realization_range=2:4 --output "$WORK/split" 2>"$WORK/r2.log" &
p2=$!
wait $p1 || fail "range 0:2: $(tail -3 "$WORK/r1.log")"
wait $p2 || fail "range 2:4: $(tail -3 "$WORK/r2.log")"
[ ! -e "$WORK/split/ensemble.h5" ] && [ ! -e "$WORK/split/report.md" ] ||
  fail "a run stage wrote final outputs"
n=$(ls "$WORK/split/realizations" | grep -c '^weibull_K_m0.5_v100_r0000[0-3]\.h5$')
[ "$n" = 4 ] || fail "expected 4 realization files of weibull_K_m0.5 after both ranges, found $n"

# 2. a gather with runs missing names them
mkdir -p "$WORK/partial"
cp -r "$WORK/split/naive" "$WORK/partial/"
mkdir -p "$WORK/partial/realizations"
cp "$WORK/split/realizations/"*r0000[01].h5 "$WORK/partial/realizations/"
cp -r "$WORK/split/realizations/"homogeneous* "$WORK/partial/realizations/" 2>/dev/null || true
"$UH" "${ARGS[@]}" --set study/stage=gather --output "$WORK/partial" 2>"$WORK/p.log" ||
  fail "partial gather: $(tail -3 "$WORK/p.log")"
grep -q "planned runs are missing" "$WORK/p.log" || fail "partial gather did not warn"
grep -q "weibull_K_m0.5_v100_r00002.h5" "$WORK/partial/report.md" ||
  fail "report does not name the missing realization r00002"
grep -q "already done (gather only)" "$WORK/p.log" || true

# 3. full gather = one job
"$UH" "${ARGS[@]}" --set study/stage=gather --output "$WORK/split" 2>"$WORK/g.log" ||
  fail "gather: $(tail -3 "$WORK/g.log")"
grep -q "planned runs are missing" "$WORK/g.log" && fail "complete gather reports missing runs"
"$PY" - "$WORK/one" "$WORK/split" <<'EOF' || fail "split + gather differs from one job"
import csv, sys, h5py, math
a, b = sys.argv[1], sys.argv[2]
def rows(d):
    with open(d + "/table.csv") as f:
        return list(csv.DictReader(f))
ra, rb = rows(a), rows(b)
assert len(ra) == len(rb) == 2, (len(ra), len(rb))
for x, y in zip(ra, rb):
    for k in x:
        if k == "seconds_per_realization":
            continue
        same = x[k] == y[k] or (x[k] in ("nan", "") and y[k] in ("nan", ""))
        assert same, f"{x['case']}: column {k}: one job {x[k]!r}, split {y[k]!r}"
with h5py.File(a + "/ensemble.h5") as fa, h5py.File(b + "/ensemble.h5") as fb:
    g = "/weibull_K_m0.5/v100"
    wa, wb = fa[g + "/wave_speed_m_s"][()], fb[g + "/wave_speed_m_s"][()]
    assert len(wa) == 4 and list(wa) == list(wb), (wa, wb)
    assert list(fb[g + "/realization_index"][()]) == [0, 1, 2, 3]
print("split + gather == one job: table.csv (all columns but timing), wave speeds")
EOF

# 4. a rebuild keeps finished runs
"$PY" - "$WORK/split/realizations" <<'EOF'
import glob, h5py, numpy, sys
f = sorted(glob.glob(sys.argv[1] + "/weibull*_r00001.h5"))[0]
with h5py.File(f, "r+") as h:
    del h.attrs["git_revision"]
    h.attrs["git_revision"] = numpy.bytes_("0000000-another-build")  # fixed-length, as written
EOF
"$UH" "${ARGS[@]}" --output "$WORK/split" 2>"$WORK/rebuild.log" || fail "rerun after rebuild"
grep -q "6 runs, 6 already done" "$WORK/rebuild.log" ||
  fail "a rebuild recomputed runs: $(grep 'already done' "$WORK/rebuild.log")"
grep -q "come from 2 git revisions" "$WORK/split/report.md" ||
  fail "report does not say the runs come from two revisions"

# 5. gather takes no range
if "$UH" "${ARGS[@]}" --set study/stage=gather --set study/realization_range=0:2 \
  --output "$WORK/bad" 2>"$WORK/bad.log"; then
  fail "gather with a range was accepted"
fi
grep -q "study/realization_range" "$WORK/bad.log" || fail "error does not name study/realization_range"

# 6. ranks per realization
same_as_one_job() {
  "$PY" - "$WORK/one" "$1" <<'EOF' || fail "ranks_per_realization: $1 differs from one job"
import csv, sys, h5py
a, b = sys.argv[1], sys.argv[2]
ra, rb = (list(csv.DictReader(open(d + "/table.csv"))) for d in (a, b))
assert len(ra) == len(rb) == 2, (len(ra), len(rb))
for x, y in zip(ra, rb):
    for k in x:
        if k != "seconds_per_realization":
            assert x[k] == y[k], f"{x['case']}: column {k}: one job {x[k]!r}, {b}: {y[k]!r}"
with h5py.File(a + "/ensemble.h5") as fa, h5py.File(b + "/ensemble.h5") as fb:
    g = "/weibull_K_m0.5/v100/wave_speed_m_s"
    assert len(fa[g][()]) == 4 and list(fa[g][()]) == list(fb[g][()]), g
print(b, "== one job")
EOF
}
for np in 2 4; do
  "$MPIEXEC" --oversubscribe -np $np "$UH" "${ARGS[@]}" --set study/ranks_per_realization=2 \
    --output "$WORK/group$np" 2>"$WORK/group$np.log" || fail "np $np in groups of 2: $(tail -3 "$WORK/group$np.log")"
  grep -q "$np rank(s) x 1 thread(s), 2 ranks per run" "$WORK/group$np.log" ||
    fail "np $np: the log does not say 2 ranks per run"
  grep -q '"ranks_per_realization": 2' "$WORK/group$np/summary.json" ||
    fail "np $np: summary.json lacks ranks_per_realization"
  same_as_one_job "$WORK/group$np"
done
if "$MPIEXEC" --oversubscribe -np 3 "$UH" "${ARGS[@]}" --set study/ranks_per_realization=2 \
  --output "$WORK/bad3" 2>"$WORK/bad3.log"; then
  fail "3 ranks in groups of 2 were accepted"
fi
grep -q "study/ranks_per_realization.*divisor" "$WORK/bad3.log" ||
  fail "error does not name study/ranks_per_realization: $(head -2 "$WORK/bad3.log")"
echo "study split over jobs + gather: all checks passed"
