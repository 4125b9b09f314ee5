#!/usr/bin/python3
"""Permeability bounds against the window size delta (paper Fig. 4b analog): <k^p> (pressure,
upper) falling, 1/<R^v> (velocity, lower) rising, periodic between, with 95 % bands; every
window's isotropic value as a dot (from windows.h5). Log scale: the bounds differ by orders.
Usage: plot_permeability.py OUTPUT_DIR   (Debian's /usr/bin/python3)."""
import csv
import json
import os
import sys

import numpy as np

from periscale.figures import integer_ticks, plt, save_figure


def window_values(out, bc, dim):
    path = os.path.join(out, "windows.h5")
    if not os.path.exists(path):
        return None
    import h5py
    with h5py.File(path, "r") as f:
        if f"/{bc}/k" not in f:
            return None
        k = f[f"/{bc}/k"][:]
        delta = np.asarray(f["/delta"][:])
    with np.errstate(divide="ignore", invalid="ignore"):
        if bc == "velocity":  # isotropic value of the resistivity, shown as its inverse
            v = np.array([1.0 / (np.trace(np.linalg.inv(t)) / dim) if np.all(np.isfinite(t))
                          else np.inf for t in k])
        else:
            v = np.array([np.trace(t) / dim for t in k])
    keep = np.isfinite(v)
    return delta[keep], v[keep]


def main(out):
    rows = list(csv.DictReader(open(os.path.join(out, "table.csv"))))
    s = json.load(open(os.path.join(out, "summary.json")))
    dim = int(s["dim"])
    fig, ax = plt.subplots(figsize=(6, 4.4))
    labels = {"pressure": "<k^p> (upper)", "periodic": "<k^per>", "velocity": "<R^v>^-1 (lower)"}
    for bc, style in (("pressure", "v-"), ("periodic", "s--"), ("velocity", "^-")):
        rr = [r for r in rows if r["bc"] == bc]
        if not rr:
            continue
        d = np.array([float(r["delta"]) for r in rr])
        m = np.array([float(r["k_iso_m2"]) for r in rr])
        ci = np.array([float(r["ci95_m2"]) for r in rr])
        ok = np.isfinite(m)
        line, = ax.plot(d[ok], m[ok], style, ms=4, label=labels[bc])
        band = ok & np.isfinite(ci)
        ax.fill_between(d[band], np.maximum(m[band] - ci[band], 1e-300), m[band] + ci[band],
                        color=line.get_color(), alpha=0.2, lw=0)
        w = window_values(out, bc, dim)
        if w is not None and w[0].size:
            jitter = np.exp(np.random.default_rng(0).uniform(-0.08, 0.08, w[0].size))
            ax.plot(w[0] * jitter, w[1], ".", color=line.get_color(), ms=2, alpha=0.35)
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("window size delta = L / d [-]")
    ax.set_ylabel("apparent permeability [m^2] (dots: single windows)")
    ax.set_title(f"{s['microstructure']} {dim}D, solid fraction {s['solid_fraction']}, "
                 f"kappa_s {s['solid_permeability_m2']:.2g} m^2", fontsize=9)
    ax.legend(fontsize=8)
    save_figure(fig, os.path.join(out, "hierarchy.png"))


if __name__ == "__main__":
    main(sys.argv[1])
