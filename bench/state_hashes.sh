#!/usr/bin/env bash
# State hashes of a fixed set of short runs: every bond model, 1/2/3 MPI ranks, the studies'
# heterogeneous, perturbed and jointed cases. A refactoring that must leave results unchanged
# runs this on the old and the new build and compares the two lists line by line:
#   bash bench/state_hashes.sh OLD_BIN_DIR > old.txt; bash bench/state_hashes.sh build/bin > new.txt
#   diff old.txt new.txt
# mpirun runs as root here, hence --allow-run-as-root.
set -euo pipefail
bin=${1:-build/bin}
mpi=(mpirun --oversubscribe)
[ "$(id -u)" = 0 ] && mpi+=(--allow-run-as-root)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
hash_of() { grep -o '"state_hash": *"[0-9]*"' "$1" | grep -o '[0-9]*' | tail -1; }
for model in elastic_brittle microelastic microplastic lps; do
  for np in 1 2 3; do
    out=$work/impact_${model}_$np
    OMP_NUM_THREADS=1 "${mpi[@]}" -np "$np" "$bin/impact" --set discretization/spacing=1e-3 \
      --set solver/end_time=8e-6 --set impact/speed=4000 --set solver/bond_model="$model" \
      --set output/plots=false --output "$out" >/dev/null 2>&1
    echo "impact $model P=$np $(hash_of "$out/summary.json")"
  done
done
out=$work/impact_lps_inverse
OMP_NUM_THREADS=2 "$bin/impact" --set discretization/spacing=1e-3 --set solver/end_time=8e-6 \
  --set solver/influence_function=inverse_distance --set solver/bond_model=lps \
  --set output/plots=false --output "$out" >/dev/null 2>&1
echo "impact lps inverse_distance threads=2 $(hash_of "$out/summary.json")"
for np in 1 2; do
  out=$work/impact_energy_$np
  OMP_NUM_THREADS=1 "${mpi[@]}" -np "$np" "$bin/impact" --set discretization/spacing=1e-3 \
    --set solver/end_time=8e-6 --set discretization/surface_correction=energy \
    --set output/plots=false --output "$out" >/dev/null 2>&1
  echo "impact microplastic surface_correction=energy P=$np $(hash_of "$out/summary.json")"
done
for np in 1 2; do
  out=$work/study_$np
  OMP_NUM_THREADS=1 "${mpi[@]}" -np "$np" "$bin/uncorrelated_heterogeneity" \
    --set discretization/spacing=2e-3 --set study/speeds=4000 --set study/end_times=3e-6 \
    --set study/realizations=2 --set study/ranks_per_realization="$np" \
    --set output/plots=false --output "$out" >/dev/null 2>&1
  python3 - "$out" "$np" <<'PY'
import json, pathlib, sys
out, np = pathlib.Path(sys.argv[1]), sys.argv[2]
for f in sorted(out.rglob("*.json")):
    d = json.load(open(f))
    def walk(x, path):
        if isinstance(x, dict):
            for k, v in x.items():
                if k in ("state_hash", "state_hashes"):
                    print(f"study P={np} {f.relative_to(out)}:{path}{k} {v}")
                else:
                    walk(v, f"{path}{k}/")
        elif isinstance(x, list):
            for i, v in enumerate(x):
                walk(v, f"{path}{i}/")
    walk(d, "")
PY
done
