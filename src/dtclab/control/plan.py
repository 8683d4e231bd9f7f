"""Switching plans: what a controller outputs for one period.

A plan is up to :data:`~dtclab.common.records.MAX_PLAN_SEGMENTS` ``(vector index, duration)`` segments
that fill the period exactly (DESIGN.md §2). Vector index 0 is "a zero vector": the inverter picks
000 or 111. Plans are records of :data:`~dtclab.common.records.PLAN_DTYPE`, one per period.
"""

from __future__ import annotations

import numba


@numba.njit(cache=True, inline="always")
def _append(plan, n: int, v: int, d: float) -> int:
    """Append ``v`` for ``d`` seconds after the first ``n`` segments (merging with an equal last
    vector); returns the new segment count."""
    if n > 0 and plan.vec[n - 1] == v:
        plan.dur[n - 1] += d
        return n
    plan.vec[n] = v
    plan.dur[n] = d
    return n + 1


@numba.njit(cache=True, inline="always")
def write_plan(plan, ts: float, v0: int, d0: float, v1: int, d1: float, v2: int) -> None:
    """Store ``v0 for d0, v1 for d1, v2 for the rest of ts`` in the plan record, dropping empty pieces.

    Durations are clipped to the period; the last piece takes what is left, so the plan always
    fills exactly ``ts`` seconds.
    """
    d0 = min(max(d0, 0.0), ts)
    d1 = min(max(d1, 0.0), ts - d0)
    rest = ts - d0 - d1
    n = 0
    if d0 > 0.0:
        n = _append(plan, n, v0, d0)
    if d1 > 0.0:
        n = _append(plan, n, v1, d1)
    if rest > 0.0 or n == 0:
        n = _append(plan, n, v2, rest)
    plan.n = n


@numba.njit(cache=True, inline="always")
def write_single(plan, ts: float, v: int) -> None:
    """Store a one-segment plan: vector ``v`` for the whole period."""
    plan.vec[0] = v
    plan.dur[0] = ts
    plan.n = 1
