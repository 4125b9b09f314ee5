#!/bin/bash
# Every workflow's command line (issue 14): --version names revision and dependency versions;
# --print-parameters writes a complete file that reads back to the same parameters, as PRM and as
# JSON (ordinary keys); --help prints allowed values; --print-parameters creates no folder.
# Usage: check_cli.sh BIN_DIR WORK_DIR
set -u
bin=$1 work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fail() { echo "FAIL: $*"; exit 1; }
for w in random_fields bounds_convergence permeability_bounds finite_strain_bounds pipeline impact \
         uncorrelated_heterogeneity \
         density_random_field timestep_stability; do
  B=$bin/$w
  v=$($B --version) || fail "$w --version rc $?"
  for k in "git revision" "deal.II: *9\." "HDF5: *1\." "FFTW" "MPI:" "target ISA"; do
    grep -q "$k" <<<"$v" || fail "$w --version lacks '$k'"
  done
  h=$($B --help) || fail "$w --help rc $?"
  grep -q "# allowed: \[Double\|# allowed: \[Selection\|# allowed: \[Integer" <<<"$h" ||
    fail "$w --help prints no allowed values"
  grep -q "^ *set [a-z_0-9]* = " <<<"$h" || fail "$w --help prints no defaults"
  $B --print-parameters prm > $w.prm || fail "$w --print-parameters prm"
  $B --print-parameters json > $w.json || fail "$w --print-parameters json"
  grep -q "_5f" $w.json && fail "$w JSON has mangled keys"
  grep -q "\"documentation\"" $w.json && fail "$w --print-parameters json is not the plain form"
  $B $w.prm --print-parameters prm > $w.from_prm.prm || fail "$w reading its own PRM"
  $B $w.json --print-parameters prm > $w.from_json.prm || fail "$w reading its own JSON"
  cmp -s $w.prm $w.from_prm.prm || fail "$w PRM round trip differs"
  cmp -s $w.prm $w.from_json.prm || fail "$w JSON round trip differs"
  [ -e results ] && fail "$w --print-parameters created an output folder"
done
# Ordinary JSON keys whose underscores look like deal.II escapes ("_fa" in contact_factor,
# "_da" in hdf5_dataset) are read as written.
cat > plain.json <<'J'
{ "contact": { "contact_factor": 20, "max_distance_factor": 1.2 },
  "discretization": { "spacing": 0.002 } }
J
$bin/impact plain.json --print-parameters prm | tr -s ' ' | grep -q "set contact_factor = 20" ||
  fail "plain JSON key contact_factor not applied"
$bin/impact plain.json --set contact/contact_factor=25 --print-parameters prm | tr -s ' ' |
  grep -q "set contact_factor = 25" || fail "--set after JSON not applied"
echo "all workflows: --version, --help, --print-parameters prm/json round trips: ok"
