"""The PMSM torque slopes: derived with sympy, checked against the exact solution's derivative, and
shown to serve Kang–Sul's and Shyu's on-time equations (Kang & Sul 1999 eq. 9, Shyu et al. 2010
eq. 19, corrected) as the induction machine's slopes do."""

from __future__ import annotations

import cmath
import dataclasses

import numpy as np
import pytest
import sympy as sp

from dtclab.control.duty import deadbeat_on_time
from dtclab.control.pmsm_slopes import pmsm_torque_slopes, torque_gradient
from dtclab.control.slopes import torque_slopes
from dtclab.model import propagation
from dtclab.model.inverter import vector_voltage
from dtclab.model.machine import ElectricalModel, rpm_to_rad_s
from dtclab.model.mtpa import mtpa
from dtclab.model.pmsm import pmsm_preset

IPM = pmsm_preset("pmsm-2.2kW")
SPM = dataclasses.replace(IPM, Lq=IPM.Ld)

psd, psq, ud, uq, w, rs, ld, lq, pf, pp = sp.symbols("psi_d psi_q u_d u_q omega R_s L_d L_q psi_f p_p", real=True)


def _slope_dq():
    """dT/dt along the machine's equations in rotor coordinates, from the definitions only."""
    i_d, i_q = (psd - pf) / ld, psq / lq
    T = sp.Rational(3, 2) * pp * (psd * i_q - psq * i_d)
    f_d = ud - rs * i_d + w * psq  # dψ/dt = u − Rs i − jωψ, by components
    f_q = uq - rs * i_q - w * psd
    return sp.expand(sp.diff(T, psd) * f_d + sp.diff(T, psq) * f_q), T


def test_slope_is_affine_in_the_voltage_with_a_gradient_of_the_flux_only():
    """``∂²(dT/dt)/∂u² = 0`` and ``∂/∂u_d + j ∂/∂u_q = k G``, ``G = j(ψ_f/L_d − 2b conj ψ)``: one
    gradient for every vector, so the period's two slopes ``S1 = S0 + Re(conj(u) g)`` and ``S0``
    are the whole input of the on-time equations, as for the induction machine."""
    s, _ = _slope_dq()
    for a in (ud, uq):
        for b in (ud, uq):
            assert sp.diff(s, a, b) == 0
    k = sp.Rational(3, 2) * pp
    b = (1 / ld - 1 / lq) / 2
    G = sp.I * (pf / ld - 2 * b * (psd - sp.I * psq))
    assert sp.simplify(sp.diff(s, ud) - k * sp.re(G)) == 0
    assert sp.simplify(sp.diff(s, uq) - k * sp.im(G)) == 0
    assert not sp.diff(s, ud).has(ud, uq, w, rs)


@pytest.mark.parametrize("machine", [IPM, SPM, dataclasses.replace(IPM, Ld=0.06, Lq=0.03)])
def test_kernel_equals_the_sympy_slope(machine):
    s, _ = _slope_dq()
    f = sp.lambdify((psd, psq, ud, uq, w, rs, ld, lq, pf, pp), s)
    rng = np.random.default_rng(4)
    m = machine.model()
    for _ in range(40):
        theta = rng.uniform(-np.pi, np.pi)
        rho = cmath.exp(1j * theta)
        psi_s = rho * complex(machine.psi_f + rng.uniform(-0.2, 0.1), rng.uniform(-0.4, 0.4))
        u = complex(*rng.uniform(-360, 360, 2))
        omega = rng.uniform(-600, 600)
        s1, s0 = pmsm_torque_slopes(m, omega, psi_s, machine.psi_f * rho, u)
        psi_dq, u_dq = psi_s / rho, u / rho
        args = (machine.Rs, machine.Ld, machine.Lq, machine.psi_f, machine.pp)
        ref1 = f(psi_dq.real, psi_dq.imag, u_dq.real, u_dq.imag, omega, *args)
        ref0 = f(psi_dq.real, psi_dq.imag, 0.0, 0.0, omega, *args)
        scale = abs(ref1) + abs(ref0)  # measured ≤ 9.3e-16 of it
        assert abs(s1 - ref1) <= 1e-14 * scale and abs(s0 - ref0) <= 1e-14 * scale
        assert abs(s1 - s0 - (u.conjugate() * torque_gradient(m, psi_s, machine.psi_f * rho)).real) <= 1e-14 * scale


@pytest.mark.parametrize("machine", [IPM, SPM])
def test_slope_is_the_derivative_of_the_exact_solution(machine):
    """Richardson's one-sided difference of the exact closed form, ``(4T(h) − T(2h) − 3T(0))/(2h)``."""
    m = machine.model()
    omega = machine.pp * rpm_to_rad_s(750.0)
    rho = cmath.exp(0.8j)
    point = mtpa(machine, 7.0)
    psi_s = rho * point.psi_dq
    h = 2e-8
    for k in range(7):
        u = vector_voltage(k, 540.0)
        t = [
            propagation.torque(m, *propagation.propagate(m, omega, psi_s, machine.psi_f * rho, u, x))
            for x in (0.0, h, 2 * h)
        ]
        fd = (4 * t[1] - t[2] - 3 * t[0]) / (2 * h)
        s1, s0 = pmsm_torque_slopes(m, omega, psi_s, machine.psi_f * rho, u)
        assert abs(s1 - fd) <= 1e-9 * (abs(s1) + abs(s0)), (k, s1, fd)  # measured ≤ 1.2e-10


def test_surface_pm_slopes_are_the_induction_machine_slopes_with_a_lossless_rotor():
    """``L_d = L_q = L``: the induction machine's ``torque_slopes`` (Shyu eqs. 5–6, corrected) with
    ``a11 = −Rs/L``, ``a22 = 0`` (``1/τ_σ = Rs/L``), ``k_T = 1.5 pp/L`` and the magnet's flux vector
    ``ψ_f e^{jθ}`` as the rotor flux."""
    L = SPM.Ld
    im = ElectricalModel(
        a11=-SPM.Rs / L, a12=SPM.Rs / L, a21=0.0, a22=0.0, cs_s=1 / L, cs_r=-1 / L, cr_s=0.0, cr_r=0.0,
        kt=1.5 * SPM.pp / L, pp=float(SPM.pp), Rs=SPM.Rs, Rr=0.0,
    )  # fmt: skip
    m = SPM.model()
    rng = np.random.default_rng(8)
    for _ in range(30):
        rho = cmath.exp(1j * rng.uniform(-np.pi, np.pi))
        psi_s = rho * complex(SPM.psi_f + rng.uniform(-0.2, 0.1), rng.uniform(-0.4, 0.4))
        u, omega = complex(*rng.uniform(-360, 360, 2)), rng.uniform(-600, 600)
        ours = pmsm_torque_slopes(m, omega, psi_s, SPM.psi_f * rho, u)
        theirs = torque_slopes(im, omega, psi_s, SPM.psi_f * rho, u)
        scale = abs(ours[0]) + abs(ours[1])  # rounding: measured ≤ 3.4e-16 (s1), 1.9e-16 (s0) of it
        assert abs(ours[0] - theirs[0]) <= 4e-15 * scale and abs(ours[1] - theirs[1]) <= 4e-15 * scale


@pytest.mark.parametrize("machine", [IPM, SPM])
def test_deadbeat_on_time_with_pmsm_slopes_cancels_the_error_to_second_order(machine):
    """Shyu's corrected eq. (19) with the PMSM's slopes: the exact end-of-period torque error of
    zero–active–zero (its centred placement, eq. 20) is below 1 % of the step at 100 µs and second
    order in the period — halving ``Ts`` quarters it (measured ratios 3.77–3.97 from 25 µs down) —
    so the constant-slope on-time carries over as for the induction machine."""
    m = machine.model()
    omega = machine.pp * rpm_to_rad_s(750.0)
    rho = cmath.exp(0.3j)
    psi_s, psi_m = rho * mtpa(machine, 7.0).psi_dq, machine.psi_f * rho
    t0 = propagation.torque(m, psi_s, psi_m)
    u = vector_voltage(3, 540.0)  # the vector that raises the torque fastest here (flux at 32°)
    s1, s0 = pmsm_torque_slopes(m, omega, psi_s, psi_m, u)
    errors, steps = [], []
    for ts in (100e-6, 25e-6, 12.5e-6, 6.25e-6):
        target = t0 + s1 * 0.6 * ts + s0 * 0.4 * ts  # a step the on-time makes with 0.6 Ts of the vector
        t_on, sat = deadbeat_on_time(t0 - target, s1, s0, ts, True)
        # rounding: measured 1.1e-14 (the step T* − T₀, 0.3–7 % of T₀, cancels its leading digits)
        assert not sat and t_on == pytest.approx(0.6 * ts, rel=1e-13, abs=0)
        t1 = 0.5 * (ts - t_on)
        ps, pm = propagation.propagate(m, omega, psi_s, psi_m, 0j, t1)
        ps, pm = propagation.propagate(m, omega, ps, pm, u, t_on)
        ps, pm = propagation.propagate(m, omega, ps, pm, 0j, ts - t1 - t_on)
        errors.append(abs(propagation.torque(m, ps, pm) - target))
        steps.append(target - t0)
    assert errors[0] <= 0.01 * steps[0]
    for a, b in zip(errors[1:], errors[2:]):
        assert 3.4 <= a / b <= 4.1, (a, b)
