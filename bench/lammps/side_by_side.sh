#!/usr/bin/env bash
# periscale's kernel and LAMMPS PERI on the paper problem (Fig. 8: 0.5 mm lattice, horizon
# 3.0001 h, 100 m/s, 144,000 nodes), side by side on the same cores, alternating the two codes for
# `repeats` rounds so that machine noise hits both alike:
#   periscale: OMP_NUM_THREADS=2 bench_peridynamics STEPS MODEL   (one process, 2 threads)
#   LAMMPS:    mpirun -np 2 lmp -in bench/lammps/paper_problem[_lps].in   (2 ranks)
# MODEL = elastic_brittle (LAMMPS peri/pmb) or lps (LAMMPS peri/lps). Prints each run's time per
# step (periscale: median over the steps; LAMMPS: "Loop time" / steps, which includes its
# neighbour rebuilds as ours includes the contact-list rebuilds), the bond counts of both inputs,
# then the medians and their ratio. Needs Debian's `lammps` package (apt-get install lammps).
#   bash bench/lammps/side_by_side.sh [model=lps] [repeats=3] [build=build]
set -euo pipefail
model=${1:-lps}
repeats=${2:-3}
build=${3:-build}
case "$model" in
  elastic_brittle) input=bench/lammps/paper_problem.in; extra=() ;;
  lps) input=bench/lammps/paper_problem_lps.in; extra=(0.5e-3 0.3 1 inverse_distance) ;; # omega = 1/|xi| as peri/lps
  *) echo "side_by_side.sh: model must be elastic_brittle or lps, got '$model'" >&2; exit 2 ;;
esac
command -v lmp >/dev/null || { echo "side_by_side.sh: lmp not found (apt-get install lammps)" >&2; exit 2; }
steps=$(awk '$1 == "run" {print $2}' "$input")
mpi=(mpirun --oversubscribe)
[ "$(id -u)" = 0 ] && mpi+=(--allow-run-as-root)
ours=$(mktemp)
theirs=$(mktemp)
tmp=$(mktemp -d)
for ((k = 0; k < repeats; ++k)); do
  OMP_NUM_THREADS=2 "$build/bin/bench_peridynamics" "$steps" "$model" "${extra[@]}" 2>/dev/null | tail -1 >>"$ours"
  (cd "$tmp" && OMP_NUM_THREADS=1 "${mpi[@]}" -np 2 lmp -log none -echo none \
     -in "$OLDPWD/$input") >"$tmp/lmp.out" 2>&1
  # "Loop time of T on 2 procs for N steps with A atoms" (the bond count is read below)
  awk -v steps="$steps" '/^Loop time of/ {t = $4} END {printf "{\"ms_per_step\": %.4f}\n", 1e3 * t / steps}' \
    "$tmp/lmp.out" >>"$theirs"
done
/usr/bin/python3 - "$ours" "$theirs" "$model" "$tmp/lmp.out" <<'PY'
import json, re, statistics, sys
ours = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
theirs = [json.loads(l) for l in open(sys.argv[2]) if l.strip()]
log = open(sys.argv[4]).read()
for a, b in zip(ours, theirs):
    print(f"periscale {a['ms_per_step_median']:.2f} ms/step (mean {a['ms_per_step']:.2f}), "
          f"LAMMPS {b['ms_per_step']:.2f} ms/step")
m_ours = statistics.median(r['ms_per_step_median'] for r in ours)
m_theirs = statistics.median(r['ms_per_step'] for r in theirs)
nb = re.search(r"Peridynamic bonds:\s*\n\s*total # of bonds = (\d+)", log)
print(json.dumps({"bond_model": sys.argv[3], "nodes": ours[0]['nodes'],
                  "half_bonds_periscale": ours[0]['half_bonds'],
                  "bonds_lammps_total": int(nb.group(1)) if nb else None,
                  "median_ms_per_step_periscale": m_ours,
                  "median_ms_per_step_lammps": m_theirs, "lammps_over_periscale": m_theirs / m_ours}))
PY
rm -rf "$ours" "$theirs" "$tmp"
