"""Pre-magnetisation from standstill (``operation.magnetize``): flux built by the flux loop, torque
held at zero, before the built-in controller takes over.

A DTC switching table cannot start from zero flux at T* = 0: both comparators are satisfied and
it applies zero vectors, so nothing is magnetised. During the first ``magnetize`` seconds the
built-in controllers therefore run this mode instead (their estimator keeps running):

* the flux reference ramps linearly from 0 to ψ* over the first half of the phase and is held
  over the second (a step would ask for the stator flux at once while the rotor flux is still zero:
  ``i_s = ψ_s/(σ Ls)``, about ten times the rated current on the 5.5 kW machine);
* the two-level flux comparator of :mod:`~dtclab.control.comparators` on |ψ̂_s| decides between the
  active vector of the estimated flux's own sector (ψ̂_s = 0: sector 1, u_1) — which lengthens the
  flux without turning it — and a zero vector. The stator flux grows along one fixed axis (DC
  magnetisation); the rotor flux follows it with the time constant ``σ Lr / Rr`` (≈ 12 ms on the
  5.5 kW machine) and, parallel to it, produces no torque: ``T ∝ Im(ψ_s ψ̄_r) = 0``.

The torque reference is zero over the phase (:func:`dtclab.engine.simulation.magnetizing`, and
the speed loop's integrator is held, :mod:`dtclab.control.speed`); afterwards T* (or the speed
loop) applies. A plan decided for a period that starts before ``magnetize`` is a magnetising plan.
The ramp's target is the samples' flux reference (``smp.flux_ref``).

**Hand-over.** The controller that takes over keeps memory of the plans issued before: the
model-based ones predict through the plan in flight with its forced response (``cs.pc_plan``,
:mod:`dtclab.control.prediction`) and MPTC counts commutations from the switching state at the end
of the last plan (``cs.sw_state``). A magnetising plan keeps both valid — its forced response with
the controller's model at the measured speed, and the state it ends in — so the first decision
after the phase predicts through it like through its own.
"""

from __future__ import annotations

import numba

from ..model.inverter import resolve_state, vector_voltage
from ..model.inverter import sector as sector_of
from .comparators import two_level
from .estimators import estimate_flux, torque_estimate
from .hysteresis import log_decision
from .plan import write_single
from .prediction import issue_forced, refresh_speed


@numba.njit(cache=True, inline="always")
def magnetizing_flux_ref(flux_ref: float, magnetize: float, t: float) -> float:
    """The flux reference [Wb] at ``t`` [s] of a magnetisation lasting ``magnetize`` [s]."""
    ramp = 0.5 * magnetize
    return flux_ref if t >= ramp else flux_ref * t / ramp


@numba.njit(cache=True)
def magnetize_step(cp, cs, k: int, smp, vdc: float, omega_m: float, plan_prev, plan_cur, plan_out, log_row) -> None:
    """One magnetising period: flux comparator only, the flux's own-sector vector or a zero vector;
    keeps the hand-over memory (module docstring) valid."""
    i1 = smp.i_s[0]
    psi = estimate_flux(cp, cs, smp, vdc, plan_prev, plan_cur)
    t_apply = (k + cp.delay) * cp.ts
    ref = magnetizing_flux_ref(smp.flux_ref, cp.magnetize, t_apply)
    c_psi = two_level(cs.flux_cmp, abs(psi), ref, cp.flux_band)
    cs.flux_cmp = c_psi
    sec = sector_of(psi)
    vec = sec if c_psi == 1 else 0
    write_single(plan_out, cp.ts, vec)
    cs.sw_state = resolve_state(vec, cs.sw_state)
    if cp.delay == 1:
        refresh_speed(cp, cs, cp.model.pp * omega_m)
        u = vector_voltage(vec, vdc)
        issue_forced(cs, cs.pc_force[0] * u, cs.pc_force[1] * u)
    t_est = torque_estimate(cp.model.pp, psi, i1)
    log_decision(log_row, k * cp.ts + smp.t[0], t_apply, 0.0, t_est, abs(psi), t_est, abs(psi), 0, c_psi, sec,
                 vec, cp.ts if vec != 0 else 0.0, i1, i1)
