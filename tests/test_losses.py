"""The switching-loss metric against an independent computation: the recorded switching sequence
re-integrated with solve_ivp (the circuit written in currents, tests/test_plant.py), the phase
currents from the three-phase definition solved as a linear system, the commutations read bit by
bit from the states."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dtclab
from dtclab.model.losses import E_SW_DEFAULT

from reference_models import current_ode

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
        sol = solve_ivp(current_ode(p, r["omega_e"], _voltage(int(r["state"]), r["vdc"])), (0.0, r["dt"]), y,
                        method="DOP853", rtol=1e-12, atol=1e-12)
        y = sol.y[:, -1]
    return energy / (t_b - t_a), count


@pytest.mark.parametrize("kind, speed", [("conventional", 1300.0), ("shyu", 700.0), ("predictive", 700.0), ("kang_sul", 100.0)])
def test_switching_loss_equals_the_independent_integration(kind, speed):
    sc = dtclab.load_scenario(None, {"control.kind": kind, "operation.speed_rpm": speed, "operation.duration": 0.02,
                                     "operation.settle": 0.01, "output.dt": 0.0,
                                     "control.delay": 0 if kind == "shyu" else 1})
    res = dtclab.simulate(sc)
    ref, count = _reference_loss(res, sc.inverter.e_sw)
    window = sc.operation.duration - sc.operation.settle
    assert count == round(res.metrics["switching_frequency_hz"] * 6 * window) > 20  # the same commutations
    # measured agreement 7e-14 – 3.3e-13 (solve_ivp at rtol 1e-12 across every segment)
    assert res.metrics["switching_loss_w"] == pytest.approx(ref, rel=5e-12)
    assert ref > 0.1


def test_switching_loss_scales_with_the_coefficient_and_is_zero_without_it():
    base = {"operation.duration": 0.02, "operation.settle": 0.01, "output.dt": 0.0}
    default = dtclab.simulate(dtclab.load_scenario(None, base)).metrics
    double = dtclab.simulate(dtclab.load_scenario(None, {**base, "inverter.e_sw": 2 * E_SW_DEFAULT})).metrics
    zero = dtclab.simulate(dtclab.load_scenario(None, {**base, "inverter.e_sw": 0.0})).metrics
    assert double["switching_loss_w"] == pytest.approx(2 * default["switching_loss_w"], rel=1e-14)
    assert zero["switching_loss_w"] == 0.0
    assert {k: v for k, v in zero.items() if k != "switching_loss_w"} == \
        {k: v for k, v in default.items() if k != "switching_loss_w"}


def test_default_coefficient_is_the_datasheet_energy_per_commutation():
    # Bourns BIDNW30N60H3: E_ts = 2.3 mJ at 400 V, 30 A; one switching cycle = two commutations
    assert E_SW_DEFAULT == pytest.approx(2.3e-3 / (2 * 400 * 30), rel=1e-15)
    assert dtclab.load_scenario(None).inverter.e_sw == E_SW_DEFAULT
