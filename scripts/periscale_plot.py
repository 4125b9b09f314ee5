"""Shared helpers of the plotting scripts (Debian's /usr/bin/python3, matplotlib Agg)."""
import os

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt


def save_figure(fig, path):
    """Write a PNG under a temporary name and rename it, so no half-written figure remains."""
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    os.replace(tmp, path)
    plt.close(fig)
