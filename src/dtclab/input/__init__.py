"""What users write: scenario and sweep files, their schema and one-line validation errors.

Modules: ``scenario`` (the scenario schema, TOML, ``--set`` overrides), ``sweepspec`` (sweep
files: ``[base]`` + ``[axes]`` or ``[[points]]``), ``comparespec`` (compare files: controllers
with their knobs, operating points, the switching-frequency range), ``timeline`` (scheduled
times to period indices), ``checks`` (numbers given straight to library functions, checked like
scenario values). Imports :mod:`dtclab.common` and :mod:`dtclab.model`.
"""

from .scenario import Scenario, load_scenario

__all__ = ["Scenario", "load_scenario"]
