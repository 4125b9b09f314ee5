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
Usage: check_problem_examples.py WORK_DIR (holding the two output folders)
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
sys.exit(1 if failures else 0)
