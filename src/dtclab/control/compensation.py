"""Dead-time and threshold-voltage compensation of the voltage-model flux estimator.

The estimator integrates what the DSP knows — its own commands and the measured Vdc — so the
inverter's dead time and device drops (:mod:`dtclab.model.converter`) corrupt it as in a real
drive. With ``control.deadtime_compensation = true`` it adds the volt-seconds it expects them to
cost, from the same conventions and the measured currents:

* each commanded leg change at offset τ (the DSP knows its commands and resolves the zero vector
  as its modulator does) costs ``2/3 a^x Vdc t_d ((1 − sign i_x)/2 − q_new)`` [V·s] on leg x
  (``a^x`` = 1, a, a²), with ``i_x`` the phase current at τ estimated by the straight line between
  the two current samples that bound the interval;
* the threshold voltage costs ``−2/3 v_th Σ_x a^x ∫ sign(i_x) dt`` over the interval, with the
  same straight-line current (whose sign integral is exact: it changes sign at most once).

Not compensated: a leg that changes again while still blanked (its error is counted twice), the
current between the samples other than by the straight line.
"""

from __future__ import annotations

import math

import numba

from ..model.converter import phase_current, sign_of
from ..model.inverter import plan_segment_end, resolve_state

_A = complex(-0.5, math.sqrt(3.0) / 2.0)


@numba.njit(cache=True, inline="always")
def edge_error(old: int, new: int, vdc: float, dead_time: float, i_s: complex) -> complex:
    """Space vector of the volt-second error [V·s] of the legs that change from ``old`` to ``new``
    with stator current ``i_s`` [A] at the change (:mod:`dtclab.model.converter` conventions)."""
    changed = old ^ new
    acc = 0j
    rot = 1.0 + 0j
    for x in range(3):
        if (changed >> (2 - x)) & 1:
            q_new = float((new >> (2 - x)) & 1)
            acc += rot * (0.5 * (1.0 - sign_of(phase_current(i_s, x))) - q_new)
        rot = rot * _A
    return (2.0 / 3.0) * vdc * dead_time * acc


@numba.njit(cache=True, inline="always")
def sign_integral(f0: float, f1: float, h: float) -> float:
    """``∫_0^h sign(f0 + (f1 − f0) τ/h) dτ`` [s]: exact for the straight line."""
    if f0 * f1 >= 0.0:
        return h * sign_of(f0 if f0 != 0.0 else f1)
    tc = h * f0 / (f0 - f1)
    return sign_of(f0) * tc + sign_of(f1) * (h - tc)


@numba.njit(cache=True)
def expected_error(cs, plan_prev, plan_cur, vdc: float, t1: float, ts: float, dead_time: float, v_th: float,
                   i_prev: complex, i_now: complex) -> complex:
    """Expected applied − commanded volt-seconds [V·s] over ``[t_{k−1} + t1, t_k + t1)``.

    Parameters
    ----------
    cs : record (CONTROLLER_STATE_DTYPE)
        ``cmd_state`` (the commanded state before ``plan_prev``) is advanced past it.
    plan_prev, plan_cur : records (PLAN_DTYPE)
        The plans of periods k−1 and k as executed.
    vdc : float
        Measured DC-link voltage [V].
    t1, ts : float
        First sample offset, period [s].
    dead_time, v_th : float
        Assumed dead time [s] and threshold voltage [V].
    i_prev, i_now : complex
        Measured currents at the interval's ends [A].
    """
    acc = 0j
    if dead_time > 0.0:
        di = (i_now - i_prev) / ts
        s = cs.cmd_state
        first = cs.cmd_walked == 0  # the first plan starts the converter: no edge at t = 0
        start = 0.0
        for j in range(plan_prev.n):
            end = plan_segment_end(plan_prev, j, start, ts)
            if end <= start:
                continue
            new = resolve_state(plan_prev.vec[j], s)
            if not first and new != s and start >= t1:
                acc += edge_error(s, new, vdc, dead_time, i_prev + di * (start - t1))
            first = False
            s = new
            start = end
        cs.cmd_state = s
        cs.cmd_walked = 1
        start = 0.0
        for j in range(plan_cur.n):
            if start >= t1:
                break
            end = plan_segment_end(plan_cur, j, start, ts)
            if end <= start:
                continue
            new = resolve_state(plan_cur.vec[j], s)
            if new != s:
                acc += edge_error(s, new, vdc, dead_time, i_prev + di * (ts - t1 + start))
            s = new
            start = end
    if v_th > 0.0:
        th = 0j
        rot = 1.0 + 0j
        for x in range(3):
            th += rot * sign_integral(phase_current(i_prev, x), phase_current(i_now, x), ts)
            rot = rot * _A
        acc -= (2.0 / 3.0) * v_th * th
    return acc
