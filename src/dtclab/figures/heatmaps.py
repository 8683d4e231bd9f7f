"""Heatmaps of one metric where two numeric axes of a sweep span a grid: x across, colour axis up.

One heatmap per panel of the layout (:mod:`dtclab.figures.panels`), one cell per (x, colour-axis)
value pair — the median over the aggregated axes — on a colour scale shared by all panels. A
heatmap is drawn only where every panel's points fill the whole grid of its x and colour values
(at least 2 × 2). Axes with more than :data:`GRID_VALUES` values are binned (cells then hold the
median over the bin too). The cells carry the gid ``"cells"``.
"""

from __future__ import annotations

from typing import Optional

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402

from .aggregate import bin_axis, group, stats  # noqa: E402
from .panels import colour_bar, facet_panels, panel_grid, slice_title  # noqa: E402
from .smallmultiples import SEQUENTIAL, Figure, aggregation_note  # noqa: E402
from .sweeplayout import Layout, short_names  # noqa: E402
from .sweeptable import SweepTable  # noqa: E402

#: Most cells along one side of a heatmap (beyond, the axis is binned).
GRID_VALUES = 200


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges halfway between ascending cell centres, the ends extended by half a step."""
    if len(centres) == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate(([2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]))


def heatmaps(table: SweepTable, layout: Layout, metric: str) -> Optional[Figure]:
    """Heatmaps of ``metric`` over ``layout.x`` × ``layout.colour`` per panel, or None where the two
    are not both numeric or do not span a grid in every panel, or the metric has no finite value."""
    if layout.colour is None:
        return None
    xa, ya = table.axis(layout.x), table.axis(layout.colour)
    values = table.metrics[metric]
    if not (xa.numeric and ya.numeric and xa.size > 1 and ya.size > 1) or not np.isfinite(values).any():
        return None
    bins = {a.key: bin_axis(a, GRID_VALUES) for a in (xa, ya) if a.size > GRID_VALUES}
    panels = facet_panels(table, layout)
    facet_axes = [table.axis(k) for k in layout.facet]
    cells = group(facet_axes + [ya, xa], bins, n_rows=table.n)
    panel_of_cell = panels.groups.of_row[cells.first]
    cx, cy = cells.codes[xa.key], cells.codes[ya.key]
    for p in range(panels.n):  # each panel must fill the grid of its own x and y values
        mine = panel_of_cell == p
        nx, ny = len(np.unique(cx[mine])), len(np.unique(cy[mine]))
        if nx < 2 or ny < 2 or mine.sum() != nx * ny:
            return None
    st = stats(cells, values)
    centres = {a.key: np.asarray(bins[a.key].centre) if a.key in bins else a.positions() for a in (xa, ya)}
    norm = Normalize(np.nanmin(st.median), np.nanmax(st.median))
    fig, axes = panel_grid(panels, extra_right=0.08)
    names = short_names([a.key for a in table.axes])
    unit = table.units.get(metric, "")
    for p, ax in enumerate(axes):
        mine = np.flatnonzero(panel_of_cell == p)
        z = np.full((len(centres[ya.key]), len(centres[xa.key])), np.nan)
        z[cy[mine], cx[mine]] = st.median[mine]
        ux, uy = np.unique(cx[mine]), np.unique(cy[mine])
        mesh = ax.pcolormesh(_edges(centres[xa.key][ux]), _edges(centres[ya.key][uy]),
                             np.ma.masked_invalid(z[np.ix_(uy, ux)]), cmap=SEQUENTIAL, norm=norm, gid="cells")
        mesh.set_rasterized(True)
        ax.set_title(panels.titles[p], fontsize=8)
        ax.grid(False)
    for ax in axes[-panels.columns:]:
        ax.set_xlabel(names[xa.key], fontsize=8)
    for ax in axes[::panels.columns]:
        ax.set_ylabel(names[ya.key], fontsize=8)
    colour_bar(fig, axes, norm, SEQUENTIAL, f"{metric} [{unit}]")
    title = f"{metric} [{unit}] over {layout.x} × {layout.colour}"
    title = slice_title(table, title)
    fig.suptitle(title, fontsize=10)
    notes = [aggregation_note(table, layout).replace("lines: median", "cells: median").replace("; band: min–max", "")]
    notes += [f"{a.key} in {bins[a.key].n} bins of its {a.size} values" for a in (xa, ya) if a.key in bins]
    return Figure(fig, title, "; ".join(n for n in notes if n) or "one cell per point")
