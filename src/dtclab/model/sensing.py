"""Sampling of the stator current and its sensor non-idealities (all off by default).

Two phase currents are measured (``i_a = Re i_s``, ``i_b = Re(i_s e^{−j2π/3})``, Kaboli §6:
"the machine currents i_a and i_b and the dc bus voltage were interfaced"), each through

    i_meas = quantise(gain · i + offset + noise),   noise ~ N(0, noise_std²)

and the space vector is rebuilt as ``i_a + j (i_a + 2 i_b)/√3``. The DC-link voltage and the speed
are measured exactly. The noise generator is seeded once per run: results are deterministic.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np


class SensorParams(NamedTuple):
    """Current-sensor model.

    Attributes
    ----------
    enabled : int
        0 → ideal samples (the other fields are ignored).
    gain : float
        Gain of both phase sensors [-].
    offset_a, offset_b : float
        Offsets of the phase-a and phase-b sensors [A].
    noise_std : float
        Standard deviation of white noise on each phase sample [A].
    quantum : float
        Quantisation step (ADC LSB) [A], 0 for none.
    """

    enabled: int
    gain: float
    offset_a: float
    offset_b: float
    noise_std: float
    quantum: float


IDEAL_SENSORS = SensorParams(0, 1.0, 0.0, 0.0, 0.0, 0.0)


@numba.njit(cache=True)
def seed_noise(seed: int) -> None:
    """Seed the compiled code's random generator (used for sensor noise)."""
    np.random.seed(seed)


@numba.njit(cache=True)
def _phase(sens, x: float, offset: float) -> float:
    y = sens.gain * x + offset
    if sens.noise_std > 0.0:
        y += sens.noise_std * np.random.standard_normal()
    if sens.quantum > 0.0:
        y = sens.quantum * math.floor(y / sens.quantum + 0.5)
    return y


@numba.njit(cache=True)
def measure_current(sens, i_s: complex) -> complex:
    """The stator current [A] as the controller sees it."""
    if sens.enabled == 0:
        return i_s
    ia = _phase(sens, i_s.real, sens.offset_a)
    ib = _phase(sens, (i_s * complex(-0.5, -math.sqrt(3.0) / 2.0)).real, sens.offset_b)
    return complex(ia, (ia + 2.0 * ib) / math.sqrt(3.0))
