"""Rotor mechanics ``J dω_m/dt = T_e − T_L − B ω_m`` coupled to the exact electrical propagation.

With mechanics on, the speed is no longer constant on a segment, so the electrical model is not
LTI there. Each segment is advanced with a second-order predictor–corrector:

1. propagate the fluxes exactly with the speed frozen at its start value, get ``T_e`` at the end;
2. advance the speed with the trapezoid of ``T_e`` (implicit in the friction term);
3. propagate the fluxes again exactly with the mid-segment speed, and redo step 2.

The local error is O(h³); a test bounds the global error against a tight ``solve_ivp`` reference
of the full five-state model. The segment record stores the mid-segment speed actually used, so
re-evaluating the stored solution reproduces the propagated states exactly.
"""

from __future__ import annotations

from typing import NamedTuple

import numba

from .propagation import propagate, torque


class MechanicalParams(NamedTuple):
    """Mechanical model of the shaft.

    Attributes
    ----------
    enabled : int
        0 → the speed stays at its initial value.
    J : float
        Inertia [kg·m²].
    B : float
        Viscous friction [N·m·s/rad].
    load_torque : float
        Load torque T_L [N·m] (opposes positive motoring torque).
    pp : float
        Pole pairs [-].
    """

    enabled: int
    J: float
    B: float
    load_torque: float
    pp: float


@numba.njit(cache=True)
def _speed_after(mech, omega0: float, t0: float, t1: float, h: float) -> float:
    c = 0.5 * h * mech.B / mech.J
    return (omega0 * (1.0 - c) + h / mech.J * (0.5 * (t0 + t1) - mech.load_torque)) / (1.0 + c)


@numba.njit(cache=True)
def advance_coupled(m, mech, psi_s: complex, psi_r: complex, omega_m: float, u: complex, h: float):
    """Advance fluxes and speed over ``h`` [s] with voltage ``u`` [V].

    Returns ``(ψ_s, ψ_r, ω_m_end, ω_e_used)``; ``ω_e_used`` is the electrical speed of the exact
    propagation that produced the returned fluxes.
    """
    t0 = torque(m, psi_s, psi_r)
    ps, pr = propagate(m, mech.pp * omega_m, psi_s, psi_r, u, h)
    w1 = _speed_after(mech, omega_m, t0, torque(m, ps, pr), h)
    w_mid = 0.5 * (omega_m + w1)
    ps, pr = propagate(m, mech.pp * w_mid, psi_s, psi_r, u, h)
    w1 = _speed_after(mech, omega_m, t0, torque(m, ps, pr), h)
    return ps, pr, w1, mech.pp * w_mid
