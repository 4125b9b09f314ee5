#!/usr/bin/python3
"""Figures of the impact workflow: tracer first-motion times with the wave-speed fit (Fig. 8
lower left) and mid-plane speed and damage at the output times (Figs. 8-10), one colour range
per quantity across the output times so that the decay can be read.
Usage: plot_impact.py OUTPUT_DIR   (Debian's /usr/bin/python3)."""
import os
import sys

import numpy as np

import periscale
from periscale.figures import DAMAGE, SEQUENTIAL, plt, save_figure, shared_range


def main(out):
    run = periscale.Run(out)
    s = run.summary
    a = run.table("arrival_times.csv")
    x, t = a["reference_x_m"], a["arrival_time_s"]
    used = a["used_in_fit"] == 1
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.plot(t[~used] * 1e6, x[~used] * 1e3, "o", mfc="none", color="0.5", label="tracers")
    ax.plot(t[used] * 1e6, x[used] * 1e3, "o", color="C0", label="tracers used in the fit")
    if s.get("wave_speed_m_s") is not None and np.any(used & np.isfinite(t)):
        tt = np.linspace(np.nanmin(t[used]), np.nanmax(t[used]), 10)
        c = s["wave_speed_m_s"]
        b = np.nanmean(x[used] - c * t[used])
        ax.plot(tt * 1e6, (b + c * tt) * 1e3, "-", color="C3",
                label="fit: %.0f ± %.0f m/s" % (c, s["wave_speed_stderr_m_s"] or 0))
    ax.set_xlabel("first-motion time [us]")
    ax.set_ylabel("tracer position x [mm]")
    ax.set_title("impact at %g m/s" % s["impact_speed_m_s"])
    ax.legend()
    save_figure(fig, os.path.join(out, "arrival_times.png"))

    snaps = run.snapshots()
    if not snaps:
        return
    panels = []
    for snap in snaps:
        p = snap["position"].values
        rz = snap["reference_position_z"].values
        h = float(snap.attrs["spacing_m"])
        zmid = 0.5 * (rz.min() + rz.max())
        sel = np.abs(rz - zmid) <= 0.5 * h + 1e-12
        panels.append((snap.time_s, p[sel], snap["speed"].values[sel], snap["damage"].values[sel]))
    # one frame for every panel: where 99 % of the mid-plane nodes are (far ejecta would shrink
    # the column), over all output times
    allp = np.concatenate([p for _, p, _, _ in panels])
    lo = np.percentile(allp[:, :2], 0.5, axis=0) - 2e-3
    hi = np.percentile(allp[:, :2], 99.5, axis=0) + 2e-3
    speed_range = shared_range([sp for _, _, sp, _ in panels])
    n = len(panels)
    width = hi[0] - lo[0]
    height = hi[1] - lo[1]
    panel_w = 3.2
    fig, axes = plt.subplots(2, n, figsize=(panel_w * n + 1.2, 2 * panel_w * height / width + 1.6),
                             squeeze=False, sharex=True, sharey=True, constrained_layout=True)
    for row, (label, cmap, vrange) in enumerate((("speed [m/s]", SEQUENTIAL, speed_range),
                                                 ("damage [-]", DAMAGE, (0.0, 1.0)))):
        for k, (tm, p, sp, dmg) in enumerate(panels):
            a = axes[row][k]
            sc = a.scatter(p[:, 0] * 1e3, p[:, 1] * 1e3, c=(sp if row == 0 else dmg), s=3,
                           cmap=cmap, vmin=vrange[0], vmax=vrange[1])
            a.set_xlim(lo[0] * 1e3, hi[0] * 1e3)
            a.set_ylim(lo[1] * 1e3, hi[1] * 1e3)
            a.set_aspect("equal")
            a.set_title("%s, t = %.3g us" % (label.split()[0], tm * 1e6))
            a.set_xlabel("current x [mm]")
            a.set_ylabel("current y [mm]")
            a.label_outer()
        fig.colorbar(sc, ax=axes[row].tolist(), shrink=0.9, label=label)
    save_figure(fig, os.path.join(out, "midplane.png"))


if __name__ == "__main__":
    main(sys.argv[1])
