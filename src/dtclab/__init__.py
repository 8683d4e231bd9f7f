"""dtclab: simulate, compare and tune direct torque control of induction-motor drives."""

from .control import BuiltinController, CompiledController, Controller, Measurement
from .common.errors import DtclabInputError, DtclabRunError
from .model.machine import MachineParams, machine_preset, preset_names
from .engine.openloop import OpenLoopResult, simulate_voltage
from .engine.result import Result, Waveforms
from .input.scenario import Scenario, load_scenario
from .engine.simulation import simulate
from .runs.tuning import Tuning, tune

__version__ = "0.1.0"

__all__ = [
    "BuiltinController",
    "CompiledController",
    "Controller",
    "DtclabInputError",
    "DtclabRunError",
    "MachineParams",
    "Measurement",
    "OpenLoopResult",
    "Result",
    "Scenario",
    "Tuning",
    "Waveforms",
    "load_scenario",
    "machine_preset",
    "preset_names",
    "simulate",
    "simulate_voltage",
    "tune",
]
