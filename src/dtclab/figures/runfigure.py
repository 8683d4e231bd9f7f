"""The figure of a run, as a drive engineer reads it (``torque.png`` of ``dtclab run`` and
``dtclab tune``, shown by ``dtclab report``).

Panels over the whole run ``[0, end]``, the metrics window (``operation.settle`` to
``operation.duration``) shaded and the scheduled events (pre-magnetisation, torque, speed-reference
and load steps, a trip) marked:

* torque: the true torque, the controller's estimate (per period, at its first sample) and the T*
  it was given (the schedule, or the speed loop's output);
* speed and its reference [rpm], where the speed varies (``operation.mechanics`` or a speed loop);
* stator-flux magnitude: true, estimated and ψ*;
* phase currents ``i_a``, ``i_b``, ``i_c``;
* with a datasheet device (``inverter.device``), the junction temperatures over the metrics
  window: the hottest transistor's and the hottest diode's T_j at every segment edge
  (:meth:`~dtclab.engine.result.Result.junction_trace`), the heatsink's temperature, and the
  device's T_vj,max where the run comes within 10 K of it;

and a zoom of the last few periods: the line voltage ``u_ab`` referred to the DC link (from the
voltage actually applied, so dead time and device drops show) with the phase current ``i_a``, and
the commanded switching state of each leg as a strip. The title is the scenario actually run.

The whole-run panels evaluate the exact solution (:meth:`~dtclab.engine.result.Result.state_at`)
at every segment start and on a uniform grid, then keep each drawing bin's extremes
(:func:`~dtclab.figures.decimate.envelope`): the PWM ripple stays visible as a band, and a 20 s run
draws as fast as a short one. Decimation is for drawing only; the metrics are the exact ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ..engine.events import Event, run_events, window_events  # noqa: E402
from ..engine.result import Result  # noqa: E402
from ..model.phases import leg_states, line_voltages, phase_values  # noqa: E402
from ..model.propagation import stator_current, torque  # noqa: E402
from .decimate import envelope  # noqa: E402

#: Periods shown by the zoom (the last ones of the run).
ZOOM_PERIODS = 12
#: Drawing bins across the whole run (about twice the panels' width in pixels).
DRAW_BINS = 2000
#: Uniform evaluation points per drawing bin, besides every segment start.
GRID_PER_BIN = 4
#: Fill of the metrics window.
WINDOW_COLOUR = "#fbe9b7"
#: Size [in] and resolution [dpi] of the figure.
WIDTH, DPI = 11.0, 110
#: How the built-in kinds are named in the title.
KIND_NAMES = {
    "conventional": "conventional DTC",
    "predictive": "predictive DTC (Kaboli)",
    "kang_sul": "Kang–Sul DTC",
    "shyu": "Shyu DTC",
    "svm": "DTC-SVM",
    "deadbeat": "deadbeat DTC",
    "mptc": "FS-MPTC",
}
_RPM = 30.0 / math.pi  # rad/s → rpm


@dataclass(frozen=True)
class RunFigure:
    """A drawn run figure (:func:`draw_run`), before it is saved.

    Attributes
    ----------
    fig : matplotlib.figure.Figure
    axes : dict
        The panels by name: ``torque``, ``speed`` (only where the speed varies), ``flux``,
        ``currents``, ``junction`` (only with a datasheet device), ``voltage`` (the zoom;
        ``current`` its twin axis) and ``states``.
    title : str
        The figure's title (the scenario actually run).
    window : (float, float)
        The metrics window shaded [s].
    zoom : (float, float)
        The interval the zoom shows [s].
    events : list of Event
    """

    fig: Figure
    axes: dict
    title: str
    window: tuple
    zoom: tuple
    events: list = field(default_factory=list)


def speed_reference_rpm(sc) -> tuple[list[float], list[float]]:
    """The speed loop's reference schedule from the scenario: ``(times [s], values [rpm])``."""
    op = sc.operation
    first = op.speed_ref_rpm if op.speed_ref_rpm is not None else op.speed_rpm
    return [0.0] + [float(s[0]) for s in op.speed_ref_steps], [first] + [float(s[1]) for s in op.speed_ref_steps]


def run_title(result: Result, controller: Optional[str] = None) -> str:
    """The title of a run's figure, from the scenario actually run: the controller, the machine,
    the speed (or the speed loop's reference), where T* comes from; then Ts, the delay, Vdc, the
    load steps and the metrics window.

    Parameters
    ----------
    controller : str, optional
        The controller's name where it is not the built-in ``control.kind`` (a user's controller).
    """
    sc = result.scenario
    op, c = sc.operation, sc.control
    name = controller or KIND_NAMES.get(c.kind, f"{c.kind} DTC")
    machine = sc.machine.preset + ("" if result.plant.name == sc.machine.preset else " (modified)")
    if c.speed_control == "pi":
        times, values = speed_reference_rpm(sc)
        steps = "".join(f", {v:g} rpm at {t:g} s" for t, v in zip(times[1:], values[1:]))
        speed = f"speed loop from {op.speed_rpm:g} rpm to {values[0]:g} rpm{steps}"
        source = "T* from the speed PI"
    else:
        speed = f"from {op.speed_rpm:g} rpm, free shaft" if sc.mechanics else f"{op.speed_rpm:g} rpm"
        steps = "".join(f", {v:g} N·m at {t:g} s" for t, v in op.torque_steps)
        source = f"T* = {op.torque_ref:g} N·m{steps}"
    if op.magnetize > 0.0:
        source += f" after {op.magnetize:g} s of pre-magnetisation"
    second = [f"Ts = {c.ts * 1e6:g} µs", f"delay {c.delay}", f"Vdc = {sc.inverter.vdc:g} V"]
    inv = sc.inverter
    if inv.dead_time > 0.0:
        second.append(f"dead time {inv.dead_time * 1e6:g} µs")
    if sc.device is not None:
        second.append(f"devices {sc.device.name} on a {inv.heatsink_temperature:g} °C heatsink")
    elif inv.threshold_voltage > 0.0:
        second.append(f"device drops {inv.threshold_voltage:g} V")
    if c.field_weakening:
        second.append("field weakening")
    loads = ", ".join(f"{v:g} N·m at {t:g} s" for t, v in op.load_steps)
    if op.load_torque != 0.0:
        second.append(f"load {op.load_torque:g} N·m" + (f", then {loads}" if loads else ""))
    elif loads:
        second.append(f"load steps {loads}")
    second.append(f"metrics over {op.settle:g}–{op.duration:g} s")
    return f"{name} · {machine} · {speed} · {source}\n{', '.join(second)}"


def _window_label(result: Result, events: list[Event]) -> str:
    sc = result.scenario
    a, b = sc.operation.settle, sc.operation.duration
    text = f"metrics window {a:g}–{b:g} s"
    d = result.metrics.get("ripple_factor")
    if d is not None:
        text += f": δ = {100 * d:.1f} %"
    inside = window_events(result, events)
    if inside:
        text += "; contains " + ", ".join(f"{e.label} at {e.time:g} s" for e in inside)
    return text


def _draw(ax, t: np.ndarray, y: np.ndarray, span: tuple, bins: int, step: bool = False, **style) -> None:
    """Draw ``y(t)``: as it is (a step where ``step``) when it has few samples, else its envelope."""
    tt, yy = envelope(t, y, span[0], span[1], bins)
    if step and tt.size == t.size:
        ax.step(np.append(tt, span[1]), np.append(yy, yy[-1]), where="post", **style)
    else:
        ax.plot(tt, yy, **style)


def _schedule(times, values, end: float) -> tuple[np.ndarray, np.ndarray]:
    """A piecewise-constant schedule as the points of its step, to ``end``."""
    t = np.asarray(times, dtype=np.float64)
    keep = t <= end
    return t[keep], np.asarray(values, dtype=np.float64)[keep]


def _whole_run_times(result: Result, bins: int) -> np.ndarray:
    end = result.end_time
    starts = result.segments["t"]
    grid = np.linspace(0.0, end, GRID_PER_BIN * bins + 1)
    return np.union1d(starts[(starts >= 0.0) & (starts <= end)], grid)


def _per_period(result: Result, offset: float, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A per-period log column at ``k·Ts + offset`` [s], the periods inside the recorded run."""
    t = np.arange(result.log.size) * result.scenario.control.ts + offset
    inside = t <= result.end_time
    return t[inside], values[inside]


#: Panel heights and the gaps above them [in]; margins [in] of the fixed layout (a layout engine
#: would draw the figure twice).
_HEIGHTS = {"torque": 2.4, "speed": 1.7, "flux": 1.5, "currents": 1.7, "junction": 1.5, "voltage": 1.7, "states": 0.75}
_GAPS = {"torque": 0.8, "speed": 0.12, "flux": 0.12, "currents": 0.12, "junction": 0.12, "voltage": 0.75, "states": 0.1}
#: How close to T_vj,max [K] the hottest junction comes before the panel draws the limit.
LIMIT_SHOWN_WITHIN = 10.0
_LEFT, _RIGHT, _BOTTOM = 0.85, 0.75, 0.5


def _layout(names: list[str]):
    """The figure and its panels, placed in inches; the whole-run panels share their time axis,
    the zoom's two theirs."""
    height = sum(_HEIGHTS[n] + _GAPS[n] for n in names) + _BOTTOM
    fig = plt.figure(figsize=(WIDTH, height), dpi=DPI)
    axes: dict = {}
    top = height
    for n in names:
        top -= _GAPS[n] + _HEIGHTS[n]
        rect = (_LEFT / WIDTH, top / height, (WIDTH - _LEFT - _RIGHT) / WIDTH, _HEIGHTS[n] / height)
        share = axes.get("torque") if n in ("speed", "flux", "currents", "junction") else axes.get("voltage")
        axes[n] = fig.add_axes(rect, sharex=share)
    return fig, axes


def draw_run(
    result: Result, controller: Optional[str] = None, zoom_periods: int = ZOOM_PERIODS, bins: int = DRAW_BINS
) -> RunFigure:
    """Draw the run figure of ``result`` (module docstring); :func:`run_figure` saves it.

    Parameters
    ----------
    result : Result
    controller : str, optional
        Name of the controller where it is not the built-in ``control.kind``.
    zoom_periods : int
        Periods the zoom shows (the last ones).
    bins : int
        Drawing bins across the whole run.
    """
    sc = result.scenario
    op, c = sc.operation, sc.control
    end = result.end_time
    span = (0.0, end)
    events = run_events(result)
    speed_varies = sc.mechanics
    trace = result.junction_trace()
    whole = ["torque", *(["speed"] if speed_varies else []), "flux", "currents", *(["junction"] if trace else [])]
    names = [*whole, "voltage", "states"]
    fig, axes = _layout(names)

    m = result.plant.model()
    t = _whole_run_times(result, bins)
    ps, pr = result.state_at(t)
    lg = result.log
    estimated = bool(np.any(lg["flux_est"] != 0.0))  # (a plain-Python controller logs no estimates)

    ax = axes["torque"]
    # the true waveforms on top: the controller's estimate shows where it departs from them
    _draw(ax, t, np.asarray(torque(m, ps, pr)), span, bins, lw=0.6, color="C0", zorder=3, label="true torque")
    if estimated:
        te, ve = _per_period(result, sc.sample_times[0], lg["torque_est"])
        _draw(ax, te, ve, span, bins, step=True, lw=0.7, color="C1", label="estimated (controller)")
    rt, rv = _schedule(*result.torque_reference, end)
    source = "speed PI" if c.speed_control == "pi" else "schedule"
    _draw(ax, rt, rv, span, bins, step=True, lw=1.0, color="k", ls="--", zorder=4, label=f"T* ({source})")
    ax.set_ylabel("torque [N·m]")

    if speed_varies:
        ax = axes["speed"]
        _draw(ax, t, result.speed_at(t) * _RPM, span, bins, lw=1.0, color="C0", label="speed")
        if c.speed_control == "pi":
            st, sv = _schedule(*speed_reference_rpm(sc), end)
            _draw(ax, st, sv, span, bins, step=True, lw=1.0, color="k", ls="--", label="speed reference")
        ax.set_ylabel("speed [rpm]")

    ax = axes["flux"]
    _draw(ax, t, np.abs(ps), span, bins, lw=0.6, color="C0", zorder=3, label="|ψ_s| true")
    if estimated:
        te, ve = _per_period(result, sc.sample_times[0], lg["flux_est"])
        _draw(ax, te, ve, span, bins, step=True, lw=0.7, color="C1", label="|ψ_s| estimated")
    if c.field_weakening or sc.mtpa:  # ψ* per period (a PMSM's MTPA flux follows T*)
        tr, vr = _per_period(result, 0.0, lg["flux_ref"])
        _draw(ax, tr, vr, span, bins, step=True, lw=1.0, color="k", ls="--", zorder=4)
        ax.plot([], [], color="k", ls="--", label="ψ* (MTPA, voltage limit)" if sc.mtpa else "ψ* (field weakening)")
    else:
        ax.axhline(sc.flux_ref, color="k", ls="--", lw=1.0, zorder=4, label="ψ*")
    ax.set_ylabel("stator flux [Wb]")

    ax = axes["currents"]
    for j, (name, x) in enumerate(zip(("i_a", "i_b", "i_c"), phase_values(np.asarray(stator_current(m, ps, pr))))):
        _draw(ax, t, x, span, bins, lw=0.5, color=f"C{j}", label=name)
    ax.set_ylabel("phase current [A]")
    if trace is not None:
        _draw_junctions(axes["junction"], trace, span, bins)
    axes[whole[-1]].set_xlabel("time [s]")
    ax.set_xlim(*span)

    label = _window_label(result, events)
    a, b = op.settle, min(op.duration, end)
    for n in whole:
        ax = axes[n]
        ax.axvspan(a, b, color=WINDOW_COLOUR, lw=0, zorder=0, label=label if n == "torque" else None)
        for e in events:
            ax.axvline(e.time, color="C3" if "trip" in e.label else "0.45", lw=0.7, ls=":", zorder=1)
        ax.legend(loc="best", fontsize=7, ncol=2, framealpha=0.85).set_zorder(5)
        if n != whole[-1]:
            ax.tick_params(labelbottom=False)
    if events:  # named above the first panel, on an axis of their own
        top = axes["torque"].secondary_xaxis("top")
        top.set_xticks([e.time for e in events], [e.label for e in events], fontsize=7, color="0.3")

    zoom = _draw_zoom(result, axes, zoom_periods)
    title = run_title(result, controller)
    fig.suptitle(title, fontsize=9, y=1.0 - 0.08 / fig.get_figheight(), va="top")
    return RunFigure(fig=fig, axes=axes, title=title, window=(a, b), zoom=zoom, events=events)


def _draw_junctions(ax, trace, span: tuple, bins: int) -> None:
    """The junction temperatures over the metrics window (module docstring)."""
    _draw(ax, trace.t, trace.transistor, span, bins, lw=0.7, color="C3", zorder=3, label=f"T_j {trace.labels[0]}")
    if trace.diode is not None:
        _draw(ax, trace.t, trace.diode, span, bins, lw=0.7, color="C0", zorder=3, label=f"T_j {trace.labels[1]}")
    ax.axhline(trace.heatsink, color="k", ls="--", lw=0.8, zorder=2, label=f"heatsink {trace.heatsink:g} °C")
    hottest = max(float(np.max(trace.transistor)), float(np.max(trace.diode)) if trace.diode is not None else -np.inf)
    if trace.limit is not None and hottest >= trace.limit - LIMIT_SHOWN_WITHIN:
        ax.axhline(trace.limit, color="C3", ls=":", lw=1.0, zorder=2, label=f"T_vj,max {trace.limit:g} °C")
    ax.set_ylabel("junction temp. [°C]")


def _draw_zoom(result: Result, axes: dict, periods: int) -> tuple[float, float]:
    """The last ``periods`` periods: ``u_ab/Vdc`` and ``i_a``, and the legs' commanded states."""
    ts = result.scenario.control.ts
    z1 = result.end_time
    z0 = max(0.0, z1 - periods * ts)
    seg = result.segments
    i0 = max(int(np.searchsorted(seg["t"], z0, side="right")) - 1, 0)
    s = seg[i0:]
    edges = np.append(np.maximum(s["t"], z0), z1)
    ms = 1e3
    ax = axes["voltage"]
    u_ab = line_voltages(s["u"])[0] / s["vdc"]
    ax.step(edges * ms, np.append(u_ab, u_ab[-1]), where="post", color="C4", lw=1.0, label="u_ab / Vdc (applied)")
    ax.set_ylabel("u_ab / Vdc")
    ax.set_ylim(-1.25, 1.25)
    tz = np.union1d(np.linspace(z0, z1, 1001), edges)
    cur = axes["current"] = ax.twinx()
    cur.plot(tz * ms, phase_values(result.current_at(tz))[0], color="C0", lw=0.9, label="i_a")
    cur.set_ylabel("i_a [A]")
    ax.set_title(f"zoom: the last {periods} periods ({z0:.6g}–{z1:.6g} s)", fontsize=8, loc="left")
    lines = ax.get_legend_handles_labels()
    more = cur.get_legend_handles_labels()  # (on the twin axis, which is drawn over the first)
    cur.legend(lines[0] + more[0], lines[1] + more[1], loc="upper right", fontsize=7, ncol=2, framealpha=0.85)
    ax.tick_params(labelbottom=False)

    ax = axes["states"]
    legs = leg_states(s["state"])
    widths = edges[1:] - edges[:-1]
    for j, on in enumerate(legs):
        bars = [(edges[q] * ms, widths[q] * ms) for q in np.flatnonzero(on)]
        ax.broken_barh(bars, (2 - j - 0.35, 0.7), color=f"C{j}", lw=0)
    ax.set_yticks([2, 1, 0], ["S_a", "S_b", "S_c"], fontsize=7)
    ax.set_ylim(-0.6, 2.6)
    ax.set_xlim(z0 * ms, z1 * ms)
    ax.ticklabel_format(axis="x", useOffset=False)
    ax.set_xlabel("time [ms] (commanded switching state: bar = upper switch on)")
    return z0, z1


def run_figure(
    result: Result,
    path: "str | Path",
    controller: Optional[str] = None,
    zoom_periods: int = ZOOM_PERIODS,
    bins: int = DRAW_BINS,
) -> Path:
    """Write the run figure of ``result`` (:func:`draw_run`) to ``path`` (PNG) and return the path."""
    drawn = draw_run(result, controller, zoom_periods, bins)
    path = Path(path)
    drawn.fig.savefig(path, dpi=DPI)
    plt.close(drawn.fig)
    return path
