#!/usr/bin/env bash
# Two builds of bench_peridynamics on the paper problem (0.5 mm, 144,000 nodes), side by side on
# the same cores, alternating for `repeats` rounds so that machine noise hits both alike; for a
# kernel or layout change, against the build before it:
#   bash bench/builds_side_by_side.sh OLD_BIN_DIR NEW_BIN_DIR [models="elastic_brittle microplastic"] [repeats=3] [steps=20]
# Prints each run's median ms per step and peak RSS, then per model and build the medians over the
# rounds, and the ratios new / old and model / elastic_brittle (of each build).
set -euo pipefail
old=$1
new=$2
models=${3:-"elastic_brittle microplastic"}
repeats=${4:-3}
steps=${5:-20}
out=$(mktemp)
trap 'rm -f "$out"' EXIT
field() { grep -o "\"$1\": *[0-9.e+-]*" | head -1 | sed 's/.*: *//'; }
for ((r = 0; r < repeats; ++r)); do
  for model in $models; do
    for which in old new; do
      dir=$old
      [ "$which" = new ] && dir=$new
      line=$(OMP_NUM_THREADS=2 "$dir/bench_peridynamics" "$steps" "$model" 2>/dev/null | tail -1)
      ms=$(echo "$line" | field ms_per_step_median)
      mb=$(echo "$line" | field peak_rss_mb)
      echo "round $r $model $which: $ms ms/step, $mb MB"
      echo "$model $which $ms $mb" >>"$out"
    done
  done
done
python3 - "$out" "$models" <<'PY'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1])]
med = {}
for m in sys.argv[2].split():
    for w in ("old", "new"):
        v = [float(r[2]) for r in rows if r[0] == m and r[1] == w]
        mb = [float(r[3]) for r in rows if r[0] == m and r[1] == w]
        med[m, w] = statistics.median(v)
        print(f"{m:16s} {w}: median {med[m, w]:.2f} ms/step over {len(v)} runs, peak RSS {max(mb):.1f} MB")
    print(f"{m:16s} new / old: {med[m, 'new'] / med[m, 'old']:.3f}")
if "elastic_brittle" in sys.argv[2].split():
    for m in sys.argv[2].split():
        if m != "elastic_brittle":
            for w in ("old", "new"):
                print(f"{m} / elastic_brittle ({w}): {med[m, w] / med['elastic_brittle', w]:.2f}")
PY
