"""Kaboli et al. 2008: current extrapolation (eq. 13), predictive DTC, the study and its claims."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import dtclab
from dtclab.control.estimators import extrapolate_current
from dtclab.studies import kaboli2008

TS = 133e-6


def _smooth(t):
    """A smooth current: rotating fundamental plus a slow offset and curvature [A]."""
    return 12 * np.exp(1j * (2 * math.pi * 45 * t + 0.3)) + 2.0 * np.exp(1j * 900.0 * t) + 40.0 * t


@pytest.mark.parametrize("frac", [0.3, 0.5])
def test_extrapolation_is_exact_to_second_order_in_ts(frac):
    t0 = 0.0123
    errs = []
    for ts in (TS, TS / 2, TS / 4):
        t1, t2 = t0, t0 + frac * ts
        pred = extrapolate_current(_smooth(t1), _smooth(t2), t1, t2, t0 + ts)
        errs.append(abs(pred - _smooth(t0 + ts)))
    # error ∝ Ts²: halving Ts divides it by 4
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.05)
    assert errs[1] / errs[2] == pytest.approx(4.0, rel=0.05)


def test_extrapolation_is_exact_on_a_straight_line_unlike_the_printed_eq13():
    a, b = 3.0 - 1.0j, 2.0e4 + 5.0e3j
    t1, t2 = 0.0, 40e-6
    line = lambda t: a + b * t  # noqa: E731
    assert abs(extrapolate_current(line(t1), line(t2), t1, t2, TS) - line(TS)) < 1e-12
    printed = (line(t2) - line(t1)) / (t2 - t1) * (TS - t2) + line(t1)  # eq. (13) as printed
    assert abs(printed - line(TS)) > 0.1 * abs(b) * t2  # off by the slope times t_m2


def _run(**over):
    base = dict(kaboli2008.BASE)
    sc = dtclab.load_scenario(base, {k.replace("__", "."): v for k, v in over.items()})
    return dtclab.simulate(sc).metrics


@pytest.mark.parametrize("speed", [100.0, 1300.0])
def test_predictive_with_ideal_samples_matches_the_no_delay_controller(speed):
    pred = _run(control__kind="predictive", operation__speed_rpm=speed)["ripple_factor"]
    ideal = _run(control__kind="conventional", control__delay=0, operation__speed_rpm=speed)["ripple_factor"]
    assert pred == pytest.approx(ideal, rel=0.05)


@pytest.mark.parametrize("speed", [100.0, 1300.0])
def test_extrapolating_predictor_ignores_the_models_parameters(speed):
    nominal = _run(control__kind="predictive", operation__speed_rpm=speed)["ripple_factor"]
    for factors in ({"Rr": 0.5}, {"Rr": 1.5}, {"Ls": 0.5, "Lr": 0.5, "Lm": 0.5}, {"Ls": 1.5, "Lr": 1.5, "Lm": 1.5}):
        over = {f"control__model_scale__{k}": v for k, v in factors.items()}
        assert _run(control__kind="predictive", operation__speed_rpm=speed, **over)["ripple_factor"] == \
            pytest.approx(nominal, rel=1e-3)


def test_model_based_predictor_depends_on_the_models_inductances():
    nominal = _run(control__kind="predictive", control__current_predictor="model",
                   operation__speed_rpm=1300.0)["ripple_factor"]
    off = _run(control__kind="predictive", control__current_predictor="model", operation__speed_rpm=1300.0,
               control__model_scale__Ls=0.5, control__model_scale__Lr=0.5, control__model_scale__Lm=0.5)
    assert off["ripple_factor"] > 1.2 * nominal


def test_flux_prediction_matters_at_high_speed():
    summ = _run(control__kind="predictive", operation__speed_rpm=1300.0)["ripple_factor"]
    none = _run(control__kind="predictive", operation__speed_rpm=1300.0, control__flux_prediction="none")
    assert none["ripple_factor"] > 1.1 * summ


def test_study_reproduces_the_claims_and_writes_its_files(reproduced):
    out, summaries = reproduced
    summary = summaries["kaboli2008"]
    d = out / "kaboli2008"
    data = json.loads((d / "results.json").read_text())
    assert set(data) >= {"cases", "assumptions"}
    cases = {(c["controller"], c["speed_rpm"]): c for c in data["cases"]}
    for c in data["cases"]:
        assert set(c) >= {"controller", "speed_rpm", "ripple_factor", "switching_frequency_hz", "torque_mean",
                          "paper_ripple_factor"}
    for speed in (100.0, 1300.0):  # the predictive controller cuts δ by at least a quarter
        assert cases[("predictive", speed)]["ripple_factor"] <= 0.75 * cases[("conventional", speed)]["ripple_factor"]
    assert abs(cases[("conventional", 100.0)]["ripple_factor"] - 0.38) <= 0.05
    table = (d / "table.md").read_text()
    assert "| 100 rpm | conventional |" in table and "not reached" in table and "Sensitivity" in table
    for name in ("fig7.png", "fig8.png"):
        assert (d / name).read_bytes()[:4] == b"\x89PNG"
    assert summary["assumptions"]["vdc_v"] == 540.0
