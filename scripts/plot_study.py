#!/usr/bin/python3
"""Figures of the stochastic impact studies (uncorrelated_heterogeneity, density_random_field,
timestep_stability): mid-plane speed maps per case (ensemble mean at the reference positions and
realization 0 in its deformed configuration, one colour range for every panel; paper Figs. 12,
13, 15-18), the rear-face velocity <v>(t) with its 95 % band against naive averaging, the
convergence of the ensemble mean wave speed with N, and the property fields of realization 0
(Fig. 14; log colour scale where a field spans decades).
Usage: plot_study.py OUTPUT_DIR   (Debian's /usr/bin/python3)."""
import os
import sys

import numpy as np

import periscale
from periscale.figures import (SEQUENTIAL, field_norm, integer_ticks, panel_grid, plt,
                               save_figure, shared_range)

PROPERTIES = {"density_kg_m3": ("density", "kg/m^3"), "bulk_modulus_Pa": ("bulk modulus", "Pa"),
              "yield_strength_Pa": ("yield strength", "Pa"),
              "critical_stretch": ("critical stretch", "-"),
              "shear_modulus_Pa": ("shear modulus", "Pa")}


def groups(run, ens):
    """(case, speed key, group) in the study's case order (table.csv), then by speed."""
    order = []
    for c in run.table("table.csv")["case"]:
        if c not in order:
            order.append(c)
    keys = ens.keys()
    cases = [c for c in order if c in ens.cases()] + [c for c in ens.cases() if c not in order]
    for case in cases:
        for c, speed in keys:
            if c == case:
                yield case, speed, ens[case, speed]


def speed_label(speed):
    return "%g" % speed


def speed_maps(run, ens):
    by_speed = {}
    for case, speed, g in groups(run, ens):
        by_speed.setdefault(speed, []).append((case, g))
    for speed, items in by_speed.items():
        n = len(items)
        ncol = min(n, 4)
        nrow = (n + ncol - 1) // ncol
        fig, grid = plt.subplots(2 * nrow, ncol, figsize=(3.6 * ncol, 2.6 * 2 * nrow),
                                 squeeze=False, constrained_layout=True)
        for ax in grid.flat:
            ax.set_visible(False)
        vmin, vmax = shared_range([g["realization0_midplane_speed_m_s"][-1] for _, g in items] +
                                  [g["midplane_speed_mean_m_s"][-1] for _, g in items
                                   if "midplane_speed_mean_m_s" in g])
        sc = None
        for k, (case, g) in enumerate(items):
            t = g["field_times_s"][-1] * 1e6
            ax = grid[2 * (k // ncol)][k % ncol]
            ax.set_visible(True)
            if "midplane_speed_mean_m_s" in g:
                sc = ax.scatter(g["midplane_reference_x_m"][:] * 1e3,
                                g["midplane_reference_y_m"][:] * 1e3,
                                c=g["midplane_speed_mean_m_s"][-1], s=2, cmap=SEQUENTIAL,
                                vmin=vmin, vmax=vmax)
            ax.set_title("%s\nmean of N = %d, %.1f us" % (case, len(g["wave_speed_m_s"]), t))
            ax.set_aspect("equal")
            ax.set_xlabel("reference x [mm]")
            ax.set_ylabel("reference y [mm]")
            ax = grid[2 * (k // ncol) + 1][k % ncol]
            ax.set_visible(True)
            sc = ax.scatter(g["realization0_midplane_x_current_m"][-1] * 1e3,
                            g["realization0_midplane_y_current_m"][-1] * 1e3,
                            c=g["realization0_midplane_speed_m_s"][-1], s=2, cmap=SEQUENTIAL,
                            vmin=vmin, vmax=vmax)
            ax.set_title("realization %d, %.1f us" % (int(g["realization_index"][0]), t))
            ax.set_aspect("equal")
            ax.set_xlabel("current x [mm]")
            ax.set_ylabel("current y [mm]")
        fig.colorbar(sc, ax=grid.ravel().tolist(), shrink=0.6, label="speed [m/s]")
        fig.suptitle("Mid-plane speed, impact at %s m/s" % speed_label(speed))
        save_figure(fig, os.path.join(run.folder, "midplane_speed_v%s.png" % speed_label(speed)))


def tracer_histories(run, ens):
    by_speed = {}
    for case, speed, g in groups(run, ens):
        by_speed.setdefault(speed, []).append((case, g))
    for speed, items in by_speed.items():
        fig, ax = plt.subplots(figsize=(7, 4.4))
        any_naive = False
        for case, g in items:
            t = g["history_time_s"][:] * 1e6
            m = g["history_vx_mean_m_s"][:, 3]  # probe 3: the rear face
            ci = g["history_vx_ci95_m_s"][:, 3]
            line, = ax.plot(t, m, lw=1.2, label=case)
            if np.isfinite(ci).any():
                ax.fill_between(t, m - ci, m + ci, color=line.get_color(), alpha=0.2, lw=0)
            if "naive/history_vx_m_s" in g:
                any_naive = True
                ax.plot(t, g["naive/history_vx_m_s"][:, 3], "--", color=line.get_color(), lw=0.8)
        ax.set_xlabel("time [us]")
        ax.set_ylabel("rear-face x-velocity [m/s]")
        # the dashed lines are promised only where a naive run exists (the pipeline's bound-field
        # cases compare with the naive Voigt/Reuss runs, which are cases of their own)
        ax.set_title("%s m/s: ensemble mean ± 95 %% CI (solid)%s" %
                     (speed_label(speed), ", naive averaging (dashed)" if any_naive else ""))
        ax.legend(ncol=2)
        save_figure(fig, os.path.join(run.folder, "tracer_velocity_v%s.png" % speed_label(speed)))


def convergence(run):
    t = run.table("wave_speed_convergence.csv")
    keys = []
    for c, s in zip(t["case"], t["impact_speed_m_s"]):
        if (c, s) not in keys:
            keys.append((c, s))
    speeds = sorted({s for _, s in keys})
    if not speeds:  # no realization detected a wave: nothing to draw
        return
    fig, axes = plt.subplots(1, len(speeds), figsize=(5.5 * len(speeds), 4), squeeze=False)
    for a, s in enumerate(speeds):
        ax = axes[0][a]
        for c, sp in keys:
            if sp != s:
                continue
            rr = t.rows(case=c, impact_speed_m_s=s)
            if len(rr) < 2:
                continue
            n = t["n"][rr]
            m = t["running_mean_m_s"][rr]
            ci = t["running_ci95_m_s"][rr]
            line, = ax.plot(n, m, "o-", ms=3, label=c)
            ax.fill_between(n, m - ci, m + ci, color=line.get_color(), alpha=0.15, lw=0)
        integer_ticks(ax, "x")
        ax.set_xlabel("realizations N [-]")
        ax.set_ylabel("ensemble mean wave speed [m/s]")
        ax.set_title("%s m/s" % speed_label(s))
        ax.legend()
    save_figure(fig, os.path.join(run.folder, "wave_speed_convergence.png"))


def property_fields(run, ens):
    items = []
    for case, speed, g in groups(run, ens):
        for name in sorted(g):
            prop = name[len("realization0_midplane_"):]
            if name.startswith("realization0_midplane_") and prop in PROPERTIES and \
                    (case, prop) not in [(c, p) for c, p, _ in items]:
                items.append((case, prop, g))
    if not items:
        return
    fig, axes = panel_grid(len(items), 4.6, 3.3)
    def column(g, prop):  # the column starts at x = 0, the impactor lies at x < 0
        x = g["midplane_reference_x_m"][:] * 1e3
        sel = x >= 0
        return x[sel], g["midplane_reference_y_m"][:][sel] * 1e3, \
            g["realization0_midplane_" + prop][:][sel]
    # one colour scale per property over every case's panel (log where it spans decades)
    norms = {}
    for prop in {p for _, p, _ in items}:
        norms[prop] = field_norm([column(g, p)[2] for _, p, g in items if p == prop])
    for k, (case, prop, g) in enumerate(items):
        ax = axes[k]
        x, y, v = column(g, prop)
        name, units = PROPERTIES[prop]
        sc = ax.scatter(x, y, c=v, s=4, cmap=SEQUENTIAL, norm=norms[prop])
        ax.set_title("%s\n%s: %.3g .. %.3g %s" % (case, name, v.min(), v.max(),
                                                  "" if units == "-" else units))
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        fig.colorbar(sc, ax=ax, shrink=0.8).set_label("%s [%s]" % (name, units))
    save_figure(fig, os.path.join(run.folder, "property_fields.png"))


def main(out):
    run = periscale.Run(out)
    ens = run.ensemble()
    speed_maps(run, ens)
    tracer_histories(run, ens)
    property_fields(run, ens)
    convergence(run)


if __name__ == "__main__":
    main(sys.argv[1])
