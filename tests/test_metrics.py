"""Metrics on analytic waveforms, and on a simulated run against brute-force integration."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import roots_legendre

import dtclab
from dtclab.engine.metrics import mean_angular_speed, metrics_from_samples


def _nodes(edges, n=4):
    """Gauss–Legendre nodes and weights on each piece between consecutive edges."""
    x, w = roots_legendre(n)
    a, b = np.asarray(edges[:-1]), np.asarray(edges[1:])
    t = (a[:, None] + 0.5 * (b - a)[:, None] * (x[None, :] + 1)).ravel()
    wt = (0.5 * (b - a)[:, None] * w[None, :]).ravel()
    return t, wt


def _triangle(t, period, amp):
    ph = (t / period) % 1.0
    return amp * np.where(ph < 0.5, 4 * ph - 1, 3 - 4 * ph)


def _analytic(torque_fn, i_fn, w1=2 * math.pi * 50, periods=20, tp=1e-3):
    piece = tp / 2 / math.ceil(tp / 2 / 20e-6)  # short pieces, aligned with the triangle's kinks
    edges = np.linspace(0.0, periods * tp, int(round(periods * tp / piece)) + 1)
    t, w = _nodes(edges)
    psi = 0.8 * np.exp(1j * w1 * t)
    return t, w, torque_fn(t), i_fn(t), psi


def test_triangle_torque_rms_is_amplitude_over_sqrt3():
    amp, tref = 1.7, 10.0
    t, w, torque, i_s, psi = _analytic(
        lambda t: tref + _triangle(t, 1e-3, amp), lambda t: 5 * np.exp(1j * 2 * math.pi * 50 * t)
    )
    m = metrics_from_samples(t, w, torque, np.full_like(t, tref), i_s, psi, 0.8, 0, t[-1])
    # the nodes integrate the squared triangle exactly: rounding, measured 2.3e-15, 1.5e-15, 2.6e-13
    # (the bias: the sums of T − T* at 10 N·m) and 1.8e-15
    assert m["torque_rms_error"] == pytest.approx(amp / math.sqrt(3), rel=2e-14, abs=0)
    assert m["torque_std"] == pytest.approx(amp / math.sqrt(3), rel=1.5e-14, abs=0)
    assert m["torque_bias"] == pytest.approx(0.0, abs=1e-12)
    assert m["ripple_factor"] == pytest.approx(amp / math.sqrt(3) / tref, rel=2e-14, abs=0)


def test_sinusoid_has_zero_thd_and_known_rms():
    w1 = 2 * math.pi * 43.0
    i0 = 7.5 * np.exp(0.4j)
    t, w, torque, i_s, psi = _analytic(
        lambda t: np.full_like(t, 3.0), lambda t: i0 * np.exp(1j * w1 * t), w1=w1, periods=1, tp=0.0371
    )
    m = metrics_from_samples(t, w, torque, torque, i_s, psi, 0.8, 0, t[-1])
    # rounding: measured 7.1e-14, 3.8e-13 A, 5.2e-14, 1.6e-14, 1.7e-13 and 7.3e-17 Wb
    assert m["current_thd"] == pytest.approx(0.0, abs=5e-13)
    assert m["current_ripple_rms"] == pytest.approx(0.0, abs=3e-12)
    assert m["current_rms"] == pytest.approx(abs(i0) / math.sqrt(2), rel=5e-13, abs=0)
    assert m["stator_frequency_hz"] == pytest.approx(43.0, rel=1.5e-13, abs=0)
    assert m["ripple_factor"] == pytest.approx(0.0, abs=1e-12)
    assert m["flux_rms_error"] == pytest.approx(0.0, abs=7e-16)


def test_harmonic_content_counts_as_ripple():
    w1 = 2 * math.pi * 50
    i1, i5 = 10.0, 0.6
    t, w, torque, i_s, psi = _analytic(
        lambda t: np.full_like(t, 1.0),
        lambda t: i1 * np.exp(1j * w1 * t) + i5 * np.exp(-5j * w1 * t),
        periods=1,
        tp=0.02,
    )
    m = metrics_from_samples(t, w, torque, torque, i_s, psi, 0.8, 0, t[-1])
    # rounding: measured 6.8e-15 and 3.8e-14
    assert m["current_thd"] == pytest.approx(i5 / i1, rel=7e-14, abs=0)
    assert m["current_ripple_rms"] == pytest.approx(i5 / math.sqrt(2), rel=4e-13, abs=0)


def test_sine_torque_ripple_factor():
    t0, a = 8.0, 2.0
    t, w, torque, i_s, psi = _analytic(lambda t: t0 + a * np.sin(2 * math.pi * 1e3 * t), lambda t: 0 * t + 1.0)
    m = metrics_from_samples(t, w, torque, np.full_like(t, t0), i_s, psi, 0.8, 0, t[-1])
    # 4 nodes per 20 µs of a 1 kHz sine integrate its square to rounding: measured 4.9e-15
    assert m["ripple_factor"] == pytest.approx(a / math.sqrt(2) / t0, rel=5e-14, abs=0)


def test_mean_angular_speed_unwraps_many_turns():
    t = np.linspace(0, 1.0, 20001)
    wts = np.full(t.size, t[1])
    for w in (314.0, -77.0, 0.0):
        x = 2.0 * np.exp(1j * (w * t + 1.0))
        # rounding of ~300 rad of unwrapped phase: measured ≤ 4.8e-12 rad/s
        assert mean_angular_speed(t, x, wts) == pytest.approx(w, abs=4e-11)
        assert mean_angular_speed(t, x, wts, 3) == pytest.approx(w, abs=4e-11)


def test_mean_angular_speed_is_not_tilted_by_ripple_at_the_edges():
    t = np.linspace(0, 0.1, 10001)
    wts = np.full(t.size, t[1])
    ripple = 0.05 * np.sin(2 * math.pi * 3000 * t + 0.7)  # phase ripple, as PWM leaves on the flux
    x = np.exp(1j * (200.0 * t + ripple))
    assert mean_angular_speed(t, x, wts) == pytest.approx(200.0, rel=6e-5)  # measured 1.2e-5


def test_ripple_factor_is_positive_for_negative_torque():
    t0, a = -8.0, 2.0
    t, w, torque, i_s, psi = _analytic(lambda t: t0 + a * np.sin(2 * math.pi * 1e3 * t), lambda t: 0 * t + 1.0)
    m = metrics_from_samples(t, w, torque, np.full_like(t, t0), i_s, psi, 0.8, 0, t[-1])
    assert m["ripple_factor"] == pytest.approx(a / math.sqrt(2) / abs(t0), rel=3e-14, abs=0)  # measured 2.8e-15


def _brute_force(res, dt=1e-7):
    sc = res.scenario
    t = np.arange(sc.operation.settle, sc.operation.duration + 0.5 * dt, dt)
    ps, pr = res.state_at(t)
    m = res.plant.model()
    torque = m.kt * np.imag(ps * np.conj(pr))
    i_s = m.cs_s * ps + m.cs_r * pr
    w = np.full(t.size, dt)
    w[0] = w[-1] = dt / 2  # trapezoid
    W = w.sum()

    def mean(x):
        return np.sum(w * x) / W

    tm = mean(torque)
    tref = sc.operation.torque_ref
    ang = np.unwrap(np.angle(ps))
    w1 = np.polyfit(t - t[0], ang, 1)[0]  # least-squares slope of the unwrapped flux phase
    i1 = mean(i_s * np.exp(-1j * w1 * t))
    ripple = math.sqrt(mean(np.abs(i_s - i1 * np.exp(1j * w1 * t)) ** 2))
    return {
        "torque_mean": tm,
        "torque_std": math.sqrt(mean((torque - tm) ** 2)),
        "torque_rms_error": math.sqrt(mean((torque - tref) ** 2)),
        "ripple_factor": math.sqrt(mean((torque / tm - 1) ** 2)),
        "flux_rms_error": math.sqrt(mean((np.abs(ps) - sc.flux_ref) ** 2)),
        "current_rms": math.sqrt(mean(np.abs(i_s) ** 2) / 2),
        "current_ripple_rms": ripple / math.sqrt(2),
    }


#: Relative bounds against the brute-force integration, ~5× the larger error measured on the two runs.
BRUTE_FORCE_REL = {
    "torque_mean": 3.5e-9,  # measured 7.2e-10
    "torque_std": 2e-7,  # measured 3.9e-8
    "torque_rms_error": 2e-7,  # measured 3.4e-8
    "ripple_factor": 2e-7,  # measured 3.9e-8
    "flux_rms_error": 6e-8,  # measured 1.3e-8
    "current_rms": 2.5e-8,  # measured 5.4e-9
    "current_ripple_rms": 1e-4,  # measured 2.1e-5
}


@pytest.mark.parametrize("kind, delay", [("conventional", 1), ("shyu", 0)])
def test_simulated_metrics_match_brute_force_integration(kind, delay):
    sc = dtclab.load_scenario(
        None,
        {
            "control.kind": kind,
            "control.delay": delay,
            "operation.duration": 0.03,
            "operation.settle": 0.02,
            "output.dt": 0.0,
        },
    )
    res = dtclab.simulate(sc)
    ref = _brute_force(res)
    for key, value in ref.items():
        # trapezoid at 0.1 µs against Gauss–Legendre on the exact segments; the current ripple also
        # depends on ω₁, fitted here to every 0.1 µs point and there to one node per segment
        assert res.metrics[key] == pytest.approx(value, rel=BRUTE_FORCE_REL[key], abs=0), key


def test_commutations_and_reference_at_nodes_count_as_defined():
    """Leg commutations in a half-open window (bits that differ between consecutive switching
    states) and the piecewise-constant references (T*, ψ*) at node times, against direct definitions."""
    from dtclab.common.records import SEGMENT_DTYPE
    from dtclab.engine.metrics import window_moments
    from dtclab.model.losses import window_switching
    from dtclab.model.machine import machine_preset

    rng = np.random.default_rng(7)
    seg = np.zeros(400, SEGMENT_DTYPE)
    seg["t"] = np.cumsum(rng.uniform(1e-6, 1e-4, seg.size))
    seg["state"] = rng.integers(0, 8, seg.size)
    t_a, t_b = seg["t"][37], seg["t"][300]  # boundaries exactly at segment starts: [t_a, t_b)
    expected = sum(
        bin(int(seg["state"][i]) ^ int(seg["state"][i - 1])).count("1")
        for i in range(1, seg.size)
        if t_a <= seg["t"][i] < t_b
    )
    m = machine_preset("kaboli2008").model()
    assert window_switching(m, seg, t_a, t_b, 0.0, 0.0) == (expected, 0.0)
    assert window_switching(m, seg, t_a, t_b, 0.0, 2e-6)[0] == expected  # dead time moves energy, not counts
    assert expected > 0

    # the reference as window_moments reads it at the nodes: with T = 0, mean(T*) and mean(T*²) are
    # the weighted means of the values in force at each node time
    ref_times, ref_values = np.array([0.0, 0.01, 0.02]), np.array([5.0, -3.0, 7.0])
    t = np.array([0.0, 0.005, 0.01 - 1e-12, 0.01, 0.015, 0.02, 0.5])
    w = np.array([1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0])
    at_nodes = np.array([5.0, 5.0, 5.0, -3.0, -3.0, 7.0, 7.0])
    flux_times, flux_values = np.array([0.0, 0.012]), np.array([0.9, 0.5])
    flux_at_nodes = np.array([0.9, 0.9, 0.9, 0.9, 0.5, 0.5, 0.5])
    moments = window_moments(
        t, w, np.zeros(7), ref_times, ref_values, np.zeros(7, complex), np.zeros(7), flux_times, flux_values, 0.0
    )
    # rounding: measured 0
    assert moments[1] == pytest.approx(np.average(at_nodes, weights=w), rel=1e-15, abs=0)
    assert moments[3] == pytest.approx(np.average(at_nodes**2, weights=w), rel=1e-15, abs=0)
    assert moments[5] == pytest.approx(np.average(flux_at_nodes**2, weights=w), rel=1e-15, abs=0)
