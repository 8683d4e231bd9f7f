"""A memo of transition matrices shared by the plant and a controller whose model is the plant.

The duty-ratio and space-vector controllers predict with their own machine model through the plans
they issue, and the engine propagates the plant through the same plans: with the default
``control.model_scale`` (all 1) and no on-resistance, both models are bitwise the same, and so are
many of the interval lengths — Kang & Sul's on-time and the rest of the period, Shyu's three
pieces, the outer pieces of the centred sequence. Whichever side evaluates ``Φ(h) = e^{A h}``
first (:func:`~dtclab.model.propagation.transition_from`) keeps it here, and the other side takes
it instead of evaluating it again.

A memo hit returns the very numbers the evaluation would give: ``transition_from`` is a
deterministic function of the model, the modes ``md`` (themselves a function of the model and the
speed) and ``h``, and a hit requires ``md`` and ``h`` bitwise equal to the entry's, while the
memo is switched on only when the controller's model equals the plant's field by field
(:func:`new_memo`). Nothing of the physics changes: a memo that is off evaluates every matrix.
(One saved evaluation is ≈ 28–50 ns; a Kang–Sul period needs two for the plant and two for the
controller's prediction through the plan in flight.)
"""

from __future__ import annotations

import numba
import numpy as np

from ..common.records import MEMO_SLOTS, TRANSITION_MEMO_DTYPE
from .propagation import transition_from


def new_memo(on: bool) -> np.ndarray:
    """An empty memo (one record; every length NaN, which no length equals), switched on or off.

    Parameters
    ----------
    on : bool
        True only when the controller's model is the plant's, field by field (``ElectricalModel``
        tuples equal): then both sides evaluate the same matrices.
    """
    memo = np.zeros(1, TRANSITION_MEMO_DTYPE)
    memo[0]["on"] = 1 if on else 0
    memo[0]["h"] = np.nan
    return memo


def memo_of(cp) -> np.ndarray:
    """The memo of a controller's parameters ``cp``: dtclab's ``ControlParams.memo``, or a memo
    that is off for parameters without one (a compiled user controller's own ``cp``)."""
    memo = getattr(cp, "memo", None)
    if isinstance(memo, np.ndarray) and memo.dtype == TRANSITION_MEMO_DTYPE and memo.shape == (1,):
        return memo
    return new_memo(False)


@numba.njit(cache=True, inline="always")
def memo_transition(memo, m, md, h: float):
    """``transition_from(m, md, h)`` [2×2 as four entries], from the memo record ``memo`` when it
    holds ``h`` [s] at the modes ``md``, else evaluated (and kept, in the oldest slot). A memo at
    other modes (the speed changed) is emptied first."""
    if memo.on == 0:
        return transition_from(m, md, h)
    if memo.md[0] == md[0] and memo.md[1] == md[1] and memo.md[2] == md[2]:
        for s in range(MEMO_SLOTS):
            if memo.h[s] == h:
                memo.hits += 1
                return memo.phi[s, 0], memo.phi[s, 1], memo.phi[s, 2], memo.phi[s, 3]
    else:
        for s in range(MEMO_SLOTS):
            memo.h[s] = np.nan
        for j in range(3):
            memo.md[j] = md[j]
    p = transition_from(m, md, h)
    s = memo.next
    memo.h[s] = h
    for e in range(4):
        memo.phi[s, e] = p[e]
    memo.next = (s + 1) % MEMO_SLOTS
    return p
