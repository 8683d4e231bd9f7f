"""What the controller knows: stator-flux and torque estimates and current predictions.

Everything here works from measurements (sampled stator currents, the measured DC-link voltage
and speed) and from the plans the controller itself issued — never from the true plant state,
except the ``ideal`` flux estimator, which stands for a perfect flux sensor.

* Voltage-model flux estimator (Kaboli eqs. 2–3): ``ψ̂_s(t_k) = ψ̂_s(t_{k−1}) + ∫ u dt − R̂s ∫ i_s dt``
  where ``∫ u dt`` is exact (the applied plan and the measured Vdc are known) and the current
  integral is the trapezoid of the two current samples bounding the period — exact for a
  current linear in the period (hysteresis DTC applies one vector per period). The duty-ratio
  controllers, which switch inside the period and use the machine model anyway, add the
  plan's shape correction (:func:`plan_current_shape`, uses σLs).
* PMSM (``control.estimator``, :mod:`dtclab.model.pmsm`): the drive reads the rotor angle θ̂ from
  its encoder (``smp.rho``, :func:`dtclab.model.sensing.measure_rotor`), so the magnet's flux vector
  is ``ψ̂_m = ψ̂_f e^{jθ̂}`` (:func:`rotor_flux_estimate`) and the **current model** gives the stator
  flux from the measured current, ``ψ̂_s = e^{jθ̂} (ψ̂_f + L̂_d i_d + j L̂_q i_q)``,
  ``i_d + j i_q = e^{−jθ̂} i_s`` (:func:`current_model_flux`): exact at every speed, standstill
  included, with no integration and no R̂s — its errors are those of ``L̂_d, L̂_q, ψ̂_f`` and of the
  encoder (the default for a PMSM). The **blend** runs the voltage model and pulls it towards the
  current model by ``k = 1 − e^{−2π f_c Ts}`` each period (``f_c = control.estimator_crossover``):
  a complementary first-order filter, the current model below ``f_c`` and the voltage model above.
* Torque (Kaboli eq. 4 with the 3/2 of the amplitude-invariant transform):
  ``T̂ = 1.5 pp Im(conj(ψ̂_s) i_s)``.
* Linear current extrapolation (Kaboli eq. 13, corrected, see :func:`extrapolate_current`).
"""

from __future__ import annotations

import numba
import numpy as np

from ..model.inverter import vector_voltage
from ..model.propagation import equilibrium_gain, modes, step, transition_from
from .compensation import expected_error
from .params import ESTIMATOR_CODES

CURRENT_MODEL = ESTIMATOR_CODES["current_model"]


@numba.njit(cache=True)
def torque_estimate(pp: float, psi_s: complex, i_s: complex) -> float:
    """Kaboli eq. (4) with the 3/2 factor: T̂ = 1.5 pp (ψ_sα i_sβ − ψ_sβ i_sα) [N·m]."""
    return 1.5 * pp * (np.conj(psi_s) * i_s).imag


@numba.njit(cache=True)
def extrapolate_current(i1: complex, i2: complex, t1: float, t2: float, t_target: float) -> complex:
    """Linear extrapolation of the stator current from two samples (Kaboli eq. 13, corrected).

    The printed eq. (13), ``Î(t1+Ts) = (I(t_m2) − I(t_m1))/(t_m2 − t_m1) · (Ts − t_m2) + I(t_m1)``,
    mixes time origins: the slope times ``(Ts − t_m2)`` is the change *after the second* sample but
    it is added to the *first* sample. The consistent straight line through both samples is::

        Î(t_target) = I(t_m1) + (I(t_m2) − I(t_m1)) / (t_m2 − t_m1) · (t_target − t_m1)

    which equals ``I(t_m2) + slope · (t_target − t_m2)``; with ``t_m1 = 0`` and ``t_target = Ts``
    it is ``I(t_m1) + slope · Ts``, the first line of eq. (13).

    Parameters
    ----------
    i1, i2 : complex
        Current samples [A] at times ``t1 < t2`` [s] (any common origin).
    t_target : float
        Time [s] (same origin) to extrapolate to.
    """
    return i1 + (i2 - i1) * ((t_target - t1) / (t2 - t1))


@numba.njit(cache=True, inline="always")
def plan_volt_seconds(plan, vdc: float, a: float, b: float) -> complex:
    """∫ u dt [V·s] of one plan over the offsets [a, b) of its period [s]."""
    acc = 0j
    start = 0.0
    for j in range(plan.n):
        end = start + plan.dur[j]
        lo = start if start > a else a
        hi = end if end < b else b
        if hi > lo:
            acc += vector_voltage(plan.vec[j], vdc) * (hi - lo)
        start = end
    return acc


@numba.njit(cache=True, inline="always")
def plan_current_shape(plan, vdc: float, ts: float, inv_l: float, sal: complex) -> complex:
    """∫ (i − chord) dt [A·s] over one period of ``plan`` for a current that is piecewise linear
    with ``di/dt = (u_j − v)/L`` on segment j (v unknown but constant over the period).

    The chord is the straight line between the current samples at the period's ends, so
    ``∫ i dt = Ts (i(t_k) + i(t_k+1))/2 + shape``. With ``ū`` the period's mean voltage, the
    deviation from the chord has slopes ``(u_j − ū)/L`` — independent of v — and::

        shape = (1/L) Σ_j τ_j [Σ_{m<j} (u_m − ū) τ_m + (u_j − ū) τ_j / 2]

    It vanishes for one-segment plans (hysteresis DTC) and for symmetric zero–active–zero
    patterns, and not for the active-then-zero sawtooth of Kang–Sul, where the plain trapezoid
    biases the flux estimate. ``inv_l`` is 1/(σ Ls) of the controller's model. A PMSM's current
    answers a volt-second deviation ``D`` real-linearly, ``a D + b ρ² conj(D)`` (saliency): ``inv_l``
    is then ``a`` and ``sal = b ρ̂²`` (0 for the induction machine and the surface PM).
    """
    ubar = plan_volt_seconds(plan, vdc, 0.0, ts) / ts
    acc = 0j
    dev = 0j
    start = 0.0
    for j in range(plan.n):
        tau = min(plan.dur[j], ts - start)
        if tau <= 0.0:
            continue
        du = vector_voltage(plan.vec[j], vdc) - ubar
        acc += tau * (dev + 0.5 * du * tau)
        dev += du * tau
        start += tau
    out = acc * inv_l
    if sal != 0j:
        out += sal * np.conj(acc)
    return out


@numba.njit(cache=True, inline="always")
def advance_flux_estimate(
    cs,
    estimator: int,
    rs_hat: float,
    psi_hat0: complex,
    i_now: complex,
    psi_true: complex,
    vs: complex,
    dt: float,
    shape: complex,
) -> complex:
    """Move the stator-flux estimate to the present sample instant and return it [Wb].

    Parameters
    ----------
    cs : record (CONTROLLER_STATE_DTYPE)
        Holds the previous estimate and current sample.
    estimator : int
        0 voltage model (Kaboli eq. 3, trapezoidal current integral), 1 ideal (true flux).
    rs_hat : float
        The estimator's stator resistance [Ω] (may differ from the plant's).
    psi_hat0 : complex
        Estimate at the very first sample [Wb].
    i_now, psi_true : complex
        Measured current [A] and true flux [Wb] at this sample.
    vs : complex
        ∫ u dt [V·s] since the previous sample.
    dt : float
        Time [s] since the previous sample.
    shape : complex
        ∫ (i − chord) dt [A·s] over that interval (:func:`plan_current_shape`), or 0.
    """
    if estimator == 1:
        cs.psi_hat = psi_true
    elif cs.started == 0:
        cs.psi_hat = psi_hat0
    else:
        cs.psi_hat = cs.psi_hat + vs - rs_hat * (dt * 0.5 * (cs.i_prev + i_now) + shape)
    cs.i_prev = i_now
    cs.started = 1
    return cs.psi_hat


@numba.njit(cache=True)
def rotor_flux_from(mh, psi_s: complex, i_s: complex) -> complex:
    """Rotor flux [Wb] implied by stator flux and current in the model ``mh``: ψ_r = (Lr/Lm)(ψ_s − σLs i_s)."""
    return (i_s - mh.cs_s * psi_s) / mh.cs_r


@numba.njit(cache=True, inline="always")
def rotor_flux_estimate(mh, smp, psi_s: complex, i_s: complex) -> complex:
    """The controller's rotor flux [Wb] at its first sample: an induction machine's implied by
    ``ψ̂_s`` and ``i_s`` (:func:`rotor_flux_from`), a PMSM's magnet flux vector at the encoder's angle,
    ``ψ̂_f e^{jθ̂}`` (``smp.rho[0]``)."""
    if mh.kind != 0.0:
        return mh.psi_f * smp.rho[0]
    return rotor_flux_from(mh, psi_s, i_s)


@numba.njit(cache=True)
def current_model_flux(mh, i_s: complex, rho: complex) -> complex:
    """A PMSM's stator flux [Wb] from the current ``i_s`` [A] at the rotor angle ``e^{jθ̂} = rho``:
    ``ρ (ψ_f + L_d i_d + j L_q i_q)``, ``i_d + j i_q = conj(ρ) i_s`` (module docstring)."""
    i_dq = np.conj(rho) * i_s
    return rho * complex(mh.psi_f + mh.Ld * i_dq.real, mh.Lq * i_dq.imag)


@numba.njit(cache=True, inline="always")
def model_advance(mh, omega_e: float, psi_s: complex, psi_r: complex, plan, offset: float, vdc: float):
    """Advance the controller's model state from ``offset`` [s] into ``plan`` to that period's end.

    Uses the exact propagator with the controller's own parameters ``mh`` and the measured speed.
    Returns the predicted ``(ψ_s, ψ_r)`` [Wb].
    """
    return model_advance_from(mh, modes(mh, omega_e), equilibrium_gain(mh, omega_e), psi_s, psi_r, plan, offset, vdc)


@numba.njit(cache=True, inline="always")
def model_advance_from(mh, md, gain, psi_s: complex, psi_r: complex, plan, offset: float, vdc: float):
    """:func:`model_advance` with the speed's modes ``md`` and equilibrium gain ``gain`` given
    (kept by the caller while the speed stays the same, :func:`dtclab.control.prediction.refresh_speed`)."""
    start = 0.0
    for j in range(plan.n):
        end = start + plan.dur[j]
        w = end - (offset if offset > start else start)
        if w > 0.0:
            psi_s, psi_r = step(psi_s, psi_r, vector_voltage(plan.vec[j], vdc), transition_from(mh, md, w), gain)
        start = end
    return psi_s, psi_r


@numba.njit(cache=True, inline="always")
def estimate_flux(cp, cs, smp, vdc: float, plan_prev, plan_cur) -> complex:
    """The controller's stator-flux estimate [Wb] at its first sample of the period, ``t_k + t1``.

    Advances the estimate of :func:`advance_flux_estimate` over the preceding period
    ``[t_{k−1} + t1, t_k + t1)`` with the volt-seconds of the plans actually issued
    (``plan_prev`` for period k−1, ``plan_cur`` for period k) at the measured Vdc — what the DSP
    knows, so the inverter's dead time and drops corrupt it — plus, with
    ``cp.deadtime_compensation``, the error they are expected to cause
    (:func:`~dtclab.control.compensation.expected_error`).
    """
    t1 = smp.t[0]
    if cp.estimator >= CURRENT_MODEL:  # a PMSM's current model or blend (a call, with what it reads)
        return _pmsm_estimate(
            cp.model,
            cp.estimator,
            cp.deadtime_compensation,
            cp.current_shape,
            cp.blend_gain,
            cp.ts,
            cp.inverter,
            cs,
            smp,
            vdc,
            plan_prev,
            plan_cur,
        )
    vs = plan_volt_seconds(plan_prev, vdc, t1, cp.ts) + plan_volt_seconds(plan_cur, vdc, 0.0, t1)
    shape = 0j
    if cp.current_shape == 1 and t1 == 0.0:
        shape = plan_current_shape(plan_prev, vdc, cp.ts, cp.model.cs_s, _saliency(cp.model, smp))
    if cp.deadtime_compensation == 1 and cs.started == 1:
        vs += expected_error(
            cs, plan_prev, plan_cur, vdc, t1, cp.ts, cp.inverter.dead_time, cp.inverter.v_th, cs.i_prev, smp.i_s[0]
        )
    return advance_flux_estimate(
        cs, cp.estimator, cp.model.Rs, cp.psi_hat0, smp.i_s[0], smp.psi_true[0], vs, cp.ts, shape
    )


@numba.njit(cache=True)
def _saliency(mh, smp) -> complex:
    """``b ρ̂²`` of a salient PMSM's current response (:func:`plan_current_shape`), 0 without saliency."""
    if mh.c_sal == 0.0:
        return 0j
    return mh.inv_dif * smp.rho[0] * smp.rho[0]


@numba.njit(cache=True)
def _pmsm_estimate(
    mh,
    estimator: int,
    deadtime_compensation: int,
    current_shape: int,
    blend_gain: float,
    ts: float,
    inverter,
    cs,
    smp,
    vdc: float,
    plan_prev,
    plan_cur,
) -> complex:
    """:func:`estimate_flux` with a PMSM's current model or blend: a call, not inlined into every
    controller, that takes the fields of the controller's parameters it reads (the whole record
    would be passed field by field). The dead-time compensation's walk of the commands is kept with
    the current model too (the predictions through the plan in flight read it). The blend (module
    docstring): the voltage model's step, then a share ``blend_gain`` of its distance to the current
    model; its first sample starts on the current model."""
    i1 = smp.i_s[0]
    t1 = smp.t[0]
    cm = current_model_flux(mh, i1, smp.rho[0])
    vs = 0j
    if deadtime_compensation == 1 and cs.started == 1:
        vs = expected_error(cs, plan_prev, plan_cur, vdc, t1, ts, inverter.dead_time, inverter.v_th, cs.i_prev, i1)
    if estimator == CURRENT_MODEL or cs.started == 0:
        cs.psi_hat = cm
        cs.i_prev = i1
        cs.started = 1
        return cm
    vs += plan_volt_seconds(plan_prev, vdc, t1, ts) + plan_volt_seconds(plan_cur, vdc, 0.0, t1)
    shape = 0j
    if current_shape == 1 and t1 == 0.0:
        shape = plan_current_shape(plan_prev, vdc, ts, mh.cs_s, _saliency(mh, smp))
    # (started: the first sample took the current model, so no first estimate is read)
    psi = advance_flux_estimate(cs, 0, mh.Rs, 0j, i1, smp.psi_true[0], vs, ts, shape)
    cs.psi_hat = psi + blend_gain * (cm - psi)
    return cs.psi_hat
