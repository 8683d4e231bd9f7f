"""The scheduled changes of a run and those inside its metrics window.

A run's events are the end of pre-magnetisation (``operation.magnetize``), the torque steps
(``operation.torque_steps``, without a speed loop), the speed-reference steps, the load steps and
an over-current trip, within the recorded run. The run figure marks them on its whole-run panels;
the ones strictly inside the metrics window ``(operation.settle, operation.duration)`` — other than
the end of pre-magnetisation — mean that the window's metrics span more than one operating point
(a ripple factor of torque before and after a load step measures the step, not the ripple), which
the figure's window label and the command line's summary say.
"""

from __future__ import annotations

from dataclasses import dataclass

from .result import Result


@dataclass(frozen=True)
class Event:
    """A scheduled change of a run.

    Attributes
    ----------
    time : float
        When it happens [s].
    label : str
        What happens, e.g. ``"load 20 N·m"``.
    """

    time: float
    label: str


def run_events(result: Result) -> list[Event]:
    """The scheduled changes of the run (the end of pre-magnetisation, torque and speed-reference
    steps, load steps) and its trip, in time order, within the recorded run."""
    sc = result.scenario
    op = sc.operation
    events = []
    if op.magnetize > 0.0:
        events.append(Event(op.magnetize, "end of pre-magnetisation"))
    if sc.control.speed_control == "none":
        events += [Event(float(t), f"T* {v:g} N·m") for t, v in op.torque_steps]
    events += [Event(float(t), f"speed ref. {v:g} rpm") for t, v in op.speed_ref_steps]
    events += [Event(float(t), f"load {v:g} N·m") for t, v in op.load_steps]
    events = [e for e in events if e.time <= result.end_time]
    if result.trip is not None:
        events.append(Event(result.trip.time, f"over-current trip (phase {result.trip.phase})"))
    return sorted(events, key=lambda e: e.time)


def window_events(result: Result, events: "list[Event] | None" = None) -> list[Event]:
    """The events strictly inside the metrics window other than the end of pre-magnetisation
    (``events``: :func:`run_events` of the run, computed when not given)."""
    a, b = result.scenario.operation.settle, result.scenario.operation.duration
    events = run_events(result) if events is None else events
    return [e for e in events if a < e.time < b and e.label != "end of pre-magnetisation"]
