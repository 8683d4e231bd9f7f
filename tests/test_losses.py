"""The inverter-loss metrics against independent computations.

* Switching loss, ideal inverter: the recorded switching sequence re-integrated with solve_ivp (the
  circuit written in currents, tests/reference_models.py), the phase currents from the three-phase
  definition solved as a linear system, the commutations read bit by bit from the states.
* Switching loss with dead time: the reference legs of tests/reference_models.py (docs/theory/inverter.md,
  leg by leg) driven by the run's commands and integrated with solve_ivp; a commutation is where a
  leg's pole state changes, its current the reference's at that instant.
* Conduction loss: the same solve_ivp reference, split at every zero crossing of a phase current
  and integrated with 8-point Gauss–Legendre per piece; and the energy balance (DC-link energy =
  device losses + copper losses + mechanical work + change of magnetic energy) over the window.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference_models import Legs, current_ode, magnetic_energy, phase_currents, pole_pieces, replay
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.special import roots_legendre
from test_converter import commands_of, start_currents

import dtclab
from dtclab.model.losses import E_SW_DEFAULT, NODE_OVERSHOOT, R_ON_CLASS, V_TH_CLASS, _abs_quadratic

A = np.exp(2j * np.pi / 3)
#: Rows: Re and Im of 2/3 (x_a + a x_b + a² x_c), and x_a + x_b + x_c = 0.
CLARKE = np.array([[2 / 3 * c.real for c in (1, A, A * A)], [2 / 3 * c.imag for c in (1, A, A * A)], [1.0, 1.0, 1.0]])


def _phases(i_s: complex) -> np.ndarray:
    return np.linalg.solve(CLARKE, [i_s.real, i_s.imag, 0.0])


def _voltage(state: int, vdc: float) -> complex:
    sa, sb, sc = (int(b) for b in format(state, "03b"))
    return 2 / 3 * vdc * (sa + A * sb + A * A * sc)


def _reference_loss(res, e_sw: float) -> tuple[float, int]:
    """Switching loss [W] and commutations of the window, from the states and times the run
    applied, integrated independently."""
    p, seg, sc = res.plant, res.segments, res.scenario
    Ls, Lr, Lm, s = p.Ls, p.Lr, p.Lm, p.sigma
    psi_s, psi_r = seg[0]["psi_s"], seg[0]["psi_r"]
    i_s = (psi_s - Lm / Lr * psi_r) / (s * Ls)
    i_r = (psi_r - Lm / Ls * psi_s) / (s * Lr)
    y = np.array([i_s.real, i_s.imag, i_r.real, i_r.imag])
    t_a, t_b = sc.operation.settle, sc.operation.duration
    energy, count = 0.0, 0
    for k in range(len(seg)):
        r = seg[k]
        if k > 0 and t_a <= r["t"] < t_b:
            before = [int(b) for b in format(int(seg[k - 1]["state"]), "03b")]
            after = [int(b) for b in format(int(r["state"]), "03b")]
            phases = _phases(complex(y[0], y[1]))
            for leg in range(3):
                if before[leg] != after[leg]:
                    energy += e_sw * r["vdc"] * abs(phases[leg])
                    count += 1
        sol = solve_ivp(
            current_ode(p, r["omega_e"], _voltage(int(r["state"]), r["vdc"])),
            (0.0, r["dt"]),
            y,
            method="DOP853",
            rtol=1e-12,
            atol=1e-12,
        )
        y = sol.y[:, -1]
    return energy / (t_b - t_a), count


@pytest.mark.parametrize(
    "kind, speed", [("conventional", 1300.0), ("shyu", 700.0), ("predictive", 700.0), ("kang_sul", 100.0)]
)
def test_switching_loss_equals_the_independent_integration(kind, speed):
    sc = dtclab.load_scenario(
        None,
        {
            "control.kind": kind,
            "operation.speed_rpm": speed,
            "operation.duration": 0.02,
            "operation.settle": 0.01,
            "output.dt": 0.0,
            "control.delay": 0 if kind == "shyu" else 1,
        },
    )
    res = dtclab.simulate(sc)
    ref, count = _reference_loss(res, sc.inverter.e_sw)
    window = sc.operation.duration - sc.operation.settle
    assert count == round(res.metrics["switching_frequency_hz"] * 6 * window) > 20  # the same commutations
    # measured agreement 6.1e-14 – 3.2e-13 (solve_ivp at rtol 1e-12 across every segment)
    assert res.metrics["switching_loss_w"] == pytest.approx(ref, rel=1.5e-12, abs=0)
    assert ref > 0.1


def test_switching_loss_scales_with_the_coefficient_and_is_zero_without_it():
    base = {"operation.duration": 0.02, "operation.settle": 0.01, "output.dt": 0.0}
    default = dtclab.simulate(dtclab.load_scenario(None, base)).metrics
    double = dtclab.simulate(dtclab.load_scenario(None, {**base, "inverter.e_sw": 2 * E_SW_DEFAULT})).metrics
    zero = dtclab.simulate(dtclab.load_scenario(None, {**base, "inverter.e_sw": 0.0})).metrics
    # rounding: measured 0 (a doubled coefficient doubles every term exactly)
    assert double["switching_loss_w"] == pytest.approx(2 * default["switching_loss_w"], rel=1e-15, abs=0)
    assert zero["switching_loss_w"] == 0.0
    changed = ("switching_loss_w", "inverter_loss_w")
    assert {k: v for k, v in zero.items() if k not in changed} == {k: v for k, v in default.items() if k not in changed}
    # the ideal inverter conducts without loss: the total is the switching loss
    assert default["conduction_loss_w"] == 0.0 and default["inverter_loss_w"] == default["switching_loss_w"]


def test_default_coefficient_is_the_datasheet_energy_per_commutation():
    # Bourns BIDNW30N60H3: E_ts = 2.3 mJ at 400 V, 30 A; one switching cycle = two commutations
    assert E_SW_DEFAULT == pytest.approx(2.3e-3 / (2 * 400 * 30), rel=1e-15, abs=0)  # rounding: measured 0
    assert dtclab.load_scenario(None).inverter.e_sw == E_SW_DEFAULT


# -- with a device model: dead time, threshold voltage, on-resistance ------------------------------

TS = 100e-6
DEVICE = {"inverter.dead_time": 2e-6, "inverter.threshold_voltage": V_TH_CLASS, "inverter.on_resistance": R_ON_CLASS}
CASES = [("conventional", 700.0), ("shyu", 1300.0), ("svm", 100.0), ("mptc", 700.0)]


def _device_run(kind: str, speed: float, **over):
    sc = dtclab.load_scenario(
        None,
        {
            "control.kind": kind,
            "control.ts": TS,
            "operation.speed_rpm": speed,
            "operation.duration": 0.02,
            "operation.settle": 0.01,
            "output.dt": 0.0,
            **DEVICE,
            **over,
        },
    )
    return sc, dtclab.simulate(sc)


def _commands(res, sc):
    plans = [[(int(p["vec"][j]), float(p["dur"][j])) for j in range(int(p["n"]))] for p in res.plans[: sc.n_periods]]
    return commands_of(plans, TS)


def _replay(sc, res):
    """The run's commands through the reference legs, integrated with solve_ivp (DOP853, rtol 1e-12)."""
    inv = sc.inverter
    legs = Legs(inv.vdc, inv.dead_time, inv.threshold_voltage)
    i_s0, i_r0 = start_currents(res)
    pieces, _ = replay(
        res.plant,
        sc.operation.speed_rpm * 2 * math.pi / 60,
        _commands(res, sc),
        sc.operation.duration,
        legs,
        i_s0,
        i_r0,
    )
    return pieces


def _phase(sol, t: float, leg: int) -> float:
    y = sol(t)
    return phase_currents(complex(y[0], y[1]))[leg]


def _reference_conduction(pieces, t_a: float, t_b: float, v_th: float, r_on: float) -> float:
    """∫ Σ_x (v_th·|i_x| + R_on·i_x²) dt over [t_a, t_b] of the reference solution, every piece split
    at the zero crossings of each phase current (brentq), 8-point Gauss–Legendre on each part [J]."""
    x, w = roots_legendre(8)
    energy = 0.0
    for t0, t1, _, _, _, sol in pieces:
        a, b = max(t0, t_a), min(t1, t_b)
        if b <= a:
            continue
        for leg in range(3):
            grid = np.linspace(a, b, 9)
            vals = [_phase(sol, t, leg) for t in grid]
            cuts = (
                [a]
                + [
                    brentq(lambda t: _phase(sol, t, leg), g0, g1, xtol=1e-18, rtol=1e-15)  # noqa: B023
                    for g0, g1, v0, v1 in zip(grid, grid[1:], vals, vals[1:])
                    if v0 * v1 < 0
                ]
                + [b]
            )
            for c0, c1 in zip(cuts, cuts[1:]):
                i_x = np.array([_phase(sol, t, leg) for t in c0 + 0.5 * (c1 - c0) * (x + 1)])
                energy += 0.5 * (c1 - c0) * w @ (v_th * np.abs(i_x) + r_on * i_x * i_x)
    return energy


@pytest.mark.slow
@pytest.mark.parametrize("kind, speed", CASES)
def test_conduction_loss_equals_solve_ivp_split_at_the_zero_crossings(kind, speed):
    sc, res = _device_run(kind, speed)
    window = sc.operation.duration - sc.operation.settle
    ref = (
        _reference_conduction(_replay(sc, res), sc.operation.settle, sc.operation.duration, V_TH_CLASS, R_ON_CLASS)
        / window
    )
    # measured 3.4e-14 – 5.1e-10 (the metrics' quadrature; the plain Gauss sum of |i_x| was off by 1e-4)
    assert res.metrics["conduction_loss_w"] == pytest.approx(ref, rel=2.5e-9, abs=0)
    assert res.metrics["inverter_loss_w"] == res.metrics["switching_loss_w"] + res.metrics["conduction_loss_w"]
    assert ref > 5.0


@pytest.mark.parametrize("kind, speed", CASES)
def test_switching_loss_with_dead_time_is_taken_where_the_pole_changes(kind, speed):
    """With dead time a blanked leg's pole changes at the command when its diode's state is the new
    command (hard turn-off), else at the end of blanking (hard turn-on): each commutation's energy
    e_sw·|i_x|·Vdc with the reference's current there."""
    sc, res = _device_run(kind, speed)
    t_a, t_b = sc.operation.settle, sc.operation.duration
    pieces = _replay(sc, res)
    energy, at_command, at_blank_end = 0.0, 0, 0
    commands = {t for t, _ in _commands(res, sc)}
    for prev, cur in zip(pieces, pieces[1:]):
        t = cur[0]
        if not t_a <= t < t_b:
            continue
        i_abc = phase_currents(complex(*cur[5](t)[:2]))
        for leg in range(3):
            dq = abs(cur[3][leg] - prev[3][leg])
            if dq:
                energy += sc.inverter.e_sw * sc.inverter.vdc * abs(i_abc[leg]) * dq
                if t in commands:
                    at_command += 1
                else:
                    at_blank_end += 1
    assert at_command > 10 and at_blank_end > 10  # both kinds of commutation occur
    ref = energy / (t_b - t_a)
    # measured 2.6e-14 – 4.5e-13 (solve_ivp at rtol 1e-12)
    assert res.metrics["switching_loss_w"] == pytest.approx(ref, rel=2.5e-12, abs=0)
    # the frequency still counts the commanded changes
    states = res.segments["state"][(res.segments["t"] >= t_a) & (res.segments["t"] < t_b)]
    first = np.searchsorted(res.segments["t"], t_a)
    before = res.segments["state"][first - 1]
    flips = sum(bin(int(a ^ b)).count("1") for a, b in zip([before, *states[:-1]], states))
    # rounding: measured 0
    assert res.metrics["switching_frequency_hz"] == pytest.approx(flips / (6 * (t_b - t_a)), rel=2e-15, abs=0)


def test_conduction_loss_closes_the_energy_balance():
    """Over the metrics window, DC-link energy − copper losses − mechanical work − change of
    magnetic energy = the energy the model's device drops take (v_th·sign(i)·i with the signs held
    between inverter events, and R_on·i²); the metric counts v_th·|i|, which differs from that only
    between a zero crossing and the next event: that gap is integrated here separately. The poles'
    states come from the reference legs, the state from the engine."""
    sc, res = _device_run("shyu", 700.0, **{"control.delay": 1})
    vdc, v_th = sc.inverter.vdc, sc.inverter.threshold_voltage
    machine = dtclab.machine_preset("kaboli2008")
    m = machine.model()
    omega_m = sc.operation.speed_rpm * 2 * math.pi / 60
    t_a, t_b = sc.operation.settle, sc.operation.duration
    legs = Legs(vdc, sc.inverter.dead_time, v_th)
    commands = _commands(res, sc)
    pieces = pole_pieces(res.current_at, commands, legs, t_b, t_a)  # pole states and held signs per piece

    def abc(times):
        return np.array(phase_currents(res.current_at(times)))

    # the zero crossings of the phase currents: a grid per piece, then a vectorised bisection
    grid = np.array([np.linspace(a, b, 17) for a, b, _, _ in pieces])
    cur = abc(grid.ravel()).reshape(3, len(pieces), 17)
    found = np.argwhere(cur[:, :, :-1] * cur[:, :, 1:] < 0)
    lo, hi = grid[found[:, 1], found[:, 2]], grid[found[:, 1], found[:, 2] + 1]
    sign_lo = np.sign(cur[found[:, 0], found[:, 1], found[:, 2]])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        left = abc(mid)[found[:, 0], np.arange(mid.size)] * sign_lo > 0
        lo, hi = np.where(left, mid, lo), np.where(left, hi, mid)
    roots: dict = {}
    for (_, p, _), r in zip(found, 0.5 * (lo + hi)):
        roots.setdefault(p, []).append(r)
    x, w = roots_legendre(6)
    parts, q, s = [], [], []
    for p, (a, b, qp, sp) in enumerate(pieces):
        cuts = sorted([a, b, *roots.get(p, [])])
        parts += list(zip(cuts, cuts[1:]))
        q += [qp] * (len(cuts) - 1)
        s += [sp] * (len(cuts) - 1)
    parts = np.array(parts)
    tn = (parts[:, :1] + 0.5 * (parts[:, 1:] - parts[:, :1]) * (x + 1)).ravel()
    hw = (0.5 * (parts[:, 1:] - parts[:, :1]) * w).ravel()
    q, s = np.repeat(np.array(q), x.size, axis=0).T, np.repeat(np.array(s), x.size, axis=0).T
    ps, pr = res.state_at(tn)
    i_s, i_r = m.cs_s * ps + m.cs_r * pr, m.cr_s * ps + m.cr_r * pr
    i_abc = np.array(phase_currents(i_s))
    e_dc = hw @ (vdc * (q * i_abc).sum(axis=0))
    e_cu = hw @ (1.5 * (machine.Rs * np.abs(i_s) ** 2 + machine.Rr * np.abs(i_r) ** 2))
    e_mech = hw @ (m.kt * (ps * np.conj(pr)).imag * omega_m)
    gap = hw @ (v_th * (np.abs(i_abc) - s * i_abc).sum(axis=0))
    (ps0,), (pr0,) = res.state_at([t_a])
    (ps1,), (pr1,) = res.state_at([t_b])
    e_devices = e_dc - e_cu - e_mech - (magnetic_energy(machine, ps1, pr1) - magnetic_energy(machine, ps0, pr0))
    metric = res.metrics["conduction_loss_w"] * (t_b - t_a)
    assert len(found) > 10 and 0 < gap < 2e-3 * metric  # measured: 22 crossings, gap 9.2e-4 of the loss
    assert metric == pytest.approx(e_devices + gap, rel=1e-10, abs=0)  # measured 3.8e-11


def test_the_on_resistance_part_is_three_times_r_on_times_the_phase_rms_squared():
    """Σ_x i_x² = 3/2 |i_s|² (balanced phases), and current_rms² = mean |i_s|² / 2."""
    sc, res = _device_run("kang_sul", 700.0, **{"inverter.threshold_voltage": 0.0})
    m = res.metrics
    # rounding: measured 4.3e-15
    assert m["conduction_loss_w"] == pytest.approx(3 * R_ON_CLASS * m["current_rms"] ** 2, rel=4e-14, abs=0)


@pytest.mark.parametrize(
    "coeffs",
    [
        (1.0, -0.3, -2.0),
        (0.5, 0.1, -0.01),
        (-1.0, 0.0, 0.2),
        (0.0, 2.0, 0.5),
        (1.0, 0.0, 0.0),
        (0.3, 0.2, 1.0),
        # positive at all three nodes but dipping below zero between them
        # (the sign test must not take the root-free path), and roots just
        # outside [-1, 1] (it must)
        (20.0, -10.0, 1.2),
        (1.0, 0.01, -1.0302),
        (-1.0, -0.01, 1.0302),
    ],
)
def test_abs_quadratic_is_the_integral_of_the_absolute_value(coeffs):
    a, b, c = coeffs
    xi = math.sqrt(0.6)
    f = [a * v * v + b * v + c for v in (-xi, 0.0, xi)]
    p = np.polynomial.Polynomial([c, b, a])
    cuts = sorted({-1.0, 1.0, *(r.real for r in p.roots() if abs(r.imag) < 1e-15 and -1 < r.real < 1)})
    P = p.integ()
    ref = sum(abs(P(x1) - P(x0)) for x0, x1 in zip(cuts, cuts[1:]))  # exact, numpy's polynomial algebra
    assert _abs_quadratic(*f) == pytest.approx(ref, rel=1.5e-15, abs=0)  # rounding: measured ≤ 1.6e-16


@pytest.mark.slow
def test_node_overshoot_bounds_the_quadratic_between_the_nodes():
    """The fast path of ``conduction_energy`` trusts one sign when the three node values stay clear
    of zero by NODE_OVERSHOOT times their spread. The worst case is the middle node high, the outer
    ones low, at ξ = ±1: ``p(±1) = lo − (2/3)·spread`` (numpy's interpolating polynomial here), so
    a clearance of 0.67 keeps the sign and 0.66 does not; and on random node values that pass the
    test the quadratic keeps its sign on a dense grid of [−1, 1]."""
    xi = math.sqrt(0.6)
    nodes = np.array([-xi, 0.0, xi])
    for clear, keeps in ((0.67, True), (0.66, False)):
        p = np.polynomial.Polynomial.fit(nodes, [clear, clear + 1.0, clear], 2).convert()
        assert bool(p(np.linspace(-1, 1, 20001)).min() > 0) is keeps
    assert 2.0 / 3.0 < NODE_OVERSHOOT < 0.75
    rng = np.random.default_rng(7)
    grid = np.linspace(-1, 1, 2001)
    passed = 0
    for f in rng.normal(size=(20000, 3)) + rng.uniform(-3, 3, size=(20000, 1)):
        lo, hi = f.min(), f.max()
        if lo > NODE_OVERSHOOT * (hi - lo) or -hi > NODE_OVERSHOOT * (hi - lo):
            passed += 1
            p = np.polynomial.Polynomial.fit(nodes, f, 2).convert()
            assert np.all(np.sign(p(grid)) == np.sign(f[0]))
    assert passed > 5000


def test_the_device_class_is_the_datasheets_saturation_voltage_at_its_current():
    # BIDNW30N60H3: V_CE(sat) = 1.65 V at 30 A (25 °C); knee 0.9 V (Semikron SKM600GAR07E3's V_CE0)
    # rounding: measured 0 and 1.4e-16
    assert V_TH_CLASS + R_ON_CLASS * 30.0 == pytest.approx(1.65, rel=1e-15, abs=0)
    assert (V_TH_CLASS, R_ON_CLASS) == pytest.approx((0.9, 0.025), rel=1e-15, abs=0)
