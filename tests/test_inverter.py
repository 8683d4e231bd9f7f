"""Inverter vectors, sectors, switching tables and zero-vector choice against the papers' tables."""

from __future__ import annotations

import cmath
import itertools
import math

import numpy as np
import pytest

from dtclab.control.tables import active_vector, table_vector
from dtclab.model.inverter import (
    commutations,
    resolve_state,
    sector,
    state_voltage,
    vector_voltage,
    zero_state_after,
)

VDC = 540.0
A = cmath.exp(2j * math.pi / 3)


@pytest.mark.parametrize("state", range(8))
def test_state_voltage_is_amplitude_invariant_clarke(state):
    sa, sb, sc = (state >> 2) & 1, (state >> 1) & 1, state & 1
    # phase voltages with respect to the neutral of a balanced star load
    v_n = VDC * (sa + sb + sc) / 3
    va, vb, vc = VDC * sa - v_n, VDC * sb - v_n, VDC * sc - v_n
    expected = 2 / 3 * (va + A * vb + A * A * vc)
    assert abs(state_voltage(state, VDC) - expected) < 3e-15 * VDC  # rounding: measured ≤ 1.8e-13 V


def test_active_vectors_are_two_thirds_vdc_at_sixty_degrees():
    states = {1: 0b100, 2: 0b110, 3: 0b010, 4: 0b011, 5: 0b001, 6: 0b101}
    for k, st in states.items():
        u = 2 / 3 * VDC * cmath.exp(1j * (k - 1) * math.pi / 3)
        # rounding: measured ≤ 2.3e-13 V and 0
        assert abs(state_voltage(st, VDC) - u) < 3e-15 * VDC
        assert abs(vector_voltage(k, VDC) - u) < 3e-15 * VDC
        assert resolve_state(k, 0) == st
    # rounding: measured 4.0e-14 V (2/3·Vdc·(1 + a + a²))
    assert vector_voltage(0, VDC) == 0 and state_voltage(0, VDC) == 0 and abs(state_voltage(7, VDC)) < 5e-16 * VDC


def _sector_by_definition(theta: float) -> int:
    for k in range(1, 7):
        lo, hi = (2 * k - 3) * math.pi / 6, (2 * k - 1) * math.pi / 6
        for off in (-2 * math.pi, 0.0, 2 * math.pi):
            if lo < theta + off <= hi:
                return k
    raise AssertionError


def test_sectors_match_definition():
    rng = np.random.default_rng(0)
    for theta in rng.uniform(-math.pi, math.pi, 20000):
        z = 0.7 * cmath.exp(1j * theta)
        assert sector(z) == _sector_by_definition(math.atan2(z.imag, z.real))
    # each vector u_k lies in the middle of its sector
    for k in range(1, 7):
        assert sector(cmath.exp(1j * (k - 1) * math.pi / 3)) == k
    # half-open boundaries: the upper edge (2k−1)π/6 belongs to sector k
    for k in range(1, 7):
        edge = (2 * k - 1) * math.pi / 6
        assert sector(cmath.exp(1j * (edge - 1e-9))) == k
        assert sector(cmath.exp(1j * (edge + 1e-9))) == k % 6 + 1


# Kaboli et al. 2008, Table 1, written out for every sector: columns T↑ψ↑, T↑ψ↓, T↓ψ↑, T↓ψ↓.
def _w(k):
    return (k - 1) % 6 + 1


KABOLI_TABLE_1 = {
    "A": lambda k: (_w(k + 1), _w(k + 2), 0, 0),
    "B": lambda k: (_w(k + 1), _w(k + 2), _w(k), 0),
    "C": lambda k: (_w(k + 1), _w(k + 2), _w(k), _w(k + 3)),
    "D": lambda k: (_w(k + 1), _w(k + 2), _w(k - 1), _w(k - 2)),
}


@pytest.mark.parametrize("strategy", "ABCD")
def test_every_switching_table_entry(strategy):
    for k in range(1, 7):
        expected = KABOLI_TABLE_1[strategy](k)
        got = tuple(
            table_vector("ABCD".index(strategy), k, t_up, f_up)
            for t_up, f_up in ((True, True), (True, False), (False, True), (False, False))
        )
        assert got == expected, (strategy, k)


def test_shyu_table_one_and_its_mirror():
    for k in range(1, 7):
        assert active_vector(k, True, True) == _w(k + 1)
        assert active_vector(k, False, True) == _w(k + 2)
        assert active_vector(k, True, False) == _w(k - 1)
        assert active_vector(k, False, False) == _w(k - 2)


def test_zero_vector_choice_needs_fewest_commutations():
    for prev in range(8):
        ones = bin(prev).count("1")
        # 000 is ones legs away, 111 is 3 − ones: the nearer one (three legs never tie)
        nearest = 0b000 if ones < 3 - ones else 0b111
        assert zero_state_after(prev) == nearest, prev
        assert resolve_state(0, prev) == nearest and resolve_state(7, prev) == nearest, prev
    assert zero_state_after(0b100) == 0b000 and zero_state_after(0b110) == 0b111


def test_commutations_count_changed_legs():
    for a, b in itertools.product(range(8), repeat=2):
        assert commutations(a, b) == bin(a ^ b).count("1")
