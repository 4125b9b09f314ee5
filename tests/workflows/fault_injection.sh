#!/usr/bin/env bash
# Fault-injection tests of the workflows' file handling (issue: hardening). One mode per ctest:
#   disk_full        an MPI study writing into a 2 MB tmpfs (root only; exit 77 = skipped)
#   concurrent       two runs into one output folder: one wins, the other names it and stops
#   truncated_ckpt   a damaged checkpoint (truncated, or changed with h5py) falls back to the
#                    previous one, or starts over
#   isa_resume       a checkpoint of another kernel ISA is not resumed (exit 77: generic CPU)
#   kill_writes      SIGKILL at random moments while results are written: nothing under a final
#                    name is incomplete
# Usage: fault_injection.sh MODE BIN_DIR WORK_DIR [MPIEXEC]
set -uo pipefail
mode=$1 bin=$2 work=$3 mpiexec=${4:-mpirun}
rm -rf "$work" && mkdir -p "$work"
py=/usr/bin/python3
fail() { echo "FAIL: $*" >&2; exit 1; }

# Every HDF5 file under a final name opens and lists its objects; no temporary file remains.
check_files_complete() {
  local dir=$1
  local tmps
  tmps=$(find "$dir" -name '*.tmp.*' | head -5)
  [[ -z "$tmps" ]] || fail "temporary files left behind: $tmps"
  "$py" - "$dir" <<'EOF' || fail "an HDF5 file under a final name is unreadable"
import sys, pathlib, h5py
n = 0
for p in pathlib.Path(sys.argv[1]).rglob("*.h5"):
    with h5py.File(p, "r") as f:
        f.visit(lambda name: None)
        for k in f.attrs: f.attrs[k]
    n += 1
print(f"{n} HDF5 files complete")
EOF
}

# the small impact problem of the checkpoint modes (1 mm, 12 us, a checkpoint every 20 steps)
small_impact=(--set discretization/spacing=1e-3 --set geometry/impactor_size=0.004,0.006,0.006
              --set geometry/column_size=0.016,0.006,0.006 --set solver/end_time=12e-6
              --set output/times=12e-6 --set output/plots=false --set output/checkpoint_interval=20
              --set impact/speed=300)
small_study=(--set discretization/spacing=2e-3 --set study/speeds=100 --set study/end_times=20e-6
             --set output/plots=false)

case $mode in
disk_full)
  if [[ $(id -u) -ne 0 ]]; then echo "skipped: mounting a tmpfs needs root"; exit 77; fi
  mnt=$work/tiny && mkdir -p "$mnt"
  if ! mount -t tmpfs -o size=2m tmpfs "$mnt" 2>/dev/null; then
    echo "skipped: cannot mount a tmpfs here"; exit 77
  fi
  trap 'umount "$mnt" 2>/dev/null' EXIT
  "$mpiexec" --allow-run-as-root --oversubscribe -np 2 "$bin/uncorrelated_heterogeneity" \
    "${small_study[@]}" --set study/realizations=6 --output "$mnt/out" >"$work/log" 2>&1
  rc=$?
  cat "$work/log" | grep -v '^\[' | head -20
  [[ $rc -ne 0 ]] || fail "the study on a full disk returned 0"
  grep -q "Segmentation fault\|signal 11\|Signal: Segmentation" "$work/log" && fail "segfault on a full disk"
  grep -q "No space left on device" "$work/log" || fail "no clear disk-full message"
  [[ ! -e "$mnt/out/ensemble.h5" ]] || fail "ensemble.h5 exists after a failed run"
  check_files_complete "$mnt/out"
  nreal=$(ls "$mnt/out/realizations" | wc -l)
  [[ $nreal -gt 0 ]] || fail "no finished realization kept"
  # one impact run over 2 ranks whose collective (parallel HDF5) checkpoint meets the full disk:
  # a clear message on every rank, no segfault at MPI_Finalize, no file under the final name
  mnt2=$work/tiny2 && mkdir -p "$mnt2"
  mount -t tmpfs -o size=2m tmpfs "$mnt2" || fail "cannot mount a second tmpfs"
  trap 'umount "$mnt" "$mnt2" 2>/dev/null' EXIT
  OMP_NUM_THREADS=1 "$mpiexec" --allow-run-as-root --oversubscribe --tag-output -np 2 "$bin/impact" \
    --set discretization/spacing=1e-3 --set solver/end_time=30e-6 --set output/times=30e-6 \
    --set output/plots=false --set output/checkpoint_interval=20 --output "$mnt2/out" \
    >"$work/log2" 2>&1
  rc2=$?
  grep -v '<stdout>:\[' "$work/log2" | head -8 # (--tag-output: one rank per line)
  [[ $rc2 -ne 0 ]] || fail "the impact run over 2 ranks on a full disk returned 0"
  grep -q "Segmentation fault\|signal 11\|Signal: Segmentation" "$work/log2" && fail "segfault (2 ranks)"
  for r in 0 1; do
    grep -aq "^\[1,$r\]<stderr>:impact: error: .*checkpoint $mnt2/out/checkpoint.h5 needs about .* MB free" \
      "$work/log2" || fail "no clear checkpoint message from rank $r"
  done
  [[ ! -e "$mnt2/out/checkpoint.h5" ]] || fail "checkpoint.h5 exists after a failed collective write"
  check_files_complete "$mnt2/out"
  echo "disk full: rc $rc, clean message, $nreal finished realizations intact; 2-rank checkpoint: rc $rc2, clean message on both ranks"
  ;;
concurrent)
  # a held lock (python's lockf is the same fcntl lock) must stop a run before any output
  mkdir -p "$work/held"
  "$py" -c "
import fcntl, os, sys, time
f = open(sys.argv[1], 'a+'); fcntl.lockf(f, fcntl.LOCK_EX); f.write('holder\n'); f.flush()
open(sys.argv[2], 'w').close(); time.sleep(30)" "$work/held/.periscale.lock" "$work/ready" &
  holder=$!
  for _ in $(seq 100); do [[ -e "$work/ready" ]] && break; sleep 0.1; done
  "$bin/random_fields" --set lattice/nx=16 --set lattice/ny=16 --set output/plots=false --output "$work/held" \
    >"$work/held.log" 2>&1 && { kill $holder; fail "ran into a locked output folder"; }
  kill $holder
  grep -q "in use by another run (pid $holder" "$work/held.log" ||
    fail "message does not name the other process: $(cat "$work/held.log")"
  [[ -z $(ls "$work/held" | grep -v '^$') ]] || fail "files written into a locked folder: $(ls "$work/held")"
  # real races: pairs of runs with different seeds; the folder holds one seed's complete output
  refused=0
  for pair in 1 2 3 4 5; do
    d=$work/pair$pair
    "$bin/random_fields" --set ensemble/seed=11 --set ensemble/n_realizations=4 --set lattice/nx=256 --set lattice/ny=256 --set output/plots=false --output "$d" >"$d.a.log" 2>&1 &
    a=$!
    "$bin/random_fields" --set ensemble/seed=22 --set ensemble/n_realizations=4 --set lattice/nx=256 --set lattice/ny=256 --set output/plots=false --output "$d" >"$d.b.log" 2>&1 &
    b=$!
    wait $a; rca=$?
    wait $b; rcb=$?
    [[ $rca -eq 0 || $rcb -eq 0 ]] || fail "pair $pair: neither run finished ($rca, $rcb)"
    [[ $rca -ne 0 || $rcb -ne 0 ]] && refused=$((refused + 1))
    if [[ $rca -ne 0 ]]; then grep -q "in use by another run" "$d.a.log" || fail "pair $pair: $(cat "$d.a.log")"; fi
    if [[ $rcb -ne 0 ]]; then grep -q "in use by another run" "$d.b.log" || fail "pair $pair: $(cat "$d.b.log")"; fi
    check_files_complete "$d"
    "$py" - "$d" <<'EOF' || fail "pair $pair: output mixes seeds"
import sys, pathlib, h5py, numpy
seeds = set()
for p in pathlib.Path(sys.argv[1]).rglob("*.h5"):
    with h5py.File(p, "r") as f:
        if "seed" in f.attrs: seeds.add(int(f.attrs["seed"]))
        for name in f:
            if isinstance(f[name], h5py.Dataset) and f[name].size > 1 and not numpy.any(f[name][()]):
                sys.exit(f"{p}:{name} is all zero")
sys.exit(0 if len(seeds) == 1 else f"seeds {seeds}")
EOF
  done
  echo "concurrent: locked folder refused with the holder's pid; 5 racing pairs each left one complete run ($refused refused by the lock)"
  ;;
truncated_ckpt)
  common=("${small_impact[@]}")
  "$bin/impact" "${common[@]}" --output "$work/whole" >/dev/null 2>&1 || fail "uninterrupted run"
  hash() { "$py" -c "import json,sys; print(json.load(open(sys.argv[1]))['state_hash'])" "$1/summary.json"; }
  want=$(hash "$work/whole")
  for damage in newest both; do
    d=$work/$damage
    "$bin/impact" "${common[@]}" --set debug/sigkill_after_step=50 --output "$d" >/dev/null 2>&1
    [[ -e $d/checkpoint.h5 && -e $d/checkpoint.h5.previous ]] || fail "$damage: two checkpoint generations expected"
    truncate -s $(( $(stat -c %s "$d/checkpoint.h5") / 2 )) "$d/checkpoint.h5"
    [[ $damage == both ]] && truncate -s 3000 "$d/checkpoint.h5.previous"
    "$bin/impact" "${common[@]}" --output "$d" >"$d.log" 2>&1 || fail "$damage: rerun failed: $(tail -3 "$d.log")"
    grep -q "checkpoint .*checkpoint.h5 is unusable" "$d.log" || fail "$damage: no warning about the damaged checkpoint"
    if [[ $damage == newest ]]; then
      grep -q "resumed from the previous checkpoint" "$d.log" || fail "newest: did not fall back to the previous checkpoint"
    else
      grep -q "starting over" "$d.log" || fail "both: did not start over"
    fi
    [[ $(hash "$d") == "$want" ]] || fail "$damage: final state differs from the uninterrupted run"
    [[ ! -e $d/checkpoint.h5 && ! -e $d/checkpoint.h5.previous ]] || fail "$damage: checkpoints left behind"
  done
  echo "truncated checkpoint: fallback to the previous one and fresh start both end bit-identical ($want)"
  # Hardening issue item 8: one NaN in /vx, or /vx scaled by 1.0001, written with h5py into a
  # complete checkpoint (its HDF5 structure intact): the state checksum rejects it
  for tamper in nan scaled; do
    d=$work/tamper_$tamper
    "$bin/impact" "${common[@]}" --set debug/sigkill_after_step=50 --output "$d" >/dev/null 2>&1
    [[ -e $d/checkpoint.h5 ]] || fail "$tamper: no checkpoint"
    "$py" - "$d/checkpoint.h5" "$tamper" <<'PY' || fail "$tamper: h5py could not change the file"
import sys, h5py, numpy as np
with h5py.File(sys.argv[1], "r+") as f:
    v = f["/vx"][...]
    k = int(np.argmax(np.abs(v)))
    v[k] = np.nan if sys.argv[2] == "nan" else v[k] * 1.0001
    f["/vx"][...] = v
PY
    "$bin/impact" "${common[@]}" --output "$d" >"$d.log" 2>&1 || fail "$tamper: rerun failed: $(tail -3 "$d.log")"
    grep -q "checkpoint.h5 is unusable (its state does not match its checksum" "$d.log" ||
      fail "$tamper: the changed checkpoint was not refused: $(grep -i checkpoint "$d.log" | head -3)"
    grep -q "resumed from the previous checkpoint" "$d.log" || fail "$tamper: no fallback to the previous one"
    [[ $(hash "$d") == "$want" ]] || fail "$tamper: final state differs from the uninterrupted run"
  done
  echo "tampered checkpoints (NaN, x1.0001 in /vx): refused by their checksum, the previous one resumed, bit-identical"
  ;;
isa_resume)
  # Hardening issue item 9: killed with the CPU's best kernel, rerun with the generic one: the
  # other kernel's checkpoint is not resumed, and the run ends as a clean generic run does
  common=("${small_impact[@]}")
  hash() { "$py" -c "import json,sys; print(json.load(open(sys.argv[1]))['state_hash'])" "$1/summary.json"; }
  "$bin/impact" "${common[@]}" --set debug/sigkill_after_step=50 --output "$work/killed" >/dev/null 2>&1
  [[ -e $work/killed/checkpoint.h5 ]] || fail "no checkpoint after the kill"
  isa=$("$py" -c "import h5py,sys; a=h5py.File(sys.argv[1])['/'].attrs['kernel_isa']; print(a.decode() if isinstance(a,bytes) else a)" "$work/killed/checkpoint.h5")
  [[ -n $isa ]] || fail "the checkpoint records no kernel"
  if [[ $isa == generic ]]; then echo "skipped: this CPU's best kernel is the generic one"; exit 77; fi
  PERISCALE_KERNEL_ISA=generic "$bin/impact" "${common[@]}" --output "$work/clean_generic" >/dev/null 2>&1 || fail "clean generic run"
  PERISCALE_KERNEL_ISA=generic "$bin/impact" "${common[@]}" --output "$work/killed" >"$work/resume.log" 2>&1 ||
    fail "generic rerun failed: $(tail -3 "$work/resume.log")"
  grep -q "written by the $isa kernel, this run uses generic" "$work/resume.log" ||
    fail "no word that the checkpoint is another kernel's: $(grep -i checkpoint "$work/resume.log" | head -3)"
  [[ $(hash "$work/killed") == $(hash "$work/clean_generic") ]] ||
    fail "the generic rerun does not end as a clean generic run"
  echo "kernel change at resume ($isa -> generic): not resumed, ends bit-identical to a clean generic run"
  ;;
kill_writes)
  # random_fields writes many result files; kill it at 20 random moments of its run
  t0=$(date +%s.%N)
  "$bin/random_fields" --set ensemble/n_realizations=8 --set lattice/nx=256 --set lattice/ny=256 --set output/plots=false --output "$work/ref" >/dev/null 2>&1 || fail "reference run"
  t1=$(date +%s.%N)
  dur=$("$py" -c "print(max(0.05, $t1 - $t0))")
  stale=0
  check_files_complete_but_temporaries() { # a killed writer's temporary is expected, never a final file
    local tmpdir
    tmpdir=$(mktemp -d)
    cp -r "$1"/. "$tmpdir"/ && find "$tmpdir" -name '*.tmp.*' -delete
    check_files_complete "$tmpdir" >/dev/null
    rm -rf "$tmpdir"
  }
  for k in $(seq 20); do
    d=$work/k$k
    "$bin/random_fields" --set ensemble/n_realizations=8 --set lattice/nx=256 --set lattice/ny=256 --set output/plots=false --output "$d" >/dev/null 2>&1 &
    p=$!
    sleep "$("$py" -c "import random; random.seed($k); print(random.uniform(0.02, $dur))")"
    kill -9 $p 2>/dev/null
    wait $p 2>/dev/null
    [[ -d $d ]] || continue # killed before it made its folder
    check_files_complete_but_temporaries "$d"
    # Hardening issue item 10: the next run into the folder removes the dead writer's temporaries
    if [[ -n $(find "$d" -name '*.tmp.*' | head -1) ]]; then
      stale=$((stale + 1))
      "$bin/random_fields" --set ensemble/n_realizations=1 --set lattice/nx=256 --set lattice/ny=256 \
        --set output/plots=false --output "$d" >"$d.log" 2>&1 || fail "rerun into $d failed"
      grep -q "note: removed .*\.tmp\..*no longer runs" "$d.log" || fail "no note of the removed temporary"
      [[ -z $(find "$d" -name '*.tmp.*' | head -1) ]] || fail "a dead writer's temporary file stays in $d"
    fi
  done
  # a live writer's temporary (this shell's pid) stays
  live=$work/ref/fields.h5.tmp.$(hostname | tr -c 'A-Za-z0-9\n-' '-').$$.0123456789
  touch "$live"
  "$bin/random_fields" --set ensemble/n_realizations=1 --set lattice/nx=256 --set lattice/ny=256 \
    --set output/plots=false --output "$work/ref" >/dev/null 2>&1 || fail "rerun into ref"
  [[ -e $live ]] || fail "a live writer's temporary file was removed"
  # and a dead one's goes, whatever the random kills above left (a process that has exited)
  sh -c 'exit 0' & dead=$!
  wait $dead
  stale_tmp=$work/ref/checkpoint.h5.tmp.$(hostname | tr -c 'A-Za-z0-9\n-' '-').$dead.0123456789
  touch "$stale_tmp"
  "$bin/random_fields" --set ensemble/n_realizations=1 --set lattice/nx=256 --set lattice/ny=256 \
    --set output/plots=false --output "$work/ref" >"$work/ref.log" 2>&1 || fail "rerun into ref"
  [[ ! -e $stale_tmp ]] || fail "a dead writer's temporary file stays"
  grep -q "note: removed .*checkpoint.h5.tmp.*no longer runs" "$work/ref.log" || fail "no note of the removed temporary"
  echo "kill during writes: 20 kills, every file under a final name complete; $stale folders with a dead writer's temporary cleaned by the next run, a live one's kept"
  ;;
*) fail "unknown mode $mode" ;;
esac
