"""dtclab: simulate, compare and tune direct torque control of electric drives (induction machines and PMSMs)."""

from .common.kernelcache import use_source_keyed_cache

use_source_keyed_cache()  # before any kernel module is imported: the cache is keyed on the source

from ._version import __version__ as __version__
from .common.allocator import keep_freed_memory
from .common.errors import DtclabInputError, DtclabRunError
from .control import BuiltinController, CompiledController, Controller, Measurement
from .engine.openloop import OpenLoopResult, simulate_voltage
from .engine.result import Result, Trip, Waveforms
from .engine.simulation import simulate
from .input.scenario import Scenario, load_scenario
from .model.machine import MachineParams, machine_preset, preset_names
from .model.pmsm import PMSMParams
from .runs.tuning import Tuning, tune

__all__ = [
    "BuiltinController",
    "CompiledController",
    "Controller",
    "DtclabInputError",
    "DtclabRunError",
    "MachineParams",
    "Measurement",
    "OpenLoopResult",
    "PMSMParams",
    "Result",
    "Scenario",
    "Trip",
    "Tuning",
    "Waveforms",
    "keep_freed_memory",
    "load_scenario",
    "machine_preset",
    "preset_names",
    "simulate",
    "simulate_voltage",
    "tune",
]
