"""Evaluate the exact piecewise solution recorded by the engine.

Each segment record holds the state at its start, its length, the commanded switching state, Vdc,
the voltage actually applied (with dead time and device drops, not the state's) and the electrical
speed used; inside a segment the state is ``x(τ) = x_eq + e^{Aτ}(x_0 − x_eq)``
(:mod:`dtclab.model.propagation`). Two evaluations are offered:

* :func:`evaluate_at` — the state at arbitrary sorted times (dense output, figures);
* :func:`gauss_nodes` — Gauss–Legendre nodes and weights on every segment inside a window, so that
  window integrals of smooth functions of the state (torque, its square, current harmonics) are
  exact to ~1e-9. Within a segment the state is ``x_eq + Σ c_i e^{λ_i τ}``; segments are
  sub-divided until ``ρ·h ≤ 0.25`` (ρ ≥ |λ| a bound on the eigenvalues), and the 3-point rule,
  exact for polynomials of degree 5, leaves an error of order ``(ρh)⁶`` times the size of the
  deviation from equilibrium ``|x_0 − x_eq|`` relative to the state — measured ~1e-9 on the
  ripple of a duty-ratio run, where that ratio is ~100. (A 2-point rule, tried, was 1e4× worse
  there.) The test suite checks the metrics against brute-force integration.

A PMSM's segments (``ElectricalModel.kind = 1``) are evaluated by the same kernels: its state is
the sum of rotating terms (:func:`~dtclab.model.propagation.spectral_bound` bounds their
exponents), and its nodes are stepped from node to node with the full step (the saliency term
depends on the state itself, not only on its deviation from an equilibrium).
"""

from __future__ import annotations

import numba
import numpy as np

from ..model.propagation import (
    equilibrium_gain,
    magnitude,
    modes,
    product,
    reuse_tolerance,
    saliency_term,
    spectral_bound,
    stator_current,
    step,
    torque,
    transition_near,
)

GAUSS_POINTS = 3  # equally spaced nodes (−ξ, 0, ξ): gauss_nodes steps from one to the next
_X, _W = np.polynomial.legendre.leggauss(GAUSS_POINTS)
GAUSS_X = np.ascontiguousarray(_X)
GAUSS_W = np.ascontiguousarray(_W)
H_RHO = 0.25  # sub-interval length × eigenvalue bound
_SLOTS = 4  # (offset, length) pairs whose node transition matrices gauss_nodes keeps


@numba.njit(cache=True)
def evaluate_at(m, seg, times):
    """States ``(ψ_s, ψ_r)`` [Wb] and switching state at sorted ``times`` [s] inside the recording."""
    n = times.shape[0]
    ps = np.empty(n, np.complex128)
    pr = np.empty(n, np.complex128)
    st = np.empty(n, np.int64)
    nseg = seg.shape[0]
    i = 0
    w_key = np.nan
    md = modes(m, 0.0)
    gain = (0j, 0j)
    for q in range(n):
        t = times[q]
        while i + 1 < nseg and seg[i + 1].t <= t:
            i += 1
        tau = t - seg[i].t
        if tau > seg[i].dt:
            tau = seg[i].dt
        if tau < 0.0:
            tau = 0.0
        r = seg[i]
        if r.omega_e != w_key:  # the speed's constants, reused while it stays the same
            w_key = r.omega_e
            md = modes(m, w_key)
            gain = equilibrium_gain(m, w_key)
        u = r.u
        ps[q], pr[q] = step(r.psi_s, r.psi_r, u, transition_near(m, md, tau), gain)
        st[q] = r.state
    return ps, pr, st


@numba.njit(cache=True)
def sub_intervals(m, seg, t_a: float, t_b: float) -> int:
    """Quadrature sub-intervals on ``[t_a, t_b]`` (:func:`gauss_nodes` puts its nodes on each):
    every segment split until ``ρ·h <= 0.25`` (:func:`_pieces`)."""
    w_key = np.nan
    hmax = 0.0
    inv = 0.0
    count = 0
    for i in range(seg.shape[0]):
        lo = max(seg[i].t, t_a)
        hi = min(seg[i].t + seg[i].dt, t_b)
        if hi > lo:
            if seg[i].omega_e != w_key:
                w_key = seg[i].omega_e
                hmax = H_RHO / spectral_bound(m, w_key)
                inv = 1.0 / hmax
            count += _pieces(hi - lo, hmax, inv)
    return count


@numba.njit(cache=True, inline="always")
def _pieces(length: float, hmax: float, inv: float) -> int:
    """``ceil(length / hmax)``, the sub-intervals of a segment; without the division where the
    product with ``inv = 1/hmax`` (within 2 ulp of the quotient) is clearly at most 1."""
    if length * inv <= 1.0 - 1e-9:
        return 1
    return int(np.ceil(length / hmax))


@numba.njit(cache=True, inline="always")
def _slot(phis, c: int, k: int):
    """The seven entries of the transition kept in ``phis[c, k]``."""
    return (phis[c, k, 0], phis[c, k, 1], phis[c, k, 2], phis[c, k, 3], phis[c, k, 4], phis[c, k, 5], phis[c, k, 6])


@numba.njit(cache=True, inline="always")
def _salient_step(psi_s: complex, psi_r: complex, u: complex, phi, g: complex):
    """:func:`~dtclab.model.propagation.step` of a PMSM (equilibrium gains ``(g, 0)``) with its
    saliency term in line: the nodes step with it three times per sub-interval, where the loop's
    step keeps it a call."""
    es = psi_s - g * u
    salient = saliency_term(psi_r, es, u, phi[4], phi[5], phi[6])
    return (g * u + phi[0] * es + phi[1] * psi_r) + salient, phi[3] * psi_r


@numba.njit(cache=True)
def gauss_nodes(m, seg, t_a: float, t_b: float, gx, gw):
    """Quadrature nodes on ``[t_a, t_b]``: ``Σ w f(t)`` ≈ ``∫ f dt`` for smooth f of the state.

    Returns ``(t, w, ψ_s, |ψ_s|, T, i_s)``: node times [s], weights [s], stator flux and its
    magnitude [Wb], torque [N·m], stator current [A]. Quantities that depend only on the speed (equilibrium gain, eigenvalue
    bound, the modes of ``e^{At}``) are reused while the speed stays the same, and the node transition matrices of
    the last few (segment offset, sub-interval length) pairs while they recur, which makes fixed-length plans
    (hysteresis DTC, also with the dead time's two pieces per switching period) cheap.

    The node matrices of a segment inside the window are those of its recorded length ``dt`` (the
    one the plant was propagated over: a difference of offsets in the period, while ``hi − lo`` is a
    difference of absolute times, ~1 ulp of t apart), so that lengths equal but for rounding — the
    mirrored pieces of a centred sequence — match a kept pair within
    :func:`~dtclab.model.propagation.reuse_tolerance` (2ε/ρ: Φ within ~2ε) and share its matrices,
    and a first sub-interval twice as long as a kept one that also starts its segment (the middle
    zero piece t0/2 after the outer t0/4) takes their squares. Node times and weights stay those of
    ``hi − lo``: the weights' sum is the window (a weight from ``dt`` would differ by ~1 ulp of t,
    which the cancellation in ``current_thd`` and ``ripple_factor`` amplifies beyond 1e-12 when
    tried); a node state from ``dt`` differs by ~1 ulp of t times the state's rate, at random.
    """
    nseg = seg.shape[0]
    nq = gx.shape[0]
    count = sub_intervals(m, seg, t_a, t_b)
    tn = np.empty(count * nq)
    wn = np.empty(count * nq)
    ps = np.empty(count * nq, np.complex128)
    fl = np.empty(count * nq)
    tq = np.empty(count * nq)
    cur = np.empty(count * nq, np.complex128)
    phis = np.empty((_SLOTS, 2, 7), np.complex128)  # Φ(τ_0) and the node-to-node Φ(ξh/2)
    salient = m.kind != 0.0
    key_off = np.full(_SLOTS, np.nan)
    key_len = np.full(_SLOTS, np.nan)
    victim = 0
    w_key = np.nan
    gain = (0j, 0j)
    md = modes(m, 0.0)
    tol = 0.0
    hmax = 0.0
    inv = 0.0
    q = 0
    for i in range(nseg):
        r = seg[i]
        lo = max(r.t, t_a)
        hi = min(r.t + r.dt, t_b)
        if hi <= lo:
            continue
        if r.omega_e != w_key:
            w_key = r.omega_e
            hmax = H_RHO / spectral_bound(m, w_key)
            inv = 1.0 / hmax
            gain = equilibrium_gain(m, w_key)
            md = modes(m, w_key)
            tol = reuse_tolerance(m, w_key)
            key_off[:] = np.nan
        nsub = _pieces(hi - lo, hmax, inv)
        h = (hi - lo) / nsub if nsub > 1 else hi - lo  # (x / 1 is x: the same lengths without the division)
        inside = lo == r.t and hi == r.t + r.dt
        hp = (r.dt / nsub if nsub > 1 else r.dt) if inside else h  # the sub-interval length of the node matrices
        u = r.u
        eq_s = gain[0] * u  # x(τ) = x_eq + Φ(τ)(x_0 − x_eq): the deviation is fixed per segment
        eq_r = gain[1] * u
        es = r.psi_s - eq_s
        er = r.psi_r - eq_r
        for s in range(nsub):
            a = lo + s * h
            off = s * hp if inside else a - r.t
            c = -1
            for slot in range(_SLOTS):
                if abs(off - key_off[slot]) <= tol and abs(hp - key_len[slot]) <= tol:
                    c = slot
                    break
            if c < 0:
                twice = -1
                if off == 0.0:
                    for slot in range(_SLOTS):
                        if key_off[slot] == 0.0 and abs(hp - 2.0 * key_len[slot]) <= tol:
                            twice = slot
                            break
                c = victim
                victim = (victim + 1) % _SLOTS
                if twice >= 0:  # Φ(2τ) = Φ(τ)²: the first node and the node spacing of a twice-as-long piece
                    for k in range(2):
                        p = _slot(phis, twice, k)
                        p = product(m, p, p)
                        for e in range(7):
                            phis[c, k, e] = p[e]
                else:
                    # Φ at the first node, and Φ(ξh/2) from node to node: Φ(τ_{j+1}) = Φ(ξh/2) Φ(τ_j)
                    # (two exponentials instead of three; the nodes are equally spaced)
                    p = transition_near(m, md, off + 0.5 * hp * (gx[0] + 1.0))
                    for e in range(7):
                        phis[c, 0, e] = p[e]
                    p = transition_near(m, md, 0.5 * hp * (gx[1] - gx[0]))
                    for e in range(7):
                        phis[c, 1, e] = p[e]
                key_off[c] = off
                key_len[c] = hp
            x_s = eq_s
            x_r = eq_r
            if salient:  # the full step from the segment's start, then from node to node
                x_s, x_r = _salient_step(r.psi_s, r.psi_r, u, _slot(phis, c, 0), gain[0])
            d_s = phis[c, 0, 0] * es + phis[c, 0, 1] * er  # the deviation from x_eq at the first node
            d_r = phis[c, 0, 2] * es + phis[c, 0, 3] * er
            for j in range(nq):
                if salient:
                    if j > 0:
                        x_s, x_r = _salient_step(x_s, x_r, u, _slot(phis, c, 1), gain[0])
                else:
                    if j > 0:
                        d_s, d_r = (
                            phis[c, 1, 0] * d_s + phis[c, 1, 1] * d_r,
                            phis[c, 1, 2] * d_s + phis[c, 1, 3] * d_r,
                        )
                    x_s = eq_s + d_s
                    x_r = eq_r + d_r
                ps[q] = x_s
                fl[q] = magnitude(x_s)
                tq[q] = torque(m, x_s, x_r)
                cur[q] = stator_current(m, x_s, x_r)
                tn[q] = a + 0.5 * h * (gx[j] + 1.0)
                wn[q] = 0.5 * h * gw[j]
                q += 1
    return tn, wn, ps, fl, tq, cur
