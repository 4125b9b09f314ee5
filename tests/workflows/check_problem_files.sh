#!/bin/bash
# User-defined problems (the impact workflow's problem section), one ctest per mode:
#   features  tests/workflows/problems/every_feature.prm (every shape, boundary-condition kind,
#             time function, bounded crack and probe): its tables; a SIGKILLed run resumed from
#             its checkpoint ends with the uninterrupted run's state hash and load_time.csv;
#             2 MPI ranks give the 1-rank state hash and load_time.csv; --help documents the
#             named sections, --print-parameters of a problem file prints them; every other
#             bond model (elastic_brittle, microelastic, lps) runs it a few steps; a body cut
#             from a voxel label image with a material per label (nodes, mass)
#   paper     examples/problems/paper_impact.prm poses the paper's problem: the default run's
#             state hash, bit for bit
#   errors    bad problem files stop before any work with one error naming the entry and the
#             file line
#   ensemble  tests/workflows/problems/ensemble.prm as a Monte Carlo study (ensemble/): one job,
#             the same split into two realization ranges and a gather, 2 MPI ranks, and a run
#             SIGKILLed after two realizations then rerun all give the same ensemble tables,
#             byte for byte; a rerun runs nothing; the statistics agree with the rows
#             (check_problem_ensemble.py)
#   examples  examples/problems/brazilian_disc.prm, sphere_on_plate.prm and pushed_bar.prm against their
#             references (tests/workflows/check_problem_examples.py)
# Usage: check_problem_files.sh MODE BIN_DIR WORK_DIR SOURCE_DIR MPIEXEC
set -u
mode=$1 bin=$2 work=$3 src=$4 mpiexec=$5
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fail() { echo "FAIL: $*"; exit 1; }
export OMP_NUM_THREADS=2 OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
CRASH='Segmentation|Aborted|core dumped|terminate called|Stacktrace'
hash_of() { grep -o '"state_hash": "[0-9]*"' "$1/summary.json" | grep -o '[0-9]*'; }
features=$src/tests/workflows/problems/every_feature.prm

expect_error() { # NAME PATTERN...: runs $NAME.prm, expects rc 1 and an error matching each
  local name=$1
  shift
  "$bin/impact" "$name.prm" --output "out_$name" >"$name.out" 2>"$name.log"
  local rc=$?
  [[ $rc -eq 1 ]] || fail "$name: rc $rc (expected 1): $(tail -3 "$name.log")"
  grep -Eq "$CRASH" "$name.log" && fail "$name: crash output: $(tail -3 "$name.log")"
  [[ $(grep -c "error:" "$name.log") -eq 1 ]] || fail "$name: not one error line: $(cat "$name.log")"
  local pattern
  for pattern in "$@"; do
    grep -Eq -- "$pattern" "$name.log" || fail "$name: the error does not say '$pattern': $(cat "$name.log")"
  done
  [[ -e "out_$name/summary.json" || -e "out_$name/load_time.csv" ]] && fail "$name: wrote results"
  echo "ok: $name: $(grep error: "$name.log" | cut -c1-200)"
}

# a two-body problem with one edit: problem FILE "extra lines" (appended)
base() {
  cat >"$1.prm" <<PRM
subsection problem
  set bodies = plate, ball
  set boundary_conditions = hold
  $2
end
subsection discretization
  set spacing = 1e-3
end
subsection solver
  set end_time = 1e-6
end
subsection body: plate
  set shape  = box
  set corner = 0, 0, 0
  set size   = 0.01, 0.01, 0.004
end
subsection body: ball
  set material = steel_4340
  set shape    = sphere
  set centre   = 0.005, 0.005, 0.007
  set radius   = 0.003
  set velocity = 0, 0, -100
end
subsection boundary: hold
  set region = face -z of plate
  set kind   = fixed
end
$3
PRM
}

case $mode in
features)
  cp "$src/tests/workflows/problems/"* . || fail "copy"
  "$bin/impact" every_feature.prm --output full >full.log 2>&1 || fail "every_feature: $(tail -3 full.log)"
  for f in load_time.csv loads.csv probes.csv planes.csv damage.csv energy.csv crack.h5 snapshots.xdmf \
           snapshot_000.h5 snapshot_001.h5 report.md summary.json; do
    [[ -s full/$f ]] || fail "every_feature: no $f"
  done
  # 4 conditions x 6 columns + time; 1 + 4 line points, 6 each + time
  [[ $(sed -n 2p full/load_time.csv | tr ',' '\n' | wc -l) -eq 25 ]] || fail "load_time.csv columns"
  [[ $(sed -n 2p full/probes.csv | tr ',' '\n' | wc -l) -eq 31 ]] || fail "probes.csv columns"
  [[ $(sed -n 2p full/loads.csv | tr ',' '\n' | wc -l) -eq 7 ]] || fail "loads.csv columns"
  [[ $(grep -vc '^#' full/load_time.csv) -eq 22 ]] || fail "load_time.csv: 21 samples expected"
  [[ -e full/checkpoint.h5 ]] && fail "the checkpoint of a complete run stays"
  # killed after step 25 (a checkpoint every 10 steps), then the same command resumes
  "$bin/impact" every_feature.prm --output killed --set debug/sigkill_after_step=25 >k1.log 2>&1
  [[ $? -eq 137 ]] || fail "sigkill run did not die by SIGKILL: $(tail -2 k1.log)"
  "$bin/impact" every_feature.prm --output killed >k2.log 2>&1 || fail "resume: $(tail -3 k2.log)"
  grep -q "resumed from checkpoint at step 20" k2.log || fail "did not resume at step 20: $(cat k2.log)"
  [[ $(hash_of killed) == $(hash_of full) ]] || fail "resumed state hash $(hash_of killed) != $(hash_of full)"
  cmp -s killed/load_time.csv full/load_time.csv || fail "resumed load_time.csv differs"
  cmp -s killed/probes.csv full/probes.csv || fail "resumed probes.csv differs"
  cmp -s killed/energy.csv full/energy.csv || fail "resumed energy.csv (boundary and load work) differs"
  echo "ok: resumed run = uninterrupted run (state hash $(hash_of full))"
  "$mpiexec" --oversubscribe -np 2 "$bin/impact" every_feature.prm --output np2 \
    --set solver/threads=1 >np2.log 2>&1 || fail "2 ranks: $(tail -3 np2.log)"
  [[ $(hash_of np2) == $(hash_of full) ]] || fail "2-rank state hash $(hash_of np2) != $(hash_of full)"
  for f in load_time.csv loads.csv probes.csv planes.csv damage.csv energy.csv; do
    cmp -s np2/$f full/$f || fail "2 ranks: $f differs"
  done
  echo "ok: 2 ranks = 1 rank"
  # every bond model on the problem (the default is microplastic): a few steps each (the run's
  # own guard stops a growing energy); the state-based lps is other physics than a bond law
  for model in elastic_brittle microelastic lps; do
    "$bin/impact" every_feature.prm --output model_$model --set solver/bond_model=$model \
      --set solver/end_time=1e-6 --set output/times=1e-6 >model_$model.log 2>&1 ||
      fail "bond model $model: $(tail -3 model_$model.log)"
    echo "ok: bond model $model runs the problem ($(grep -o '"unaccounted_energy_fraction": [^,]*' model_$model/summary.json))"
  done
  [[ $(hash_of model_lps) != $(hash_of model_elastic_brittle) ]] || fail "lps gave the bond-based state"
  # a body cut from a voxel label image (12 x 8 x 4 voxels of 1 mm: label 1 for x < 6 mm, 2
  # beyond, 0 in a 2 x 2 mm hole through z): one node per voxel of label > 0; label 2 steel, the
  # rest the body's granite; its momentum at 1 m/s is sum(rho_label h^3) (Table 1 densities)
  /usr/bin/python3 - <<'PY' || fail "labels.h5"
import h5py, numpy as np
lab = np.ones((12, 8, 4), dtype=np.int32)
lab[6:] = 2
lab[2:4, 3:5, :] = 0
with h5py.File("labels.h5", "w") as f:
    f["labels"] = lab
PY
  cat >voxels.prm <<'PRM'
subsection problem
  set bodies = slab
end
subsection discretization
  set spacing = 1e-3
end
subsection solver
  set end_time = 2e-7
end
subsection output
  set times = 2e-7
end
subsection body: slab
  set shape            = voxels
  set labels_hdf5_file = labels.h5
  set voxel_size       = 1e-3
  set corner           = 0.01, 0, 0
  set label_materials  = 2: steel_4340
  set velocity         = 0, 0, 1
end
PRM
  "$bin/impact" voxels.prm --output voxels >voxels.log 2>&1 || fail "voxels: $(tail -3 voxels.log)"
  grep -q '"nodes": 368,' voxels/summary.json || fail "voxels: not 368 nodes: $(head -c 300 voxels/summary.json)"
  /usr/bin/python3 - <<'PY' || fail "voxels: momentum"
rows = [l for l in open("voxels/energy.csv") if not l.startswith("#")]
pz = float(rows[1].split(",")[rows[0].strip().split(",").index("momentum_z_kg_m_s")])
want = (176 * 2627.0 + 192 * 7850.0) * 1e-9  # granite, steel (Table 1) x h^3 x 1 m/s
assert abs(pz / want - 1) < 1e-12, (pz, want)
print(f"ok: voxels: 368 nodes, momentum {pz:.9g} = sum rho h^3 v {want:.9g}")
PY
  "$bin/impact" voxels.prm --output voxels2 --set "body: slab/labels=2" >voxels2.log 2>&1 ||
    fail "voxels labels=2: $(tail -3 voxels2.log)"
  grep -q '"nodes": 192,' voxels2/summary.json || fail "voxels labels=2: not 192 nodes"
  cat >problem.json <<'JSON'
{
  "problem": {"bodies": "plate, ball", "boundary_conditions": "hold"},
  "discretization": {"spacing": "1e-3"},
  "solver": {"end_time": "1e-6"},
  "output": {"times": "1e-6"},
  "body: plate": {"shape": "box", "corner": "0, 0, 0", "size": "0.01, 0.01, 0.004"},
  "body: ball": {"material": "steel_4340", "shape": "sphere", "centre": "0.005, 0.005, 0.007",
                 "radius": "0.003", "velocity": "0, 0, -100"},
  "boundary: hold": {"region": "face -z of plate", "kind": "fixed"}
}
JSON
  "$bin/impact" problem.json --output json --set "boundary: hold/kind=velocity" \
    --set "boundary: hold/prescribed=0, 0, -1" >json.log 2>&1 || fail "JSON problem file: $(tail -2 json.log)"
  grep -q "| hold | 100 |" json/report.md || fail "JSON problem file: the boundary's 100 nodes not reported"
  grep -Eq "set kind +[=] velocity" json/parameters.prm || fail "JSON: --set of a named section not applied"
  "$bin/impact" --help >help.txt 2>&1 || fail "--help"
  for s in "body: NAME" "shape: NAME" "boundary: NAME" "crack: NAME" "probe: NAME"; do
    grep -q "# subsection $s" help.txt || fail "--help does not document '$s'"
  done
  "$bin/impact" every_feature.prm --print-parameters >printed.prm 2>&1 || fail "--print-parameters"
  grep -q "subsection boundary: pull_block" printed.prm || fail "--print-parameters: no named sections"
  "$bin/impact" printed.prm --output reprinted --set solver/end_time=2e-7 --set output/times=2e-7 \
    >rp.log 2>&1 ||
    fail "the printed parameters do not run: $(tail -2 rp.log)"
  ;;
paper)
  common=(--set discretization/spacing=1e-3 --set solver/end_time=3e-6)
  "$bin/impact" "${common[@]}" --output default >d.log 2>&1 || fail "default: $(tail -2 d.log)"
  "$bin/impact" "$src/examples/problems/paper_impact.prm" "${common[@]}" --output file >f.log 2>&1 ||
    fail "paper_impact.prm: $(tail -2 f.log)"
  [[ -n $(hash_of default) && $(hash_of file) == $(hash_of default) ]] ||
    fail "paper_impact.prm state hash $(hash_of file) != default $(hash_of default)"
  echo "ok: paper_impact.prm = the default run (state hash $(hash_of default))"
  ;;
errors)
  base unknown_body "" "subsection boundary: hold
  set region = face -z of slab
end"
  # (the second boundary: section of the same name is the same section: region replaced)
  expect_error unknown_body "slab" "boundary: hold/region" "problem/bodies" "unknown_body.prm:[0-9]+"
  base bad_face "" "subsection boundary: hold
  set region = face up of plate
end"
  expect_error bad_face "boundary: hold/region" "face F of NAME"
  base empty_region "set shapes = far" "subsection shape: far
  set corner = 1, 1, 1
  set size = 0.001, 0.001, 0.001
end
subsection boundary: hold
  set region = shape far
end"
  expect_error empty_region "boundary: hold/region" "selects no node"
  base overlap "" "subsection body: ball
  set centre = 0.005, 0.005, 0.003
end"
  expect_error overlap "body: ball/shape" "overlaps body plate"
  # a body inside another's box, in its hole with a gap of more than a spacing: accepted, and
  # 2 ranks give the 1-rank state (nested boxes, a boundary condition on the outer body)
  base nested "set shapes = slab, pit" "subsection shape: slab
  set shape = box
  set corner = 0, 0, 0
  set size = 0.012, 0.012, 0.008
end
subsection shape: pit
  set shape = sphere
  set centre = 0.006, 0.006, 0.008
  set radius = 0.0045
end
subsection body: plate
  set shape = difference
  set parts = slab, pit
end
subsection body: ball
  set centre = 0.006, 0.006, 0.0075
  set radius = 0.0025
end"
  "$bin/impact" nested.prm --output nested >nested.log 2>&1 || fail "nested bodies: $(tail -3 nested.log)"
  "$mpiexec" --oversubscribe -np 2 "$bin/impact" nested.prm --output nested2 --set solver/threads=1 \
    >nested2.log 2>&1 || fail "nested bodies on 2 ranks: $(tail -3 nested2.log)"
  [[ $(hash_of nested2) == $(hash_of nested) ]] || fail "nested: 2-rank state hash differs"
  base too_small "" "subsection body: ball
  set radius = 0.0001
end"
  expect_error too_small "body: ball/radius" "at least one spacing"
  base no_node "set shapes = s1" "subsection shape: s1
  set shape = sphere
  set centre = 0.005, 0.005, 0.007
  set radius = 0.003
end
subsection body: ball
  set shape = difference
  set parts = s1, s1
end"
  expect_error no_node "body: ball/shape" "at least one node"
  base custom_missing "" "subsection body: plate
  set material = custom
  set density = 2000
end"
  expect_error custom_missing "body: plate/bulk_sound_speed" "material = custom"
  base bad_density "" "subsection body: plate
  set density = -5
end"
  expect_error bad_density "body: plate/density" "\\(0, 100000\\]"
  base bad_ramp "" "subsection boundary: hold
  set kind = velocity
  set prescribed = 0, 0, 1
  set time_function = ramp 2e-6 1e-6
end"
  expect_error bad_ramp "boundary: hold/time_function"
  base missing_table "" "subsection boundary: hold
  set kind = velocity
  set prescribed = 0, 0, 1
  set time_function = table nowhere.csv
end"
  expect_error missing_table "boundary: hold/time_function" "nowhere.csv"
  printf 't,f\n0,0\n1e-6,abc\n' > bad_rows.csv
  base bad_table "" "subsection boundary: hold
  set kind = velocity
  set prescribed = 0, 0, 1
  set time_function = table bad_rows.csv
end"
  expect_error bad_table "boundary: hold/time_function" "bad_rows.csv:3"
  base free_everywhere "" "subsection boundary: hold
  set kind = velocity
  set prescribed = -, -, -
end"
  expect_error free_everywhere "boundary: hold/prescribed" "at least one constrained"
  base cycle "set shapes = a, b" "subsection shape: a
  set shape = union
  set parts = b
end
subsection shape: b
  set shape = difference
  set parts = a, a
end"
  expect_error cycle "shape: [ab]/parts" "contain themselves"
  base unknown_key "" "subsection body: plate
  set colour = red
end"
  expect_error unknown_key "unknown parameter 'body: plate/colour'"
  base bad_name "set probes = 2fast" ""
  expect_error bad_name "problem/probes" "letters, digits"
  base plane_outside "set probes = far_plane" "subsection probe: far_plane
  set kind = plane
  set point = 0, 0, 1
  set normal = 0, 0, 1
end"
  expect_error plane_outside "probe: far_plane/point" "no node"
  base crack_nothing "set cracks = c" "subsection crack: c
  set point = 0, 0, 5
  set normal = 0, 0, 1
end"
  expect_error crack_nothing "crack: c/point" "separates no bond"
  base voxels_missing "" "subsection body: plate
  set shape = voxels
  set labels_hdf5_file = nowhere.h5
end"
  expect_error voxels_missing "body: plate/labels_hdf5_file" "nowhere.h5"
  base labels_not_voxels "" "subsection body: plate
  set label_materials = 2: steel_4340
end"
  expect_error labels_not_voxels "body: plate/label_materials" "unless shape = voxels"
  base not_random "" "subsection ensemble
  set realizations = 3
end"
  expect_error not_random "ensemble/realizations" "without random heterogeneity"
  base bad_range "" "subsection body: plate
  set node_perturbation = 0.05
end
subsection ensemble
  set realizations = 3
  set realization_range = 2:1
end"
  expect_error bad_range "ensemble/realization_range" "a < b"
  ;;
ensemble)
  cp "$src/tests/workflows/problems/ensemble.prm" . || fail "copy"
  tables="ensemble.csv ensemble_summary.csv ensemble_load_time.csv"
  same() { # DIR: its tables are one's, byte for byte
    local f
    for f in $tables; do cmp -s "one/$f" "$1/$f" || fail "$1/$f differs from one job's"; done
    echo "ok: $1: the same tables as one job"
  }
  "$bin/impact" ensemble.prm --output one >one.log 2>&1 || fail "one job: $(tail -3 one.log)"
  for f in $tables summary.json report.md naive.h5 realizations/r00003.h5; do
    [[ -s one/$f ]] || fail "one job: no $f"
  done
  "$bin/impact" ensemble.prm --output one >again.log 2>&1 || fail "rerun: $(tail -3 again.log)"
  grep -q "5 run(s) in this job, 5 already done" again.log || fail "a rerun ran again: $(cat again.log)"
  same one
  "$bin/impact" ensemble.prm --output split --set ensemble/realization_range=0:2 \
    --set ensemble/stage=run >s1.log 2>&1 || fail "range 0:2: $(tail -3 s1.log)"
  [[ -e split/ensemble.csv ]] && fail "stage run gathered"
  "$bin/impact" ensemble.prm --output split --set ensemble/realization_range=2:4 \
    --set ensemble/stage=run >s2.log 2>&1 || fail "range 2:4: $(tail -3 s2.log)"
  "$bin/impact" ensemble.prm --output split --set ensemble/stage=gather >s3.log 2>&1 ||
    fail "gather: $(tail -3 s3.log)"
  same split
  "$mpiexec" --oversubscribe -np 2 "$bin/impact" ensemble.prm --output two >two.log 2>&1 ||
    fail "2 ranks: $(tail -3 two.log)"
  same two
  "$bin/impact" ensemble.prm --output killed --set debug/sigkill_after_realizations=2 \
    >k1.log 2>&1
  rc=$?
  [[ $rc -eq 137 ]] || fail "the SIGKILL run ended with rc $rc: $(tail -3 k1.log)"
  [[ -e killed/ensemble.csv ]] && fail "a killed ensemble wrote its tables"
  "$bin/impact" ensemble.prm --output killed >k2.log 2>&1 || fail "resume: $(tail -3 k2.log)"
  grep -q "5 run(s) in this job, 2 already done" k2.log || fail "resume: $(head -3 k2.log)"
  same killed
  /usr/bin/python3 "$src/tests/workflows/check_problem_ensemble.py" one || fail "ensemble statistics"
  ;;
examples)
  for ex in brazilian_disc sphere_on_plate pushed_bar; do
    /usr/bin/time -f "%e" -o $ex.wall "$bin/impact" "$src/examples/problems/$ex.prm" --output $ex \
      --set output/plots=false >$ex.log 2>&1 || fail "$ex: $(tail -3 $ex.log)"
    echo "$ex: $(cat $ex.wall) s wall"
  done
  /usr/bin/python3 "$src/tests/workflows/check_problem_examples.py" . || fail "example checks"
  # examples/README.md's ensemble command, shortened: 2 realizations to 20 us
  "$bin/impact" "$src/examples/problems/brazilian_disc.prm" --output weibull --set output/plots=false \
    --set "body: disc/random_property=critical_stretch" --set "body: disc/marginal/distribution=weibull" \
    --set "body: disc/marginal/weibull_shape=5" --set "body: disc/marginal/mean=0.000256" \
    --set "body: disc/marginal/weibull_scale_from_mean=true" --set "body: disc/marginal/correlated=false" \
    --set ensemble/realizations=2 --set solver/end_time=2e-5 --set output/times=2e-5 >weibull.log 2>&1 ||
    fail "the disc's ensemble: $(tail -3 weibull.log)"
  grep -q "^push_top_peak_reaction_N,N,2," weibull/ensemble_summary.csv || fail "the disc's ensemble: no summary row"
  echo "ok: the disc's ensemble command runs"
  ;;
*) fail "unknown mode $mode" ;;
esac
echo "check_problem_files $mode: passed"
