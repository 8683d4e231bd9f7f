"""The transition memo shared by the plant and the controller's model (``dtclab.model.memo``):
a hit is the evaluation itself, bit for bit, the memo is used where the two models are the same
and switched off where they differ, and a run gives bitwise the same result with it off."""

from __future__ import annotations

import numba
import numpy as np
import pytest

import dtclab
from dtclab.common.records import MEMO_SLOTS, PLAN_DTYPE
from dtclab.control import builtin
from dtclab.control.estimators import model_advance
from dtclab.model.memo import memo_of, memo_transition, new_memo
from dtclab.model.propagation import modes, transition_from


@numba.njit
def _through_memo(memo, m, md, hs):
    out = np.empty((hs.shape[0], 4), np.complex128)
    for q in range(hs.shape[0]):
        p = memo_transition(memo[0], m, md, hs[q])
        for e in range(4):
            out[q, e] = p[e]
    return out


@numba.njit
def _direct(m, md, hs):
    out = np.empty((hs.shape[0], 4), np.complex128)
    for q in range(hs.shape[0]):
        p = transition_from(m, md, hs[q])
        for e in range(4):
            out[q, e] = p[e]
    return out


def test_a_hit_is_the_evaluation_bit_for_bit():
    m = dtclab.load_scenario(None, {}).resolved().plant_machine().model()
    rng = np.random.default_rng(11)
    lengths = rng.uniform(0.0, 133e-6, 6)
    hs = rng.choice(lengths, 400)  # six lengths recurring: most evaluations are hits
    memo = new_memo(True)
    for rpm in (300.0, 1300.0):  # a new speed empties the memo
        md = modes(m, 2.0 * rpm * np.pi / 30.0)
        got = _through_memo(memo, m, md, hs)
        assert np.array_equal(got, _direct(m, md, hs))
    assert memo[0]["hits"] >= 2 * (400 - 6)
    off = new_memo(False)
    assert np.array_equal(_through_memo(off, m, md, hs), _direct(m, md, hs)) and off[0]["hits"] == 0
    assert np.isnan(off[0]["h"]).all() and off[0]["h"].size == MEMO_SLOTS  # an off memo is never written


def _run(kind: str, memo_off: bool = False, **over):
    """A 0.2 s run and the memo its controller had (``builtin.new_memo`` watched; forced off with
    ``memo_off``)."""
    made = []
    real = builtin.new_memo

    def watch(on):
        made.append(real(on and not memo_off))
        return made[-1]

    mp = pytest.MonkeyPatch()
    mp.setattr(builtin, "new_memo", watch)
    try:
        res = dtclab.simulate({"control.kind": kind, "operation.duration": 0.2, "operation.settle": 0.1,
                               "output.dt": 0.0, **over})
    finally:
        mp.undo()
    return res, made[-1][0]


@pytest.mark.parametrize("kind, per_period", [("kang_sul", 1.5), ("shyu", 2.5), ("svm", 2.0)])
def test_the_memo_saves_matrices_and_changes_nothing(kind, per_period):
    """With the plant's model the memo saves the controller's or the plant's evaluation of most
    lengths (Kang–Sul: the on-time and the rest; Shyu: the three pieces; DTC-SVM: the outer pieces
    of the centred sequence), and the run is bitwise the run with the memo off."""
    on, memo = _run(kind)
    off, memo_was = _run(kind, memo_off=True)
    n = on.scenario.n_periods
    assert memo["on"] == 1 and memo["hits"] >= per_period * n
    assert memo_was["on"] == 0 and memo_was["hits"] == 0
    for field in ("t", "dt", "psi_s", "psi_r", "u", "state"):
        assert np.array_equal(on.segments[field], off.segments[field]), field
    assert {k: v for k, v in on.metrics.items() if k != "warnings"} == \
        {k: v for k, v in off.metrics.items() if k != "warnings"}


@pytest.mark.parametrize("over", [{"control.model_scale.Rs": 1.2}, {"inverter.on_resistance": 0.01}])
def test_the_memo_is_off_where_the_models_differ(over):
    """A controller model other than the plant's (a parameter error, or the devices' on-resistance
    in the plant's Rs) gets a memo that is off: its matrices are not the plant's."""
    _, memo = _run("kang_sul", **over)
    assert memo["on"] == 0 and memo["hits"] == 0


def test_parameters_without_a_memo_get_one_that_is_off():
    class Params(tuple):
        pass

    memo = memo_of(Params())
    assert memo.shape == (1,) and memo[0]["on"] == 0
    cp = builtin.control_params(dtclab.load_scenario(None, {}).resolved())
    assert memo_of(cp) is cp.memo and cp.memo[0]["on"] == 1


@numba.njit
def _advance_both(mh, omega_e, plan, memo):
    a = model_advance(mh, omega_e, 0.3 + 0.1j, 0.28 + 0.09j, plan, 0.0, 540.0)
    b = model_advance(mh, omega_e, 0.3 + 0.1j, 0.28 + 0.09j, plan, 0.0, 540.0, memo[0])
    return a, b


def test_the_model_advance_takes_a_memo_or_none():
    """``estimators.model_advance`` (which a compiled user controller may call) works without a
    memo as before, and with one gives the same state."""
    sc = dtclab.load_scenario(None, {}).resolved()
    plan = np.zeros(1, PLAN_DTYPE)
    plan[0]["n"] = 2
    plan[0]["vec"][:2] = (3, 0)
    plan[0]["dur"][:2] = (40e-6, sc.control.ts - 40e-6)
    a, b = _advance_both(sc.plant_machine().model(), 272.0, plan[0], new_memo(True))
    assert a == b
