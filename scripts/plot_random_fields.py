#!/usr/bin/python3
"""Figures of the random_fields workflow: Fig. 3 analog and covariance vs model.
Usage: plot_random_fields.py OUTPUT_DIR   (run with Debian's /usr/bin/python3)."""
import csv
import glob
import json
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import h5py
import numpy as np

from periscale_plot import save_figure



def main(out):
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    cases = summary["cases"]
    # Fig. 3 analog: realization 0 of each case (mid-plane slice in 3D)
    fig, axes = plt.subplots(1, len(cases), figsize=(5.2 * len(cases), 5), squeeze=False)
    for ax, c in zip(axes[0], cases):
        with h5py.File(os.path.join(out, "fields_%s.h5" % c["label"]), "r") as h:
            d = h["realizations"]
            spacing = h["realizations"].attrs["spacing_m"]
            field = d[0]
        if field.ndim == 3:
            field = field[:, :, field.shape[2] // 2]
        if field.ndim == 1:
            ax.plot(np.arange(field.size) * spacing[0], field)
        else:
            ext = [0, field.shape[1] * spacing[1], 0, field.shape[0] * spacing[0]]
            im = ax.imshow(field, origin="lower", cmap="viridis", extent=ext)
            fig.colorbar(im, ax=ax, shrink=0.8, label="field value X(x) [units of the marginal]")
            ax.set_xlabel("y [m]")
            ax.set_ylabel("x [m]")
        ax.set_title("%s, l_c = %.3g m" % (c["label"], c["model_correlation_length_m"]))
    save_figure(fig, os.path.join(out, "fig3_realizations.png"))

    # covariance vs model
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for c in cases:
        rows = list(csv.DictReader(
            (l for l in open(os.path.join(out, "covariance_%s.csv" % c["label"]))
             if not l.startswith("#"))))
        lag = np.array([float(r["lag_m"]) for r in rows])
        model = np.array([float(r["model_correlation"]) for r in rows])
        emp = np.array([float(r["empirical_mean"]) for r in rows])
        se = np.array([float(r["empirical_stderr"] or 0) for r in rows])
        line, = ax.plot(lag, model, "-", label="model " + c["label"])
        ax.errorbar(lag, emp, yerr=2 * se, fmt=".", ms=3, color=line.get_color(), alpha=0.7,
                    label="empirical (±2 s.e.) " + c["label"])
        ax.axvline(c["model_correlation_length_m"], color=line.get_color(), ls=":",
                   label="l_c " + c["label"])
    ax.set_xlabel("lag r [m]")
    ax.set_ylabel("correlation rho(r)")
    ax.axhline(0, color="k", lw=0.5)
    ax.legend(fontsize=7)
    save_figure(fig, os.path.join(out, "covariance.png"))


if __name__ == "__main__":
    main(sys.argv[1])
