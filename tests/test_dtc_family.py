"""DTC-SVM, deadbeat and MPTC together: delay compensation, model mismatch, keys, non-idealities."""

from __future__ import annotations

import functools
import math
from pathlib import Path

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


#: Compensated ``delay = 1`` against ``delay = 0``: the largest relative difference of the ripple
#: factor, (noise-free, with 0.2 A of sensor noise). With the exact model and no noise the
#: prediction through the plan in flight is exact, so DTC-SVM and deadbeat repeat the zero-delay
#: run to rounding (measured 9e-7 and 4e-7 relative); MPTC's finite choice flips where two
#: vectors' costs nearly tie (measured 1.6e-4). With noise each run sees another noise
#: realisation through another loop (measured 0.50 %, 0.49 %, 3.4 %).
DELAY_COMPENSATED = {"svm": (1e-4, 0.02), "deadbeat": (1e-4, 0.02), "mptc": (1e-3, 0.1)}


@pytest.mark.parametrize("kind", FAMILY)
def test_delay_compensation_recovers_the_zero_delay_ripple_and_is_needed(kind):
    """Compensated delay = 1 as good as delay = 0 (:data:`DELAY_COMPENSATED`), with and without
    sensor noise; uncompensated at least twice the ripple (measured 3–6× with noise). The deadbeat
    loop without compensation, ``e_{k+2} = e_{k+1} − e_k``, has its poles on the unit circle
    (``z = e^{±jπ/3}``): in the noise-free steady state nothing excites them and its ripple equals
    the compensated one, so the "far worse" is shown with the noise that any sensor adds."""
    for over, bound in zip(({}, NOISE), DELAY_COMPENSATED[kind]):
        d0 = _ripple(kind, 0, **over)
        assert abs(_ripple(kind, 1, **over) - d0) <= bound * d0, over
    assert _ripple(kind, 1, False, **NOISE) >= 2.0 * _ripple(kind, 1, **NOISE)
    if kind != "deadbeat":
        assert _ripple(kind, 1, False) >= 2.0 * _ripple(kind, 1)


#: Controller-model scalings under which the drive must still hold T* and ψ*: each resistance
#: alone, and the three inductances together (σ and Lm/Lr unchanged).
HELD = [{"Rs": 0.5}, {"Rs": 2.0}, {"Rr": 0.5}, {"Rr": 2.0}, {"Ls": 0.5, "Lr": 0.5, "Lm": 0.5},
        {"Ls": 2.0, "Lr": 2.0, "Lm": 2.0}]
#: One inductance alone (the others nominal; σ off by 5–7×): the drive runs, but loses the torque.
ALONE = [{"Lm": 0.5}, {"Ls": 2.0}, {"Lr": 2.0}]
#: Bounds on ``|T̄ − T*|`` [N·m] and ``|ψ̄ − ψ*|`` [Wb] under :data:`HELD`, per kind; measured
#: (T* = 10 N·m, 1300 rpm, window 0.1–0.2 s): svm ≤ 0.24 N·m / 2.0e-3 Wb, deadbeat ≤ 0.45 N·m
#: (the inductances × 2) / 2.2e-3 Wb, mptc ≤ 0.97 N·m (the inductances × 0.5 or 2: its prediction
#: of the torque change is off by the factor) / 1.4e-2 Wb.
HELD_BOUNDS = {"svm": (0.5, 0.01), "deadbeat": (1.0, 0.01), "mptc": (2.0, 0.04)}


@functools.lru_cache(maxsize=None)
def _mismatch(kind: str) -> dict:
    """``{scaling: (mean torque [N·m], mean flux [Wb], σ̂/σ)}`` over :data:`HELD` and :data:`ALONE`."""
    out = {}
    for sc_ in HELD + ALONE:
        over = {f"control.model_scale.{k}": v for k, v in sc_.items()}
        sc = dtclab.load_scenario(None, dict(BASE, **{"control.kind": kind}, **over))
        m = dtclab.simulate(sc).metrics
        assert all(np.isfinite(v) for v in m.values() if isinstance(v, float)), (sc_, m)
        p, q = sc.nominal_machine(), sc.controller_machine()
        sigma = lambda x: 1 - x.Lm**2 / (x.Ls * x.Lr)  # noqa: E731 - the test's own σ
        out[tuple(sc_.items())] = (m["torque_mean"], m["flux_mean"], sigma(q) / sigma(p))
    return out


def _mismatch_line(kind: str) -> str:
    """The README's line for ``kind``, from the runs (the README must state these numbers)."""
    res = _mismatch(kind)
    held = max(abs(res[tuple(s.items())][0] - 10.0) for s in HELD)
    alone = "; ".join(f"{k} × {v:g}: T̄ = {res[((k, v),)][0]:.1f} N·m, ψ̄ = {res[((k, v),)][1]:.2f} Wb"
                      for s in ALONE for k, v in s.items())
    ratios = "–".join(f"{r:.1f}" for r in sorted({round(res[tuple(s.items())][2], 1) for s in ALONE}))
    return (f"`{kind}`: R × 0.5–2 or all L × 0.5, 2: |T̄ − T*| ≤ {held:.2f} N·m; one L alone (σ × {ratios}): "
            f"{alone}")


@pytest.mark.parametrize("kind", FAMILY)
def test_every_controller_holds_its_point_under_resistance_and_common_inductance_mismatch(kind):
    res = _mismatch(kind)
    bt, bf = HELD_BOUNDS[kind]
    for sc_ in HELD:
        torque, flux, _ = res[tuple(sc_.items())]
        assert abs(torque - 10.0) < bt and abs(flux - 0.65) < bf, (sc_, torque, flux)
    for sc_ in ALONE:  # runs (finite metrics, checked in _mismatch) and loses at least half of T*
        assert res[tuple(sc_.items())][0] < 5.0, sc_


def test_readme_states_the_mismatch_numbers():
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    for kind in FAMILY:
        line = _mismatch_line(kind)
        assert line in text, f"README.md should state, under Model mismatch:\n{line}"


#: ``|T̄ − T*|`` [N·m] with the shaft, a load, a torque step and sensor offset, quantum and noise;
#: measured svm 0.093, deadbeat 0.021, mptc 0.059.
MECHANICS_BOUND = {"svm": 0.3, "deadbeat": 0.1, "mptc": 0.2}
#: ``(|T̄ − T*| [N·m], |ψ̄ − ψ*| [Wb])`` in reverse rotation (−700 rpm, −10 N·m); measured svm
#: 4.8e-4 / 1.8e-5, deadbeat 4.8e-4 / 1.9e-5, mptc 3.2e-2 / 4.7e-4.
REVERSE_BOUNDS = {"svm": (2e-3, 1e-4), "deadbeat": (2e-3, 1e-4), "mptc": (0.1, 2e-3)}


@pytest.mark.parametrize("kind", FAMILY)
def test_with_mechanics_sensor_errors_steps_and_reverse_rotation(kind):
    over = {"control.kind": kind, "operation.mechanics": True, "operation.load_torque": 10.0,
            "operation.torque_steps": [[0.1, 15.0]], "sensing.current_offset_a": 0.05, "sensing.current_quantum": 0.01,
            "sensing.current_noise": 0.05}
    m = dtclab.simulate(dtclab.load_scenario(None, dict(BASE, **over))).metrics
    assert abs(m["torque_mean"] - 15.0) < MECHANICS_BOUND[kind]
    rev = dtclab.simulate(dtclab.load_scenario(None, dict(BASE, **{"control.kind": kind, "operation.speed_rpm": -700.0,
                                                                   "operation.torque_ref": -10.0}))).metrics
    bt, bf = REVERSE_BOUNDS[kind]
    assert abs(rev["torque_mean"] + 10.0) < bt and abs(rev["flux_mean"] - 0.65) < bf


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


#: ``(|T̄ − T*| [N·m], |ψ̄ − ψ*| [Wb])`` after a start from zero flux (window 0.1–0.2 s), delay 0
#: and 1; measured svm 2.7e-4 / 6.4e-5, deadbeat 2.4e-4 / 6.6e-5, mptc 0.175 / 1.25e-3 (its bias
#: from the nominal point: the cost sees only the period ends).
DEMAGNETISED_BOUNDS = {"svm": (1e-3, 3e-4), "deadbeat": (1e-3, 3e-4), "mptc": (0.5, 5e-3)}


@pytest.mark.parametrize("kind", FAMILY)
def test_start_from_a_demagnetised_machine(kind):
    """From zero flux the controllers build the flux up (deadbeat: flux first while the torque is
    out of reach) and then track T* and ψ*."""
    for delay in (0, 1):
        m = dtclab.simulate(dtclab.load_scenario(None, dict(BASE, **{"control.kind": kind, "control.delay": delay,
                                                                     "operation.initial": "zero"}))).metrics
        bt, bf = DEMAGNETISED_BOUNDS[kind]
        assert abs(m["torque_mean"] - 10.0) < bt and abs(m["flux_mean"] - 0.65) < bf, (delay, m)
