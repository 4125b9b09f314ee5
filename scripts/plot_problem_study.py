#!/usr/bin/python3
"""Figures of a study on a problem file (a study workflow with problem/bodies): per speed of
study/loading, the load-time curve of each boundary condition, the ensemble mean |reaction| of
every case with its 95 % band and the case's naive run dashed (Strategy 1 against Strategy 2 on
the user's specimen), from cases/<case>_v<speed>/ensemble_load_time.csv; and the splitting /
peak reaction per case against its naive run (table.csv). Writes load_time_<speed>.png and
peak_reactions.png into OUTPUT_DIR.
Usage: plot_problem_study.py OUTPUT_DIR   (Debian's /usr/bin/python3)."""
import json
import os
import sys

import numpy as np

import periscale
from periscale.figures import categorical, panel_grid, plt, save_figure
from periscale.outputs import read_table


def main(out):
    summary = json.load(open(os.path.join(out, "summary.json")))
    table = read_table(os.path.join(out, "table.csv"))
    speeds = []
    for item in summary["cases"]:
        if item["impact_speed_m_s"] not in speeds:
            speeds.append(item["impact_speed_m_s"])
    made = 0
    for speed in speeds:
        items = [c for c in summary["cases"] if c["impact_speed_m_s"] == speed]
        curves = []
        for c in items:
            path = os.path.join(out, c["folder"], "ensemble_load_time.csv")
            if os.path.exists(path):
                curves.append((c["case"], read_table(path)))
        if not curves:
            continue
        conditions = [col[:-len("_mean_N")] for col in curves[0][1].columns
                      if col.endswith("_mean_N")][:3]
        fig, axes = panel_grid(len(conditions), 4.2, 3.0)
        cmap, _ = categorical(max(1, min(10, len(curves))))
        for ax, cond in zip(axes, conditions):
            for k, (case, t) in enumerate(curves):
                colour = cmap(k % 10)
                time_us = t["time_s"] * 1e6
                mean, ci = t[cond + "_mean_N"], t[cond + "_ci95_N"]
                ax.plot(time_us, mean * 1e-3, color=colour, lw=1.2, label=case)
                band = np.nan_to_num(ci)
                ax.fill_between(time_us, (mean - band) * 1e-3, (mean + band) * 1e-3,
                                color=colour, alpha=0.2, lw=0)
                naive = t[cond + "_naive_N"]
                if np.any(np.isfinite(naive)):
                    ax.plot(time_us, naive * 1e-3, color=colour, lw=0.9, ls="--")
            ax.set_xlabel("time [us]")
            ax.set_ylabel("|reaction| of %s [kN]" % cond)
        axes[0].legend(loc="upper left", fontsize=8, frameon=False)
        fig.suptitle("load-time curves at %g m/s: ensemble mean, 95 %% band; naive run dashed"
                     % speed)
        save_figure(fig, os.path.join(out, "load_time_v%g.png" % speed))
        made += 1
    # the peak reaction of the first boundary condition per case: ensemble mean +- CI, naive
    peaks = [m for m in dict.fromkeys(table["measure"]) if m.endswith("_peak_reaction_N")]
    if peaks:
        rows = table.rows(measure=peaks[0])
        fig, ax = plt.subplots(figsize=(5.5, 1.0 + 0.35 * len(rows)), constrained_layout=True)
        y = np.arange(len(rows))[::-1]
        mean, ci, naive = (table[c][rows] for c in ("mean", "ci95_half_width", "naive"))
        ax.errorbar(mean * 1e-3, y, xerr=np.nan_to_num(ci) * 1e-3, fmt="o", capsize=3,
                    label="ensemble mean, 95 % CI")
        ax.plot(naive * 1e-3, y, "x", ms=7, label="naive run")
        ax.set_yticks(y)
        ax.set_yticklabels(["%s, %g m/s" % (c, v) for c, v in
                            zip(table["case"][rows], table["impact_speed_m_s"][rows])])
        ax.set_ylabel("case [-]")
        ax.set_xlabel("%s [kN]" % peaks[0][:-len("_N")].replace("_", " "))
        ax.legend(loc="best", frameon=False)
        save_figure(fig, os.path.join(out, "peak_reactions.png"))
        made += 1
    return made


if __name__ == "__main__":
    sys.exit(0 if main(sys.argv[1]) >= 0 else 1)
