"""Minimum pulse: commands held shorter than ``inverter.min_pulse`` are dropped.

A duty-ratio controller may ask for an on-time of a few nanoseconds (and then pays two leg
commutations for it); a real modulator suppresses pulses shorter than the gate drivers' minimum.
Rule, applied to each period's plan before it runs: a plan segment with ``0 < duration <
min_pulse`` is not commanded — the command in force before it (the previous segment, or for the
first segment the state the previous period ended in) simply continues over its duration, i.e. the
segment merges into its predecessor. Segments are taken in order, so a dropped segment's
successor compares with what is really in force. The plan record is rewritten in place (equal
neighbours merged), so that the controller's estimator, the log of plans and the commutation
counts see the commands the inverter received.
"""

from __future__ import annotations

import numba

from .inverter import VECTOR_OF_STATE, plan_segment_end


@numba.njit(cache=True, inline="always")
def _zero_as_0(v: int) -> int:
    return 0 if v == 7 else v


@numba.njit(cache=True)
def drop_short_pulses(plan, ts: float, min_pulse: float, state_before: int) -> None:
    """Rewrite ``plan`` (PLAN_DTYPE record filling ``ts`` [s]) without commands shorter than
    ``min_pulse`` [s]; ``state_before`` is the switching state in force at the period start.

    Durations are read as the engine reads them (each clipped to the period, the last segment
    taking what is left of it); empty segments are removed.
    """
    n = plan.n
    prev = VECTOR_OF_STATE[state_before]
    out = 0
    t_in = 0.0
    for s in range(n):
        t_end = plan_segment_end(plan, s, t_in, ts)
        d = t_end - t_in
        if d <= 0.0:
            continue
        v = _zero_as_0(plan.vec[s])
        if d < min_pulse:
            v = prev
        if out > 0 and plan.vec[out - 1] == v:
            plan.dur[out - 1] += d
        else:
            plan.vec[out] = v
            plan.dur[out] = d
            out += 1
        prev = v
        t_in = t_end
    if out == 0:  # nothing left (a plan of empty segments): keep the state in force
        plan.vec[0] = prev
        plan.dur[0] = ts
        out = 1
    plan.n = out
