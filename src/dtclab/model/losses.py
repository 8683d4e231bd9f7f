"""Inverter losses from a device model: the switching energy of every leg commutation.

Device model (switching): a commutation of leg x dissipates ::

    E = e_sw · |i_x| · Vdc

``i_x`` the phase current the leg commutates, at the instant of the commutation, ``Vdc`` the
DC-link voltage it blocks. Switching energy proportional to the switched current and voltage is
the usual linear scaling of datasheet switching energies measured at one (V, I) test point.
A leg's switching cycle is two commutations (the device carrying the current turns on once and
off once), so a datasheet's total switching energy ``E_ts = E_on + E_off`` at ``(V_ref, I_ref)``
gives ``e_sw = E_ts / (2 · V_ref · I_ref)``.

Default (:data:`E_SW_DEFAULT`): the 600 V / 30 A IGBT class — the nominal ratings of the inverter
switches in Kaboli et al. 2008, Table 3 — taken from the Bourns BIDNW30N60H3 datasheet
(600 V, 30 A trench field-stop IGBT; inductive load, V_CE = 400 V, I_C = 30 A, V_GE = 15 V,
R_G = 10 Ω, T_C = 25 °C): E_on = 1.85 mJ, E_off = 0.45 mJ, E_ts = 2.3 mJ, hence
``e_sw = 2.3 mJ / (2 · 400 V · 30 A) = 9.58e-8 J/(A·V)``. Left out: the diode's own
reverse-recovery energy (not in that table), the dependence on junction temperature (energies
at a hot junction are higher than these 25 °C values) and any non-linearity in current; set
``inverter.e_sw`` for another device.

The metric ``switching_loss_w`` (:mod:`dtclab.engine.metrics`) is the energy of the commutations
in the metrics window divided by its length; the currents are those of the exact solution at the
commutation instants (every recorded segment starts with the exact state, so the current at a
segment's first instant is exact, not interpolated).
"""

from __future__ import annotations

import math

import numba

from .propagation import stator_current

#: Datasheet test point of the default device class (Bourns BIDNW30N60H3, see the module docstring).
DATASHEET_E_TS = 2.3e-3  # [J] E_on + E_off
DATASHEET_V = 400.0  # [V]
DATASHEET_I = 30.0  # [A]
#: Default energy per commutation per ampere and volt [J/(A·V)].
E_SW_DEFAULT = DATASHEET_E_TS / (2.0 * DATASHEET_V * DATASHEET_I)

_COS120 = -0.5
_SIN120 = math.sqrt(3.0) / 2.0


@numba.njit(cache=True)
def phase_currents(i_s: complex):
    """Phase currents ``(i_a, i_b, i_c)`` [A] of a space vector (amplitude-invariant Clarke,
    balanced phases): ``i_a = Re i_s``, ``i_b = Re(i_s e^{−j2π/3})``, ``i_c = Re(i_s e^{+j2π/3})``."""
    re = i_s.real
    im = i_s.imag
    return re, _COS120 * re + _SIN120 * im, _COS120 * re - _SIN120 * im


@numba.njit(cache=True)
def window_switching(m, seg, t_a: float, t_b: float, e_sw: float):
    """Leg commutations at segment boundaries ``t_a <= t < t_b`` (the window is half-open like a
    period: the bits that differ between consecutive switching states) and their switching
    energy [J].

    Parameters
    ----------
    m : ElectricalModel
        The plant model the segments were propagated with.
    seg : ndarray (SEGMENT_DTYPE)
        The recorded exact solution.
    t_a, t_b : float
        Window [s].
    e_sw : float
        Energy per commutation per ampere and volt [J/(A·V)].

    Returns
    -------
    (int, float)
        Commutations, energy [J].
    """
    count = 0
    energy = 0.0
    for i in range(1, seg.shape[0]):
        r = seg[i]
        changed = r.state ^ seg[i - 1].state
        if changed == 0 or not (t_a <= r.t < t_b):
            continue
        ia, ib, ic = phase_currents(stator_current(m, r.psi_s, r.psi_r))
        amps = 0.0
        for bit, i_x in ((4, ia), (2, ib), (1, ic)):  # state = 4·Sa + 2·Sb + Sc
            if changed & bit:
                amps += abs(i_x)
                count += 1
        energy += e_sw * r.vdc * amps
    return count, energy
