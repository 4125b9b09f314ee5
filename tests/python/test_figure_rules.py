#!/usr/bin/python3
"""The figure rules of periscale.figures catch what they promise: each test draws a figure that
breaks one rule (the faults issue 38 found in the figures) and asserts that rule_violations reports it, and that the fixed figure
passes. Usage: test_figure_rules.py (PYTHONPATH: the scripts folder)."""
import unittest

import numpy as np

from periscale.figures import (categorical, field_norm, integer_ticks, legend_for_categories,
                               plt, rule_violations, shared_range)


def scatter_panel(ax, values, **kw):
    sc = ax.scatter(np.arange(len(values)), np.zeros(len(values)), c=values, **kw)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    return sc


class FigureRules(unittest.TestCase):
    def tearDown(self):
        plt.close("all")

    def assertBreaks(self, fig, fragment):
        problems = rule_violations(fig)
        self.assertTrue(any(fragment in p for p in problems), (fragment, problems))

    def test_labels_need_units(self):
        fig, ax = plt.subplots()
        ax.plot([0, 0.5, 1], [0, 1, 2])
        ax.set_xlabel("time")
        ax.set_ylabel("speed [m/s]")
        self.assertBreaks(fig, "has no [unit]")
        ax.set_xlabel("time [us]")
        self.assertEqual(rule_violations(fig), [])

    def test_small_fonts(self):
        fig, ax = plt.subplots()
        ax.plot([0, 1], [0, 1])
        ax.set_xlabel("x [mm]", fontsize=6)
        ax.set_ylabel("y [mm]")
        self.assertBreaks(fig, "pt (< 8 pt)")

    def test_rainbow_colour_map(self):
        fig, ax = plt.subplots()
        sc = scatter_panel(ax, [1., 2., 3.], cmap="jet")
        fig.colorbar(sc, ax=ax, label="speed [m/s]")
        self.assertBreaks(fig, "colour map jet")

    def test_panels_of_one_quantity_share_a_range(self):
        fig, axes = plt.subplots(1, 2, figsize=(9, 3))
        for ax, v in zip(axes, ([0., 100.], [0., 80.])):
            fig.colorbar(scatter_panel(ax, v), ax=ax, label="speed [m/s]")
        self.assertBreaks(fig, "different ranges")
        plt.close(fig)
        fig, axes = plt.subplots(1, 2, figsize=(9, 3), constrained_layout=True)
        lo, hi = shared_range([[0., 100.], [0., 80.]], upper_percentile=100)
        for ax, v in zip(axes, ([0., 100.], [0., 80.])):
            fig.colorbar(scatter_panel(ax, v, vmin=lo, vmax=hi), ax=ax, label="speed [m/s]")
        self.assertEqual(rule_violations(fig), [])

    def test_heavy_tailed_property_on_a_log_scale(self):
        k = np.array([1.2e4, 3e9, 2e10, 8.5e11])  # a Weibull K with m = 0.5 spans decades
        fig, ax = plt.subplots()
        fig.colorbar(scatter_panel(ax, k), ax=ax, label="bulk modulus [Pa]")
        self.assertBreaks(fig, "linear colour scale")
        plt.close(fig)
        fig, ax = plt.subplots()
        fig.colorbar(scatter_panel(ax, k, norm=field_norm([k])), ax=ax, label="bulk modulus [Pa]")
        self.assertEqual(rule_violations(fig), [])

    def test_categories_get_a_legend(self):
        fig, ax = plt.subplots()
        fig.colorbar(scatter_panel(ax, [0, 1, 4], cmap="viridis"), ax=ax, label="phase id [-]")
        self.assertBreaks(fig, "use a legend")
        plt.close(fig)
        fig, ax = plt.subplots()
        cmap, norm = categorical(5)
        scatter_panel(ax, [0, 1, 4], cmap=cmap, norm=norm)
        legend_for_categories(ax, ["quartz", "plagioclase", "K-feldspar", "biotite", "compliant"],
                              cmap)
        self.assertEqual(rule_violations(fig), [])

    def test_counts_get_integer_ticks(self):
        fig, ax = plt.subplots()
        ax.plot([1, 2], [3000., 3100.], "o-")
        ax.set_xlabel("realizations N [-]")
        ax.set_ylabel("wave speed [m/s]")
        self.assertBreaks(fig, "integer ticks")
        integer_ticks(ax, "x")
        self.assertEqual(rule_violations(fig), [])

    def test_maps_are_not_transposed(self):
        fig, ax = plt.subplots()
        ax.imshow(np.zeros((3, 2)), origin="lower")
        ax.set_xlabel("y [m]")
        ax.set_ylabel("x [m]")
        self.assertBreaks(fig, "x on the vertical axis")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        self.assertEqual(rule_violations(fig), [])

    def test_overlapping_labels(self):
        fig, axes = plt.subplots(1, 2, figsize=(3, 2))
        for ax in axes:
            ax.plot([0, 1e5], [0, 1e5])
            ax.set_xlabel("a long horizontal axis label [m]")
            ax.set_ylabel("a long vertical axis label [m]")
        self.assertBreaks(fig, "overlaps")


if __name__ == "__main__":
    unittest.main(verbosity=2)
