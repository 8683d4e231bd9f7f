"""What a closed-loop run returns: the exact solution, the controller's log, waveforms, metrics."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model.machine import MachineParams
from ..model.propagation import stator_current
from ..model.propagation import torque as plant_torque
from .trajectory import evaluate_at


@dataclass(frozen=True)
class Waveforms:
    """Dense output on a uniform grid plus every segment edge inside it.

    Attributes
    ----------
    t : ndarray
        Times [s].
    torque : ndarray
        True electromagnetic torque [N·m].
    i_s, psi_s, psi_r : ndarray of complex
        Stator current [A], stator and rotor flux [Wb].
    state : ndarray of int
        Switching state applied from each time on (4·Sa + 2·Sb + Sc).
    """

    t: np.ndarray
    torque: np.ndarray
    i_s: np.ndarray
    psi_s: np.ndarray
    psi_r: np.ndarray
    state: np.ndarray


@dataclass(frozen=True)
class Result:
    """A simulated run.

    Attributes
    ----------
    scenario : Scenario
        The fully resolved scenario.
    plant : MachineParams
        The simulated machine (after ``machine.scale``; its Rs includes ``inverter.on_resistance``).
    segments : ndarray (SEGMENT_DTYPE)
        The exact piecewise solution: every constant-voltage piece with its start state, the
        commanded switching state and the voltage actually applied (``u``).
    log : ndarray (LOG_DTYPE)
        One row per period: what the controller saw and decided.
    plans : ndarray (PLAN_DTYPE)
        Plan k applied in period k as executed (commands shorter than ``inverter.min_pulse``
        merged into their predecessor), one more record: the last decision.
    metrics : dict
        The metrics of :mod:`dtclab.engine.metrics` (SI units; None where undefined).
    dense : Waveforms or None
        Dense output (None when ``output.dt = 0``).
    final_speed : float
        Mechanical speed at the end [rad/s].
    """

    scenario: object
    plant: MachineParams
    segments: np.ndarray
    log: np.ndarray
    plans: np.ndarray
    metrics: dict
    dense: "Waveforms | None"
    final_speed: float
    torque_reference: tuple = field(default=((0.0,), (0.0,)))

    def state_at(self, times: "np.ndarray | list[float]"):
        """Exact ``(ψ_s, ψ_r)`` [Wb] at arbitrary times inside the run, in the order given."""
        t = np.asarray(times, dtype=float).ravel()
        order = np.argsort(t, kind="stable")
        ps_sorted, pr_sorted, _ = evaluate_at(self.plant.model(), self.segments, t[order])
        ps = np.empty_like(ps_sorted)
        pr = np.empty_like(pr_sorted)
        ps[order] = ps_sorted
        pr[order] = pr_sorted
        return ps, pr

    def torque_at(self, times: "np.ndarray | list[float]") -> np.ndarray:
        """Exact true torque [N·m] at arbitrary times inside the run."""
        ps, pr = self.state_at(times)
        return plant_torque(self.plant.model(), ps, pr)

    def current_at(self, times: "np.ndarray | list[float]") -> np.ndarray:
        """Exact stator current [A] at arbitrary times inside the run."""
        ps, pr = self.state_at(times)
        return stator_current(self.plant.model(), ps, pr)

    def voltage_at(self, times: "np.ndarray | list[float]") -> np.ndarray:
        """Stator voltage [V] actually applied at arbitrary times inside the run (with dead time and
        device drops; right-continuous at switching instants and inverter events)."""
        t = np.asarray(times, dtype=float)
        k = np.clip(np.searchsorted(self.segments["t"], t, side="right") - 1, 0, self.segments.size - 1)
        return self.segments["u"][k]

    def save_waveforms(self, path: "str | Path") -> None:
        """Write segments, controller log and dense output to one ``.npz`` file."""
        arrays = {f"segment_{k}": self.segments[k] for k in self.segments.dtype.names}
        arrays.update({f"log_{k}": self.log[k] for k in self.log.dtype.names})
        if self.dense is not None:
            for k in ("t", "torque", "i_s", "psi_s", "psi_r", "state"):
                arrays[f"dense_{k}"] = getattr(self.dense, k)
        np.savez_compressed(path, **arrays)
