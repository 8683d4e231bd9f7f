"""Per-device conduction and switching (dtclab.model.devicelosses) against independent computations.

* Against solve_ivp: closed-loop runs with dead time replayed through the reference legs of
  tests/reference_models.py (the dead-time convention leg by leg, integrated with solve_ivp); every piece split
  at the phase currents' zero crossings (brentq) and integrated with 8-point Gauss–Legendre; the
  device of each part from the leg's state and the current's sign (the inverter-devices convention), written here
  from the table, not from dtclab's code; the commutations' devices and energies likewise.
* Against the analytic mean losses of sinusoidal-reference PWM: open-loop centred space-vector
  modulation built here (sector, on-times, the 7-piece sequence) and propagated exactly, compared
  with the local-average loss integrals of the modulation (derived in ``_analytic``), which reduce
  to the classic closed forms for sine-triangle PWM (checked).
"""

from __future__ import annotations

import cmath
import math
from dataclasses import replace

import numpy as np
import pytest
from reference_models import Legs, phase_currents, replay
from scipy.integrate import quad
from scipy.optimize import brentq
from scipy.special import roots_legendre
from test_converter import commands_of, start_currents

import dtclab
from dtclab.common.records import SEGMENT_DTYPE
from dtclab.engine.trajectory import GAUSS_W, GAUSS_X, gauss_nodes
from dtclab.model.devicelosses import N_DEVICES, device_integrals
from dtclab.model.devices import library_device
from dtclab.model.propagation import propagate, stator_current
from dtclab.model.steady import steady_state
from dtclab.model.thermal import CONDUCTION, SWITCHING, junction_temperatures

A = cmath.exp(2j * math.pi / 3)


def _no_temperature(name: str):
    """A library part with its 25 °C values at every temperature (the loss integrals alone)."""
    return replace(library_device(name), t_hot=None, hot={})


# -- the reference: devices from the inverter-devices convention ---------------------------------


class TrackingLegs(Legs):
    """The reference legs, also telling which legs are blanked."""

    def blanked(self, t):
        return [self.until[x] > t for x in range(3)]


def _device(leg: int, cmd: int, blanked: bool, positive: bool, mosfet: bool) -> int:
    """4·leg + 2·lower + diode (the inverter-devices convention)."""
    if blanked:
        return 4 * leg + (3 if positive else 1)  # the lower diode takes i > 0, the upper i < 0
    if cmd == 1:
        return 4 * leg + (0 if positive or mosfet else 1)
    return 4 * leg + (2 if (not positive) or mosfet else 3)


def _run(kind: str, speed: float, dead_time: float = 2e-6):
    sc = dtclab.load_scenario(
        None,
        {
            "control.kind": kind,
            "control.ts": 100e-6,
            "operation.speed_rpm": speed,
            "operation.duration": 0.02,
            "operation.settle": 0.01,
            "output.dt": 0.0,
            "inverter.dead_time": dead_time,
            "inverter.threshold_voltage": 0.9,
            "inverter.on_resistance": 0.025,
        },
    )
    return sc, dtclab.simulate(sc)


def _reference(sc, res, mosfet: bool):
    """Per device ``∫|i|``, ``∫i²`` over the window, and the commutations (time, leg, direction,
    current, step), from solve_ivp through the reference legs."""
    ts = sc.control.ts
    plans = [[(int(p["vec"][j]), float(p["dur"][j])) for j in range(int(p["n"]))] for p in res.plans[: sc.n_periods]]
    inv = sc.inverter
    legs = TrackingLegs(inv.vdc, inv.dead_time, inv.threshold_voltage)
    i_s0, i_r0 = start_currents(res)
    pieces, _ = replay(
        res.plant,
        sc.operation.speed_rpm * 2 * math.pi / 60,
        commands_of(plans, ts),
        sc.operation.duration,
        legs,
        i_s0,
        i_r0,
    )
    # replay() calls legs.q(t) once per piece, in order: rebuild the blanked flags the same way
    t_a, t_b = sc.operation.settle, sc.operation.duration
    x8, w8 = roots_legendre(8)
    integrals = np.zeros((N_DEVICES, 2))
    legs2 = TrackingLegs(inv.vdc, inv.dead_time, inv.threshold_voltage)
    cmds = commands_of(plans, ts)
    c = 0
    events = []
    prev_q = None
    for t0, t1, _u, q, _sgn, sol in pieces:
        i_now = complex(*sol(t0)[:2])
        if t0 in legs2.until:
            legs2.blank_end(t0, i_now)
        while c < len(cmds) and cmds[c][0] <= t0:
            legs2.command(t0, cmds[c][1], i_now)
            c += 1
        blanked = legs2.blanked(t0)
        cmd = legs2.cmd
        assert legs2.q(t0) == q  # the same legs

        def phase(t, leg, sol=sol):
            return phase_currents(complex(*sol(t)[:2]))[leg]

        if prev_q is not None and t_a <= t0 < t_b:
            i_abc = phase_currents(i_now)
            for leg in range(3):
                if q[leg] != prev_q[leg]:
                    events.append((t0, leg, 1 if q[leg] > prev_q[leg] else -1, i_abc[leg], abs(q[leg] - prev_q[leg])))
        prev_q = q
        a, b = max(t0, t_a), min(t1, t_b)
        if b <= a:
            continue
        for leg in range(3):
            grid = np.linspace(a, b, 9)
            vals = [phase(t, leg) for t in grid]
            cuts = [a]
            for g0, g1, v0, v1 in zip(grid, grid[1:], vals, vals[1:]):
                if v0 * v1 < 0:
                    cuts.append(brentq(phase, g0, g1, args=(leg,), xtol=1e-18, rtol=1e-15))
            cuts.append(b)
            for c0, c1 in zip(cuts, cuts[1:]):
                i_x = np.array([phase(t, leg) for t in c0 + 0.5 * (c1 - c0) * (x8 + 1)])
                d = _device(leg, cmd[leg], blanked[leg], float(np.mean(i_x)) > 0, mosfet)
                integrals[d, 0] += 0.5 * (c1 - c0) * w8 @ np.abs(i_x)
                integrals[d, 1] += 0.5 * (c1 - c0) * w8 @ (i_x * i_x)
    return integrals, events


def _engine_integrals(sc, res):
    m = res.plant.model()
    t_a, t_b = sc.operation.settle, sc.operation.duration
    t, w, _, _, _, i_s = gauss_nodes(m, res.segments, t_a, t_b, GAUSS_X, GAUSS_W)
    return device_integrals(m, res.segments, t_a, t_b, sc.inverter.dead_time, t, w, i_s)


def _per_device(ints, mosfet: bool):
    """∫|i| and ∫i² per device from the window integrals, assigned with the reference's table."""
    _, modes, cond, _ = ints
    out = np.zeros((N_DEVICES, 2))
    for j in range(modes.shape[0]):
        for x in range(3):
            md = modes[j, x]
            for positive, (ca, cs) in ((True, (0, 2)), (False, (1, 3))):
                d = _device(x, 1 if md == 0 else 0, md == 2, positive, mosfet)
                out[d, 0] += cond[j, x, ca]
                out[d, 1] += cond[j, x, cs]
    return out


CASES = [("conventional", 700.0), ("svm", 100.0), ("shyu", 1300.0)]


@pytest.mark.slow
@pytest.mark.parametrize("kind, speed", CASES)
@pytest.mark.parametrize("mosfet", [False, True])
def test_conduction_integrals_per_device_equal_solve_ivp(kind, speed, mosfet):
    sc, res = _run(kind, speed)
    ref, _ = _reference(sc, res, mosfet)
    got = _per_device(_engine_integrals(sc, res), mosfet)
    scale = ref.max(axis=0)
    assert np.count_nonzero(ref[:, 0]) >= 6
    # measured within 2.6e-12 of the largest device's integral (SVM at 100 rpm; 3.6e-14 conventional,
    # 7.3e-13 Shyu) and 1.4e-9 of each device's own (SVM's smallest; 4.7e-13 conventional, 5.1e-12
    # Shyu): the crossings located on the exact solution, against solve_ivp at rtol 1e-12
    np.testing.assert_allclose(got, ref, rtol=0, atol=3e-11 * scale.max())
    for d in range(N_DEVICES):
        for k in range(2):
            assert got[d, k] == pytest.approx(ref[d, k], rel=1e-8, abs=1e-12 * scale[k])


@pytest.mark.slow
@pytest.mark.parametrize("kind, speed", CASES)
def test_switching_energies_per_device_equal_the_reference_commutations(kind, speed):
    """Every pole change of the reference legs with the devices of the inverter-devices convention and the energies
    E(|i|)·(Vdc/v_ref)^k_v at the reference's current there."""
    sc, res = _run(kind, speed)
    _, events = _reference(sc, res, False)
    dev = _no_temperature("stgw40h120df2")
    scale = (sc.inverter.vdc / dev.v_ref) ** dev.k_v

    def energy(coef, i):
        return (coef[0] + coef[1] * abs(i) + coef[2] * i * i) * scale

    ref = np.zeros(N_DEVICES)
    hard_on = hard_off = 0
    for _t, leg, direction, i_x, step in events:
        if direction > 0 and i_x >= 0:  # upper transistor on against the lower diode
            ref[4 * leg] += step * energy(dev.e_on, i_x)
            ref[4 * leg + 3] += step * energy(dev.e_rr, i_x)
            hard_on += 1
        elif direction > 0:
            ref[4 * leg + 2] += step * energy(dev.e_off, i_x)
            hard_off += 1
        elif i_x > 0:
            ref[4 * leg] += step * energy(dev.e_off, i_x)
            hard_off += 1
        else:
            ref[4 * leg + 2] += step * energy(dev.e_on, i_x)
            ref[4 * leg + 1] += step * energy(dev.e_rr, i_x)
            hard_on += 1
    assert hard_on > 10 and hard_off > 10  # both kinds of commutation occur
    ints = _engine_integrals(sc, res)
    jt = junction_temperatures(
        res.segments, sc.operation.settle, sc.operation.duration, ints, dev, sc.control.ts, 40.0, start="cold"
    )
    # measured 1.5e-13 – 6.7e-12 of each device's energy, 4e-10 on SVM's smallest (within 1e-12 of the
    # largest): the currents of solve_ivp at rtol 1e-12
    np.testing.assert_allclose(jt.energy[:, SWITCHING], ref, rtol=1e-10, atol=1e-12 * ref.max())


# -- open-loop space-vector modulation against the analytic mean losses ------------------------


def _svm_plan(vs: complex, vdc: float, ts: float):
    """The centred seven-piece sequence for the volt-seconds ``vs`` over ``ts`` (written here:
    sector n of ((n−1)π/3, nπ/3], on-times from t_n u_n + t_{n+1} u_{n+1} = vs)."""
    ang = cmath.phase(vs) % (2 * math.pi)
    n = min(int(ang // (math.pi / 3)), 5) + 1
    un = 2 / 3 * vdc * cmath.exp(1j * (n - 1) * math.pi / 3)
    um = 2 / 3 * vdc * cmath.exp(1j * n * math.pi / 3)
    det = (un.conjugate() * um).imag
    tn = (vs.conjugate() * um).imag / det
    tm = (un.conjugate() * vs).imag / det
    states = [0b100, 0b110, 0b010, 0b011, 0b001, 0b101]  # u_1 … u_6
    sa, sb = states[n - 1], states[n % 6]
    odd, even = (sa, sb) if bin(sa).count("1") == 1 else (sb, sa)
    ta, tb = (tn, tm) if odd == sa else (tm, tn)
    t0 = ts - tn - tm
    assert t0 > 0
    return [(0, t0 / 4), (odd, ta / 2), (even, tb / 2), (7, t0 / 2), (even, tb / 2), (odd, ta / 2), (0, t0 / 4)]


def _svm_segments(machine, speed_rpm: float, torque: float, psi: float, vdc: float, ts: float, periods: int):
    """Open-loop centred SVM of the steady-state voltage of ``(ψ_s, T, n)``, propagated exactly."""
    omega_e = machine.pp * speed_rpm * 2 * math.pi / 60
    ps, pr, w1 = steady_state(machine, psi, torque, omega_e)
    m = machine.model()
    u_ref = 1j * w1 * ps + machine.Rs * stator_current(m, ps, pr)  # u = jω₁ψ_s + Rs i_s at t = 0
    rows = []
    t = 0.0
    for k in range(periods):
        vs = u_ref * cmath.exp(1j * w1 * k * ts) * (cmath.exp(1j * w1 * ts) - 1) / (1j * w1)  # ∫u dt
        tk = k * ts
        for state, dt in _svm_plan(vs, vdc, ts):
            if dt <= 0:
                continue
            sa, sb, sc_ = (state >> 2) & 1, (state >> 1) & 1, state & 1
            u = 2 / 3 * vdc * (sa + A * sb + A * A * sc_)
            rows.append((tk + (t - tk), dt, state, vdc, omega_e, u, ps, pr))
            ps, pr = propagate(m, omega_e, ps, pr, u, dt)
            t += dt
        t = (k + 1) * ts
    seg = np.array(rows, dtype=SEGMENT_DTYPE)
    return seg, u_ref, w1


def _analytic(v_amp, vdc, i_amp, phi, dev, fc, sine_triangle=False):
    """Mean losses per device of a two-level leg under carrier PWM with the local-average model
    (carrier ≫ fundamental, current ripple left out): duty ``d(θ) = 1/2 + v*(θ)/Vdc`` with the phase
    reference ``v*(θ) = V cos θ + v_zs(θ)``, ``v_zs = −(max + min)/2`` of the three references
    (centred space-vector modulation; 0 for sine-triangle PWM), current ``Î cos(θ − φ)``. The upper
    transistor conducts ``d·i⁺``, the lower diode ``(1 − d)·i⁺`` (and mirrored for ``i < 0``); each
    carrier period switches the leg once on and once off at the local current. Returns per device
    ``(P_cond,T, P_sw,T, P_cond,D, P_rr,D)`` [W] (the six transistors and the six diodes alike)."""
    scale = (vdc / dev.v_ref) ** dev.k_v

    def duty(th):
        refs = [v_amp * math.cos(th - 2 * math.pi * x / 3) for x in range(3)]
        zs = 0.0 if sine_triangle else -(max(refs) + min(refs)) / 2
        return 0.5 + (refs[0] + zs) / vdc

    def energy(coef, i):
        return (coef[0] + coef[1] * i + coef[2] * i * i) * scale

    lo, hi = phi - math.pi / 2, phi + math.pi / 2  # the half period with i > 0
    knots = sorted({lo, hi, *[k * math.pi / 3 for k in range(-6, 7) if lo < k * math.pi / 3 < hi]})
    # (the zero sequence has kinks every 60°: integrate piece by piece)

    def mean(f):
        return sum(quad(f, a, b, epsabs=0, epsrel=1e-13, limit=200)[0] for a, b in zip(knots, knots[1:])) / (
            2 * math.pi
        )

    def cur(th):
        return i_amp * math.cos(th - phi)

    p_t = mean(lambda th: duty(th) * (dev.v_t0 * cur(th) + dev.r_t * cur(th) ** 2))
    p_d = mean(lambda th: (1 - duty(th)) * (dev.v_d0 * cur(th) + dev.r_d * cur(th) ** 2))
    p_sw = fc * mean(lambda th: energy(dev.e_on, cur(th)) + energy(dev.e_off, cur(th)))
    p_rr = fc * mean(lambda th: energy(dev.e_rr, cur(th)))
    return p_t, p_sw, p_d, p_rr


def test_the_local_average_integrals_are_the_classic_sine_triangle_formulas():
    """With no zero sequence the integrals of ``_analytic`` are the textbook closed forms
    (e.g. Bierhoff & Fuchs, PESC 2004, eqs. for the two-level VSI with sinusoidal PWM):
    ``P_T = v_t0 Î (1/(2π) + M cos φ/8) + r_t Î² (1/8 + M cos φ/(3π))``,
    ``P_D = v_d0 Î (1/(2π) − M cos φ/8) + r_d Î² (1/8 − M cos φ/(3π))``, ``M = V/(Vdc/2)``."""
    dev = _no_temperature("stgw40h120df2")
    for v_amp, i_amp, phi in ((150.0, 20.0, 0.4), (250.0, 12.0, -1.1), (60.0, 30.0, 2.5)):
        mm = v_amp / 270.0
        p_t, _, p_d, _ = _analytic(v_amp, 540.0, i_amp, phi, dev, 1.0, sine_triangle=True)
        c = math.cos(phi)
        assert p_t == pytest.approx(
            dev.v_t0 * i_amp * (1 / (2 * math.pi) + mm * c / 8) + dev.r_t * i_amp**2 * (1 / 8 + mm * c / (3 * math.pi)),
            rel=1e-13,  # quad's epsrel (measured 0 and 3.7e-16)
            abs=0,
        )
        assert p_d == pytest.approx(
            dev.v_d0 * i_amp * (1 / (2 * math.pi) - mm * c / 8) + dev.r_d * i_amp**2 * (1 / 8 - mm * c / (3 * math.pi)),
            rel=1e-13,
            abs=0,
        )


@pytest.mark.parametrize(
    "speed, torque",
    [(1000.0, 25.0), (300.0, 30.0), (1300.0, -20.0)],  # motoring, low modulation, generating
)
def test_open_loop_svm_losses_equal_the_analytic_mean_losses(speed, torque):
    machine = dtclab.machine_preset("kaboli2008")
    vdc, ts = 540.0, 50e-6
    seg, u_ref, w1 = _svm_segments(machine, speed, torque, 0.65, vdc, ts, periods=int(0.3 / 50e-6))
    m = machine.model()
    period = 2 * math.pi / w1
    t_b = seg[-1]["t"] + seg[-1]["dt"]
    t_a = t_b - period * math.floor((t_b - 0.1) / period)  # whole electrical periods after 0.1 s
    t, w, _, _, _, i_s = gauss_nodes(m, seg, t_a, t_b, GAUSS_X, GAUSS_W)
    i1 = np.sum(w * i_s * np.exp(-1j * w1 * t)) / np.sum(w)  # the current fundamental I₁ e^{jω₁t}
    phi = cmath.phase(u_ref / i1)
    dev = _no_temperature("stgw40h120df2")
    ints = device_integrals(m, seg, t_a, t_b, 0.0, t, w, i_s)
    jt = junction_temperatures(seg, t_a, t_b, ints, dev, ts, 40.0, start="cold")
    window = t_b - t_a
    transistors = jt.energy[[0, 2, 4, 6, 8, 10]].sum(axis=0) / window
    diodes = jt.energy[[1, 3, 5, 7, 9, 11]].sum(axis=0) / window
    p_t, p_sw, p_d, p_rr = _analytic(abs(u_ref), vdc, abs(i1), phi, dev, 1.0 / ts)
    got = (transistors[CONDUCTION], transistors[SWITCHING], diodes[CONDUCTION], diodes[SWITCHING])
    want = (6 * p_t, 6 * p_sw, 6 * p_d, 6 * p_rr)
    # measured (M = 0.54, 0.19, 0.63; cos φ = 0.71, 0.77, −0.62): the transistors' conduction within
    # 6e-5, the diodes' within 8.5e-6 (the current ripple), the transistors' switching within 0.22 %,
    # the diodes' recovery −0.6 … −1.6 % (E_rr is taken at the turn-on edges only, where the ripple
    # does not cancel as between E_on and E_off)
    for g, e, tol in zip(got, want, (5e-4, 0.02, 5e-5, 0.02)):
        assert g == pytest.approx(e, rel=tol)
