"""Shared helpers of the plotting scripts (Debian's /usr/bin/python3, matplotlib Agg)."""
import os

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt


def unlabelled_axes(fig):
    """Every visible axes of `fig` that lacks a label with its unit: data axes need an x and a
    y label (a line plot or image without them cannot be read), colour bars need a label. An
    axes switched off (a table or legend panel) is exempt. Returns descriptions, empty if fine."""
    missing = []
    for ax in fig.get_axes():
        if not ax.get_visible() or not ax.axison:
            continue
        name = ax.get_title() or ax.get_label() or "untitled axes"
        colorbar = getattr(ax, "_colorbar", None) is not None or ax.get_label() == "<colorbar>"
        if colorbar:
            if not (ax.get_ylabel() or ax.get_xlabel()):
                missing.append("a colour bar has no label")
            continue
        for which, label in (("x", ax.get_xlabel()), ("y", ax.get_ylabel())):
            if not label:
                missing.append("axes '%s' has no %s label" % (name, which))
    return missing


def save_figure(fig, path):
    """Check that every axis and colour bar is labelled (a figure without units is an error, so
    the test that makes every figure fails on one), then write a PNG under a temporary name and
    rename it, so no half-written figure remains."""
    missing = unlabelled_axes(fig)
    if missing:
        plt.close(fig)
        raise ValueError("%s: %s" % (os.path.basename(path), "; ".join(missing)))
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    os.replace(tmp, path)
    plt.close(fig)
