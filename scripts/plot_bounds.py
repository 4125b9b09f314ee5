#!/usr/bin/python3
"""Hierarchy of scale-dependent bounds against the window size delta (paper Fig. 4 analog):
<C^d>_11 falling and <S^t>^-1_11 rising toward the effective value, C^dt between, with 95 %
bands; every window's value as a dot (from windows.h5, the scatter of Fig. 4a); Voigt/Reuss,
Hashin-Shtrikman and the exact value where one exists.
Usage: plot_bounds.py OUTPUT_DIR   (Debian's /usr/bin/python3)."""
import csv
import json
import os
import sys

import numpy as np

from periscale.figures import integer_ticks, plt, save_figure


def window_values(out, ph, bc):
    """delta and the stiffness-like C11 of every window: C^d, C^dt; 1 / S^t_11 for t."""
    path = os.path.join(out, "windows.h5")
    if not os.path.exists(path):
        return None
    import h5py
    with h5py.File(path, "r") as f:
        g = f"/{ph}/{bc}"
        if g not in f:
            return None
        v = f[g + "/S"][:, 0, 0] if bc == "t" else f[g + "/C"][:, 0, 0]
        return np.asarray(f["/delta"][:]), (1.0 / v if bc == "t" else v)


def main(out):
    rows = list(csv.DictReader(open(os.path.join(out, "table.csv"))))
    s = json.load(open(os.path.join(out, "summary.json")))
    phys = sorted({r["physics"] for r in rows})
    bulk = [r for r in rows if r["component"] in ("K_d", "K_t")]
    n = len(phys) + (1 if bulk else 0)
    fig, axes = plt.subplots(1, n, figsize=(5.5 * n, 4.2), squeeze=False)
    for a, ph in enumerate(phys):
        ax = axes[0][a]
        for bc, style in (("d", "v-"), ("dt", "s-"), ("t", "^-")):
            rr = [r for r in rows if r["physics"] == ph and r["bc"] == bc and r["component"] == "C11"]
            if not rr:
                continue
            d = np.array([float(r["delta"]) for r in rr])
            m = np.array([float(r["ensemble_mean"]) for r in rr])
            ci = np.array([float(r["ci95"]) for r in rr])
            label = {"d": "<C^d>", "dt": "<C^dt>", "t": "<S^t>^-1"}[bc]
            line, = ax.plot(d, m, style, ms=4, label=label)
            ax.fill_between(d, m - ci, m + ci, color=line.get_color(), alpha=0.2, lw=0)
            w = window_values(out, ph, bc)
            if w is not None:  # one dot per window, jittered along delta to show the density
                jitter = np.exp(np.random.default_rng(0).uniform(-0.08, 0.08, w[0].size))
                ax.plot(w[0] * jitter, w[1], ".", color=line.get_color(), ms=2, alpha=0.35)
            naive = float(rr[0]["naive_arithmetic"])
            naive_h = float(rr[0]["naive_harmonic"])
        ax.axhline(naive, color="0.3", ls=":", lw=1, label="Voigt / naive arithmetic")
        ax.axhline(naive_h, color="0.6", ls=":", lw=1, label="Reuss / naive harmonic")
        if ph == "scalar":
            lo, hi = s["scalar_hashin_shtrikman"]
            ax.axhspan(lo, hi, color="y", alpha=0.15, label="Hashin-Shtrikman")
            if s.get("scalar_exact") is not None:
                ax.axhline(s["scalar_exact"], color="k", lw=1, label="exact sqrt(k1 k2)")
        ax.set_xscale("log", base=2)
        ax.set_xlabel("window size delta = L / d [-]")
        unit = "Pa" if ph == "elasticity" else "units of phase0_conductivity"
        ax.set_ylabel("apparent C11 [%s] (dots: windows)" % unit)
        ax.set_title(f"{ph}, {s['microstructure']} {s['dim']}D, contrast {s['contrast']}")
        ax.legend(fontsize=8)
    if bulk:  # elasticity: K^d falling, K^t rising, inside the Hashin-Shtrikman bulk bounds
        ax = axes[0][n - 1]
        for bc, style in (("d", "v-"), ("dt", "s-"), ("t", "^-")):
            rr = [r for r in bulk if r["bc"] == bc]
            if rr:
                ax.plot([float(r["delta"]) for r in rr], [float(r["ensemble_mean"]) for r in rr],
                        style, ms=4, label={"d": "K^d", "dt": "K^dt", "t": "K^t"}[bc])
        if s.get("elastic_hashin_shtrikman_bulk") is not None:
            lo, hi = s["elastic_hashin_shtrikman_bulk"]
            ax.axhspan(lo, hi, color="y", alpha=0.15, label="Hashin-Shtrikman")
        ax.set_xscale("log", base=2)
        ax.set_xlabel("window size delta = L / d [-]")
        ax.set_ylabel("bulk modulus [Pa] (2D: plane-strain kappa)")
        ax.set_title("elasticity, isotropic reduction")
        ax.legend(fontsize=8)
    save_figure(fig, os.path.join(out, "hierarchy.png"))


if __name__ == "__main__":
    main(sys.argv[1])
