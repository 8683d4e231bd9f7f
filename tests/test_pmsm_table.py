"""The switching table of conventional DTC on a PMSM (Zhong, Rahman, Hu & Lim 1997) and the zero
vector's effect on a PMSM, from the exact plant.

Zhong et al.'s table is Kaboli's strategy D (``control.table = "D"``, a PMSM's default): with the
stator flux in sector k, ``U_{k+1}`` raises torque and flux, ``U_{k+2}`` raises the torque and
lowers the flux, ``U_{k−1}`` lowers the torque and raises the flux, ``U_{k−2}`` lowers both — the
reverse vectors, no zero vector. The paper itself could not be retrieved here; the table is
derived below from the machine: each vector's effect on T and |ψ_s| over a few microseconds of the
exact solution, at every position in the sector (its central ±25°: near a sector's edge a vector
at right angles to the flux moves |ψ_s| only by the resistive drop, the table's known ambiguity).
"""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from dtclab.control.tables import table_vector
from dtclab.model.inverter import vector_voltage
from dtclab.model.loadangle import angle_slope, load_angle
from dtclab.model.mtpa import mtpa
from dtclab.model.pmsm import pmsm_preset
from dtclab.model.propagation import propagate, torque

IPM = pmsm_preset("pmsm-2.2kW")
M = IPM.model()
VDC = 540.0
D = 3  # Kaboli's strategy D, Zhong et al.'s table


def _state(flux_angle: float, psi: float, torque_ref: float):
    """The stator flux of magnitude ``psi`` at the stationary angle ``flux_angle`` with the load angle
    of ``torque_ref``: ``(ψ_s, ψ_m)``."""
    delta, ok = load_angle(M, psi, torque_ref)
    assert ok
    theta = flux_angle - delta
    return psi * cmath.exp(1j * flux_angle), IPM.psi_f * cmath.exp(1j * theta)


@pytest.mark.parametrize("speed_rpm, torque_ref", [(750.0, 7.0), (150.0, 14.0), (0.0, 7.0), (750.0, -7.0)])
def test_the_table_does_what_the_comparators_ask_in_every_sector(speed_rpm, torque_ref):
    omega_e = IPM.pp * speed_rpm * math.pi / 30.0
    psi = mtpa(IPM, torque_ref).flux
    dt = 5e-6
    for sector in range(1, 7):
        centre = (sector - 1) * math.pi / 3.0
        for offset in np.linspace(-25.0, 25.0, 11) * math.pi / 180.0:
            ps, pm = _state(centre + offset, psi, torque_ref)
            t0 = torque(M, ps, pm)
            for torque_up in (True, False):
                for flux_up in (True, False):
                    vec = table_vector(D, sector, torque_up, flux_up)
                    assert vec != 0  # no zero vector in Zhong et al.'s table
                    s1, m1 = propagate(M, omega_e, ps, pm, vector_voltage(vec, VDC), dt)
                    assert (torque(M, s1, m1) > t0) == torque_up, (sector, offset, vec)
                    assert (abs(s1) > abs(ps)) == flux_up, (sector, offset, vec)


def test_near_base_speed_the_forward_flux_lowering_vector_no_longer_raises_the_torque():
    """The table's limit: at 1500 rpm (the rated speed, near base speed at 540 V) the back-EMF
    ``ω_e |ψ_s|`` (260 V) exceeds the tangential part of ``U_{k+2}`` where the flux is at the
    sector's trailing edge (0.57 · 360 V): there the vector the table gives for "torque up, flux
    down" lowers the torque — the comparators then ask for it again, and the flux falls until
    ``U_{k+1}`` is chosen."""
    omega_e = IPM.pp * 1500.0 * math.pi / 30.0
    psi = mtpa(IPM, 3.0).flux
    ps, pm = _state(-25.0 * math.pi / 180.0, psi, 3.0)
    vec = table_vector(D, 1, True, False)
    s1, m1 = propagate(M, omega_e, ps, pm, vector_voltage(vec, VDC), 5e-6)
    assert vec == 3 and torque(M, s1, m1) < torque(M, ps, pm)
    ps, pm = _state(25.0 * math.pi / 180.0, psi, 3.0)  # at the leading edge it still does
    assert torque(M, *propagate(M, omega_e, ps, pm, vector_voltage(vec, VDC), 5e-6)) > torque(M, ps, pm)


def test_the_zero_vector_turns_the_torque_down_at_the_rotors_speed():
    """With the zero vector the stator flux stands still while the magnet turns on: the load angle
    falls at ω_e and the torque at ``ω_e ∂T/∂δ`` (plus the resistive drop's share, here 8 %) — a rate
    the speed sets: 6.8 kN·m/s at 750 rpm and 7 N·m, against the 22.4 kN·m/s of the reverse vector,
    and little at standstill (the resistive drop alone), where the reverse vectors lower it 32 times faster.
    (An induction machine's zero vector lowers the torque at a rate set by its rotor and leakage time
    constants, also at standstill: the table of Takahashi — Kaboli's A — relies on it.)"""
    psi = mtpa(IPM, 7.0).flux
    delta, _ = load_angle(M, psi, 7.0)
    h = 1e-7
    rates = {}
    for rpm in (750.0, 0.0):
        omega_e = IPM.pp * rpm * math.pi / 30.0
        ps, pm = _state(0.2, psi, 7.0)  # the flux in sector 1
        t0 = torque(M, ps, pm)
        zero = (torque(M, *propagate(M, omega_e, ps, pm, 0j, h)) - t0) / h
        back = (
            torque(M, *propagate(M, omega_e, ps, pm, vector_voltage(table_vector(D, 1, False, True), VDC), h)) - t0
        ) / h
        rates[rpm] = (zero, back)
    zero, back = rates[750.0]
    ideal = -IPM.pp * 750.0 * math.pi / 30.0 * angle_slope(M, psi, delta)
    # the resistive drop's 8 % against the ideal; the rate itself measured within 2.7e-4 of 6.8 kN·m/s
    assert zero == pytest.approx(ideal, rel=0.1) and zero == pytest.approx(-6.8e3, rel=1e-3)
    assert back < 2.0 * zero  # the reverse vector lowers it more than twice as fast
    zero0, back0 = rates[0.0]
    assert abs(zero0) < abs(back0) / 20.0  # (measured 32×)
