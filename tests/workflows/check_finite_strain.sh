#!/usr/bin/env bash
# finite_strain_bounds (issue 16, part 2), checked independently of the workflow's own code
# (Python recomputes from windows.h5 and from the closed-form neo-Hookean response):
#  1. per window and step the energies of the nested admissible sets are ordered,
#     W^d >= W^dt >= W^t, and the Hill-Mandel residuals are at round-off;
#  2. per window, W^d is below the affine (Voigt-type) bound with the window's own inclusion
#     fraction (closed form, lateral stretch from sum c_i P22_i = 0, solved here);
#  3. the table's means and CIs are those of windows.h5 (Student t quantile recomputed);
#  4. 2 MPI ranks x 1 thread give the same table as 1 rank x 2 threads, but the timings;
#  5. an HDF5 laminate stretched along its layers under dt: <P11> = sum c_i P11_i exactly;
#  6. the checkerboard medium runs; max_stretch = 1 is refused naming the parameter and origin;
#  7. 3D, neo-Hookean spheres in an Ogden (isochoric) matrix: per window and step the ordering,
#     the Hill-Mandel residuals, and W^d below the affine bound recomputed here from the
#     principal-stretch closed forms of both laws with the window's own fraction; the iterative
#     solver (CG + AMG) on 2 ranks x 1 thread gives the table of 1 rank x 2 threads, and the
#     direct solver's within 1e-8; a mismatched Ogden list is refused naming the parameter.
# Usage: check_finite_strain.sh BIN_DIR WORK_DIR MPIEXEC
set -uo pipefail
bin=$1 work=$2 mpiexec=${3:-mpirun}
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAIL: $*" >&2; exit 1; }
B=$bin/finite_strain_bounds
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
ARGS=(--set study/deltas=1,2 --set study/realizations=5 --set microstructure/grain_pixels=5
      --set finite_strain/load_steps=3 --set output/plots=false)
OMP_NUM_THREADS=2 "$B" "${ARGS[@]}" --output "$work/a" >"$work/a.log" 2>&1 || fail "run: $(tail -3 "$work/a.log")"
OMP_NUM_THREADS=1 "$mpiexec" --oversubscribe -np 2 "$B" "${ARGS[@]}" --output "$work/b" >"$work/b.log" 2>&1 ||
  fail "2-rank run: $(tail -3 "$work/b.log")"
# every column but the timing (seconds_per_window, column 11)
cut -d, -f1-10,12- "$work/a/table.csv" >"$work/a.csv"
cut -d, -f1-10,12- "$work/b/table.csv" >"$work/b.csv"
cmp -s "$work/a.csv" "$work/b.csv" || fail "ranks/threads change the table: $(diff "$work/a.csv" "$work/b.csv" | head -4)"
/usr/bin/python3 - "$work/a" <<'PY' || fail "ensemble checks"
import csv, math, sys
import h5py, numpy as np
out = sys.argv[1]
def uniaxial(lam, phases, c):
    l2 = 1.0
    for _ in range(100):
        f = df = 0.0
        for (G, K), ci in zip(phases, c):
            L = K - 2 * G / 3; lnJ = math.log(lam * l2)
            f += ci * (G * (l2 - 1 / l2) + L * lnJ / l2)
            df += ci * (G * (1 + 1 / l2**2) + L * (1 - lnJ) / l2**2)
        l2 -= f / df
    lnJ = math.log(lam * l2)
    P = sum(ci * (G * (lam - 1 / lam) + (K - 2 * G / 3) * lnJ / lam) for (G, K), ci in zip(phases, c))
    W = sum(ci * (0.5 * G * (lam**2 + l2**2 - 2 - 2 * lnJ) + 0.5 * (K - 2 * G / 3) * lnJ**2) for (G, K), ci in zip(phases, c))
    return l2, P, W
def t975(df):
    def cdf(t):
        x = np.linspace(0, t, 20001)
        f = math.gamma((df + 1) / 2) / (math.sqrt(df * math.pi) * math.gamma(df / 2)) * (1 + x * x / df) ** (-(df + 1) / 2)
        return 0.5 + np.trapz(f, x)
    lo, hi = 0.0, 50.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cdf(mid) < 0.975 else (lo, mid)
    return 0.5 * (lo + hi)
phases = [(1e9, 2.5e9), (1e10, 2.5e10)]
with h5py.File(f"{out}/windows.h5", "r") as f:
    delta = f["/delta"][:]; frac = f["/inclusion_fraction"][:]; lam = f["/stretch"][:]
    W = {bc: f[f"/{bc}/energy"][:] for bc in ("d", "dt", "t")}
    P = {bc: f[f"/{bc}/nominal_stress"][:] for bc in ("d", "dt", "t")}
    hm = max(f[f"/{bc}/hill_mandel"][:].max() for bc in ("d", "dt", "t"))
assert hm < 1e-7, hm
tol = 1e-9
assert np.all(W["d"][:, 1:] >= W["dt"][:, 1:] * (1 - tol)), "W^d < W^dt"
assert np.all(W["dt"][:, 1:] >= W["t"][:, 1:] * (1 - tol)), "W^dt < W^t"
for i in range(delta.size):
    for k in range(1, lam.size):
        bound = uniaxial(lam[k], phases, [1 - frac[i], frac[i]])[2]
        assert W["d"][i, k] <= bound * (1 + 1e-9), (i, k, W["d"][i, k], bound)
rows = {(r["bc"], int(r["delta"]), round(float(r["stretch"]), 9)): r for r in csv.DictReader(open(f"{out}/table.csv"))}
for d in sorted(set(delta.astype(int))):
    sel = delta == d; n = int(sel.sum())
    for bc in ("d", "dt", "t"):
        for k in range(1, lam.size):
            r = rows[(bc, d, round(lam[k], 9))]
            x = P[bc][sel, k]
            assert abs(x.mean() - float(r["nominal_stress_Pa"])) <= 1e-8 * abs(x.mean()), (bc, d, k)
            ci = t975(n - 1) * x.std(ddof=1) / math.sqrt(n)
            assert abs(ci - float(r["ci95_Pa"])) <= 1e-5 * ci, (bc, d, k, ci, r["ci95_Pa"])
            assert abs(W[bc][sel, k].mean() - float(r["energy_J_m3"])) <= 1e-8 * W[bc][sel, k].mean()
print("ordering, affine bound and table checked on", delta.size, "windows")
PY
# 5. an HDF5 laminate: rows j % 5 < 3 matrix (0), else inclusion (1); layers normal to y
/usr/bin/python3 - "$work" <<'PY' || fail "cannot write the laminate"
import sys, h5py, numpy as np
a = np.zeros((8, 10)); a[:, [3, 4, 8, 9]] = 1
with h5py.File(f"{sys.argv[1]}/lam.h5", "w") as f: f["phase"] = a
PY
"$B" --set microstructure/type=hdf5 --set microstructure/hdf5_file="$work/lam.h5" \
  --set study/boundary_conditions=dt --set finite_strain/max_stretch=1.25 --set output/plots=false \
  --output "$work/lam" >"$work/lam.log" 2>&1 || fail "laminate: $(tail -3 "$work/lam.log")"
/usr/bin/python3 - "$work/lam" <<'PY' || fail "laminate response"
import math, sys, h5py
def one(lam, G, K):
    L = K - 2 * G / 3; l2 = 1.0
    for _ in range(100):
        lnJ = math.log(lam * l2)
        f = G * (l2 - 1 / l2) + L * lnJ / l2
        df = G * (1 + 1 / l2**2) + L * (1 - lnJ) / l2**2
        l2 -= f / df
    return G * (lam - 1 / lam) + L * math.log(lam * l2) / lam
with h5py.File(f"{sys.argv[1]}/windows.h5", "r") as f:
    lam = f["/stretch"][:]; P = f["/dt/nominal_stress"][0]
for k in range(1, lam.size):
    ex = 0.6 * one(lam[k], 1e9, 2.5e9) + 0.4 * one(lam[k], 1e10, 2.5e10)
    assert abs(P[k] / ex - 1) < 1e-8, (k, P[k], ex)
PY
"$B" --set microstructure/type=checkerboard --set study/deltas=1,2 --set study/realizations=2 \
  --set output/plots=false --output "$work/cb" >"$work/cb.log" 2>&1 || fail "checkerboard: $(tail -3 "$work/cb.log")"
grep -q "^| t | 2 |" "$work/cb/report.md" || fail "checkerboard: no report rows"
"$B" --set finite_strain/max_stretch=1 --output "$work/bad" >"$work/bad.log" 2>&1 && fail "max_stretch = 1 accepted"
grep -q "finite_strain/max_stretch" "$work/bad.log" && grep -q "command line" "$work/bad.log" ||
  fail "error does not name the parameter and its origin: $(cat "$work/bad.log")"
[ ! -e "$work/bad/report.md" ] || fail "a refused run wrote a report"
# 7. 3D with an Ogden matrix
OG=(--set microstructure/dim=3 --set microstructure/grain_pixels=3 --set study/deltas=1,2
    --set study/realizations=3 --set finite_strain/max_stretch=1.3 --set finite_strain/load_steps=2
    --set microstructure/matrix_model=ogden_isochoric --set "microstructure/matrix_ogden_mu=1.2e9,-0.05e9"
    --set "microstructure/matrix_ogden_alpha=1.5,-2.5" --set microstructure/matrix_bulk_modulus=5.3125e9
    --set output/plots=false)
OMP_NUM_THREADS=2 "$B" "${OG[@]}" --set finite_strain/linear_solver=iterative --output "$work/og_it" >"$work/og_it.log" 2>&1 ||
  fail "3D Ogden (iterative): $(tail -3 "$work/og_it.log")"
OMP_NUM_THREADS=1 "$mpiexec" --oversubscribe -np 2 "$B" "${OG[@]}" --set finite_strain/linear_solver=iterative \
  --output "$work/og_it2" >"$work/og_it2.log" 2>&1 || fail "3D Ogden, 2 ranks: $(tail -3 "$work/og_it2.log")"
OMP_NUM_THREADS=2 "$B" "${OG[@]}" --set finite_strain/linear_solver=direct --output "$work/og_d" >"$work/og_d.log" 2>&1 ||
  fail "3D Ogden (direct): $(tail -3 "$work/og_d.log")"
cut -d, -f1-10,12- "$work/og_it/table.csv" >"$work/og_it.csv"
cut -d, -f1-10,12- "$work/og_it2/table.csv" >"$work/og_it2.csv"
cmp -s "$work/og_it.csv" "$work/og_it2.csv" || fail "3D: ranks/threads change the table: $(diff "$work/og_it.csv" "$work/og_it2.csv" | head -4)"
/usr/bin/python3 - "$work" <<'PY' || fail "3D Ogden checks"
import math, sys
import h5py, numpy as np
work = sys.argv[1]
mu, al, Km = [1.2e9, -0.05e9], [1.5, -2.5], 5.3125e9      # isochoric Ogden matrix
Gi, Ki = 1e10, 2.5e10                                      # neo-Hookean inclusions (defaults)
def ogden(l):      # W, P_2 at principal stretches l (isochoric form)
    J = l[0] * l[1] * l[2]; lnJ = math.log(J); W = 0.5 * Km * lnJ**2; P2 = Km * lnJ / l[1]
    for m, a in zip(mu, al):
        f = J ** (-a / 3); T = sum(x**a for x in l)
        W += m / a * (f * T - 3); P2 += m * f * (l[1] ** (a - 1) - T / (3 * l[1]))
    return W, P2
def neo(l):        # coupled neo-Hookean
    J = l[0] * l[1] * l[2]; lnJ = math.log(J); L = Ki - 2 * Gi / 3
    return 0.5 * Gi * (sum(x * x for x in l) - 3 - 2 * lnJ) + 0.5 * L * lnJ**2, Gi * (l[1] - 1 / l[1]) + L * lnJ / l[1]
def affine(lam, c):  # F = diag(lam, l, l), sum c_i P_22 = 0 (secant)
    g = lambda l: (1 - c) * ogden([lam, l, l])[1] + c * neo([lam, l, l])[1]
    a, b = 1.0, 1.0 - 0.1 * (lam - 1)
    for _ in range(100):
        fa, fb = g(a), g(b)
        if fb == fa: break
        a, b = b, b - fb * (b - a) / (fb - fa)
    return (1 - c) * ogden([lam, b, b])[0] + c * neo([lam, b, b])[0]
def load(d):
    with h5py.File(f"{work}/{d}/windows.h5", "r") as f:
        return (f["/inclusion_fraction"][:], f["/stretch"][:],
                {bc: f[f"/{bc}/energy"][:] for bc in ("d", "dt", "t")},
                {bc: f[f"/{bc}/nominal_stress"][:] for bc in ("d", "dt", "t")},
                max(f[f"/{bc}/hill_mandel"][:].max() for bc in ("d", "dt", "t")),
                f["/d/lateral_stretch_z"][:])
frac, lam, W, P, hm, latz = load("og_it")
assert hm < 1e-7, hm
tol = 1e-9
assert np.all(W["d"][:, 1:] >= W["dt"][:, 1:] * (1 - tol)), "W^d < W^dt"
assert np.all(W["dt"][:, 1:] >= W["t"][:, 1:] * (1 - tol)), "W^dt < W^t"
for i in range(frac.size):
    for k in range(1, lam.size):
        bound = affine(lam[k], frac[i])
        assert W["d"][i, k] <= bound * (1 + 1e-9), (i, k, W["d"][i, k], bound)
assert np.all(latz[:, 1:] < 1), "no lateral contraction along z"
_, _, Wd, Pd, _, _ = load("og_d")
for bc in ("d", "dt", "t"):
    assert np.allclose(Pd[bc], P[bc], rtol=1e-8, atol=0), (bc, np.abs(Pd[bc] / P[bc] - 1)[:, 1:].max())
print("3D Ogden: ordering, affine bound, direct = iterative on", frac.size, "windows")
PY
"$B" --set microstructure/matrix_model=ogden_coupled --set "microstructure/matrix_ogden_mu=1e9,2e8" \
  --set microstructure/matrix_ogden_alpha=2 --output "$work/bad_og" >"$work/bad_og.log" 2>&1 && fail "mismatched Ogden lists accepted"
grep -q "microstructure/matrix_ogden_alpha" "$work/bad_og.log" || fail "Ogden error does not name the parameter: $(cat "$work/bad_og.log")"
# 8. a window that cannot converge does not end the ensemble (finite_strain/stop_on_failure =
#    false, the default): compression to 0.6 in 2 steps without step halving fails in some
#    windows; the run completes, each failure is logged with its window and stretch, the table
#    keeps the windows that reached each step (its `windows` column counts them, the means are
#    theirs) and the report counts the others; with stop_on_failure = true the run stops naming
#    the step's parameter.
FAIL=(--set study/deltas=1,2 --set study/realizations=3 --set microstructure/grain_pixels=5
      --set finite_strain/load_steps=2 --set finite_strain/max_stretch=0.6
      --set finite_strain/max_step_halvings=0 --set output/plots=false)
OMP_NUM_THREADS=2 "$B" "${FAIL[@]}" --output "$work/fails" >"$work/fails.log" 2>&1 ||
  fail "a failing window ended the run: $(tail -3 "$work/fails.log")"
grep -q "stopped at lambda = " "$work/fails.log" || fail "no window failed: the test no longer tests"
grep -q "did not reach lambda = 0.6" "$work/fails/report.md" || fail "report does not count the failures"
/usr/bin/python3 - "$work/fails" <<'PY' || fail "statistics over the windows that reached a step"
import csv, math, sys
import h5py, numpy as np
out = sys.argv[1]
rows = list(csv.DictReader(open(out + "/table.csv")))
f = h5py.File(out + "/windows.h5", "r")
lam, delta = f["/stretch"][:], f["/delta"][:]
short = 0
for r in rows:
    k = int(np.argmin(np.abs(lam - float(r["stretch"]))))
    P = f[r["bc"] + "/nominal_stress"][:, k][delta == int(r["delta"])]
    kept = P[np.isfinite(P)]
    assert int(r["windows"]) == kept.size, (r["bc"], r["delta"], r["windows"], kept.size)
    short += kept.size < P.size
    if kept.size == 0:
        assert math.isnan(float(r["nominal_stress_Pa"])), r
    else:
        assert abs(float(r["nominal_stress_Pa"]) / kept.mean() - 1) < 1e-8, (r, kept.mean())
assert short > 0, "no step lost a window"
print("failing windows: ", short, "rows with fewer than 3 windows")
PY
"$B" "${FAIL[@]}" --set finite_strain/stop_on_failure=true --output "$work/stops" >"$work/stops.log" 2>&1 &&
  fail "stop_on_failure = true did not stop"
grep -q "finite_strain/load_steps" "$work/stops.log" || fail "the stop does not name the parameter: $(tail -2 "$work/stops.log")"
echo "finite_strain_bounds checks passed"
