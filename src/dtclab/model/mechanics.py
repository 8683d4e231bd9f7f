"""Rotor mechanics ``J dω_m/dt = T_e − T_L(ω_m) − B ω_m`` coupled to the exact electrical propagation.

The load (``operation.load_model``) is ``T_L = L`` (constant), ``L·ω_m/ω_L`` (linear, a viscous
load) or ``L·ω_m|ω_m|/ω_L²`` (quadratic, a fan or pump: it opposes the motion in either direction),
with ``L`` the load setting in force (``operation.load_torque``, then ``operation.load_steps``; the
engine splits a segment at a step's exact time) and ``ω_L`` the speed at which ``L`` is the load
(``operation.load_speed_rpm``). A constant load is an active one (it keeps its sign at standstill).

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
        Load setting at t = 0 [N·m] (opposes positive motoring torque).
    pp : float
        Pole pairs [-].
    load_model : int
        0 constant, 1 linear, 2 quadratic in the speed (:data:`LOAD_MODELS`).
    load_speed : float
        ω_L [rad/s]: the speed at which the setting is the load (linear and quadratic models).
    """

    enabled: int
    J: float
    B: float
    load_torque: float
    pp: float
    load_model: int = 0
    load_speed: float = 1.0


#: ``operation.load_model`` → the code of :attr:`MechanicalParams.load_model`.
LOAD_MODELS = {"constant": 0, "linear": 1, "quadratic": 2}


@numba.njit(cache=True)
def load_torque(mech, load: float, omega: float) -> float:
    """T_L [N·m] at the speed ``omega`` [rad/s] for the load setting ``load`` [N·m] (module docstring)."""
    if mech.load_model == 0:
        return load
    x = omega / mech.load_speed
    if mech.load_model == 1:
        return load * x
    return load * x * abs(x)


@numba.njit(cache=True)
def _speed_after(mech, omega0: float, t0: float, t1: float, h: float, load: float, omega1: float) -> float:
    """Trapezoid of ``J dω/dt = T − T_L − Bω`` over ``h``: the friction and a linear load implicit, a
    constant load exact, a quadratic one at the trapezoid of its values at ``omega0`` and the
    estimate ``omega1`` of the end speed."""
    b = mech.B
    fixed = 0.0
    if mech.load_model == 0:
        fixed = load
    elif mech.load_model == 1:
        b += load / mech.load_speed
    else:
        fixed = 0.5 * (load_torque(mech, load, omega0) + load_torque(mech, load, omega1))
    c = 0.5 * h * b / mech.J
    return (omega0 * (1.0 - c) + h / mech.J * (0.5 * (t0 + t1) - fixed)) / (1.0 + c)


@numba.njit(cache=True)
def advance_coupled(m, mech, psi_s: complex, psi_r: complex, omega_m: float, u: complex, h: float, load: float):
    """Advance fluxes and speed over ``h`` [s] with voltage ``u`` [V] and the load setting ``load`` [N·m].

    Returns ``(ψ_s, ψ_r, ω_m_end, ω_e_used)``; ``ω_e_used`` is the electrical speed of the exact
    propagation that produced the returned fluxes.
    """
    t0 = torque(m, psi_s, psi_r)
    ps, pr = propagate(m, mech.pp * omega_m, psi_s, psi_r, u, h)
    w1 = _speed_after(mech, omega_m, t0, torque(m, ps, pr), h, load, omega_m)
    w_mid = 0.5 * (omega_m + w1)
    ps, pr = propagate(m, mech.pp * w_mid, psi_s, psi_r, u, h)
    w1 = _speed_after(mech, omega_m, t0, torque(m, ps, pr), h, load, w1)
    return ps, pr, w1, mech.pp * w_mid
