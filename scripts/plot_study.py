#!/usr/bin/python3
"""Figures of the stochastic impact studies (uncorrelated_heterogeneity, density_random_field,
timestep_stability): mid-plane speed maps per case (ensemble mean at the reference positions and
realization 0 in its deformed configuration; paper Figs. 12, 13, 15-18), the rear-face velocity
<v>(t) with its 95 % band against naive averaging, the convergence of the ensemble mean wave
speed with N, and the property fields of realization 0 (Fig. 14).
Usage: plot_study.py OUTPUT_DIR   (Debian's /usr/bin/python3)."""
import csv
import os
import sys

import h5py
import numpy as np

from periscale_plot import plt, save_figure


ORDER = []  # case order of table.csv (the study's order)


def groups(f):
    cases = [c for c in ORDER if c in f] + [c for c in f if c not in ORDER]
    for case in cases:
        for speed in f[case]:
            yield case, speed, f[case][speed]


def speed_maps(f, out):
    by_speed = {}
    for case, speed, g in groups(f):
        by_speed.setdefault(speed, []).append((case, g))
    for speed, items in by_speed.items():
        n = len(items)
        ncol = min(n, 4)
        nrow = (n + ncol - 1) // ncol
        fig, grid = plt.subplots(2 * nrow, ncol, figsize=(3.3 * ncol, 2.3 * 2 * nrow), squeeze=False)
        for ax in grid.flat:
            ax.set_visible(False)
        axes = [[grid[2 * (k // ncol)][k % ncol] for k in range(n)],
                [grid[2 * (k // ncol) + 1][k % ncol] for k in range(n)]]
        for ax in axes[0] + axes[1]:
            ax.set_visible(True)
        vmax = 0
        for _, g in items:
            vmax = max(vmax, float(np.nanpercentile(g["realization0_midplane_speed_m_s"][-1], 99.5)))
        for k, (case, g) in enumerate(items):
            t = g["field_times_s"][-1] * 1e6
            ax = axes[0][k]
            if "midplane_speed_mean_m_s" in g:
                ax.scatter(g["midplane_reference_x_m"][:] * 1e3, g["midplane_reference_y_m"][:] * 1e3,
                           c=g["midplane_speed_mean_m_s"][-1], s=2, cmap="jet", vmin=0, vmax=vmax)
            ax.set_title(f"{case}\nmean, N={len(g['wave_speed_m_s'])}", fontsize=7)
            ax.set_aspect("equal")
            ax.set_xlabel("reference x [mm]", fontsize=7)
            ax.set_ylabel("reference y [mm]", fontsize=7)
            ax = axes[1][k]
            sc = ax.scatter(g["realization0_midplane_x_current_m"][-1] * 1e3,
                            g["realization0_midplane_y_current_m"][-1] * 1e3,
                            c=g["realization0_midplane_speed_m_s"][-1], s=2, cmap="jet", vmin=0,
                            vmax=vmax)
            ax.set_title(f"realization 0, {t:.1f} us", fontsize=7)
            ax.set_aspect("equal")
            ax.set_xlabel("current x [mm]", fontsize=7)
            ax.set_ylabel("current y [mm]", fontsize=7)
        fig.colorbar(sc, ax=grid, shrink=0.6, label="speed [m/s]")
        fig.suptitle(f"Mid-plane speed at {speed[1:]} m/s")
        save_figure(fig, os.path.join(out, f"midplane_speed_{speed}.png"))


def tracer_histories(f, out):
    by_speed = {}
    for case, speed, g in groups(f):
        by_speed.setdefault(speed, []).append((case, g))
    for speed, items in by_speed.items():
        fig, ax = plt.subplots(figsize=(7, 4.2))
        any_naive = False
        for k, (case, g) in enumerate(items):
            t = g["history_time_s"][:] * 1e6
            m = g["history_vx_mean_m_s"][:, 3]
            ci = g["history_vx_ci95_m_s"][:, 3]
            line, = ax.plot(t, m, lw=1.2, label=case)
            if np.isfinite(ci).any():
                ax.fill_between(t, m - ci, m + ci, color=line.get_color(), alpha=0.2, lw=0)
            if "naive" in g:
                any_naive = True
                ax.plot(t, g["naive/history_vx_m_s"][:, 3], "--", color=line.get_color(), lw=0.8)
        ax.set_xlabel("time [us]")
        ax.set_ylabel("rear-face x-velocity [m/s]")
        # the dashed lines are promised only where a naive run exists (the pipeline's bound-field
        # cases compare with the naive Voigt/Reuss runs, which are cases of their own)
        ax.set_title(f"{speed[1:]} m/s: ensemble mean ± 95 % CI (solid)" +
                     (", naive averaging (dashed)" if any_naive else ""), fontsize=9)
        ax.legend(fontsize=6, ncol=2)
        save_figure(fig, os.path.join(out, f"tracer_velocity_{speed}.png"))


def convergence(out):
    path = os.path.join(out, "wave_speed_convergence.csv")
    rows = list(csv.DictReader(open(path)))
    keys = []
    for r in rows:
        k = (r["case"], r["impact_speed_m_s"])
        if k not in keys:
            keys.append(k)
    speeds = sorted({k[1] for k in keys}, key=float)
    if not speeds:  # no realization detected a wave: nothing to draw
        return
    fig, axes = plt.subplots(1, len(speeds), figsize=(5.5 * len(speeds), 4), squeeze=False)
    for a, s in enumerate(speeds):
        ax = axes[0][a]
        for k in keys:
            if k[1] != s:
                continue
            rr = [r for r in rows if (r["case"], r["impact_speed_m_s"]) == k]
            if len(rr) < 2:
                continue
            n = np.array([int(r["n"]) for r in rr])
            m = np.array([float(r["running_mean_m_s"]) for r in rr])
            ci = np.array([float(r["running_ci95_m_s"]) for r in rr])
            line, = ax.plot(n, m, "o-", ms=3, label=k[0])
            ax.fill_between(n, m - ci, m + ci, color=line.get_color(), alpha=0.15, lw=0)
        ax.set_xlabel("realizations N")
        ax.set_ylabel("ensemble mean wave speed [m/s]")
        ax.set_title(f"{s} m/s")
        ax.legend(fontsize=6)
    save_figure(fig, os.path.join(out, "wave_speed_convergence.png"))


def property_fields(f, out):
    items = []
    for case, speed, g in groups(f):
        names = [k for k in g if k.startswith("realization0_midplane_") and
                 k.split("realization0_midplane_")[1] in
                 ("density", "bulk_modulus", "yield_strength", "critical_stretch",
                  "shear_modulus")]
        for name in names:
            if (case, name) not in [(c, n) for c, n, _ in items]:
                items.append((case, name, g))
    if not items:
        return
    units = {"density": "kg/m^3", "bulk_modulus": "Pa", "yield_strength": "Pa",
             "critical_stretch": "-", "shear_modulus": "Pa"}
    ncol = min(3, len(items))
    nrow = (len(items) + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.4 * ncol, 2.9 * nrow), squeeze=False)
    for a in axes.flat[len(items):]:
        a.set_visible(False)
    for k, (case, name, g) in enumerate(items):
        ax = axes[k // ncol][k % ncol]
        x = g["midplane_reference_x_m"][:] * 1e3
        y = g["midplane_reference_y_m"][:] * 1e3
        sel = x >= 0  # the column starts at x = 0, the impactor lies at x < 0
        v = g[name][:][sel]
        sc = ax.scatter(x[sel], y[sel], c=v, s=3, cmap="viridis_r")
        prop = name.split("realization0_midplane_")[1]
        ax.set_title(f"{case}\n{prop}: {v.min():.4g} .. {v.max():.4g}", fontsize=7)
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]", fontsize=7)
        ax.set_ylabel("y [mm]", fontsize=7)
        ax.tick_params(labelsize=6)
        fig.colorbar(sc, ax=ax, shrink=0.7).set_label(f"{prop} [{units.get(prop, '-')}]", fontsize=7)
    save_figure(fig, os.path.join(out, "property_fields.png"))


def main(out):
    for r in csv.DictReader(open(os.path.join(out, "table.csv"))):
        if r["case"] not in ORDER:
            ORDER.append(r["case"])
    with h5py.File(os.path.join(out, "ensemble.h5"), "r") as f:
        speed_maps(f, out)
        tracer_histories(f, out)
        property_fields(f, out)
    convergence(out)


if __name__ == "__main__":
    main(sys.argv[1])
