"""Sinusoidal steady state of the induction machine at a given stator flux, torque and speed.

In the frame rotating with the stator flux at ω₁ = ω_e + ω_sl, the rotor equation
``0 = Rr i_r + j ω_sl ψ_r`` with ``i_r = (ψ_r − (Lm/Ls) ψ_s)/(σ Lr)`` gives::

    ψ_r = (Lm/Ls) ψ_s / (1 + j a),       a = ω_sl σ Lr / Rr

and the torque ``T = K a / (1 + a²)``, ``K = 1.5 pp Lm² |ψ_s|² / (σ Ls² Lr)``. The stable (small-slip)
root is ``a = (K − √(K² − 4T²)) / (2T)``; no steady state exists for ``|T| > K/2`` (pull-out).
Used to start runs at their operating point (``operation.initial = "steady"``).
"""

from __future__ import annotations

import math

from ..common.errors import DtclabInputError
from .machine import MachineParams


def steady_state(machine: MachineParams, psi_s: float, torque: float, omega_e: float):
    """Steady-state fluxes at angle 0 and the synchronous speed.

    Parameters
    ----------
    machine : MachineParams
    psi_s : float
        Stator-flux amplitude [Wb], > 0.
    torque : float
        Electromagnetic torque [N·m].
    omega_e : float
        Electrical rotor speed [rad/s].

    Returns
    -------
    (complex, complex, float)
        ``ψ_s`` [Wb], ``ψ_r`` [Wb] at t = 0 and the stator frequency ω₁ [rad/s].
    """
    s = machine.sigma
    k = 1.5 * machine.pp * machine.Lm**2 * psi_s**2 / (s * machine.Ls**2 * machine.Lr)
    if abs(torque) > 0.5 * k:
        raise DtclabInputError(
            "operation.torque_ref",
            f"|{torque:g}| N·m exceeds the pull-out torque {0.5 * k:.4g} N·m of this machine at a stator "
            f"flux of {psi_s:g} Wb; lower the torque or raise control.flux_ref",
        )
    a = 0.0 if torque == 0 else (k - math.sqrt(k * k - 4 * torque * torque)) / (2 * torque)
    omega_sl = a * machine.Rr / (s * machine.Lr)
    psi_r = (machine.Lm / machine.Ls) * psi_s / complex(1.0, a)
    return complex(psi_s), psi_r, omega_e + omega_sl
