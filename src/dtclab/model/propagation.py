"""Exact propagation of the machine model across constant-voltage, constant-speed intervals.

With the stator voltage ``u`` and the electrical speed ``ω_e`` constant, the model of
:mod:`dtclab.model.machine` is linear time-invariant, ``dx/dt = A x + B u`` with ``x = (ψ_s, ψ_r)``::

    A = [[a11, a12], [a21, a22 + j ω_e]],   B = [1, 0]ᵀ

and its solution is exact in closed form (docs/theory/timeline.md)::

    x(t) = x_eq + e^{At} (x(0) − x_eq),     x_eq = −A⁻¹ B u

The 2×2 complex exponential is evaluated with Cayley–Hamilton, which stays exact when the two
eigenvalues coincide (no eigenvector basis needed)::

    e^{At} = e^{μt} [cosh(d t) I + t·sinh(d t)/(d t) · (A − μ I)],
    μ = (a11 + a22 + j ω_e)/2,   d² = ((a11 − a22 − j ω_e)/2)² + a12 a21

All kernels are numba-compiled (``cache=True``) and take the model as an
:class:`~dtclab.model.electrical.ElectricalModel`.

**Both machines, one set of kernels.** A PMSM's record (``kind = 1``) carries it in the induction
machine's state form — the stator flux and, in the rotor-flux slot, the magnet's flux vector
``ψ_m = ψ_f e^{jθ}`` — whose step is the induction machine's (equilibrium gains ``(g, 0)``,
``p21 = 0``, ``p22 = e^{jωt}``) plus a saliency term (:mod:`dtclab.model.pmsm_propagation`). The
speed's constants and an interval's transition are therefore tuples of the same layout for both:
:func:`modes` six complex numbers (the induction machine's ``(μ, δ, d)`` and three zeros), a
transition seven (``(p11, p12, p21, p22)`` and the saliency's ``(s1, s2, s3)``, zeros for the
induction machine and the surface PM). Where the two differ a kernel branches on ``m.kind`` to a
*call* of the PMSM's own kernel; the step, current and torque add the saliency terms only where
they are not zero, so the induction machine computes exactly what it computed before (bit for bit),
and the period loop is compiled once for both machines.
"""

from __future__ import annotations

import cmath
import math

import numba
import numpy as np

from ..common.inlining import alwaysinline, noinline
from .pmsm_propagation import compose as pmsm_compose
from .pmsm_propagation import speed_constants as pmsm_speed_constants
from .pmsm_propagation import transition as pmsm_transition
from .series import INV_FACTORIALS

_SERIES_LIMIT = 0.05  # |z| below which cosh(z) and sinh(z)/z use their Taylor series (next term < 1e-20)


@numba.njit(cache=True)
def modes(m, omega_e: float):
    """The constants of ``e^{At}`` at one speed, six complex numbers: for the induction machine
    ``(μ, δ, d, 0, 0, 0)`` with ``μ = (a11 + a22 + jω_e)/2``, ``δ = (a11 − a22 − jω_e)/2`` and
    ``d² = δ² + a12 a21`` (the eigenvalues are ``μ ± d``); for a PMSM its
    :func:`~dtclab.model.pmsm_propagation.speed_constants` ``(μ, d², ω, g, h, κ)``.

    Parameters
    ----------
    m : ElectricalModel
    omega_e : float
        Electrical rotor speed [rad/s].
    """
    if m.kind != 0.0:
        return pmsm_speed_constants(m, omega_e)
    a22 = m.a22 + 1j * omega_e
    delta = 0.5 * (m.a11 - a22)
    return 0.5 * (m.a11 + a22), delta, cmath.sqrt(delta * delta + m.a12 * m.a21), 0j, 0j, 0j


@numba.njit(cache=True)
def transition_from(m, md, dt: float):
    """Transition Φ = e^{A dt} as seven entries ``(p11, p12, p21, p22, s1, s2, s3)``, from the speed's
    :func:`modes` ``md`` (callers that evaluate many intervals at one speed compute them once): the
    2×2 matrix and, for a PMSM, its saliency terms (:func:`~dtclab.model.pmsm_propagation.transition`,
    a call; zeros for the induction machine).

    ``Φ = ch·I + sh·(A − μI)`` with ``ch = e^{μdt} cosh z``, ``sh = e^{μdt} dt sinh(z)/z``,
    ``z = d·dt``. With ``|z| < 0.05`` they are evaluated with one complex exponential and the
    series of ``cosh z`` and ``sinh(z)/z`` (exact as the eigenvalues coincide); otherwise from
    the two eigenvalue exponentials ``e^± = e^{(μ±d)dt}``: ``ch = (e⁺ + e⁻)/2``,
    ``sh = (e⁺ − e⁻)/(2d)``, whose difference loses at most ``log10(1/0.05)`` ≈ 1.3 digits and
    which cannot overflow (Re λ < 0). Two exponentials instead of four transcendental complex
    functions: ≈ 3× faster than ``exp``, ``cosh`` and ``sinh`` of the Cayley–Hamilton form.

    Parameters
    ----------
    m : ElectricalModel
        Model coefficients.
    md : tuple
        ``modes(m, omega_e)``.
    dt : float
        Interval length [s], >= 0.
    """
    if m.kind != 0.0:
        return pmsm_transition(m, md, dt)
    mu = md[0]
    delta = md[1]
    d = md[2]
    z = d * dt
    if z.real * z.real + z.imag * z.imag < _SERIES_LIMIT * _SERIES_LIMIT:
        return _series_transition(m, md, dt, z, cmath.exp(mu * dt))
    e1 = cmath.exp((mu + d) * dt)
    e2 = cmath.exp((mu - d) * dt)
    ch = 0.5 * (e1 + e2)
    sh = 0.5 * (e1 - e2) / d
    return ch + sh * delta, sh * m.a12, sh * m.a21, ch - sh * delta, 0j, 0j, 0j


@numba.njit(cache=True, inline="always")
def _series_transition(m, md, dt: float, z: complex, emu: complex):
    """Φ(dt) of :func:`transition_from` where ``|z| = |d·dt| < 0.05``, from ``emu = e^{μ dt}``: the
    series of ``cosh z`` and ``sinh(z)/z``."""
    delta = md[1]
    z2 = z * z
    ch = emu * (1.0 + z2 * (0.5 + z2 * (1.0 / 24.0 + z2 * (1.0 / 720.0 + z2 * INV_FACTORIALS[8]))))
    sh = emu * dt * (1.0 + z2 * (1.0 / 6.0 + z2 * (1.0 / 120.0 + z2 * (1.0 / 5040.0 + z2 * INV_FACTORIALS[9]))))
    return ch + sh * delta, sh * m.a12, sh * m.a21, ch - sh * delta, 0j, 0j, 0j


#: ``|Re w|``, ``|Im w|`` up to which :func:`small_exp` takes ``e^w`` by its series.
SMALL_EXP_LIMIT = 0.01
#: ``|y|`` [rad] up to which :func:`unit_rotation` is ``e^{jy}`` to rounding.
SMALL_ROTATION = 0.05


@numba.njit(cache=True, inline="always")
def unit_rotation(y: float) -> complex:
    """``e^{jy}`` for ``|y| <= 0.05`` [rad]: the Taylor series of cos through ``y⁸/8!`` and of sin
    through ``y⁷/7!`` (the first terms left out, ``y¹⁰/10!`` and ``y⁹/9!``, are below 3e-20 and
    6e-18: within rounding; a cosine stopped at ``y⁶/6!`` is off by up to 1e-15, 4 ulp, at
    0.05 rad). The metrics' rotation steps and :func:`small_exp` use it."""
    f = INV_FACTORIALS
    y2 = y * y
    c = 1.0 - y2 * (0.5 - y2 * (f[4] - y2 * (f[6] - y2 * f[8])))
    sn = y * (1.0 - y2 * (f[3] - y2 * (f[5] - y2 * f[7])))
    return complex(c, sn)


@numba.njit(cache=True, inline="always")
def small_exp(w: complex) -> complex:
    """``e^w`` for ``|Re w|, |Im w| <= 0.01``: ``e^x`` through ``x⁷/7!`` (the first term left out
    is below 3e-21) times :func:`unit_rotation` of ``y`` — within half an ulp of ``cmath.exp``, at
    a fraction of its three libm calls."""
    x = w.real
    f = INV_FACTORIALS
    ex = 1.0 + x * (1.0 + x * (f[2] + x * (f[3] + x * (f[4] + x * (f[5] + x * (f[6] + x * f[7]))))))
    return ex * unit_rotation(w.imag)


@numba.njit(cache=True, inline="always")
def transition_near(m, md, dt: float):
    """Φ(dt) within an ulp of :func:`transition_from` — its ``e^{μ dt}`` by :func:`small_exp` where
    that applies — for evaluations *outside* the closed loop: the metrics' quadrature nodes and
    dense output (``dtclab.engine.trajectory``), where a last-bit difference changes a result by
    rounding only. The plant and the controllers keep :func:`transition_from`: there a last-bit
    change would be carried on by the loop. A PMSM's is :func:`transition_from`'s."""
    if m.kind != 0.0:
        return pmsm_transition(m, md, dt)
    mu = md[0]
    z = md[2] * dt
    w = mu * dt
    if (
        z.real * z.real + z.imag * z.imag < _SERIES_LIMIT * _SERIES_LIMIT
        and abs(w.real) <= SMALL_EXP_LIMIT
        and abs(w.imag) <= SMALL_EXP_LIMIT
    ):
        return _series_transition(m, md, dt, z, small_exp(w))
    return transition_from(m, md, dt)


@numba.njit(cache=True)
def spectral_bound(m, omega_e: float) -> float:
    """ρ [1/s]: the largest absolute row sum of A at ``omega_e`` [rad/s], a bound on ‖A‖ and on
    the eigenvalues' magnitudes. A PMSM's stationary-frame solution holds the exponents ``jω``
    (the magnet), ``0`` and ``2jω`` (the rotating input's response turned by the rotor) and
    ``jω + μ ± d`` (its rotor-frame modes, ``|μ ± d| <= Rs a + max(Rs|b|, |ω|)``), all within
    ``ρ = Rs/min(L_d, L_q) + 2|ω|``."""
    if m.kind != 0.0:
        return m.Rs * (m.inv_sum + abs(m.inv_dif)) + 2.0 * abs(omega_e)
    a22 = abs(complex(m.a22, omega_e))
    return max(abs(m.a11) + abs(m.a12), abs(m.a21) + a22)


#: Two interval lengths closer than ``REUSE_EPS / ρ`` share one transition matrix
#: (:func:`reuse_tolerance`).
REUSE_EPS = 2.0 * 2.220446049250313e-16


@numba.njit(cache=True)
def reuse_tolerance(m, omega_e: float) -> float:
    """Largest length difference [s] for which Φ(h') may stand for Φ(h): ``2ε/ρ``
    (:func:`spectral_bound`, ε the double-precision epsilon).

    ``Φ(h) = Φ(h') e^{A(h − h')}``, so ``‖Φ(h) − Φ(h')‖ ≤ ‖Φ(h')‖ (e^{ρ|h − h'|} − 1) ≈ 2ε ‖Φ(h')‖``:
    the substitute differs from the matrix by two units of rounding, what evaluating Φ(h) itself
    commits. That is the case the tolerance is for: lengths that are equal but for rounding, as the
    mirrored pieces of a centred sequence, whose lengths are differences of offsets within the
    period and differ by at most ~1 ulp of Ts (2.7e-20 s at Ts = 133 µs; the tolerance is 7e-19 s
    for the kaboli2008 machine at 1300 rpm, ρ ≈ 630 1/s).
    """
    return REUSE_EPS / spectral_bound(m, omega_e)


@numba.njit(cache=True, inline="always")
def magnitude(z: complex) -> float:
    """``|z|`` as ``sqrt(re² + im²)``: within about 1 ulp of ``abs(z)`` (libm's ``hypot``, which
    numba calls and which guards against overflow, about a fifth of the metrics' node cost), for
    values as far from overflow as fluxes and currents are."""
    return math.sqrt(z.real * z.real + z.imag * z.imag)


@numba.njit(cache=True, inline="always")
def product(m, p, q):
    """Φ(a)Φ(b) = Φ(a + b) of two transitions at one speed (:func:`transition_from`'s seven
    entries): the product of the 2×2 matrices, or with saliency (an interior PMSM, ``m`` its
    model) their composition :func:`~dtclab.model.pmsm_propagation.compose` (a call; the two
    intervals commute)."""
    if p[4] != 0j or p[5] != 0j or q[4] != 0j or q[5] != 0j:
        return pmsm_compose(q, p, m.psi_f * m.psi_f)
    return (
        p[0] * q[0] + p[1] * q[2],
        p[0] * q[1] + p[1] * q[3],
        p[2] * q[0] + p[3] * q[2],
        p[2] * q[1] + p[3] * q[3],
        0j,
        0j,
        0j,
    )


@numba.njit(cache=True)
def transition(m, omega_e: float, dt: float):
    """Transition Φ = e^{A dt} as its seven entries (:func:`transition_from`).

    Parameters
    ----------
    m : ElectricalModel
        Model coefficients.
    omega_e : float
        Electrical rotor speed [rad/s].
    dt : float
        Interval length [s], >= 0.
    """
    return transition_from(m, modes(m, omega_e), dt)


@numba.njit(cache=True)
def equilibrium_gain(m, omega_e: float):
    """Gains (g_s, g_r) with x_eq = (g_s u, g_r u), the equilibrium under a constant voltage u (a
    PMSM's ``(g, 0)``: :func:`~dtclab.model.pmsm_propagation.speed_constants`).

    Parameters
    ----------
    m : ElectricalModel
    omega_e : float
        Electrical rotor speed [rad/s].
    """
    if m.kind != 0.0:
        return pmsm_speed_constants(m, omega_e)[3], 0j
    a22 = m.a22 + 1j * omega_e
    g_s = -1.0 / (m.a11 - m.a12 * m.a21 / a22)
    g_r = -m.a21 * g_s / a22
    return g_s, g_r


@numba.njit(cache=True)
def step(psi_s: complex, psi_r: complex, u: complex, phi, gain):
    """Advance the state by one interval with a precomputed Φ and equilibrium gain.

    The induction machine's ``x_eq + Φ (x − x_eq)``; with saliency (an interior PMSM,
    :mod:`dtclab.model.pmsm_propagation`) plus ``ψ_m² [s1 conj(ψ_s − g u) + s2 conj(u)] + s3 u``
    (``s1 = 0`` implies ``s3 = 0``: both are proportional to the transition's ``φ₂``).

    LLVM inlines it at every call site and keeps the saliency term a call
    (:mod:`dtclab.common.inlining`): the induction machine's segments pay no call.

    Returns the new ``(ψ_s, ψ_r)`` [Wb].
    """
    alwaysinline()
    es = psi_s - gain[0] * u
    er = psi_r - gain[1] * u
    new_s = gain[0] * u + phi[0] * es + phi[1] * er
    new_r = gain[1] * u + phi[2] * es + phi[3] * er
    if phi[4] != 0j or phi[5] != 0j:
        new_s += _saliency_step(psi_r, es, u, phi[4], phi[5], phi[6])
    return new_s, new_r


@numba.njit(cache=True)
def _saliency_step(psi_r: complex, es: complex, u: complex, s1: complex, s2: complex, s3: complex) -> complex:
    """:func:`saliency_term` kept a call (:func:`~dtclab.common.inlining.noinline`): the loop's
    kernels pay no code for it on the induction machine."""
    noinline()
    return saliency_term(psi_r, es, u, s1, s2, s3)


@numba.njit(cache=True, inline="always")
def saliency_term(psi_r: complex, es: complex, u: complex, s1: complex, s2: complex, s3: complex) -> complex:
    """:func:`step`'s saliency term ``ψ_m² [s1 conj(ψ_s − g u) + s2 conj(u)] + s3 u`` [Wb],
    ``es = ψ_s − g u``; in line where a PMSM's state is stepped many times (the metrics' nodes)."""
    return psi_r * psi_r * (s1 * np.conj(es) + s2 * np.conj(u)) + s3 * u


@numba.njit(cache=True)
def propagate(m, omega_e: float, psi_s: complex, psi_r: complex, u: complex, dt: float):
    """Exact state after ``dt`` seconds of constant voltage ``u`` [V] and speed ``omega_e`` [rad/s]."""
    return step(psi_s, psi_r, u, transition(m, omega_e, dt), equilibrium_gain(m, omega_e))


@numba.njit(cache=True)
def stator_current(m, psi_s: complex, psi_r: complex) -> complex:
    """i_s = (ψ_s − (Lm/Lr) ψ_r)/(σ Ls) [A]; a PMSM's ``cs_s ψ_s + cs_r ψ_m + c_sal ψ_m² conj(ψ_s)``
    (the last term only with saliency). Scalars or arrays."""
    i = m.cs_s * psi_s + m.cs_r * psi_r
    if m.c_sal != 0.0:
        i = i + m.c_sal * psi_r * psi_r * np.conj(psi_s)
    return i


@numba.njit(cache=True)
def rotor_current(m, psi_s: complex, psi_r: complex) -> complex:
    """i_r = (ψ_r − (Lm/Ls) ψ_s)/(σ Lr) [A] (zero for a PMSM: no rotor winding)."""
    return m.cr_s * psi_s + m.cr_r * psi_r


@numba.njit(cache=True)
def torque(m, psi_s: complex, psi_r: complex) -> float:
    """T = 1.5 pp Lm/(σ Ls Lr) Im(ψ_s conj ψ_r) = 1.5 pp Im(conj ψ_s · i_s) [N·m]; a PMSM's
    ``kt Im(ψ_s conj ψ_m) + k_sal Im((conj(ψ_s) ψ_m)²)`` (the last term only with saliency).
    Scalars or arrays."""
    t = m.kt * (psi_s * np.conj(psi_r)).imag
    if m.k_sal != 0.0:
        x = np.conj(psi_s) * psi_r
        t = t + m.k_sal * (x * x).imag
    return t


@numba.njit(cache=True)
def torque_change(m, psi_s: complex, psi_r: complex, d_s: complex, d_r: complex) -> float:
    """The first-order change of :func:`torque` [N·m] at ``(ψ_s, ψ_r)`` when the state moves by
    ``(d_s, d_r)`` [Wb]: ``kt Im(d_s conj ψ_r + ψ_s conj d_r)`` plus, with saliency,
    ``2 k_sal Im(x (conj(d_s) ψ_r + conj(ψ_s) d_r))``, ``x = conj(ψ_s) ψ_r``."""
    t = m.kt * (d_s * np.conj(psi_r) + psi_s * np.conj(d_r)).imag
    if m.k_sal != 0.0:
        x = np.conj(psi_s) * psi_r
        t = t + 2.0 * m.k_sal * (x * (np.conj(d_s) * psi_r + np.conj(psi_s) * d_r)).imag
    return t


@numba.njit(cache=True)
def propagate_sequence(m, omega_e: float, u, dt: float, psi_s0: complex, psi_r0: complex):
    """States at the len(u)+1 edges of consecutive intervals of length ``dt`` [s].

    ``u[n]`` [V] is held on interval n. Returns arrays ``psi_s, psi_r`` [Wb].
    """
    n = u.shape[0]
    psi_s = np.empty(n + 1, np.complex128)
    psi_r = np.empty(n + 1, np.complex128)
    psi_s[0] = psi_s0
    psi_r[0] = psi_r0
    phi = transition(m, omega_e, dt)
    gain = equilibrium_gain(m, omega_e)
    for k in range(n):
        psi_s[k + 1], psi_r[k + 1] = step(psi_s[k], psi_r[k], u[k], phi, gain)
    return psi_s, psi_r
