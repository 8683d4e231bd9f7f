"""Conventional (Takahashi) DTC: comparator logic, estimator, table use, the cost of the delay."""

from __future__ import annotations

import numpy as np
import pytest

import dtclab
from dtclab.control.tables import table_vector
from dtclab.model.inverter import state_voltage


def _run(**over):
    base = {"operation.duration": 0.06, "operation.settle": 0.03, "output.dt": 0.0}
    base.update(over)
    return dtclab.simulate(dtclab.load_scenario(None, base))


def test_two_level_comparators_follow_their_bands():
    res = _run()
    lg = res.log[50:]
    h, hf, tref, fref = 1.0, 0.01, 10.0, 0.65
    for prev, row in zip(lg[:-1], lg[1:]):
        t, f = row["torque_ctl"], row["flux_ctl"]
        exp_t = 1 if t < tref - h else 0 if t > tref + h else prev["torque_cmp"]
        exp_f = 1 if f < fref - hf else 0 if f > fref + hf else prev["flux_cmp"]
        assert row["torque_cmp"] == exp_t and row["flux_cmp"] == exp_f
        assert row["vector"] == table_vector(0, int(row["sector"]), exp_t == 1, exp_f == 1)


def test_three_level_comparator_follows_its_rule_and_uses_reverse_vectors_with_table_d():
    """Takahashi's three-level rule, row by row: −1 above T* + h until the torque falls below T*,
    +1 below T* − h until it rises above T*, 0 (zero vector) in between."""
    res = _run(**{"control.comparator": "three_level", "control.table": "D", "operation.speed_rpm": 100.0})
    lg = res.log[50:]
    h, tref = 1.0, 10.0
    assert {-1, 0, 1} <= set(np.unique(lg["torque_cmp"]))
    for prev, row in zip(lg[:-1], lg[1:]):
        e = tref - row["torque_ctl"]
        p = prev["torque_cmp"]
        exp = 1 if e > h else -1 if e < -h else 0 if (p == 1 and e < 0) or (p == -1 and e > 0) else p
        assert row["torque_cmp"] == exp
    rev = lg[lg["torque_cmp"] == -1]
    assert np.all(rev["torque_ctl"] >= tref)  # the rule keeps −1 only while T >= T* (observed min 10.35)
    for row in rev:
        assert row["vector"] == table_vector(3, int(row["sector"]), False, row["flux_cmp"] == 1)
    assert np.all(lg["vector"][lg["torque_cmp"] == 0] == 0)


@pytest.mark.parametrize("rs_scale", [1.0, 1.2])
def test_voltage_model_estimator_is_the_integral_of_u_minus_its_rs_times_the_true_current(rs_scale):
    """With the controller's R̂s = c·Rs and a zero start, eq. (3) gives ψ̂ = ∫(u − c·Rs·i_s) dt, and the
    plant's own dψ_s/dt = u − Rs·i_s turns that into ψ̂ = c·ψ_s − (c − 1)·∫u dt: the true flux for
    c = 1, a measured drift of 11 mWb for c = 1.2. ∫u dt is summed over the recorded segments."""
    res = _run(**{"operation.initial": "zero", "control.model_scale.Rs": rs_scale})
    seg = res.segments
    u = np.array([state_voltage(int(s), float(v)) for s, v in zip(seg["state"], seg["vdc"])])
    volt_seconds = np.cumsum(u * seg["dt"])  # ∫u dt up to each segment's end
    lg = res.log[1:]
    last = np.searchsorted(seg["t"] + seg["dt"], lg["t"] + 1e-15, side="right") - 1
    psi = res.state_at(lg["t"])[0]
    expected = np.abs(rs_scale * psi - (rs_scale - 1.0) * volt_seconds[last])
    # what is left is the trapezoidal current integral's error: measured 3.4 µWb (c = 1), 4.1 µWb (c = 1.2)
    assert np.max(np.abs(lg["flux_est"] - expected)) < 1e-5
    drift = np.max(np.abs(lg["flux_est"] - np.abs(psi))[100:])
    assert (drift < 1e-5) if rs_scale == 1.0 else (drift > 5e-3)  # c = 1.2: measured 11 mWb


def test_ideal_estimator_sees_the_true_flux():
    res = _run(**{"control.estimator": "ideal"})
    lg = res.log[10:]
    assert np.allclose(lg["flux_est"], np.abs(res.state_at(lg["t"])[0]), rtol=1e-12)


@pytest.mark.parametrize("speed", [100.0, 1300.0])
def test_one_period_delay_adds_torque_ripple(speed):
    """Kaboli §3: deciding on start-of-period values and applying one period later costs ripple."""
    delayed = _run(**{"operation.speed_rpm": speed})
    ideal = _run(**{"operation.speed_rpm": speed, "control.delay": 0})
    assert delayed.metrics["ripple_factor"] > 1.2 * ideal.metrics["ripple_factor"]


@pytest.mark.parametrize("speed", [100.0, 700.0, 1300.0])
@pytest.mark.parametrize("delay", [0, 1])
def test_flux_stays_within_its_band_plus_the_periods_it_takes_to_react(speed, delay):
    """A flux-band crossing is seen at the next sample and acted on at once (delay 0) or one period
    later (delay 1); each period moves ψ_s by at most (|u| + Rs·max|i_s|)·Ts, so |ψ_s| stays within
    ψ* ± (h_ψ + (1 + delay) periods' worth). Measured peak 48 / 83 mWb against bounds 58 / 106 mWb;
    the mean stays inside the band (measured at most 5.3 mWb off, band ±10 mWb)."""
    res = _run(**{"operation.speed_rpm": speed, "control.delay": delay})
    t = np.linspace(0.03, 0.06, 100_001)
    psi_s, psi_r = res.state_at(t)
    i_max = np.max(np.abs(res.current_at(t)))
    step = (2 / 3 * 540.0 + res.plant.Rs * i_max) * 133e-6
    hf = 0.01
    assert np.max(np.abs(np.abs(psi_s) - 0.65)) < hf + (1 + delay) * step
    assert abs(res.metrics["flux_mean"] - 0.65) < hf
