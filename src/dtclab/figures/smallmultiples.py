"""Small multiples of one metric over a sweep: a panel per facet combination, x and colour by layout.

Every point is a marker (up to :data:`MARKER_LIMIT` points; above, only the summary lines are
drawn, and the caption says so). Lines join the points of one colour value along x; where the
layout aggregates axes, a line is the median over their values and a band spans min to max. A
numeric colour axis with more than :data:`COLOUR_LINES` values gets one line per bin of
consecutive values (the markers keep their own colour). Markers carry the gid ``"points"`` and
their data are the plotted (x, metric) pairs, so tests can count them.
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from .aggregate import bin_axis, group, stats  # noqa: E402
from .panels import colour_bar, facet_panels, panel_grid, slice_title, x_ticks  # noqa: E402
from .sweeplayout import Layout, short_names  # noqa: E402
from .sweeptable import SweepTable  # noqa: E402

#: Most points drawn one by one in a figure.
MARKER_LIMIT = 20_000
#: Most lines per panel (one per colour value or bin).
COLOUR_LINES = 12
#: Colour map of a numeric colour axis and a heatmap.
SEQUENTIAL = "viridis"
#: Colours of a categorical colour axis (cycled beyond ten values).
CATEGORICAL = "tab10"


@dataclass(frozen=True)
class Figure:
    """A drawn figure and what a caption must say about it."""

    fig: object
    title: str
    caption: str


def colours_of(table: SweepTable, key: "str | None"):
    """``(rgba per value index, Normalize or None)`` of a colour axis (None: one colour)."""
    if key is None:
        return np.array([[0.12, 0.47, 0.71, 1.0]]), None
    a = table.axis(key)
    if a.numeric:
        pos = a.positions()
        norm = Normalize(pos.min(), pos.max() if pos.max() > pos.min() else pos.min() + 1)
        return plt.get_cmap(SEQUENTIAL)(norm(pos)), norm
    cmap = plt.get_cmap(CATEGORICAL)
    return cmap(np.arange(a.size) % cmap.N), None


def aggregation_note(table: SweepTable, layout: Layout) -> str:
    """What the figure's lines summarise, e.g. ``median and min–max over torque_ref (10 values)``."""
    if not layout.aggregated:
        return ""
    names = short_names([a.key for a in table.axes])
    over = ", ".join(f"{names[k]} ({table.axis(k).size} values)" for k in layout.aggregated)
    return f"lines: median over {over}; band: min–max"


def small_multiples(table: SweepTable, layout: Layout, metric: str, marker_limit: "int | None" = None) -> Figure:
    """Draw ``metric`` against ``layout.x`` in one panel per facet combination; markers for
    every point up to ``marker_limit`` points (default :data:`MARKER_LIMIT`)."""
    marker_limit = MARKER_LIMIT if marker_limit is None else marker_limit
    values = table.metrics[metric]
    unit = table.units.get(metric, "")
    names = short_names([a.key for a in table.axes])
    panels = facet_panels(table, layout)
    xa = table.axis(layout.x)
    ca = table.axis(layout.colour) if layout.colour else None
    rgba, norm = colours_of(table, layout.colour)
    numeric_colour = ca is not None and ca.numeric
    legend = ca is not None and not ca.numeric
    fig, axes = panel_grid(panels, extra_right=0.08 if numeric_colour else 0.0,
                           extra_bottom=0.35 if legend else 0.0)
    xpos = xa.positions()
    colour_bins = bin_axis(ca, COLOUR_LINES) if numeric_colour and ca.size > COLOUR_LINES else None
    line_axes = [table.axis(k) for k in layout.facet] + ([ca] if ca else []) + [xa]
    lines = group(line_axes, {ca.key: colour_bins} if colour_bins else None, n_rows=table.n)
    st = stats(lines, values)
    panel_of_line = panels.groups.of_row[lines.first]
    colour_code = lines.codes[ca.key] if ca else np.zeros(lines.n, dtype=np.int32)
    line_rgba = rgba if colour_bins is None else plt.get_cmap(SEQUENTIAL)(norm(np.asarray(colour_bins.centre)))
    aggregated = bool(layout.aggregated) or colour_bins is not None
    draw_markers = table.n <= marker_limit
    for p, ax in enumerate(axes):
        ax.set_title(panels.titles[p], fontsize=8)
        mine = panel_of_line == p
        polys, poly_colours = [], []
        for c in np.unique(colour_code[mine]):
            sel = np.flatnonzero(mine & (colour_code == c))
            sel = sel[np.argsort(lines.codes[xa.key][sel], kind="stable")]
            x = xpos[lines.codes[xa.key][sel]]
            colour = line_rgba[c % len(line_rgba)]
            ax.plot(x, st.median[sel], "-", lw=1.1, color=colour, alpha=0.85 if draw_markers else 1.0)
            if aggregated and np.any(lines.size[sel] > 1):
                ok = np.isfinite(st.lo[sel])
                polys.append(np.column_stack((np.r_[x[ok], x[ok][::-1]], np.r_[st.hi[sel][ok], st.lo[sel][ok][::-1]])))
                poly_colours.append(colour)
        if polys:  # every min–max band of the panel in one collection (one draw call)
            ax.add_collection(PolyCollection(polys, facecolors=poly_colours, alpha=0.15, lw=0, gid="bands"),
                              autolim=True)
        if draw_markers:
            rows = np.flatnonzero(panels.groups.of_row == p)
            cc = ca.codes[rows] if ca else np.zeros(len(rows), dtype=np.int32)
            ax.scatter(xpos[xa.codes[rows]], values[rows], s=9, c=rgba[cc % len(rgba)], lw=0, zorder=3, gid="points")
        x_ticks(ax, table, layout.x)
    for ax in axes[-panels.columns:]:
        ax.set_xlabel(names[layout.x], fontsize=8)
    for ax in axes[::panels.columns]:
        ax.set_ylabel(f"{metric} [{unit}]", fontsize=8)
    if numeric_colour:
        colour_bar(fig, axes, norm, SEQUENTIAL, layout.colour)
    if legend:
        handles = [Line2D([], [], marker="o", ls="-", color=rgba[i % len(rgba)], label=lab)
                   for i, lab in enumerate(ca.labels())]
        fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 6), fontsize=7, frameon=False,
                   title=layout.colour, title_fontsize=7)
    title = f"{metric} [{unit}] against {layout.x}" + (f", colour: {layout.colour}" if ca else "")
    title = slice_title(table, title)
    fig.suptitle(title, fontsize=10)
    notes = [aggregation_note(table, layout)]
    if colour_bins is not None:
        notes.append(f"one line per bin of {layout.colour} ({colour_bins.n} bins of {ca.size} values)")
    notes.append(f"markers: every point ({table.n})" if draw_markers else
                 f"{table.n} points: above {marker_limit} the points are not drawn one by one, only the lines")
    return Figure(fig, title, "; ".join(n for n in notes if n))

