"""The PMSM's closed-loop solution is exact: every recorded segment against an own ``solve_ivp`` of the
stationary-frame model (``pmsm_reference``: the rotor-angle-dependent inductance matrix, no rotor
frame), the metrics against brute-force integration of the recorded solution, the energy balance
over the window, the shaft's mechanics, the over-current trip and the inverter's dead time and
threshold voltage against a leg-by-leg replay (``reference_models.Legs``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pmsm_reference import current, field_energy
from reference_models import Legs, phase_currents
from scipy.integrate import solve_ivp
from scipy.special import roots_legendre

import dtclab
from dtclab.model.inverter import resolve_state

BASE = {
    "machine.preset": "pmsm-2.2kW",
    "operation.speed_rpm": 750.0,
    "operation.torque_ref": 7.0,
    "output.dt": 0.0,
}
REAL = {
    "inverter.dead_time": 2e-6,
    "inverter.threshold_voltage": 0.9,
    "inverter.on_resistance": 0.025,
    "control.deadtime_compensation": True,
}
#: Runs that exercise the plant's every path: the seven-segment sequences (DTC-SVM) with the real
#: inverter's events, the duty-ratio sawtooth, single vectors at 25 µs without delay.
RUNS = {
    "svm-real": {**BASE, **REAL, "control.kind": "svm", "operation.duration": 0.004, "operation.settle": 0.002},
    "kang_sul": {**BASE, "control.kind": "kang_sul", "operation.duration": 0.006, "operation.settle": 0.003},
    "conventional": {
        **BASE,
        "control.kind": "conventional",
        "control.ts": 25e-6,
        "control.delay": 0,
        "operation.duration": 0.004,
        "operation.settle": 0.002,
    },
}


def _rhs(params, omega_e: float, theta0: float, u: complex):
    """dψ/dt = u − Rs i(ψ, θ) with θ = θ₀ + ω_e t (``pmsm_reference.current``)."""

    def f(t, y):
        i = current(params, complex(y[0], y[1]), theta0 + omega_e * t)
        return [u.real - params.Rs * i.real, u.imag - params.Rs * i.imag]

    return f


@pytest.mark.parametrize("name", sorted(RUNS))
def test_every_recorded_segment_is_the_exact_solution(name):
    """Each segment, integrated from its recorded start state (DOP853, rtol 1e-13) under its recorded
    voltage at its speed, ends in the next segment's recorded start state; the magnet's flux vector
    is ``ψ_f e^{jω_e t}`` (the d axis on α at t = 0). Measured ≤ 3e-15 of ψ_f (the bound 3e-14)."""
    res = dtclab.simulate(dtclab.load_scenario(None, RUNS[name]))
    seg, p = res.segments, res.plant
    worst = worst_m = 0.0
    for n in range(seg.size - 1):
        r = seg[n]
        w = float(r["omega_e"])
        y0 = [r["psi_s"].real, r["psi_s"].imag]
        sol = solve_ivp(
            _rhs(p, w, w * float(r["t"]), complex(r["u"])),
            (0.0, float(r["dt"])),
            y0,
            method="DOP853",
            rtol=1e-13,
            atol=1e-16,
        )
        worst = max(worst, abs(complex(*sol.y[:, -1]) - seg[n + 1]["psi_s"]))
        worst_m = max(worst_m, abs(seg[n + 1]["psi_r"] - p.psi_f * np.exp(1j * w * float(seg[n + 1]["t"]))))
    assert worst <= 3e-14 * p.psi_f, worst
    assert worst_m <= 3e-14 * p.psi_f, worst_m


def _window_integrals(res, ta: float, tb: float, points: int = 12):
    """∫ f dt over [ta, tb] for T, T², |ψ_s|, |i_s|², the input power 3/2 Re(u conj i), the copper loss
    3/2 Rs |i|² and the shaft power T ω_m: a 12-point Gauss–Legendre rule on every recorded segment,
    the states from ``Result.state_at`` (not the metrics' quadrature nodes)."""
    x, w = roots_legendre(points)
    seg, p = res.segments, res.plant
    acc = dict.fromkeys(("T", "T2", "flux", "i2", "in", "cu", "mech"), 0.0)
    for r in seg:
        lo, hi = max(float(r["t"]), ta), min(float(r["t"] + r["dt"]), tb)
        if hi <= lo:
            continue
        t = lo + (hi - lo) * (x + 1.0) / 2.0
        wt = w * (hi - lo) / 2.0
        torque, i = res.torque_at(t), res.current_at(t)
        ps, _ = res.state_at(t)
        acc["T"] += wt @ torque
        acc["T2"] += wt @ (torque * torque)
        acc["flux"] += wt @ np.abs(ps)
        acc["i2"] += wt @ (np.abs(i) ** 2)
        acc["in"] += 1.5 * wt @ (np.conj(complex(r["u"])) * i).real
        acc["cu"] += 1.5 * p.Rs * wt @ (np.abs(i) ** 2)
        acc["mech"] += wt @ torque * float(r["omega_e"]) / p.pp
    return acc


def test_metrics_and_the_energy_balance_of_a_pmsm_run():
    """Kang–Sul with the real inverter (the sawtooth, dead time, drops): the metrics equal the window
    integrals of the recorded solution (measured ≤ 6.9e-14), and the energy balance
    ``∫ 3/2 u·i = ∫ 3/2 Rs |i|² + ΔW + ∫ T ω_m`` closes with the field energy ``3/4 iᵀ L(θ) i``
    of the reference model (measured 1.7e-14 of the input)."""
    sc = dtclab.load_scenario(
        None, {**BASE, **REAL, "control.kind": "kang_sul", "operation.duration": 0.03, "operation.settle": 0.01}
    )
    res = dtclab.simulate(sc)
    m, p = res.metrics, res.plant
    ta, tb = 0.01, 0.03
    acc = _window_integrals(res, ta, tb)
    mean = acc["T"] / (tb - ta)
    # two quadratures' accumulated rounding: measured 2.9e-14, 6.9e-14, 5.5e-14
    assert m["torque_mean"] == pytest.approx(mean, rel=3e-13, abs=0)
    assert m["flux_mean"] == pytest.approx(acc["flux"] / (tb - ta), rel=3e-13, abs=0)
    assert m["current_rms"] == pytest.approx(math.sqrt(acc["i2"] / (tb - ta) / 2.0), rel=3e-13, abs=0)
    var = acc["T2"] / (tb - ta) - mean * mean
    # the brute force's T² − T̄² cancels, (T̄/σ)² ≈ 1900 times its rounding: measured 8.2e-10
    assert m["torque_std"] == pytest.approx(math.sqrt(var), rel=5e-9, abs=0)
    w = float(res.segments["omega_e"][0])
    ps = res.state_at([ta, tb])[0]
    d_w = field_energy(p, complex(ps[1]), w * tb) - field_energy(p, complex(ps[0]), w * ta)
    assert acc["in"] == pytest.approx(acc["cu"] + d_w + acc["mech"], rel=1e-13, abs=0)  # measured 1.7e-14
    assert acc["mech"] > 0.5 * acc["in"]  # a motoring drive: most of it reaches the shaft


def test_dense_output_and_the_state_between_segments():
    """``Result.current_at`` at instants inside segments agrees with ``solve_ivp`` from the segment's
    start (measured 2.9e-14 of the peak); the dense output with the current and torque of the
    reference model at the recorded flux and magnet vector (``Result.state_at``)."""
    sc = dtclab.load_scenario(None, {**RUNS["svm-real"], "output.dt": 1e-6})
    res = dtclab.simulate(sc)
    seg, p = res.segments, res.plant
    rng = np.random.default_rng(3)
    worst = 0.0
    for n in rng.choice(seg.size - 1, 40, replace=False):
        r = seg[n]
        w = float(r["omega_e"])
        tau = rng.uniform(0.0, float(r["dt"]))
        sol = solve_ivp(
            _rhs(p, w, w * float(r["t"]), complex(r["u"])),
            (0.0, tau),
            [r["psi_s"].real, r["psi_s"].imag],
            method="DOP853",
            rtol=1e-13,
            atol=1e-16,
        )
        t = float(r["t"]) + tau
        ref = current(p, complex(*sol.y[:, -1]), w * t)
        worst = max(worst, abs(res.current_at([t])[0] - ref))
    peak = np.max(np.abs(res.dense.i_s))
    assert worst <= 1e-13 * peak, worst / peak
    # the dense grid is the solution at its instants: the reference model's current of the state
    # there, ``i = L(θ)⁻¹(ψ_s − ψ_m)`` with θ the magnet vector's angle, and ``T = 1.5 pp Im(conj(ψ_s) i)``
    # (measured 2.7e-14 of the peak — ψ_s − ψ_m cancels digits — and 2.4e-15 of T_nom)
    ps, pm = res.state_at(res.dense.t)
    i_ref = np.array([current(p, complex(x), math.atan2(y.imag, y.real)) for x, y in zip(ps, pm)])
    t_ref = 1.5 * p.pp * (np.conj(ps) * i_ref).imag
    assert np.max(np.abs(res.dense.i_s - i_ref)) <= 1e-13 * peak
    assert np.max(np.abs(res.dense.torque - t_ref)) <= 2e-14 * p.T_nom


def test_mechanics_against_solve_ivp():
    """A PMSM accelerating against a load (conventional DTC, the speed free): the speed, the rotor
    angle and the stator flux against a ``solve_ivp`` of the whole drive, ``(ψ_sα, ψ_sβ, θ, ω_m)``
    under the recorded voltages, θ' = pp ω_m, J ω_m' = T − T_L − B ω_m. The engine's
    predictor–corrector (:mod:`dtclab.model.mechanics`, the electrical step exact at the segment's
    mid speed, the rotor angle advanced with it) leaves after 50 ms 7.4e-6 of the speed, 3.1e-5 rad
    of the angle and 9e-6 Wb of the flux (2.3e-6, 1.9e-5 rad, 5.9e-6 Wb at half the period); the
    bounds are 3× those."""
    sc = dtclab.load_scenario(
        None,
        {
            **BASE,
            "control.kind": "conventional",
            "operation.mechanics": True,
            "operation.load_torque": 4.0,
            "operation.speed_rpm": 300.0,
            "operation.duration": 0.05,
            "operation.settle": 0.04,
        },
    )
    res = dtclab.simulate(sc)
    p, seg = res.plant, res.segments

    def f(_t, y, u):
        ps = complex(y[0], y[1])
        i = current(p, ps, y[2])
        d = u - p.Rs * i
        torque = 1.5 * p.pp * (np.conj(ps) * i).imag
        return [d.real, d.imag, p.pp * y[3], (torque - 4.0 - p.B * y[3]) / p.J]

    y = [seg["psi_s"][0].real, seg["psi_s"][0].imag, 0.0, 300.0 * math.pi / 30.0]
    for r in seg:
        y = solve_ivp(f, (0.0, float(r["dt"])), y, args=(complex(r["u"]),), method="DOP853", rtol=1e-12, atol=1e-13).y[
            :, -1
        ]
    assert abs(y[3] - res.final_speed) <= 2.2e-5 * abs(y[3])
    end = seg[-1]
    ps, pm = res.state_at([end["t"] + end["dt"]])
    theta = np.angle(pm[0])  # arg ψ_m: the electrical angle
    assert abs(np.angle(np.exp(1j * (theta - y[2])))) <= 1e-4
    assert abs(ps[0] - complex(y[0], y[1])) <= 3e-5
    assert res.final_speed > 300.0 * math.pi / 30.0 * 1.2  # the shaft did accelerate


def test_the_over_current_trip_of_a_pmsm():
    """A torque step far beyond the machine's rating with ``inverter.current_limit = 12 A``: the run
    ends where a phase current reaches the limit — on the recorded solution (its last state) and
    against a ``solve_ivp`` of the same voltages with the crossing as an event (measured 0: the same
    double; the bound 1e-13, as solve_ivp's rtol 1e-12 may move its root)."""
    sc = dtclab.load_scenario(
        None,
        {
            **BASE,
            "control.kind": "conventional",
            "operation.duration": 0.02,
            "operation.settle": 0.005,
            "operation.torque_steps": [[0.01, 40.0]],
            "inverter.current_limit": 12.0,
        },
    )
    res = dtclab.simulate(sc)
    trip = res.trip
    assert trip is not None and trip.time > 0.01 and res.end_time == trip.time
    assert abs(trip.current) == pytest.approx(12.0, rel=1e-14, abs=0)  # rounding: measured 8.9e-16
    grid = np.linspace(0.0, trip.time, 100_001)[:-1]
    assert np.max(np.abs(np.stack(phase_currents(res.current_at(grid))))) < 12.0
    assert not res.metrics["valid"] and res.metrics["invalid_reason"].startswith("over-current trip")
    p, seg = res.plant, res.segments
    found = None
    for r in seg:
        w_e, t0 = float(r["omega_e"]), float(r["t"])
        events = []
        for x in range(3):
            for sign in (1.0, -1.0):

                def hit(t, y, x=x, sign=sign, w_e=w_e, t0=t0):
                    return sign * phase_currents(current(p, complex(y[0], y[1]), w_e * (t0 + t)))[x] - 12.0

                hit.terminal = True
                hit.direction = 1.0
                events.append(hit)
        sol = solve_ivp(
            _rhs(p, w_e, w_e * t0, complex(r["u"])),
            (0.0, 2.0 * float(r["dt"]) if r is seg[-1] else float(r["dt"])),
            [r["psi_s"].real, r["psi_s"].imag],
            method="DOP853",
            rtol=1e-12,
            atol=1e-15,
            events=events,
        )
        hits = [e[0] for e in sol.t_events if e.size]
        if hits:
            found = t0 + min(hits)
            break
    assert found == pytest.approx(trip.time, rel=1e-13, abs=0)


def _commands(res):
    """The command instants and states of the executed plans (each plan segment a command, zero
    vectors resolved from the command before, as the inverter does)."""
    ts = res.scenario.control.ts
    out, prev = [], 0
    for k in range(res.log.size):
        plan = res.plans[k]
        t = k * ts
        for j in range(int(plan["n"])):
            d = float(plan["dur"][j])
            if d > 0.0:
                prev = int(resolve_state(int(plan["vec"][j]), prev))
                out.append((t, prev))
                t += d
    return out


def test_dead_time_and_threshold_on_a_pmsm_match_the_leg_by_leg_replay():
    """DTC-SVM with 2 µs dead time and 0.9 V threshold on the PMSM: the commands it issued, replayed
    through three independent legs (``reference_models.Legs``, their blanking and current signs
    taken from the reference model's current at every event) and the stationary-frame PMSM model
    (DOP853, rtol 1e-12), give the engine's current (measured 1.8e-13 of the peak) and, piece by
    piece, its applied voltage."""
    sc = dtclab.load_scenario(None, RUNS["svm-real"])
    res = dtclab.simulate(sc)
    p = res.plant
    w = float(res.segments["omega_e"][0])
    commands = _commands(res)
    legs = Legs(sc.inverter.vdc, sc.inverter.dead_time, sc.inverter.threshold_voltage)
    y = np.array([res.segments["psi_s"][0].real, res.segments["psi_s"][0].imag])
    t, c, t_stop = 0.0, 0, res.end_time
    worst = worst_u = 0.0
    seg = res.segments
    while t < t_stop - 1e-15:
        i_s = current(p, complex(y[0], y[1]), w * t)
        if t in legs.until:
            legs.blank_end(t, i_s)
        while c < len(commands) and commands[c][0] <= t + 1e-15:
            legs.command(t, commands[c][1], i_s)
            c += 1
        t_next = min(commands[c][0] if c < len(commands) else math.inf, legs.next_end(t), t_stop)
        u = legs.voltage(t)
        k = int(np.searchsorted(seg["t"], t + 1e-12, side="right")) - 1
        worst_u = max(worst_u, abs(complex(seg["u"][k]) - u))
        y = solve_ivp(_rhs(p, w, w * t, u), (0.0, t_next - t), y, method="DOP853", rtol=1e-12, atol=1e-15).y[:, -1]
        t = t_next
        worst = max(worst, abs(current(p, complex(y[0], y[1]), w * t) - res.current_at([min(t, t_stop)])[0]))
    peak = np.max(np.abs(res.current_at(np.linspace(0.0, t_stop, 2001))))
    assert worst <= 1e-12 * peak, worst / peak
    assert worst_u <= 4e-15 * sc.inverter.vdc, worst_u
    # the dead time acted: some pieces carry a blanked leg's voltage, not the commanded state's
    from dtclab.model.inverter import state_voltage

    commanded = np.array([state_voltage(int(s), sc.inverter.vdc) for s in seg["state"]])
    assert np.sum(np.abs(seg["u"] - commanded) > 0.5 * sc.inverter.threshold_voltage) > 100
