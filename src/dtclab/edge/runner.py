"""`dtclab run` and `dtclab tune`: simulate one scenario and write its result directory."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from ..common.outdir import atomic_directory, check_replaceable, write_json
from ..figures.plots import torque_figure, tune_figure
from ..engine.result import Result
from ..input.scenario import Scenario
from ..engine.simulation import ProgressFn, simulate
from ..runs.tuning import Tuning


def write_run(result: Result, directory: Path) -> None:
    """Write metrics.json, scenario.toml, waveforms.npz and torque.png into ``directory``."""
    write_json(directory / "metrics.json", result.metrics)
    (directory / "scenario.toml").write_text(result.scenario.to_toml(), encoding="utf-8")
    result.save_waveforms(directory / "waveforms.npz")
    torque_figure(result, directory / "torque.png")


def run_to_directory(scenario: Scenario, out: "str | Path", progress: Optional[ProgressFn] = None) -> Result:
    """Simulate ``scenario`` and write its result directory atomically; return the result."""
    check_replaceable(Path(out).resolve())  # before the work, not after
    result = simulate(scenario, progress=progress)
    with atomic_directory(out, "run") as stage:
        write_run(result, stage)
    return result


def tuning_to_directory(tuning: Tuning, out: "str | Path", progress: Optional[ProgressFn] = None) -> Result:
    """Write the run of the tuned scenario (as :func:`run_to_directory`, with its dense output)
    plus ``tune.json`` (the search) and ``tune.png`` into ``out``, atomically; return the run."""
    check_replaceable(Path(out).resolve())
    result = simulate(tuning.scenario.resolved(), progress=progress)
    with atomic_directory(out, "run") as stage:
        write_run(result, stage)
        write_json(stage / "tune.json", tuning.to_dict())
        tune_figure(tuning, stage / "tune.png")
    return result
