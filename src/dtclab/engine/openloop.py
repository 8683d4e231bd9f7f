"""Open-loop entry point: feed the machine a sequence of held voltages, get its exact response."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..common.errors import DtclabInputError
from ..model.machine import MachineParams, resolve_machine, rpm_to_rad_s
from ..model.propagation import propagate_sequence, stator_current, torque


@dataclass(frozen=True)
class OpenLoopResult:
    """Machine response at the len(u)+1 interval edges.

    Attributes
    ----------
    t : ndarray of float
        Edge times [s], ``t[n] = n·dt``.
    i_s : ndarray of complex
        Stator current [A].
    psi_s, psi_r : ndarray of complex
        Stator and rotor flux [Wb].
    torque : ndarray of float
        Electromagnetic torque [N·m].
    machine : MachineParams
        The machine simulated.
    """

    t: np.ndarray
    i_s: np.ndarray
    psi_s: np.ndarray
    psi_r: np.ndarray
    torque: np.ndarray
    machine: MachineParams


def simulate_voltage(
    machine: "str | MachineParams",
    u: "np.ndarray | list[complex]",
    dt: float,
    speed_rpm: float,
    psi_s0: complex = 0.0,
    psi_r0: complex = 0.0,
) -> OpenLoopResult:
    """Exact response of the machine to piecewise-constant stator voltages at constant speed.

    Parameters
    ----------
    machine : str or MachineParams
        Preset name (``kaboli2008``, ``shyu2010-0.37kW``, ``shyu2010-4kW``) or parameters.
    u : array_like of complex
        Stationary-frame stator voltages [V]; ``u[n]`` is held on ``[n·dt, (n+1)·dt)``.
    dt : float
        Hold time of each voltage [s], > 0.
    speed_rpm : float
        Constant mechanical speed [rpm].
    psi_s0, psi_r0 : complex
        Initial stator and rotor flux [Wb].

    Returns
    -------
    OpenLoopResult
        ``t, i_s, psi_s, psi_r, torque`` at the ``len(u) + 1`` interval edges.
    """
    params = resolve_machine(machine)
    try:
        u_arr = np.asarray(u, dtype=np.complex128)
    except (TypeError, ValueError) as exc:
        raise DtclabInputError("u", f"must be an array of complex voltages [V] ({exc})") from None
    if u_arr.ndim != 1:
        raise DtclabInputError("u", f"must be one-dimensional, got shape {u_arr.shape}")
    if not np.all(np.isfinite(u_arr)):
        raise DtclabInputError("u", "must contain only finite voltages [V]")
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise DtclabInputError("dt", f"must be a finite hold time > 0 [s], got {dt!r}")
    if not (isinstance(speed_rpm, (int, float)) and math.isfinite(speed_rpm)):
        raise DtclabInputError("speed_rpm", f"must be a finite speed [rpm], got {speed_rpm!r}")
    for key, val in (("psi_s0", psi_s0), ("psi_r0", psi_r0)):
        if not cmath_isfinite(val):
            raise DtclabInputError(key, f"must be a finite complex flux [Wb], got {val!r}")
    m = params.model()
    omega_e = params.pp * rpm_to_rad_s(float(speed_rpm))
    psi_s, psi_r = propagate_sequence(m, omega_e, u_arr, float(dt), complex(psi_s0), complex(psi_r0))
    i_s = stator_current(m, psi_s, psi_r)
    T = torque(m, psi_s, psi_r)
    t = np.arange(u_arr.size + 1) * float(dt)
    return OpenLoopResult(t=t, i_s=i_s, psi_s=psi_s, psi_r=psi_r, torque=T, machine=params)


def cmath_isfinite(value: complex) -> bool:
    """True when ``value`` is a number whose real and imaginary parts are finite."""
    try:
        c = complex(value)
    except (TypeError, ValueError):
        return False
    return math.isfinite(c.real) and math.isfinite(c.imag)

