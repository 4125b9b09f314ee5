#!/usr/bin/env bash
# One impact run over P = 1 and P = 2 MPI ranks at one thread each, side by side: the paper
# problem (bench_peridynamics: 0.5 mm, 144,000 nodes, 16.1 M half-bonds), alternating P = 1 and
# P = 2 for `repeats` rounds so that machine noise hits both alike. Prints each run's ms/step
# (mean and median over the steps), the largest peak RSS of any rank and the state hash (equal
# for every P: the decomposition is bit-identical), then the medians and their ratio.
#   bash bench/decomposition.sh [bond_model=elastic_brittle] [steps=40] [repeats=3] [build=build]
set -euo pipefail
model=${1:-elastic_brittle}
steps=${2:-40}
repeats=${3:-3}
build=${4:-build}
mpi=(mpirun --oversubscribe)
[ "$(id -u)" = 0 ] && mpi+=(--allow-run-as-root)
out=$(mktemp)
for ((k = 0; k < repeats; ++k)); do
  for np in 1 2; do
    OMP_NUM_THREADS=1 "${mpi[@]}" -np "$np" "$build/bin/bench_peridynamics" "$steps" "$model" \
      2>/dev/null | tail -1 >>"$out"
  done
done
/usr/bin/python3 - "$out" <<'PY'
import json, statistics, sys
runs = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
for r in runs:
    print(f"P={r['ranks']}: mean {r['ms_per_step']:.2f} ms/step, median {r['ms_per_step_median']:.2f}, "
          f"peak RSS max over ranks {r['peak_rss_mb_max_over_ranks']:.1f} MB, hash {r['state_hash']}")
med = {p: statistics.median(r['ms_per_step_median'] for r in runs if r['ranks'] == p) for p in (1, 2)}
mean = {p: statistics.median(r['ms_per_step'] for r in runs if r['ranks'] == p) for p in (1, 2)}
same = len({r['state_hash'] for r in runs}) == 1
print(json.dumps({"bond_model": runs[0]['bond_model'], "nodes": runs[0]['nodes'],
                  "half_bonds": runs[0]['half_bonds'], "median_ms_per_step_P1": med[1],
                  "median_ms_per_step_P2": med[2], "speedup_median": med[1] / med[2],
                  "speedup_mean": mean[1] / mean[2], "bit_identical": same}))
PY
rm -f "$out"
