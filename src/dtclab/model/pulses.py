"""Minimum pulse: a leg's on or off interval shorter than ``inverter.min_pulse`` is suppressed.

A duty-ratio controller may ask for an on-time of a few nanoseconds (and then pays two leg
commutations for it); a gate driver suppresses pulses shorter than its minimum. The rule acts on
each leg, as a gate driver does — not on the plan's space-vector segments: DTC-SVM's centred
sequence 000–a–b–111–b–a–000 at low modulation has segments of a microsecond while every leg's
pulse lasts tens of microseconds, and nothing is suppressed there.

Rule, applied to each period's plan before it runs (the zero vectors resolved first, as the
inverter resolves them, from the state in force at the period start — the last command of the
previous period as executed):

* each leg's commanded level is walked segment by segment against the level the leg is really at;
  where the command differs (an edge at that segment's start), the pulse it would begin lasts until
  the command next returns to the leg's present level — or, if it does not return within the
  period, until the period end;
* a pulse shorter than ``min_pulse`` is not started: the leg keeps its level, and the command that
  returns it is no edge either (both edges of the short pulse are suppressed);
* hence every interval between two edges of a leg the inverter executes lasts at least
  ``min_pulse``: a pulse begun in the period was judged to its return, and one that ran past the
  period end had at least ``min_pulse`` left in its own period.

A pulse asked for within ``min_pulse`` of the period end and meant to go on in the next period is
judged on its part in this period: it is not started here, and the next plan starts it at its own
beginning if it still asks for that level (the edge is then late by less than ``min_pulse``). That
is how a short pulse across the period start is suppressed — DTC-SVM's zero segments near the
voltage hexagon: the off-pulse of a leg across the period end lasts ``t0``, both halves are
dropped.

The plan record is rewritten in place (the legs' states as executed, equal neighbours merged), so
that the controller's estimator, the log of plans and the commutation counts see the commands the
inverter received. Zero states are written as the zero vector (index 0), which the engine resolves
to the zero state nearer the state before (:func:`~dtclab.model.inverter.resolve_state`): where the
kept edges would take two legs at once into the farther zero state — possible only for a plan that
switches several legs at one instant, never for the built-in controllers' plans — the nearer one
is used.
"""

from __future__ import annotations

import numba

from .inverter import VECTOR_OF_STATE, plan_segment_end, resolve_state

#: ``plan.vec`` holds, while a plan is rewritten, the commanded state in bits 0–2 and the executed
#: state in bits 3–5.
_OUT = 3


@numba.njit(cache=True, inline="always")
def _bit(state: int, leg: int) -> int:
    """Level 0/1 of leg 0, 1, 2 (a, b, c) in a switching state."""
    return (state >> (2 - leg)) & 1


@numba.njit(cache=True)
def drop_short_pulses(plan, ts: float, min_pulse: float, state_before: int) -> None:
    """Rewrite ``plan`` (PLAN_DTYPE record filling ``ts`` [s]) without leg pulses shorter than
    ``min_pulse`` [s] (module docstring); ``state_before`` is the switching state in force at the
    period start.

    Durations are read as the engine reads them (each clipped to the period, the last segment
    taking what is left of it); empty segments are removed.
    """
    if plan.n == 1:  # one state for the whole period (ts > 4·min_pulse, validated): nothing to drop
        plan.vec[0] = VECTOR_OF_STATE[resolve_state(plan.vec[0], state_before)]
        plan.dur[0] = ts  # (the last segment fills the period)
        return
    # the commanded states, zero vectors resolved, empty segments dropped
    m = 0
    t_in = 0.0
    prev = state_before
    for s in range(plan.n):
        t_end = plan_segment_end(plan, s, t_in, ts)
        d = t_end - t_in
        if d <= 0.0:
            continue
        prev = resolve_state(plan.vec[s], prev)
        plan.vec[m] = prev
        plan.dur[m] = d
        m += 1
        t_in = t_end
    if m == 0:  # nothing left (a plan of empty segments): keep the state in force
        plan.vec[0] = VECTOR_OF_STATE[state_before]
        plan.dur[0] = ts
        plan.n = 1
        return
    # each leg against the level it is really at
    for x in range(3):
        level = _bit(state_before, x)
        j = 0
        t_j = 0.0
        while j < m:
            if _bit(plan.vec[j], x) != level:
                r = j + 1  # the command's next return to the present level
                t_r = t_j + plan.dur[j]
                while r < m and _bit(plan.vec[r], x) != level:
                    t_r += plan.dur[r]
                    r += 1
                if t_r - t_j < min_pulse:  # too short: not started, the return is no edge either
                    while j < r:
                        plan.vec[j] |= level << (_OUT + 2 - x)
                        t_j += plan.dur[j]
                        j += 1
                    continue
                level = 1 - level
            plan.vec[j] |= level << (_OUT + 2 - x)
            t_j += plan.dur[j]
            j += 1
    # the executed states, equal neighbours merged, as vector indices
    out = 0
    last = -1
    for j in range(m):
        st = plan.vec[j] >> _OUT
        if st == last:
            plan.dur[out - 1] += plan.dur[j]
        else:
            plan.vec[out] = st  # (out <= j: entry j is read before anything at or after it is written)
            plan.dur[out] = plan.dur[j]
            out += 1
            last = st
    for j in range(out):
        plan.vec[j] = VECTOR_OF_STATE[plan.vec[j]]
    plan.n = out
