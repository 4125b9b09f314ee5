#!/usr/bin/env python3
"""The problem-file examples against their references (check_problem_files.sh examples).

brazilian_disc: the splitting crack runs along the loaded diameter (Hondros 1959, ISRM 1978):
  of the bonds broken by the end, at least 2.5 times the uniform share lie in the band |x| < 5 mm
  about it (uniform: 10 / 50 of the disc's width); the split crosses the disc's middle, not only
  the crushed zones under the platens (broken bonds with |y| < 15 mm), and the crack-tip probe
  from the top platen reaches the centre; the two platens' reactions are equal and opposite
  to 1e-9 of the peak (the problem is mirror-symmetric about y = 0, and the kernel's fixed
  summation order keeps it so); sigma_t = 2 P_max / (pi D t) is printed beside
  Table 1's Y = 9.8 MPa (the paper's granite strength: a comparison, not a fit).
sphere_on_plate: no boundary condition: momentum is the initial m v to 1e-12 relative, the
  energy never grows (fracture and contact only dissipate), the sphere slows down.
pushed_bar: 1-D wave theory (uniaxial strain, Graff 1975 Sec. 2.1) with the modulus M of the
  bond-based lattice (1/2 sum c xi_x^4 / |xi|^3 beta V over a node's bonds, beta the linear
  partial volume; the continuum's 9K/5 far inside a body, less within a horizon of the lateral
  faces; averaged over the cross-section): the front runs at sqrt(M / rho) (5 %: the probes
  are sampled every 0.1 us), the push reads rho c v0 A (1 %), the bar behind the front moves at v0
  (5 %), the free end at 2 v0 after the reflection (12 %, the lattice's dispersion rings), and no
  energy goes missing (nothing breaks or yields at 0.2 m/s: 2 MPa).
Usage: check_problem_examples.py WORK_DIR (holding the three output folders)
"""
import csv
import math
import sys

import h5py
import numpy as np

work = sys.argv[1]
failures = []


def table(path):
    rows = [r for r in csv.reader(open(path)) if r and not r[0].startswith("#")]
    head = rows[0]
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    return {h: data[:, k] for k, h in enumerate(head)}


def check(ok, what):
    print(("ok: " if ok else "FAIL: ") + what)
    if not ok:
        failures.append(what)


# ---- Brazilian disc ------------------------------------------------------------------------
lt = table(f"{work}/brazilian_disc/load_time.csv")
top, bottom = lt["push_top_reaction_y_N"], lt["push_bottom_reaction_y_N"]
P = np.max(np.abs(top))
check(P > 0, f"brazilian_disc: the platens load the disc (peak {P:.4g} N)")
check(np.max(np.abs(top + bottom)) <= 1e-9 * P,
      f"brazilian_disc: equal and opposite platen reactions (max |sum| "
      f"{np.max(np.abs(top + bottom)):.3g} N)")
D, t = 0.05, 0.01
sigma_t = 2 * P / (math.pi * D * t)
print(f"brazilian_disc: sigma_t = 2 P / (pi D t) = {sigma_t / 1e6:.3g} MPa "
      f"(Table 1 granite Y = 9.8 MPa)")
with h5py.File(f"{work}/brazilian_disc/crack.h5", "r") as f:
    last = len(f["field_times"]) - 1
    p = f[f"t{last}_midpoints"][:]
check(len(p) > 1000, f"brazilian_disc: the disc cracks ({len(p)} bonds broken)")
if len(p):
    band = np.mean(np.abs(p[:, 0]) < 0.005)
    check(band >= 2.5 * 10 / 50,
          f"brazilian_disc: {100 * band:.1f} % of the broken bonds within 5 mm of the loaded "
          f"diameter (uniform: 20 %)")
    inner = np.mean(np.abs(p[:, 1]) < 0.015)
    check(inner > 0.2, f"brazilian_disc: {100 * inner:.1f} % of them in the disc's middle "
                       f"(|y| < 15 mm), not only under the platens")

ct = table(f"{work}/brazilian_disc/crack_tip.csv")
reached = ct["split_tip_m"][-1]
check(reached >= 0.95 * 0.0245, f"brazilian_disc: the crack-tip probe reaches {1e3 * reached:.3g} "
                                 f"mm of the 24.5 mm from the top platen to the centre")
first = next((t for t, x in zip(ct["time_s"], ct["split_tip_m"]) if x == x), float("nan"))
print(f"brazilian_disc: first broken bond on the split path at {1e6 * first:.3g} us")

# ---- sphere on a plate ---------------------------------------------------------------------
en = table(f"{work}/sphere_on_plate/energy.csv")
pz = en["momentum_z_kg_m_s"]
check(np.max(np.abs(pz - pz[0])) <= 1e-12 * abs(pz[0]),
      f"sphere_on_plate: momentum conserved (max change {np.max(np.abs(pz - pz[0])):.3g} of "
      f"{pz[0]:.4g} kg m/s)")
tot = en["total_J"]
check(np.all(np.diff(tot) <= 1e-9 * tot[0]), "sphere_on_plate: the energy never grows")
pr = table(f"{work}/sphere_on_plate/probes.csv")
v = pr["sphere_centre_vz_m_s"]
check(v[0] == -1000 and -1000 < v[-1] < 0,
      f"sphere_on_plate: the sphere slows from 1000 m/s to {abs(v[-1]):.4g} m/s (residual speed)")
# ---- pushed bar ----------------------------------------------------------------------------
h, v0, L, ny, nz = 1e-3, 0.2, 0.1, 6, 6
rho, cK = 2627.0, 3750.0  # Table 1 Westerly granite: density, bulk sound speed
K, delta = rho * cK**2, 3 * h
cm = 18 * K / (math.pi * delta**4)  # PMB micromodulus
M = 0.0
for iy in range(ny):
    for iz in range(nz):
        for ox in range(-3, 4):
            for oy in range(-3, 4):
                for oz in range(-3, 4):
                    r2 = ox * ox + oy * oy + oz * oz
                    if r2 == 0 or r2 > 9 or not (0 <= iy + oy < ny and 0 <= iz + oz < nz):
                        continue
                    r = math.sqrt(r2) * h
                    # the workflow's default partial volume (linear, Parks et al. 2008)
                    beta = (delta + 0.5 * h - r) / h if r > delta - 0.5 * h else 1.0
                    M += 0.5 * cm * (ox * h) ** 4 / r**3 * h**3 * beta
M /= ny * nz
c_lat = math.sqrt(M / rho)
pl = table(f"{work}/pushed_bar/planes.csv")
tt = pl["time_s"]


def arrival(v):
    k = next(i for i, x in enumerate(v) if x > 0.5 * v0)
    return tt[k - 1] + (0.5 * v0 - v[k - 1]) / (v[k] - v[k - 1]) * (tt[k] - tt[k - 1])


t30, t60 = arrival(pl["at_30mm_vx_m_s"]), arrival(pl["at_60mm_vx_m_s"])
c = 0.03 / (t60 - t30)
check(abs(c / c_lat - 1) < 0.05, f"pushed_bar: the front runs at {c:.0f} m/s, sqrt(M / rho) = "
                                 f"{c_lat:.0f} m/s (M = {M / K:.3f} K over the 6 x 6 mm section)")
lt = table(f"{work}/pushed_bar/load_time.csv")
win = (lt["time_s"] > 0.3 * L / c_lat) & (lt["time_s"] < 0.8 * L / c_lat)
F = np.mean(lt["push_reaction_x_N"][win])
F1 = rho * c_lat * v0 * ny * nz * h * h
check(abs(F / F1 - 1) < 0.01, f"pushed_bar: the push reads {F:.4g} N, rho c v0 A = {F1:.4g} N")
behind = (tt > t30 + 3e-6) & (tt < (2 * L - 0.03) / c_lat)
vb = np.mean(pl["at_30mm_vx_m_s"][behind])
check(abs(vb / v0 - 1) < 0.05, f"pushed_bar: behind the front the bar moves at {vb:.4g} m/s (v0 "
                               f"{v0})")
after = tt > L / c_lat + 3e-6
ve = np.mean(pl["free_end_vx_m_s"][after])
check(abs(ve / (2 * v0) - 1) < 0.12, f"pushed_bar: after the reflection the free end moves at "
                                     f"{ve:.4g} m/s (2 v0 = {2 * v0})")
summ = open(f"{work}/pushed_bar/summary.json").read()
un = float(summ.split('"unaccounted_energy_fraction": ')[1].split(",")[0])
check(abs(un) < 1e-3, f"pushed_bar: energy = boundary work (unaccounted {un:.2g})")
sys.exit(1 if failures else 0)
