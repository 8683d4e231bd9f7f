"""Junction temperatures (dtclab.model.thermal) against closed forms and invariants.

* The Foster network's step and impulse responses against ``Σ R_n (1 − e^{−t/τ_n})`` and
  ``Σ (E R_n/τ_n) e^{−t/τ_n}``, through the segment-by-segment pass with uneven segments.
* A periodic loss (open-loop space-vector modulation, whole electrical periods): with the steady
  start the mean junction temperature is ``T_hs + Σ R·P̄`` and the start is periodic.
* The electro-thermal coupling: the iteration converges, to a start that the coupled pass brings
  back to itself; a runaway is an error.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from test_device_losses import _svm_segments

import dtclab
from dtclab.common.errors import DtclabRunError
from dtclab.common.records import SEGMENT_DTYPE
from dtclab.engine.trajectory import GAUSS_W, GAUSS_X, gauss_nodes
from dtclab.model.devicelosses import GATED_HIGH, N_DEVICES, POS_SQ, device_integrals
from dtclab.model.devices import MAX_FOSTER_TERMS, device_from_table, library_device
from dtclab.model.thermal import CONDUCTION, SWITCHING, junction_temperatures, step_response, thermal_pass

ZTH = [[0.05, 1e-3], [0.2, 1e-2], [0.3, 0.1], [0.25, 1.0]]


def _unit_device(**over):
    """An IGBT of 1 Ω and no threshold, E_on = 1 mJ/A, no other energy, temperature independent."""
    table = dict(
        transistor="igbt",
        v_t0=0.0,
        r_t=1.0,
        v_d0=0.0,
        r_d=1.0,
        e_on=[0.0, 1e-3, 0.0],
        e_off=[0.0, 0.0, 0.0],
        e_rr=[0.0, 0.0, 0.0],
        v_ref=500.0,
        k_v=1.0,
        zth_t=ZTH,
        zth_d=[[0.5, 1e-2]],
    )
    table.update(over)
    return device_from_table(table)


def _synthetic(lengths, power, event_at=None, current=10.0):
    """Segments of the given lengths on which device 0 (upper transistor, leg a) dissipates
    ``power`` [W] (∫i² = P·h/r_t with r_t = 1 Ω), and optionally one turn-on of leg a at segment
    ``event_at`` with ``current`` [A]."""
    n = len(lengths)
    seg = np.zeros(n, SEGMENT_DTYPE)
    seg["dt"] = lengths
    seg["t"] = np.concatenate(([0.0], np.cumsum(lengths)[:-1]))
    seg["vdc"] = 500.0
    modes = np.full((n, 3), GATED_HIGH, np.int64)
    cond = np.zeros((n, 3, 4))
    cond[:, 0, POS_SQ] = power * np.asarray(lengths)
    if event_at is None:
        events = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros(0))
    else:
        events = (np.array([event_at]), np.array([0]), np.array([1]), np.array([current]), np.array([1.0]))
    return seg, (0, modes, cond, events)


def test_step_response_is_the_foster_closed_form():
    rng = np.random.default_rng(3)
    lengths = rng.uniform(1e-6, 2e-3, 3000)  # uneven segments over ~3 s
    seg, ints = _synthetic(lengths, 100.0)
    t_end = float(np.sum(lengths))
    dev = _unit_device()
    res = junction_temperatures(seg, 0.0, t_end, ints, dev, 1e-4, 40.0, start="cold", keep=True)
    edges = np.concatenate(([0.0], np.cumsum(lengths)))
    expected = 40.0 + 100.0 * step_response(ZTH, edges)
    # measured 4e-11 K at most (the last edge: the window end as a sum of 3000 lengths, ~1 ulp of 3 s
    # apart from their running sum), 4e-12 K elsewhere
    np.testing.assert_allclose(res.edges[:, 0], expected, rtol=0, atol=2e-10)
    # the mean: the closed-form integral of the step response (rounding: measured 2.6e-16)
    integral = sum(r * (t_end - tau * (1 - math.exp(-t_end / tau))) for r, tau in ZTH)
    assert res.mean[0] == pytest.approx(40.0 + 100.0 * integral / t_end, rel=3e-15, abs=0)
    assert res.peak[0] == pytest.approx(expected.max(), abs=2e-10)
    # nothing else heats; the energy is the power times the window (rounding: measured 7.7e-16)
    assert np.all(res.edges[:, 1:] == 40.0)
    assert res.energy[0, CONDUCTION] == pytest.approx(100.0 * t_end, rel=1e-14, abs=0)


def test_an_energy_impulse_raises_each_term_by_e_r_over_tau_and_decays():
    lengths = np.full(2000, 1e-4)
    seg, ints = _synthetic(lengths, 0.0, event_at=100, current=20.0)
    dev = _unit_device()
    res = junction_temperatures(seg, 0.0, 0.2, ints, dev, 1e-4, 25.0, start="cold", keep=True)
    e = 1e-3 * 20.0 * (500.0 / 500.0)  # E_on(20 A) at v_ref
    t = np.arange(2001) * 1e-4 - 100 * 1e-4
    rise = sum(e * r / tau * np.exp(-np.maximum(t, 0) / tau) for r, tau in ZTH)
    expected = 25.0 + np.where(t > -1e-12, rise, 0.0)
    expected[100] = 25.0  # the edge before the segment whose start takes the impulse
    # rounding: measured 3.6e-15 K (1 ulp at 25 K), the bound 14 ulp
    np.testing.assert_allclose(res.edges[:, 0], expected, rtol=0, atol=5e-14)
    assert res.energy[0, SWITCHING] == e
    # the peak is the edge right after the impulse (rounding: measured 0, the bound ~50 ulp)
    assert res.peak[0] == pytest.approx(25.0 + e * sum(r / tau for r, tau in ZTH), rel=1e-14, abs=0)


def _svm_window(torque=25.0, speed=1000.0):
    machine = dtclab.machine_preset("kaboli2008")
    ts = 50e-6
    seg, _, w1 = _svm_segments(machine, speed, torque, 0.65, 540.0, ts, periods=int(0.2 / ts))
    m = machine.model()
    period = 2 * math.pi / w1
    t_b = seg[-1]["t"] + seg[-1]["dt"]
    t_a = t_b - period * math.floor((t_b - 0.05) / period)
    t, w, _, _, _, i_s = gauss_nodes(m, seg, t_a, t_b, GAUSS_X, GAUSS_W)
    return seg, t_a, t_b, ts, device_integrals(m, seg, t_a, t_b, 0.0, t, w, i_s)


@pytest.mark.parametrize("name, coupled", [("stgw40h120df2", False), ("stgw40h120df2", True), ("sct3030al", True)])
def test_a_periodic_loss_gives_the_mean_t_hs_plus_r_times_p(name, coupled):
    seg, t_a, t_b, ts, ints = _svm_window()
    dev = library_device(name)
    if not coupled:
        dev = replace(dev, t_hot=None, hot={})
    res = junction_temperatures(seg, t_a, t_b, ints, dev, ts, 60.0)
    window = t_b - t_a
    power = res.energy.sum(axis=1) / window
    for d in range(N_DEVICES):
        if dev.mosfet:  # the body diode heats its transistor's junction
            node = d - d % 2
            p = power[node] + power[node + 1]
            r = dev.r_th("t")
        else:
            p, r = power[d], dev.r_th("t" if d % 2 == 0 else "d")
        # measured within 3.3e-13 K (the window's rounding)
        assert res.mean[d] == pytest.approx(60.0 + r * p, abs=1.5e-12)
    assert res.peak.max() > res.mean.max() > 61.0
    # the start is periodic: the coupled pass brings every term back to it (measured within 9.6e-14 K)
    assert res.residual < 4e-13


def test_the_electro_thermal_iteration_converges_to_the_exact_periodic_start():
    """The fixed-point iteration θ(0) ← θ(0) + (θ(W) − θ(0))/(1 − e^{−W/τ}) through the exact pass
    (each pass couples the losses of a period to its start's T_j) converges, geometrically, to
    the start the affine solve finds without iterating."""
    seg, t_a, t_b, ts, ints = _svm_window()
    dev = library_device("stgw40h120df2")
    exact = junction_temperatures(seg, t_a, t_b, ints, dev, ts, 80.0)
    args = (seg, t_a, t_b, ints, dev.coefficients(), dev.foster(), ts, 80.0)
    tau = np.array([dev.foster()[0 if d % 2 == 0 else 1, :, 1] for d in range(N_DEVICES)])
    gain = 1.0 / (1.0 - np.exp(-(t_b - t_a) / tau))
    theta = np.zeros((N_DEVICES, MAX_FOSTER_TERMS))
    steps = []
    for _ in range(12):
        _, _, _, end, _, _ = thermal_pass(*args, theta, 0, 0.0)
        step = (end - theta) * gain
        theta = theta + step
        steps.append(np.max(np.abs(step)))
        if steps[-1] < 1e-12:
            break
    rates = [b / a for a, b in zip(steps[1:], steps[2:])]
    assert steps[-1] < 1e-12 and max(rates) < 0.05  # measured: each step at most 0.026 of the one before
    np.testing.assert_allclose(theta, exact.theta0, rtol=0, atol=2e-12)  # measured 4.8e-13 K
    # the losses follow the temperature: the IGBT's rise with T_j (r_t, E_on, E_off, E_rr rise)
    flat = junction_temperatures(seg, t_a, t_b, ints, replace(dev, t_hot=None, hot={}), ts, 80.0)
    assert exact.energy[0::2].sum() > flat.energy[0::2].sum() * 1.05
    assert exact.mean[0::2].max() > flat.mean[0::2].max()
    # a cold start approaches the steady state: its end is closer to the steady mean than its start
    warm = junction_temperatures(seg, t_a, t_b, ints, dev, ts, 80.0, start="cold", keep=True)
    assert np.all(warm.edges[0] == 80.0) and warm.residual == 0.0
    assert np.abs(warm.edges[-1] - exact.mean).max() < np.abs(warm.edges[0] - exact.mean).max()


def test_a_thermal_runaway_is_an_error():
    seg, t_a, t_b, ts, ints = _svm_window()
    dev = _unit_device(r_t=0.05, r_d=0.05, t_hot=30.0, r_t_hot=2.0, r_d_hot=2.0, zth_t=[[5.0, 1e-3]])
    with pytest.raises(DtclabRunError, match="no steady state"):
        junction_temperatures(seg, t_a, t_b, ints, dev, ts, 40.0)


def test_foster_array_pads_unused_terms():
    dev = library_device("sct3030al")
    f = dev.foster()
    assert f.shape == (2, MAX_FOSTER_TERMS, 2) and np.all(f[0] == f[1])
    assert f[0, :4, 0].sum() == pytest.approx(dev.r_th("t")) and np.all(f[0, 4:, 0] == 0)


def test_the_swing_of_a_sinusoidal_loss_is_the_foster_frequency_response():
    """A loss ``P0 (1 + sin ωt)`` (held per segment, 2000 segments a period) through one Foster term
    in its periodic steady state swings by ``2 R P0 / sqrt(1 + (ωτ)²)`` peak to peak."""
    r, tau, p0, period, n = 0.5, 0.01, 40.0, 0.02, 2000
    lengths = np.full(10 * n, period / n)
    seg, (i0, modes, cond, events) = _synthetic(lengths, 0.0)
    mid = seg["t"] + 0.5 * lengths
    cond[:, 0, POS_SQ] = p0 * (1.0 + np.sin(2 * math.pi * mid / period)) * lengths
    dev = _unit_device(zth_t=[[r, tau]])
    res = junction_temperatures(
        seg, 0.0, 10 * period, (i0, modes, cond, events), dev, period / n, 30.0, electrical_period=period
    )
    expected = 2 * r * p0 / math.sqrt(1 + (2 * math.pi / period * tau) ** 2)
    # measured 3e-7 relative (the hold of the sine per segment and the edges' sampling of the peak)
    assert res.swing[0] == pytest.approx(expected, rel=3e-6)
    assert res.mean[0] == pytest.approx(30.0 + r * p0, rel=5e-14, abs=0)  # measured 1.3e-14
    assert np.all(res.swing[1:] == 0.0)  # the others stay at the heatsink's temperature
    # no electrical period, or none whole in the window: no swing
    assert np.all(
        np.isnan(junction_temperatures(seg, 0.0, 10 * period, (i0, modes, cond, events), dev, period / n, 30.0).swing)
    )
    short = junction_temperatures(
        seg, 0.0, 10 * period, (i0, modes, cond, events), dev, period / n, 30.0, electrical_period=20 * period
    )
    assert np.all(np.isnan(short.swing))


@pytest.mark.parametrize("start, growth", [("cold", 0.0), ("steady", 0.25)])
def test_the_swing_is_the_largest_range_of_any_whole_electrical_period(start, growth):
    """The swing is each whole electrical period's own peak-to-peak T_j, the largest of them: from
    a cold start the first period's (the warm-up), under a loss whose swing grows period by period
    the last one's — read here from the edges of the same pass (each period's edges, both of its
    boundary edges included)."""
    r, tau, p0, period, n, periods = 0.5, 0.01, 40.0, 0.02, 400, 6
    lengths = np.full(periods * n, period / n)
    seg, (i0, modes, cond, events) = _synthetic(lengths, 0.0)
    mid = seg["t"] + 0.5 * lengths
    amplitude = 1.0 + growth * np.floor(mid / period)
    cond[:, 0, POS_SQ] = p0 * (1.0 + 0.9 * np.sin(2 * math.pi * mid / period)) * amplitude * lengths
    dev = _unit_device(zth_t=[[r, tau]])
    args = (seg, 0.0, periods * period, (i0, modes, cond, events), dev, period / n, 30.0)
    res = junction_temperatures(*args, start=start, keep=True, electrical_period=period)
    ranges = [np.ptp(res.edges[k * n : (k + 1) * n + 1, 0]) for k in range(periods)]
    expected_at = 0 if start == "cold" else periods - 1
    assert int(np.argmax(ranges)) == expected_at and ranges[expected_at] > 1.1 * sorted(ranges)[-2]
    # rounding: measured 0 (max − min of the same edges), the bound ~10 ulp
    assert res.swing[0] == pytest.approx(max(ranges), rel=2e-15, abs=0)
