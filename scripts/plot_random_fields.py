#!/usr/bin/python3
"""Figures of the random_fields workflow: Fig. 3 analog (realization 0 of each case, x to the
right and y up as ParaView shows the same file, one colour range for all panels) and the
correlation against its model.
Usage: plot_random_fields.py OUTPUT_DIR   (run with Debian's /usr/bin/python3)."""
import os
import sys

import numpy as np

import periscale
from periscale.figures import SEQUENTIAL, panel_grid, plt, save_figure


def main(out):
    run = periscale.Run(out)
    cases = run.summary["cases"]
    fields = []
    for c in cases:
        h = run.h5("fields_%s.h5" % c["label"])
        d = h["realizations"]
        field = d.values[0]
        if field.ndim == 3:
            field = field[:, :, field.shape[2] // 2]
        fields.append((c, field, np.atleast_1d(d.attrs["spacing_m"]), d.units))
    # Fig. 3 analog: realization 0 of each case (mid-plane slice in 3D); the stored order is
    # (x, y[, z]), so the image is the transpose (x to the right, y up)
    fig, axes = panel_grid(len(cases), 4.3, 3.9)
    finite = [f for _, f, _, _ in fields if f.ndim == 2]
    lo = min(float(np.nanmin(f)) for f in finite) if finite else 0.0
    hi = max(float(np.nanmax(f)) for f in finite) if finite else 1.0
    im = None
    for k, (c, field, spacing, units) in enumerate(fields):
        ax = axes[k]
        if field.ndim == 1:
            ax.plot(np.arange(field.size) * spacing[0] * 1e3, field)
            ax.set_xlabel("x [mm]")
            ax.set_ylabel("field value [%s]" % ("-" if units == "1" else units))
        else:
            ext = [0, field.shape[0] * spacing[0] * 1e3, 0, field.shape[1] * spacing[1] * 1e3]
            im = ax.imshow(field.T, origin="lower", cmap=SEQUENTIAL, extent=ext, vmin=lo, vmax=hi)
            ax.set_xlabel("x [mm]")
            ax.set_ylabel("y [mm]")
        ax.set_title("%s\nl_c = %.3g mm" % (c["label"], c["model_correlation_length_m"] * 1e3))
    if im is not None:
        units = fields[0][3]
        fig.colorbar(im, ax=axes, shrink=0.8,
                     label="field value X(x) [%s]" % ("-" if units == "1" else units))
    save_figure(fig, os.path.join(out, "fig3_realizations.png"))

    # correlation vs model
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for c in cases:
        t = run.table("covariance_%s.csv" % c["label"])
        lag = t["lag_m"] * 1e3
        se = np.nan_to_num(t["empirical_stderr"])
        line, = ax.plot(lag, t["model_correlation"], "-", label="model " + c["label"])
        ax.errorbar(lag, t["empirical_mean"], yerr=2 * se, fmt=".", ms=3, color=line.get_color(),
                    alpha=0.7, label="empirical (±2 s.e.) " + c["label"])
        ax.axvline(c["model_correlation_length_m"] * 1e3, color=line.get_color(), ls=":",
                   label="l_c " + c["label"])
    ax.set_xlabel("lag r [mm]")
    ax.set_ylabel("correlation rho(r) [-]")
    ax.axhline(0, color="k", lw=0.5)
    ax.legend(fontsize=8)
    save_figure(fig, os.path.join(out, "covariance.png"))


if __name__ == "__main__":
    main(sys.argv[1])
