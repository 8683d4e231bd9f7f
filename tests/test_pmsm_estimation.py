"""A PMSM drive's estimation: the rotor position encoder, the current model (the default), the voltage
model and their blend — each against the true state of the recorded solution or a closed form."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

import dtclab
from dtclab.common.records import SAMPLES_DTYPE
from dtclab.model.sensing import IDEAL_SENSORS, measure_rotor

BASE = {
    "machine.preset": "pmsm-2.2kW",
    "control.kind": "svm",
    "operation.speed_rpm": 750.0,
    "operation.torque_ref": 7.0,
    "operation.duration": 0.06,
    "operation.settle": 0.02,
    "output.dt": 0.0,
}


@numba.njit
def _read(sens, smp, psi_m, psi_f):
    out = np.empty(psi_m.shape[0], np.complex128)
    for q in range(psi_m.shape[0]):
        out[q] = measure_rotor(sens, smp, psi_m[q], psi_f)
    return out


@pytest.mark.parametrize("lines, pp, direction", [(1024, 3, 1.0), (2500, 3, -1.0), (1000, 2, 1.0)])
def test_the_encoder_counts_the_mechanical_angle(lines, pp, direction):
    """An incremental encoder of N lines in quadrature: the electrical angle it reads is
    ``pp · (2π/4N) · floor(θ_m 4N/2π)``, θ_m the mechanical angle unwrapped from the start — a
    count behind the true angle by less than one count, in either direction of rotation, over
    several mechanical turns (pp that do not divide 4N included), plus the offset."""
    psi_f = 0.5
    rng = np.random.default_rng(lines)
    steps = rng.uniform(0.0, 0.02, 5 * 314 * pp)  # random steps (no angle on a count's edge), five turns
    theta = direction * np.concatenate(([0.0], np.cumsum(steps)))
    psi_m = psi_f * np.exp(1j * theta)
    counts = 4 * lines / (2 * math.pi * pp)
    for offset in (0.0, 0.3):
        smp = np.zeros(1, SAMPLES_DTYPE)
        sens = IDEAL_SENSORS._replace(encoder_counts=counts, encoder_offset=offset)
        rho = _read(sens, smp[0], psi_m, psi_f)
        theta_m = theta / pp
        expected = pp * (2 * math.pi / (4 * lines)) * np.floor(theta_m * 4 * lines / (2 * math.pi)) + offset
        # rounding: measured 7.2e-15 — cos and sin of angles up to 94 rad, whose ulp is 1.4e-14
        assert np.max(np.abs(rho - np.exp(1j * expected))) <= 1e-13
        lag = np.angle(np.exp(1j * (theta + offset)) * np.conj(rho))  # true − measured
        step = 2 * math.pi * pp / (4 * lines)
        assert np.all(lag >= -1e-13) and np.all(lag < step + 1e-12)  # (measured lag ≥ −9.4e-18)
        # the unwrapped angle (rounding: measured 0, the bound ~70 ulp at 94 rad)
        assert smp[0]["theta"] == pytest.approx(theta[-1], abs=1e-12)


def test_the_ideal_encoder_is_the_magnets_axis():
    """The ideal encoder reads the unit vector at the magnet's angle (plus the offset): against
    ``e^{j(θ + offset)}`` of the angles the magnet's flux vectors were made from."""
    smp = np.zeros(1, SAMPLES_DTYPE)
    angles = np.array([0.0, 1.0, -3.0, 3.1])
    psi_m = 0.545 * np.exp(1j * angles)
    rho = _read(IDEAL_SENSORS, smp[0], psi_m, 0.545)
    # rounding: measured 0 and 2.2e-16, the bounds ~10 ulp
    assert np.max(np.abs(rho - np.exp(1j * angles))) <= 2e-15
    off = _read(IDEAL_SENSORS._replace(encoder_offset=-0.2), smp[0], psi_m, 0.545)
    assert np.max(np.abs(off - np.exp(1j * (angles - 0.2)))) <= 2e-15


def _sample_states(res):
    """The true stator flux and torque at each period's first sample instant."""
    log = res.log
    t = log["t"]
    ps, _ = res.state_at(t)
    return ps, res.torque_at(t)


def test_the_current_model_is_exact_with_the_plants_parameters():
    """The default estimator of a PMSM, with the ideal encoder and the model equal to the plant: the
    estimated flux and torque at every sample are the true ones (measured 1.1e-15 Wb, 1.33e-14 N·m)."""
    sc = dtclab.load_scenario(None, BASE).resolved()
    assert sc.control.estimator == "current_model"
    res = dtclab.simulate(sc)
    ps, torque = _sample_states(res)
    assert np.max(np.abs(res.log["flux_est"] - np.abs(ps))) <= 1e-14
    # rounding: 1.33e-14 N·m is ~15 ulp of 7 N·m; the bound 2.1e-13 N·m
    assert np.max(np.abs(res.log["torque_est"] - torque)) <= 1.5e-14 * res.plant.T_nom


def test_the_current_model_under_an_inductance_mismatch():
    """With the controller's L_q 20 % high the current model's estimate is ``ψ_f + L_d i_d + 1.2 j L_q
    i_q`` at the true angle and current — the estimate's magnitude against that closed form from the
    true state (measured 2.2e-15 Wb) — and the drive, which controls the estimate, holds its flux
    1.8 % below the reference it believes it holds (0.5493 Wb against 0.5592 Wb)."""
    sc = dtclab.load_scenario(None, {**BASE, "control.model_scale.Lq": 1.2})
    res = dtclab.simulate(sc)
    p = res.plant
    ps, pm = res.state_at(res.log["t"])
    rho = pm / p.psi_f
    i_dq = np.conj(rho) * res.current_at(res.log["t"])
    believed = np.abs(p.psi_f + p.Ld * i_dq.real + 1j * 1.2 * p.Lq * i_dq.imag)
    assert np.max(np.abs(res.log["flux_est"] - believed)) <= 1e-14
    assert res.metrics["flux_mean"] < 0.99 * res.scenario.flux_ref


@pytest.mark.parametrize("estimator", ["voltage_model", "blend"])
def test_the_voltage_model_and_the_blend_hold_the_torque(estimator):
    """The voltage model (Kaboli eqs. 2–3, from the true flux at the start) and the blend (crossover
    f_nom/20 = 3.75 Hz) on the PMSM: the mean torque within 0.06 % of T* (the estimator's trapezoid
    error; measured 0.014 % and 0.015 %), the estimate within 0.02 % of the true flux (measured
    4.7e-5)."""
    sc = dtclab.load_scenario(None, {**BASE, "control.estimator": estimator}).resolved()
    if estimator == "blend":
        assert sc.control.estimator_crossover == pytest.approx(75.0 / 20.0)
    res = dtclab.simulate(sc)
    assert res.metrics["torque_mean"] == pytest.approx(7.0, rel=6e-4)
    ps, _ = _sample_states(res)
    assert np.max(np.abs(res.log["flux_est"] / np.abs(ps) - 1.0)) <= 2e-4


def test_the_blend_pulls_a_biased_voltage_model_towards_the_current_model():
    """With the controller's R̂s 20 % high the voltage model's estimate drifts (its integral of
    ``R̂s i`` is wrong, and nothing pulls it back): at 750 rpm its flux is 33 % off and the run
    invalid; the blend (crossover 10 Hz) bounds the drift — 1.5 % — and the run holds T* within
    1 %."""
    errors, results = {}, {}
    for estimator in ("voltage_model", "blend"):
        over = {
            **BASE,
            "control.estimator": estimator,
            "control.model_scale.Rs": 1.2,
            "operation.duration": 0.3,
            "operation.settle": 0.1,
        }
        if estimator == "blend":
            over["control.estimator_crossover"] = 10.0
        res = results[estimator] = dtclab.simulate(dtclab.load_scenario(None, over))
        ps, _ = _sample_states(res)
        errors[estimator] = np.mean(np.abs(res.log["flux_est"] / np.abs(ps) - 1.0)[res.log["t"] > 0.1])
    assert errors["voltage_model"] > 0.2 and errors["blend"] < 0.03, errors
    assert not results["voltage_model"].metrics["valid"] and results["blend"].metrics["valid"]
    assert results["blend"].metrics["torque_mean"] == pytest.approx(7.0, rel=0.01)


def test_a_quantised_encoder_in_the_loop():
    """A 256-line encoder (1024 counts, 1.05° electrical on pp = 3) in the current model: the drive
    still holds the torque within 0.06 % (measured 1.27e-4), and the estimated torque differs from the true one at the
    samples by what one count of angle can make (|Δψ| ≤ |ψ| · 2 sin(Δθ/2) at most)."""
    res = dtclab.simulate(dtclab.load_scenario(None, {**BASE, "sensing.encoder_lines": 256}))
    assert res.metrics["torque_mean"] == pytest.approx(7.0, rel=6e-4)
    ps, _ = _sample_states(res)
    step = 2 * math.pi * 3 / 1024
    assert np.max(np.abs(res.log["flux_est"] - np.abs(ps))) <= np.max(np.abs(ps)) * 2 * math.sin(step / 2)
    assert np.max(np.abs(res.log["flux_est"] - np.abs(ps))) > 0.0  # the count did act


def test_standstill_torque_with_the_current_model():
    """At standstill the current model needs no integration: 7 N·m held at 0 rpm (DTC-SVM), within
    5e-6 (measured 9.2e-7)."""
    res = dtclab.simulate(dtclab.load_scenario(None, {**BASE, "operation.speed_rpm": 0.0}))
    assert res.metrics["torque_mean"] == pytest.approx(7.0, rel=5e-6)
    assert res.metrics["valid"], res.metrics["invalid_reason"]
