"""`dtclab tune`: a key's value for a metric's target, checked against the equivalent circuit."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

import dtclab
from dtclab.errors import DtclabInputError
from dtclab.steady import steady_state
from dtclab.tuning import tune

SHORT = {"operation.duration": 0.25, "operation.settle": 0.1}


def _speed_for(plant, stator_hz: float, flux: float, torque: float) -> float:
    """The speed [rpm] at which the T-equivalent circuit in steady state at (|ψ_s|, T) has the
    stator frequency ``stator_hz``: ω₁ = pp·ω_m + ω_sl, with ω_sl fixed by flux and torque."""
    omega_sl = steady_state(plant, flux, torque, 0.0)[2]
    return (2 * math.pi * stator_hz - omega_sl) / plant.pp * 60 / (2 * math.pi)


def test_the_speed_tuned_for_a_stator_frequency_is_the_equivalent_circuits():
    sc = dtclab.load_scenario(None, {"control.kind": "predictive", **SHORT})
    found = tune(sc, "operation.speed_rpm", (100.0, 1400.0), "stator_frequency_hz", 30.0, rtol=1e-3)
    assert found.within_tolerance and abs(found.achieved - 30.0) <= 0.03
    assert 100.0 < found.value < 1400.0 and found.scenario.operation.speed_rpm == found.value
    m = dtclab.simulate(found.scenario).metrics
    # the slip belongs to the run's own mean flux and torque (DTC holds them near ψ*, T*, not exactly)
    expected = _speed_for(found.scenario.plant_machine(), found.achieved, m["flux_mean"], m["torque_mean"])
    assert found.value == pytest.approx(expected, abs=0.2)  # of ≈ 880 rpm
    assert len(found.evaluations) <= 12


def test_a_tuned_band_reruns_to_the_metric_it_reports_with_dense_output_on():
    sc = dtclab.load_scenario(None, {"operation.speed_rpm": 100.0, **SHORT})
    lo, hi = (dtclab.simulate(sc.model_copy(update={"control": sc.control.model_copy(update={"torque_band": b})}))
              .metrics["switching_frequency_hz"] for b in (0.5, 2.0))
    target = 0.5 * (lo + hi)
    found = tune(sc, "control.torque_band", (0.5, 2.0), "switching_frequency_hz", target, rtol=0.02)
    assert 0.5 <= found.value <= 2.0
    again = dtclab.simulate(found.scenario).metrics  # the searched runs had output.dt = 0
    assert again["switching_frequency_hz"] == pytest.approx(found.achieved, rel=1e-12)
    best = min(abs(m - target) for _, m in found.evaluations)
    assert abs(found.achieved - target) == best
    assert found.within_tolerance == (best <= 0.02 * target)


@pytest.mark.parametrize("key, bounds, metric, target, field, text", [
    ("control.torque_band", (0.5, 2.0), "ripple", 0.3, "--target", "unknown metric"),
    ("control.torque_band", (2.0, 0.5), "ripple_factor", 0.3, "--range", "LO < HI"),
    ("control.torque_band", (0.5, math.inf), "ripple_factor", 0.3, "--range", "finite"),
    ("control.torque_band", (0.5, 2.0), "ripple_factor", math.nan, "--target", "finite"),
    ("control.torque_band", (-1.0, 2.0), "ripple_factor", 0.3, "control.torque_band", ">"),
    ("control.kind", (0.0, 1.0), "ripple_factor", 0.3, "control.kind", ""),
    ("machine.pp", (1.0, 3.0), "ripple_factor", 0.3, "machine.pp", "integer"),
    ("control.nope", (0.5, 2.0), "ripple_factor", 0.3, "control.nope", ""),
    ("operation.speed_rpm", (100.0, 200.0), "stator_frequency_hz", 1000.0, "--target", "not between"),
])
def test_bad_requests_are_one_line_errors_naming_the_field(key, bounds, metric, target, field, text):
    sc = dtclab.load_scenario(None, SHORT)
    with pytest.raises(DtclabInputError) as err:
        tune(sc, key, bounds, metric, target)
    assert err.value.key == field and text in err.value.message and "\n" not in str(err.value)


def test_the_command_writes_the_tuned_run_and_its_search(tmp_path):
    out = tmp_path / "tuned"
    cmd = [sys.executable, "-m", "dtclab.cli", "tune", "--set", "operation.duration=0.25", "--vary",
           "operation.speed_rpm", "--range", "100", "1400", "--target", "stator_frequency_hz=30", "--out", str(out)]
    res = subprocess.run(cmd, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    t = json.loads((out / "tune.json").read_text())
    assert t["within_tolerance"] and abs(t["achieved"] - 30) <= 0.3 and len(t["evaluations"]) >= 3
    assert dtclab.load_scenario(out / "scenario.toml").operation.speed_rpm == t["value"]
    assert {"metrics.json", "waveforms.npz", "torque.png", "tune.png"} <= {p.name for p in out.iterdir()}
    assert f"operation.speed_rpm = {t['value']:.6g}" in res.stdout
    from dtclab.report import render_report

    kind, page = render_report(out)
    assert kind == "run" and "Tuning of operation.speed_rpm" in page and page.count("<img") == 2

    bad = subprocess.run(cmd[:-4] + ["--target", "stator_frequency_hz", "--out", str(tmp_path / "x")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "--target" in bad.stderr and "Traceback" not in bad.stderr
    assert not (tmp_path / "x").exists()
