#!/usr/bin/python3
"""Finite-strain bounds (paper Fig. 4c analog): left, the mean nominal stress against stretch
per delta under d (solid), dt (dotted) and t (dashed), with the naive homogeneous response;
right, the mean energy at the final stretch against delta with 95 % bands, the affine bound and
the naive response.
Usage: plot_finite_strain.py OUTPUT_DIR   (Debian's /usr/bin/python3)."""
import csv
import json
import os
import sys

import numpy as np

from periscale.figures import integer_ticks, plt, save_figure


def main(out):
    rows = list(csv.DictReader(open(os.path.join(out, "table.csv"))))
    s = json.load(open(os.path.join(out, "summary.json")))
    deltas = sorted({int(r["delta"]) for r in rows})
    bcs = [b for b in ("d", "dt", "t") if any(r["bc"] == b for r in rows)]
    style = {"d": "-", "dt": ":", "t": "--"}
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, d in enumerate(deltas):
        for bc in bcs:
            rr = [r for r in rows if r["bc"] == bc and int(r["delta"]) == d]
            lam = [1.0] + [float(r["stretch"]) for r in rr]
            P = [0.0] + [float(r["nominal_stress_Pa"]) for r in rr]
            a1.plot(lam, P, style[bc], color=colours[i % len(colours)],
                    label=f"{bc}, delta {d}")
    rr = [r for r in rows if r["bc"] == bcs[0] and int(r["delta"]) == deltas[0]]
    a1.plot([1.0] + [float(r["stretch"]) for r in rr],
            [0.0] + [float(r["naive_nominal_stress_Pa"]) for r in rr], "k-.", lw=1,
            label="naive (averaged moduli)")
    a1.set_xlabel("mean stretch lambda [-]")
    a1.set_ylabel("mean nominal stress P11 [Pa]")
    a1.set_title(f"{s['microstructure']} ({s.get('dim', 2)}D), inclusion fraction "
                 f"{s['inclusion_fraction']}")
    a1.legend(fontsize=8, ncol=2)
    lmax = max(float(r["stretch"]) for r in rows)
    for bc, mk in (("d", "v-"), ("dt", "s:"), ("t", "^--")):
        rr = [r for r in rows if r["bc"] == bc and float(r["stretch"]) == lmax]
        if not rr:
            continue
        d = np.array([float(r["delta"]) for r in rr])
        m = np.array([float(r["energy_J_m3"]) for r in rr])
        ci = np.array([float(r["energy_ci95_J_m3"]) for r in rr])
        line, = a2.plot(d, m, mk, ms=4, label=f"<W^{bc}>")
        ok = np.isfinite(ci)
        a2.fill_between(d[ok], m[ok] - ci[ok], m[ok] + ci[ok], color=line.get_color(), alpha=0.2, lw=0)
    a2.axhline(s["affine_bound_energy_at_max_stretch"], color="0.3", ls=":", lw=1,
               label="affine (Voigt-type) bound")
    if "naive_energy_at_max_stretch" in s:
        a2.axhline(s["naive_energy_at_max_stretch"], color="k", ls="-.", lw=1,
                   label="naive (averaged moduli)")
    a2.set_xscale("log", base=2)
    a2.set_xlabel("window size delta = L / d [-]")
    a2.set_ylabel(f"mean energy density at lambda = {lmax:g} [J/m^3]")
    a2.set_title("hierarchy against delta")
    a2.legend(fontsize=8)
    save_figure(fig, os.path.join(out, "hierarchy.png"))


if __name__ == "__main__":
    main(sys.argv[1])
