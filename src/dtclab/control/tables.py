"""Switching tables of DTC: Kaboli et al. 2008 Table 1 (strategies A–D) and Shyu et al. 2010 Table I.

With the stator flux in sector k, Kaboli's Table 1 reads:

============  ==========  ==========  ============  ============
strategy      T↑ ψ↑       T↑ ψ↓       T↓ ψ↑         T↓ ψ↓
============  ==========  ==========  ============  ============
A             U_{k+1}     U_{k+2}     U_0, U_7      U_0, U_7
B             U_{k+1}     U_{k+2}     U_k           U_0, U_7
C             U_{k+1}     U_{k+2}     U_k           U_{k+3}
D             U_{k+1}     U_{k+2}     U_{k−1}       U_{k−2}
============  ==========  ==========  ============  ============

Shyu's Table I is strategy A. Where its forward vectors cannot bracket the torque (the zero
vector raising it: reverse rotation, or negative torque near standstill) the duty-ratio
controllers use the mirror image, U_{k−1} / U_{k−2}, which lower it.
"""

from __future__ import annotations

import numba
import numpy as np

from ..model.inverter import wrap_vector

STRATEGIES = ("A", "B", "C", "D")
_Z = 99  # marker: zero vector
#: Offset from the sector index for the columns (T↑ψ↑, T↑ψ↓, T↓ψ↑, T↓ψ↓), or _Z for a zero vector.
TABLE_OFFSETS = np.array(
    [
        [1, 2, _Z, _Z],  # A
        [1, 2, 0, _Z],  # B
        [1, 2, 0, 3],  # C
        [1, 2, -1, -2],  # D
    ],
    dtype=np.int64,
)


@numba.njit(cache=True)
def table_vector(strategy: int, sector: int, torque_up: bool, flux_up: bool) -> int:
    """Vector index (0 = zero vector, 1…6 active) of Kaboli Table 1.

    Parameters
    ----------
    strategy : int
        0…3 for A…D.
    sector : int
        Sector 1…6 of the stator flux.
    torque_up, flux_up : bool
        Comparator demands: raise torque / raise flux.
    """
    col = (0 if flux_up else 1) if torque_up else (2 if flux_up else 3)
    off = TABLE_OFFSETS[strategy, col]
    if off == _Z:
        return 0
    return wrap_vector(sector + off)


@numba.njit(cache=True)
def active_vector(sector: int, flux_up: bool, forward: bool) -> int:
    """Shyu Table I's active vector: U_{k+1} (flux up) or U_{k+2} (flux down), mirrored for reverse torque."""
    step = 1 if flux_up else 2
    return wrap_vector(sector + step if forward else sector - step)
