#!/usr/bin/python3
"""Figures of the impact workflow: tracer first-motion times with the wave-speed fit (Fig. 8
lower left) and mid-plane speed and damage at the output times (Figs. 8-10).
Usage: plot_impact.py OUTPUT_DIR   (Debian's /usr/bin/python3)."""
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
    s = json.load(open(os.path.join(out, "summary.json")))
    rows = [r for r in csv.DictReader(l for l in open(os.path.join(out, "arrival_times.csv"))
                                      if not l.startswith("#"))]
    x = np.array([float(r["reference_x_m"]) for r in rows])
    t = np.array([float(r["arrival_time_s"]) if r["arrival_time_s"] not in ("nan", "") else np.nan
                  for r in rows])
    used = np.array([r["used_in_fit"] == "1" for r in rows])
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
    ax.legend(fontsize=8)
    save_figure(fig, os.path.join(out, "arrival_times.png"))

    snaps = sorted(glob.glob(os.path.join(out, "snapshot_*.h5")))
    if not snaps:
        return
    fig, axes = plt.subplots(2, len(snaps), figsize=(3.6 * len(snaps), 5.6), squeeze=False)
    for k, path in enumerate(snaps):
        with h5py.File(path, "r") as f:
            p = f["position"][...]
            rz = f["reference_position_z"][...]
            sp = f["speed"][...]
            dmg = f["damage"][...]
            h = f.attrs["spacing_m"]
            tm = f.attrs["time_s"]
        zmid = 0.5 * (rz.min() + rz.max())
        sel = np.abs(rz - zmid) <= 0.5 * h + 1e-12
        # frame: where 99 % of the mid-plane nodes are (far ejecta would shrink the column)
        lo = np.percentile(p[sel, :2], 0.5, axis=0) - 2e-3
        hi = np.percentile(p[sel, :2], 99.5, axis=0) + 2e-3
        for row, (val, label, cmap) in enumerate(((sp, "speed [m/s]", "jet"),
                                                  (dmg, "damage", "inferno"))):
            a = axes[row][k]
            sc = a.scatter(p[sel, 0] * 1e3, p[sel, 1] * 1e3, c=val[sel], s=2, cmap=cmap,
                           vmin=0, vmax=(1 if row else max(1e-9, np.percentile(val[sel], 99.5))))
            a.set_xlim(lo[0] * 1e3, hi[0] * 1e3)
            a.set_ylim(lo[1] * 1e3, hi[1] * 1e3)
            a.set_aspect("equal")
            a.set_title("%s, t = %.3g us" % (label.split()[0], tm * 1e6), fontsize=8)
            a.set_xlabel("x [mm] (current)", fontsize=7)
            a.set_ylabel("y [mm]", fontsize=7)
            a.tick_params(labelsize=6)
            cb = fig.colorbar(sc, ax=a, shrink=0.7)
            cb.set_label(label if row == 0 else "damage [-]", fontsize=7)
            cb.ax.tick_params(labelsize=6)
    save_figure(fig, os.path.join(out, "midplane.png"))


if __name__ == "__main__":
    main(sys.argv[1])
