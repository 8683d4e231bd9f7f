"""Trade-off figures of a comparison: one panel per operating point, one curve per controller.

In each panel (log–log; the x axis linear for a junction temperature,
:data:`~dtclab.runs.tradeoff.LINEAR_BASES`) every valid run of a controller is a small faint dot and its Pareto front a
line through ringed markers (the front's runs; one marker shape per controller, :data:`MARKERS`); every invalid run (:mod:`dtclab.engine.validity`) is a
grey cross, on no line; the requested switching-frequency range is shaded
and the table's values are dotted vertical lines. The x range is the requested range widened by
:data:`MARGIN` on each side (for a loss basis: the span of the fronts' runs inside the requested
frequency range, widened by :data:`LOSS_MARGIN`; for a temperature: that span, padded by
:data:`TEMPERATURE_PAD`); the y range fits the valid points inside it (an
invalid run's metric — a δ of 1e5 where the drive lost its torque — does not set the scale; crosses
beyond it are not drawn). Every drawn artist carries a gid (``"runs:<controller>"``,
``"front:<controller>"``, ``"invalid:<controller>"``) so tests can read back what was drawn.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter  # noqa: E402

from ..common.outdir import atomic_file  # noqa: E402
from ..engine.metrics import METRIC_UNITS  # noqa: E402
from ..runs.comparison import Comparison, figure_name  # noqa: E402
from ..runs.tradeoff import LINEAR_BASES, TRADE_METRICS, levels  # noqa: E402
from .smallmultiples import CATEGORICAL, Figure  # noqa: E402

#: Factor the x range extends beyond the requested range on each side.
MARGIN = 1.6
#: The same beyond the loss fronts' span (the conduction loss is a floor common to all controllers:
#: their losses differ by less than their frequencies).
LOSS_MARGIN = 1.1
#: A temperature basis's x range beyond its fronts' span, a share of it (at least 1 K).
TEMPERATURE_PAD = 0.08
#: Panels per row.
COLUMNS = 3
#: One marker per controller as well as its colour: fronts that coincide (DTC-SVM and deadbeat
#: often do) stay told apart, as they do in grey print and for colour-blind readers.
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "h")


def _x_range(comp: Comparison, basis: str) -> tuple[float, float]:
    lo, hi = comp.meta["f_range"]
    if basis != "switching_frequency_hz":
        xs = [
            r[basis]
            for r in comp.fronts
            if r["front_x"] == basis and r[basis] and lo <= r["switching_frequency_hz"] <= hi
        ]
        if not xs:
            xs = [r[basis] for r in comp.rows if r[basis] and r.get("valid", True)] or [1.0]
        if basis in LINEAR_BASES:
            pad = max(1.0, TEMPERATURE_PAD * (max(xs) - min(xs)))
            return min(xs) - pad, max(xs) + pad
        return min(xs) / LOSS_MARGIN, max(xs) * LOSS_MARGIN
    return lo / MARGIN, hi * MARGIN


def _positive(*values) -> bool:
    return all(v is not None and v > 0 and math.isfinite(v) for v in values)


def _drawable(basis: str, x, y) -> bool:
    """A point that the panel can place: finite, and positive on each log axis."""
    if basis in LINEAR_BASES:
        return x is not None and math.isfinite(x) and _positive(y)
    return _positive(x, y)


def _ticks(axis, lo: float, hi: float) -> None:
    """Major ticks at 1-2-5 values labelled as plain numbers (in a range too narrow for two of
    them, at round values with one or two significant digits), unlabelled minor ticks."""
    major = [v for v in levels(lo, hi) if round(v / 10.0 ** math.floor(math.log10(v)), 9) in (1.0, 2.0, 5.0)]
    for mantissas in (range(1, 10), range(10, 100, 2), range(10, 100)):
        if len(major) >= 2:
            break
        major = [
            m * 10.0**k
            for k in range(math.floor(math.log10(lo)) - 2, math.ceil(math.log10(hi)) + 1)
            for m in mantissas
            if lo <= m * 10.0**k <= hi
        ]
        major = [float(f"{v:.6g}") for v in major][:: max(1, len(major) // 6)]
    if len(major) > 7:
        major = [v for v in major if f"{v:g}"[0] in "1"] or major
    axis.set_major_locator(matplotlib.ticker.FixedLocator(major))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_locator(LogLocator(subs="all"))
    axis.set_minor_formatter(NullFormatter())


def tradeoff_figure(comp: Comparison, basis: str, metric: str) -> Figure:
    """The figure of ``metric`` against ``basis`` (module docstring)."""
    ops = comp.meta["operating_points"]
    names = [c["name"] for c in comp.meta["controllers"]]
    curves = {tuple(cv): i for i, cv in enumerate(comp.meta["curves"])}
    cols = min(len(ops), COLUMNS)
    nrows = math.ceil(len(ops) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.3 * cols, 3.5 * nrows), squeeze=False)
    cmap = plt.get_cmap(CATEGORICAL)
    x0, x1 = _x_range(comp, basis)
    at = next(b["at_by_op"] for b in comp.tables["bases"] if b["basis"] == basis)
    for j in range(len(ops)):
        ax = axes[j // cols][j % cols]
        ys = []
        for k, name in enumerate(names):
            colour = cmap(k % cmap.N)
            marker = MARKERS[k % len(MARKERS)]
            ci = curves[(name, j)]
            mine = [r for r in comp.rows if r["curve"] == ci and _drawable(basis, r[basis], r[metric])]
            runs = [(r[basis], r[metric]) for r in mine if r.get("valid", True)]
            invalid = [(r[basis], r[metric]) for r in mine if not r.get("valid", True)]
            front = [
                (r[basis], r[metric]) for r in comp.front(ci, basis, metric) if _drawable(basis, r[basis], r[metric])
            ]
            if runs:
                ax.scatter(*zip(*runs), s=7, color=colour, alpha=0.3, linewidths=0, gid=f"runs:{name}")
            if invalid:
                ax.scatter(*zip(*invalid), s=12, marker="x", color="0.6", linewidths=0.7, gid=f"invalid:{name}")
            if front:
                ax.plot(
                    *zip(*front), "-", marker=marker, color=colour, lw=1.3, ms=4, mec="k", mew=0.5, gid=f"front:{name}"
                )
            ys += [y for x, y in runs if x0 <= x <= x1]
        if basis == "switching_frequency_hz":
            ax.axvspan(*comp.meta["f_range"], color="0.93", zorder=0, lw=0)
        for x in at[j]:
            ax.axvline(x, color="0.6", lw=0.7, ls=":", zorder=1)
        ax.set_xscale("linear" if basis in LINEAR_BASES else "log")
        ax.set_yscale("log")
        ax.set_xlim(x0, x1)
        if ys:
            ax.set_ylim(min(ys) / 1.15, max(ys) * 1.15)
        if basis in LINEAR_BASES:
            ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        else:
            _ticks(ax.xaxis, x0, x1)
        _ticks(ax.yaxis, *ax.get_ylim())
        ax.set_title(comp.op_label(j), fontsize=9)
        ax.set_xlabel(f"{basis} [{METRIC_UNITS[basis]}]", fontsize=8)
        ax.set_ylabel(f"{metric} [{METRIC_UNITS[metric]}]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, which="both", color="0.9", lw=0.5)
    for j in range(len(ops), nrows * cols):
        axes[j // cols][j % cols].set_visible(False)
    handles = [
        Line2D([], [], color=cmap(k % cmap.N), marker=MARKERS[k % len(MARKERS)], ms=5, mec="k", mew=0.5, label=name)
        for k, name in enumerate(names)
    ]
    fig.legend(
        handles=handles,
        loc="lower center",
        ncol=min(len(names), 6),
        fontsize=8,
        frameon=False,
        bbox_to_anchor=(0.5, 0.0),
    )
    fig.tight_layout(rect=(0, 0.07 if nrows == 1 else 0.04, 1, 1))
    return Figure(fig, *describe(basis, metric))


def describe(basis: str, metric: str) -> tuple[str, str]:
    """The title and caption of a trade-off figure."""
    return (
        f"{metric} against {basis}",
        "one panel per operating point, one colour per controller; faint dots: every valid run, ringed dots on a "
        "line: its Pareto front; grey crosses: invalid runs (on no front; the y range is the valid runs')"
        + ("; shaded: the requested range" if basis == "switching_frequency_hz" else "")
        + "; dotted: the table's values",
    )


def write_figures(comp: Comparison) -> list[Path]:
    """Every (basis, metric) figure as a PNG in the comparison's directory (each written whole)."""
    paths = []
    for basis in comp.bases:
        for metric in TRADE_METRICS:
            fig = tradeoff_figure(comp, basis, metric)
            path = comp.directory / figure_name(basis, metric)
            with atomic_file(path) as tmp:
                fig.fig.savefig(tmp, format="png", dpi=110)
            plt.close(fig.fig)
            paths.append(path)
    return paths
