#!/usr/bin/env bash
# bounds_convergence statistics and N-phase windows (issue 16, part 3), each checked
# independently of the workflow's own code (Python recomputes from windows.h5):
#  1. sequential sampling stops where the rule says: at every delta either the 95 % CI of C11
#     under d, t, dt is <= target x (<C^d> - <S^t>^-1) or max_realizations is reached, and the
#     counts are whole batches; windows.h5 reproduces the table's means; antithetic pairs are
#     exact complements (phase-1 fractions of windows 2k and 2k+1 sum to 1); the CI is over pair
#     means (recomputed with the Student t quantile).
#  2. the same run on 2 MPI ranks gives the same table byte for byte but the timings
#     (rank-independent batches).
#  3. a 3-phase HDF5 window with a phase table: volume fractions are the file's id counts,
#     Voigt/Reuss/HS from them, per-window C^d <= Voigt and (S^t)^-1 >= Reuss (exact bounds),
#     C^dt symmetric; without a table the error names microstructure/phase_table; a bad table
#     row names the file and line; antithetic on a medium where the swap changes the law is
#     refused.
# Usage: check_bounds_statistics.sh BIN_DIR WORK_DIR MPIEXEC
set -uo pipefail
bin=$1 work=$2 mpiexec=${3:-mpirun}
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAIL: $*" >&2; exit 1; }
B=$bin/bounds_convergence
export OMP_NUM_THREADS=1 OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
ARGS=(--set study/deltas=2,4,8 --set study/realizations=6 --set study/batch=4
      --set study/max_realizations=28 --set study/target_ci_fraction=0.25
      --set study/physics=scalar --set output/plots=false)
"$B" "${ARGS[@]}" --output "$work/seq" >"$work/seq.log" 2>&1 || fail "sequential run: $(tail -3 "$work/seq.log")"
"$mpiexec" --oversubscribe -np 2 "$B" "${ARGS[@]}" --output "$work/seq2" >"$work/seq2.log" 2>&1 ||
  fail "2-rank run: $(tail -3 "$work/seq2.log")"
# every column but the timing (seconds_per_window, column 14)
cut -d, -f1-13,15- "$work/seq/table.csv" >"$work/seq1.csv"
cut -d, -f1-13,15- "$work/seq2/table.csv" >"$work/seq2.csv"
cmp -s "$work/seq1.csv" "$work/seq2.csv" || fail "1 and 2 ranks differ: $(diff "$work/seq1.csv" "$work/seq2.csv" | head -4)"
/usr/bin/python3 - "$work/seq" <<'PY' || fail "sequential sampling checks"
import csv, json, math, sys
import h5py, numpy as np
out = sys.argv[1]
s = json.load(open(f"{out}/summary.json"))
smp = s["sampling"]
assert smp["antithetic"] is True, smp
target, first, batch, nmax = smp["target_ci_fraction"], 6, 4, 28
rows = {(r["bc"], int(r["delta"])): r for r in csv.DictReader(open(f"{out}/table.csv"))
        if r["physics"] == "scalar" and r["component"] == "C11"}
# Student t 0.975 quantile by bisection on the regularized incomplete beta (no scipy)
def t975(df):
    def cdf(t):  # P(T <= t), t >= 0, by numerical integration of the density
        x = np.linspace(0, t, 20001)
        f = math.gamma((df + 1) / 2) / (math.sqrt(df * math.pi) * math.gamma(df / 2)) * (1 + x * x / df) ** (-(df + 1) / 2)
        return 0.5 + np.trapz(f, x)
    lo, hi = 0.0, 50.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cdf(mid) < 0.975 else (lo, mid)
    return 0.5 * (lo + hi)
with h5py.File(f"{out}/windows.h5", "r") as f:
    delta = f["/delta"][:]; vf = f["/volume_fractions"][:]
    C = {bc: f[f"/scalar/{bc}/C"][:] for bc in ("d", "dt")}
    S = f["/scalar/t/S"][:]
    assert np.array_equal(C["dt"], np.transpose(C["dt"], (0, 2, 1))), "C^dt not symmetric"
for pd in smp["per_delta"]:
    d, n = pd["delta"], pd["windows"]
    assert first <= n <= nmax and (n == nmax or (n - first) % batch == 0), pd
    sel = delta == d
    assert sel.sum() == n, (d, sel.sum(), n)
    f1 = vf[sel, 1]
    assert np.allclose(f1[0::2] + f1[1::2], 1.0, atol=1e-15), "antithetic pairs are not complements"
    vals = {"d": C["d"][sel, 0, 0], "dt": C["dt"][sel, 0, 0], "t": S[sel, 0, 0]}
    ci = {}
    for bc, v in vals.items():
        r = rows[(bc, d)]
        assert int(r["windows"]) == n and int(r["independent_samples"]) == n // 2, r
        units = 0.5 * (v[0::2] + v[1::2])
        m = v.mean()
        shown = np.linalg.inv(S[sel].mean(axis=0))[0, 0] if bc == "t" else m  # <S^t>^-1
        assert abs(shown - float(r["ensemble_mean"])) <= 1e-9 * shown, (bc, d, shown, r["ensemble_mean"])
        c = t975(len(units) - 1) * units.std(ddof=1) / math.sqrt(len(units))
        if bc == "t":
            c /= m * m
        assert abs(c - float(r["ci95"])) <= 1e-6 * c, (bc, d, c, r["ci95"])
        ci[bc] = c
    gap = float(rows[("d", d)]["ensemble_mean"]) - float(rows[("t", d)]["ensemble_mean"])
    ok = all(ci[bc] <= target * gap for bc in ci)
    assert ok == pd["target_reached"], (pd, ci, gap)
    assert ok or n == nmax, ("stopped early", pd, ci, gap)
reached = [p["target_reached"] for p in smp["per_delta"]]
assert any(reached) and not all(reached), ("the run should exercise both stops", smp["per_delta"])
print("sequential sampling: counts", [p["windows"] for p in smp["per_delta"]], "reached", reached)
PY
# 3. three phases from a file
/usr/bin/python3 - "$work" <<'PY' || fail "cannot write the 3-phase window"
import sys, h5py, numpy as np
d = sys.argv[1]; rng = np.random.default_rng(3)
a = rng.choice(3, size=(12, 12), p=[0.5, 0.3, 0.2]).astype(float)
with h5py.File(f"{d}/w3.h5", "w") as f: f["phase"] = a
open(f"{d}/phases.csv", "w").write("# three isotropic phases\nphase,name,bulk_modulus_Pa,shear_modulus_Pa,conductivity,density_kg_m3\n"
  "0,matrix,10e9,6e9,1,2600\n1,stiff,50e9,30e9,8,2800\n2,soft,3e9,1e9,0.2,1500\n")
open(f"{d}/bad.csv", "w").write("phase,name,bulk_modulus_Pa,shear_modulus_Pa,conductivity,density_kg_m3\n"
  "0,matrix,10e9,6e9,1,2600\n1,stiff,-5,30e9,8,2800\n2,soft,3e9,1e9,0.2,1500\n")
PY
H=(--set microstructure/type=hdf5 --set microstructure/hdf5_file="$work/w3.h5" --set output/plots=false)
"$B" "${H[@]}" --set microstructure/phase_table="$work/phases.csv" --output "$work/three" >"$work/three.log" 2>&1 ||
  fail "3-phase window: $(tail -3 "$work/three.log")"
/usr/bin/python3 - "$work" <<'PY' || fail "3-phase checks"
import json, sys, h5py, numpy as np
d = sys.argv[1]
ids = h5py.File(f"{d}/w3.h5", "r")["phase"][:]
s = json.load(open(f"{d}/three/summary.json"))
c = np.array([(ids == q).mean() for q in range(3)])
assert s["volume_fractions_from"] == "file" and np.allclose(s["volume_fractions"], c, rtol=1e-9, atol=0)  # JSON: 10 digits, s["volume_fractions"]
k = np.array([1, 8, 0.2]); K = np.array([10e9, 50e9, 3e9]); G = np.array([6e9, 30e9, 1e9])
assert abs(s["scalar_voigt"] - (c * k).sum()) < 1e-9 * (c * k).sum()
assert abs(s["scalar_reuss"] - 1 / (c / k).sum()) < 1e-9 / (c / k).sum()
lo, hi = s["scalar_hashin_shtrikman"]
assert 1 / (c / k).sum() < lo < hi < (c * k).sum(), (lo, hi)
with h5py.File(f"{d}/three/windows.h5", "r") as f:
    for ph, voigt, reuss in (("scalar", (c * k).sum(), 1 / (c / k).sum()),):
        Cd = f[f"/{ph}/d/C"][0]; St = f[f"/{ph}/t/S"][0]; Cdt = f[f"/{ph}/dt/C"][0]
        assert Cd[0, 0] <= voigt * (1 + 1e-12) and 1 / St[0, 0] >= reuss * (1 - 1e-12), (Cd, St)
        assert 1 / St[0, 0] <= Cdt[0, 0] <= Cd[0, 0], (St, Cdt, Cd)
    Ce = f["/elasticity/d/C"][0]
    assert np.array_equal(Ce, Ce.T)
    # plane-strain Voigt bound on C11 = sum c (K + 4G/3)
    assert Ce[0, 0] <= (c * (K + 4 * G / 3)).sum() * (1 + 1e-12)
print("3-phase window: fractions", c)
PY
expect_error() { # name, regex, args...
  local name=$1 re=$2; shift 2
  "$B" "$@" --output "$work/$name" >"$work/$name.log" 2>&1 && fail "$name: accepted"
  grep -Eq "$re" "$work/$name.log" || fail "$name: message: $(tail -2 "$work/$name.log")"
  [[ ! -e $work/$name/report.md ]] || fail "$name: wrote a report"
}
expect_error no_table "microstructure/phase_table.*every id 0..2" "${H[@]}"
expect_error bad_row "bad.csv:3.*bulk_modulus_Pa" "${H[@]}" --set microstructure/phase_table="$work/bad.csv"
expect_error table_not_hdf5 "microstructure/phase_table.*type = hdf5" --set microstructure/phase_table="$work/phases.csv"
expect_error antithetic "study/antithetic.*checkerboard" --set microstructure/type=inclusions --set study/antithetic=true
expect_error vf_hdf5 "microstructure/volume_fraction.*file" "${H[@]}" --set microstructure/phase_table="$work/phases.csv" --set microstructure/volume_fraction=0.3
echo "bounds_convergence statistics and N-phase windows: all as expected"
