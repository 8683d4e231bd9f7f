"""Finite-set MPTC: the chosen vector is the brute-force optimum over the exact plant (scipy expm)."""

from __future__ import annotations

import cmath
import itertools
import math

import numpy as np
import pytest
from scipy.linalg import expm

import dtclab

STATES = {1: (1, 0, 0), 2: (1, 1, 0), 3: (0, 1, 0), 4: (0, 1, 1), 5: (0, 0, 1), 6: (1, 0, 1)}
A3 = cmath.exp(2j * math.pi / 3)


def _legs(a, b):
    return sum(x != y for x, y in zip(a, b))


def _resolve(v, prev):
    if v == 0:
        return (0, 0, 0) if _legs(prev, (0, 0, 0)) <= _legs(prev, (1, 1, 1)) else (1, 1, 1)
    return STATES[v]


class Plant:
    """The T-equivalent circuit over one period, from the machine's parameters, by scipy's expm."""

    def __init__(self, p, omega_e, ts, vdc):
        sig = 1 - p.Lm**2 / (p.Ls * p.Lr)
        # x = (ψs, ψr): dψs/dt = u − Rs i_s, dψr/dt = −Rr i_r + jω ψr (DESIGN.md §1)
        self.cs = np.array([1 / (sig * p.Ls), -p.Lm / (sig * p.Ls * p.Lr)])  # i_s = cs · x
        cr = np.array([-p.Lm / (sig * p.Ls * p.Lr), 1 / (sig * p.Lr)])
        a = np.array([-p.Rs * self.cs, -p.Rr * cr + np.array([0, 1j * omega_e])])
        m = np.zeros((3, 3), complex)
        m[:2, :2] = a
        m[0, 2] = 1.0  # a unit voltage on the stator
        e = expm(m * ts)
        self.phi, self.gamma = e[:2, :2], e[:2, 2]
        self.pp = p.pp
        self.volts = [0j] + [2 / 3 * vdc * (s[0] + A3 * s[1] + A3 * A3 * s[2]) for s in
                             (STATES[v] for v in range(1, 7))]

    def step(self, x, v):
        return self.phi @ x + self.gamma * self.volts[v]

    def torque(self, x):
        return 1.5 * self.pp * (np.conj(x[0]) * (self.cs @ x)).imag


def _cost(plant, x, sw, seq, tref, psi_ref, t_nom, psi_nom, lam_f, lam_sw):
    total = 0.0
    for v in seq:
        st = _resolve(v, sw)
        x = plant.step(x, v)
        total += (((tref - plant.torque(x)) / t_nom) ** 2 + lam_f * ((psi_ref - abs(x[0])) / psi_nom) ** 2
                  + lam_sw * _legs(sw, st))
        sw = st
    return total


def _state_before(res, t):
    seg = res.segments
    s = int(seg["state"][np.searchsorted(seg["t"], t - 1e-12 * 133e-6, side="left") - 1])
    return ((s >> 2) & 1, (s >> 1) & 1, s & 1)


@pytest.mark.parametrize("horizon, delay", [(1, 0), (2, 0), (2, 1), (3, 0)])
def test_chosen_vector_is_the_brute_force_optimum_over_the_exact_plant(horizon, delay):
    lam_f, lam_sw = 1.0, 2e-3
    sc = dtclab.load_scenario(None, {"control.kind": "mptc", "control.horizon": horizon, "control.delay": delay,
                                     "control.estimator": "ideal", "control.switching_weight": lam_sw,
                                     "control.flux_weight": lam_f, "operation.duration": 0.012,
                                     "operation.settle": 0.006, "output.dt": 0.0})
    res = dtclab.simulate(sc)
    p = sc.plant_machine()
    ts = sc.control.ts
    plant = Plant(p, p.pp * 1300 * 2 * math.pi / 60, ts, sc.inverter.vdc)
    args = (sc.operation.torque_ref, sc.flux_ref, p.T_nom, p.psi_nom, lam_f, lam_sw)
    compared = 0
    for k in range(20, sc.n_periods - 1, 3 if horizon == 3 else 1):
        t_apply = (k + delay) * ts
        ps, pr = res.state_at([t_apply])
        x0 = np.array([ps[0], pr[0]])
        sw0 = _state_before(res, t_apply)
        costs = {seq: _cost(plant, x0, sw0, seq, *args) for seq in itertools.product(range(7), repeat=horizon)}
        best_seq = min(costs, key=costs.get)
        per_first = sorted(min(c for s, c in costs.items() if s[0] == v) for v in range(7))
        row = res.log[k]
        assert row["cost"] == pytest.approx(costs[best_seq], rel=1e-9)
        # the horizon-N optimum is never above the greedy (horizon-1 choice, repeated) over N steps
        x, sw, greedy = x0, sw0, []
        for _ in range(horizon):
            v = min(range(7), key=lambda v: _cost(plant, x, sw, (v,), *args))
            greedy.append(v)
            sw, x = _resolve(v, sw), plant.step(x, v)
        assert row["cost"] <= costs[tuple(greedy)] * (1 + 1e-12)
        if per_first[1] - per_first[0] < 1e-9 * per_first[0]:
            continue  # a tie: either vector is optimal
        assert row["vector"] == best_seq[0]
        compared += 1
    assert compared > 0.9 * len(range(20, sc.n_periods - 1, 3 if horizon == 3 else 1))


def test_switching_penalty_trades_ripple_for_commutations():
    base = {"control.kind": "mptc", "operation.duration": 0.15, "operation.settle": 0.05, "output.dt": 0.0}
    free = dtclab.simulate(dtclab.load_scenario(None, base)).metrics
    penal = dtclab.simulate(dtclab.load_scenario(None, dict(base, **{"control.switching_weight": 1e-2}))).metrics
    assert penal["switching_frequency_hz"] < 0.8 * free["switching_frequency_hz"]  # measured 1143 vs 2093 Hz
    assert penal["ripple_factor"] > free["ripple_factor"]
    assert abs(penal["torque_mean"] - 10.0) < 1.0
