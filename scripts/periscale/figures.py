"""One figure style for every periscale plot script, and the rules a figure must pass before it
is written (save_figure checks them; a figure that breaks one is an error, so the test that makes
every figure, tests/workflows/check_figures.sh, fails on it):

  1. every data axis has an x and a y label and every colour bar a label, each with its unit in
     brackets ("speed [m/s]", "[-]" for a pure number);
  2. no text smaller than MIN_FONT_PT;
  3. perceptual colour maps only (PERCEPTUAL, or a categorical map from categorical());
  4. colour bars of one quantity (the same label) in one figure share one colour range, so
     panels can be compared;
  5. a property field (modulus, density, strength, stretch) whose positive values span more than
     HEAVY_TAIL_RATIO is drawn on a log scale;
  6. categorical data (ids) gets a legend with names, not a colour bar;
  7. an axis whose plotted values are all integers (counts such as N) has integer ticks;
  8. no two texts (titles, axis labels, tick labels, colour-bar labels) overlap;
  9. a map is not transposed: x runs to the right (an x label "y ..." with a y label "x ..."
     is the transpose of what ParaView shows of the same file).
"""
import os
import re

import matplotlib
matplotlib.use("Agg")
import matplotlib.colors as mcolors
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

MIN_FONT_PT = 8
HEAVY_TAIL_RATIO = 1e3
PERCEPTUAL = ("viridis", "cividis", "magma", "inferno", "plasma")
SEQUENTIAL = "viridis"  # speeds, moduli, densities
DAMAGE = "inferno"      # damage 0..1
CATEGORICAL = "periscale_categorical"

STYLE = {
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 8,
    "figure.titlesize": 10,
    "image.cmap": SEQUENTIAL,
    "savefig.dpi": 110,
}
plt.rcParams.update(STYLE)


def categorical(n):
    """A colour map of n distinct colours (tab10) for ids 0..n-1, drawn with a legend
    (legend_for_categories), never a colour bar."""
    cmap = mcolors.ListedColormap(plt.get_cmap("tab10").colors[:n], name=CATEGORICAL)
    norm = mcolors.BoundaryNorm(np.arange(-0.5, n + 0.5), n)
    return cmap, norm


def legend_for_categories(ax, names, cmap, **kwargs):
    """A legend with one patch per category (names[k] for id k)."""
    from matplotlib.patches import Patch
    handles = [Patch(color=cmap(k), label=name) for k, name in enumerate(names)]
    return ax.legend(handles=handles, **kwargs)


def shared_range(arrays, upper_percentile=99.5, lower=0.0):
    """(vmin, vmax) for every panel of one quantity: vmin = lower, vmax = the upper percentile
    over all the panels' finite values (one far outlier does not wash out the rest)."""
    vals = np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays])
    vals = vals[np.isfinite(vals)]
    vmax = float(np.percentile(vals, upper_percentile)) if vals.size else 1.0
    return lower, max(vmax, lower + 1e-12 * max(1.0, abs(lower)))


def field_norm(arrays):
    """The colour scale of a property field: logarithmic where its positive values span more
    than HEAVY_TAIL_RATIO (a Weibull modulus with m = 0.5 spans many decades), else linear;
    one norm for all the given panels."""
    vals = np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays])
    vals = vals[np.isfinite(vals)]
    if vals.size and vals.min() > 0 and vals.max() / vals.min() > HEAVY_TAIL_RATIO:
        return mcolors.LogNorm(vmin=vals.min(), vmax=vals.max())
    lo, hi = (float(vals.min()), float(vals.max())) if vals.size else (0.0, 1.0)
    return mcolors.Normalize(vmin=lo, vmax=hi if hi > lo else lo + 1e-12 * max(1.0, abs(lo)))


def panel_grid(n, panel_width, panel_height, max_columns=3):
    """A figure with n panels in rows of at most max_columns (constrained layout), the unused
    cells hidden: (fig, list of the n axes)."""
    ncol = min(max_columns, n)
    nrow = (n + ncol - 1) // ncol
    fig, axes = plt.subplots(nrow, ncol, figsize=(panel_width * ncol, panel_height * nrow),
                             squeeze=False, constrained_layout=True)
    for a in axes.flat[n:]:
        a.set_visible(False)
    return fig, list(axes.flat[:n])


def integer_ticks(ax, axis="x"):
    (ax.xaxis if axis == "x" else ax.yaxis).set_major_locator(MaxNLocator(integer=True))


_UNIT = re.compile(r"\[[^\]]+\]")
# colour-bar labels of material-property fields (rule 5)
PROPERTY = re.compile(r"modulus|density|strength|stretch|\bK\^|\bG\^|\brho\b")


def _is_colorbar(ax):
    return getattr(ax, "_colorbar", None) is not None or ax.get_label() == "<colorbar>"


def _labelled_sibling(ax, which):
    """True if ax shares its x (y) axis with a visible axes that has that label."""
    shared = ax.get_shared_x_axes() if which == "x" else ax.get_shared_y_axes()
    for other in shared.get_siblings(ax):
        if other is not ax and other.get_visible() and \
                (other.get_xlabel() if which == "x" else other.get_ylabel()):
            return True
    return False


def unlabelled_axes(fig):
    """Rule 1: every visible data axis has x and y labels with units, every colour bar a label
    with its unit. An axes switched off (a table or legend panel) is exempt."""
    missing = []
    for ax in fig.get_axes():
        if not ax.get_visible() or not ax.axison:
            continue
        name = ax.get_title() or ax.get_label() or "untitled axes"
        if _is_colorbar(ax):
            label = ax.get_ylabel() or ax.get_xlabel()
            if not label:
                missing.append("a colour bar has no label")
            elif not _UNIT.search(label):
                missing.append("colour bar '%s' has no [unit]" % label)
            continue
        for which, label in (("x", ax.get_xlabel()), ("y", ax.get_ylabel())):
            if not label and _labelled_sibling(ax, which):
                continue  # a panel of a grid that shares the axis (label_outer)
            if not label:
                missing.append("axes '%s' has no %s label" % (name, which))
            elif not _UNIT.search(label):
                missing.append("axes '%s': %s label '%s' has no [unit]" % (name, which, label))
    return missing


def _texts(fig):
    """(description, Text) of every visible text of the figure that the rules look at."""
    out = []
    if fig._suptitle is not None and fig._suptitle.get_text():
        out.append(("suptitle", fig._suptitle))
    for ax in fig.get_axes():
        if not ax.get_visible():
            continue
        tag = ax.get_title() or ax.get_label() or "axes"
        for t in (ax.title, ax._left_title, ax._right_title):
            if t.get_text():
                out.append(("title of '%s'" % tag, t))
        if not ax.axison:
            continue
        for which, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            if axis.label.get_text() and axis.label.get_visible():
                out.append(("%s label of '%s'" % (which, tag), axis.label))
            lo, hi = sorted(axis.get_view_interval())
            for tick in axis.get_major_ticks():
                loc = tick.get_loc()
                for lab in (tick.label1, tick.label2):
                    if lab.get_visible() and lab.get_text() and lo - 1e-9 * abs(hi - lo) <= loc <= hi + 1e-9 * abs(hi - lo):
                        out.append(("%s tick '%s' of '%s'" % (which, lab.get_text(), tag), lab))
    return out


def rule_violations(fig):
    """Every rule of the module docstring that `fig` breaks (descriptions; empty if none)."""
    problems = list(unlabelled_axes(fig))
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    texts = _texts(fig)
    # 2. font sizes
    for what, t in texts:
        if t.get_fontsize() < MIN_FONT_PT - 1e-9:
            problems.append("%s is %.3g pt (< %d pt)" % (what, t.get_fontsize(), MIN_FONT_PT))
    # 3., 5., 6. colour maps, scales, categories; 4. shared ranges
    ranges = {}
    for ax in fig.get_axes():
        if _is_colorbar(ax):
            cb = ax._colorbar
            label = ax.get_ylabel() or ax.get_xlabel()
            if re.search(r"\bids?\b", label):
                problems.append("colour bar '%s' shows categories: use a legend with names" % label)
            clim = (float(cb.mappable.norm.vmin), float(cb.mappable.norm.vmax))
            if label in ranges and not np.allclose(ranges[label], clim, rtol=1e-9, atol=0):
                problems.append("colour bars '%s' have different ranges %s and %s: panels of one "
                                "quantity share one" % (label, ranges[label], clim))
            ranges.setdefault(label, clim)
            arr = cb.mappable.get_array()
            if arr is not None and PROPERTY.search(label):
                v = np.ma.masked_invalid(np.asarray(arr, dtype=float)).compressed()
                if (v.size and v.min() > 0 and v.max() / v.min() > HEAVY_TAIL_RATIO and
                        not isinstance(cb.mappable.norm, mcolors.LogNorm)):
                    problems.append("'%s' spans %.2g .. %.2g on a linear colour scale (log scale "
                                    "above a ratio of %g)" % (label, v.min(), v.max(),
                                                              HEAVY_TAIL_RATIO))
            continue
        for m in list(ax.collections) + list(ax.images):
            arr = m.get_array() if hasattr(m, "get_array") else None
            if arr is None:
                continue
            cmap = m.get_cmap().name
            if cmap not in PERCEPTUAL and cmap != CATEGORICAL:
                problems.append("'%s' uses colour map %s (perceptual maps only: %s)" %
                                (ax.get_title() or "axes", cmap, ", ".join(PERCEPTUAL)))
    # 9. maps with x to the right
    for ax in fig.get_axes():
        if ax.get_visible() and ax.axison and not _is_colorbar(ax) and \
                ax.get_xlabel().lower().startswith("y") and ax.get_ylabel().lower().startswith("x"):
            problems.append("'%s' shows x on the vertical axis (transposed)" %
                            (ax.get_title() or "axes"))
    # 7. integer data, integer ticks
    for ax in fig.get_axes():
        if not ax.get_visible() or not ax.axison or _is_colorbar(ax) or not ax.lines:
            continue
        xs = np.concatenate([np.asarray(l.get_xdata(), dtype=float) for l in ax.lines])
        xs = xs[np.isfinite(xs)]
        if xs.size and np.all(xs == np.round(xs)) and xs.max() - xs.min() >= 1:
            lo, hi = sorted(ax.get_xlim())
            ticks = [t for t in ax.get_xticks() if lo <= t <= hi]
            if any(abs(t - round(t)) > 1e-9 for t in ticks):
                problems.append("'%s' plots integers (counts) against x ticks %s: use integer "
                                "ticks" % (ax.get_title() or "axes", ticks))
    # 8. overlapping texts
    boxes = [(w, t.get_window_extent(renderer)) for w, t in texts]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            a, b = boxes[i][1], boxes[j][1]
            if a.width <= 0 or b.width <= 0:
                continue
            ox = min(a.x1, b.x1) - max(a.x0, b.x0)
            oy = min(a.y1, b.y1) - max(a.y0, b.y0)
            if ox > 1.0 and oy > 1.0:  # (more than a pixel each way)
                problems.append("%s overlaps %s" % (boxes[i][0], boxes[j][0]))
    return problems


def save_figure(fig, path):
    """Check the rules (a figure that breaks one raises ValueError and is not written), then
    write the PNG under a temporary name and rename it, so no half-written figure remains."""
    problems = rule_violations(fig)
    if problems:
        plt.close(fig)
        raise ValueError("%s: %s" % (os.path.basename(path), "; ".join(problems)))
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=STYLE["savefig.dpi"], bbox_inches="tight")
    os.replace(tmp, path)
    plt.close(fig)
