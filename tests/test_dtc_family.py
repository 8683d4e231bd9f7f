"""DTC-SVM, deadbeat and MPTC together: delay compensation, model mismatch, keys, non-idealities."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dtclab
from dtclab.control import BuiltinController, control_params
from dtclab.engine.simulation import initial_state

FAMILY = ("svm", "deadbeat", "mptc")
BASE = {"operation.duration": 0.2, "operation.settle": 0.1, "output.dt": 0.0}  # 5.5 kW, 1300 rpm, 10 N·m
NOISE = {"sensing.current_noise": 0.2, "sensing.seed": 1}  # 0.2 A rms on each phase current sample


def _ripple(kind, delay, compensate=True, **over):
    keys = dict(BASE, **{"control.kind": kind, "control.delay": delay, "control.delay_compensation": compensate})
    keys.update(over)
    return dtclab.simulate(dtclab.load_scenario(None, keys)).metrics["ripple_factor"]


@pytest.mark.parametrize("kind", FAMILY)
def test_delay_compensation_recovers_the_zero_delay_ripple_and_is_needed(kind):
    """Compensated delay = 1 within 15 % of delay = 0 (measured ≤ 3.4 %), with and without sensor
    noise; uncompensated at least twice the ripple (measured 3–6× with noise). The deadbeat loop
    without compensation, ``e_{k+2} = e_{k+1} − e_k``, has its poles on the unit circle
    (``z = e^{±jπ/3}``): in the noise-free steady state nothing excites them and its ripple equals
    the compensated one, so the "far worse" is shown with the noise that any sensor adds."""
    for over in ({}, NOISE):
        d0 = _ripple(kind, 0, **over)
        assert abs(_ripple(kind, 1, **over) - d0) <= 0.15 * d0
    assert _ripple(kind, 1, False, **NOISE) >= 2.0 * _ripple(kind, 1, **NOISE)
    if kind != "deadbeat":
        assert _ripple(kind, 1, False) >= 2.0 * _ripple(kind, 1)


@pytest.mark.parametrize("kind", FAMILY)
def test_every_controller_runs_under_model_mismatch(kind):
    scales = [{"Rs": 0.5}, {"Rs": 2.0}, {"Rr": 0.5}, {"Rr": 2.0}, {"Lm": 0.5}, {"Ls": 2.0}, {"Lr": 2.0},
              {"Ls": 0.5, "Lr": 0.5, "Lm": 0.5}, {"Ls": 2.0, "Lr": 2.0, "Lm": 2.0}]
    for sc_ in scales:
        over = {f"control.model_scale.{k}": v for k, v in sc_.items()}
        sc = dtclab.load_scenario(None, dict(BASE, **{"control.kind": kind, "operation.duration": 0.1,
                                                      "operation.settle": 0.05}, **over))
        m = dtclab.simulate(sc).metrics
        assert all(np.isfinite(v) for v in m.values() if isinstance(v, float)), (sc_, m)
        assert abs(m["torque_mean"]) < 5 * sc.plant_machine().T_nom and 0.1 < m["flux_mean"] < 2.0, (sc_, m)


@pytest.mark.parametrize("kind", FAMILY)
def test_with_mechanics_sensor_errors_steps_and_reverse_rotation(kind):
    over = {"control.kind": kind, "operation.mechanics": True, "operation.load_torque": 10.0,
            "operation.torque_steps": [[0.1, 15.0]], "sensing.current_offset_a": 0.05, "sensing.current_quantum": 0.01,
            "sensing.current_noise": 0.05}
    m = dtclab.simulate(dtclab.load_scenario(None, dict(BASE, **over))).metrics
    assert abs(m["torque_mean"] - 15.0) < 1.0
    rev = dtclab.simulate(dtclab.load_scenario(None, dict(BASE, **{"control.kind": kind, "operation.speed_rpm": -700.0,
                                                                   "operation.torque_ref": -10.0}))).metrics
    assert abs(rev["torque_mean"] + 10.0) < 1.0 and abs(rev["flux_mean"] - 0.65) < 0.02


@pytest.mark.parametrize("kind", FAMILY)
def test_builtin_runs_through_the_python_protocol_identically(kind):
    sc = dtclab.load_scenario(None, dict(BASE, **{"control.kind": kind, "operation.duration": 0.01,
                                                  "operation.settle": 0.005})).resolved()
    ctrl = BuiltinController(control_params(sc, initial_state(sc)[0]), sc.sample_times)
    a = dtclab.simulate(sc).segments
    b = dtclab.simulate(sc, controller=ctrl).segments
    # the same decisions; the same arithmetic compiled into another function rounds differently in
    # the last bits, which the start-up transient's saturated periods amplify (measured: switching
    # instants 1e-15 s, fluxes 7e-13 Wb apart for deadbeat)
    assert np.array_equal(a["state"], b["state"])
    assert np.allclose(a["t"], b["t"], rtol=0, atol=1e-14) and np.allclose(a["dt"], b["dt"], rtol=0, atol=1e-14)
    assert np.allclose(a["psi_s"], b["psi_s"], rtol=0, atol=1e-11)


@pytest.mark.parametrize("key, value", [("control.horizon", 0), ("control.horizon", 6), ("control.flux_weight", -1.0),
                                        ("control.switching_weight", -0.1), ("control.torque_kp", 0.0),
                                        ("control.torque_ti", -1.0), ("control.delay_compensation", "yes")])
def test_new_keys_are_validated_with_one_line_errors(key, value):
    with pytest.raises(dtclab.DtclabInputError) as err:
        dtclab.load_scenario(None, {"control.kind": "mptc", key: value})
    text = str(err.value)
    assert text.startswith(key) and "\n" not in text


def test_default_torque_pi_follows_the_stated_formula():
    sc = dtclab.load_scenario(None, {"control.kind": "svm"}).resolved()
    p = sc.controller_machine()
    cp = control_params(sc)
    sigma = 1 - p.Lm**2 / (p.Ls * p.Lr)
    k_delta = 1.5 * p.pp * p.Lm / (sigma * p.Ls * p.Lr) * (p.Lm / p.Ls) * sc.flux_ref**2
    assert cp.torque_kp == pytest.approx(1 / k_delta, rel=1e-12)
    assert cp.torque_ti == pytest.approx(sigma * p.Lr / p.Rr, rel=1e-12)
    # a torque step: the PI brings the torque to the new reference within 2 ms (≈ 15 periods)
    res = dtclab.simulate(dtclab.load_scenario(None, dict(BASE, **{"control.kind": "svm",
                                                                   "operation.torque_steps": [[0.15, 20.0]]})))
    t = 0.15 + np.arange(15, 40) * 133e-6
    assert np.max(np.abs(res.torque_at(t) - 20.0)) < 2.0
    assert not math.isnan(res.metrics["ripple_factor"])


@pytest.mark.parametrize("kind", FAMILY)
def test_start_from_a_demagnetised_machine(kind):
    """From zero flux the controllers build the flux up (deadbeat: flux first while the torque is
    out of reach) and then track T* and ψ*."""
    for delay in (0, 1):
        m = dtclab.simulate(dtclab.load_scenario(None, dict(BASE, **{"control.kind": kind, "control.delay": delay,
                                                                     "operation.initial": "zero"}))).metrics
        assert abs(m["torque_mean"] - 10.0) < 0.5 and abs(m["flux_mean"] - 0.65) < 0.01, (delay, m)
