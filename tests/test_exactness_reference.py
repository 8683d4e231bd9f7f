"""The speed work of issue #16 changes no result: every scenario of ``tests/data/exactness_reference.json``
(generated once from the implementation before it, ``tests/data/make_exactness_reference.py``,
which documents the commit and how to regenerate) gives the same metrics and dense samples to 1e-12.

Rule: ``|new − ref| <= 1e-12 · max(|ref|, scale)``, with ``scale`` the typical size of the
quantity's family in that scenario, so that a value near zero (a torque bias, a sample of the
torque at a zero crossing) is compared at 1e-12 of its family's size rather than of itself:

* torque metrics (mean, rms error, std, bias): ``|torque_mean| + torque_std``;
* flux metrics: ``flux_mean``; current metrics (rms, ripple rms): ``current_rms``;
* loss metrics: ``inverter_loss_w``; every other metric (ratios, frequencies, speed error): itself;
* dense samples of T, i_s, ψ_s: the largest magnitude of that quantity over the scenario's samples.

A metric that was None must still be None; a metric newer than the reference (the datasheet
device's, issue #26) must be None in its scenarios, which set no device. One deliberate change since the reference: the ripple
factor δ, which divides by the mean torque, is None where ``|mean T| < validity.ripple_floor · T_nom``
(issue #23; 10 % by default): there the reference's value is not compared, the run's own mean
torque (compared as the others) says it is below the floor.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data"
sys.path.insert(0, str(DATA))
from make_exactness_reference import numbers  # noqa: E402

from dtclab.engine.metrics import DEVICE_LOSS_KEYS, THERMAL_KEYS  # noqa: E402

REFERENCE = json.loads((DATA / "exactness_reference.json").read_text())
#: The room a change that reorders arithmetic (a speed-up) has against the recorded reference; it
#: is a statement of what the project allows, not a fit to today's error: measured ≤ 7.3e-14
#: (metrics, shyu-field-weakening's ripple factor; half of the metrics equal bit for bit) and
#: ≤ 2.3e-14 (samples, mptc-d1's torque). At 1e-14 30 of the 53 scenarios fail: the comparison bites.
RTOL = 1e-12

_FAMILY = {
    "torque_mean": "torque",
    "torque_rms_error": "torque",
    "torque_std": "torque",
    "torque_bias": "torque",
    "flux_mean": "flux",
    "flux_rms_error": "flux",
    "current_rms": "current",
    "current_ripple_rms": "current",
    "switching_loss_w": "loss",
    "conduction_loss_w": "loss",
    "inverter_loss_w": "loss",
}


def _scales(ref: dict) -> dict:
    m = ref["metrics"]
    return {
        "torque": abs(m["torque_mean"]) + m["torque_std"],
        "flux": m["flux_mean"],
        "current": m["current_rms"],
        "loss": m["inverter_loss_w"] or 0.0,
    }


def _below_the_ripple_floor(ref: dict) -> bool:
    """Whether δ is undefined in this scenario by the definition of issue #23 (module docstring)."""
    import dtclab

    sc = dtclab.load_scenario(None, ref["doc"])
    return abs(ref["metrics"]["torque_mean"]) < sc.validity.ripple_floor * sc.plant_machine().T_nom


def _close(new: float, old: float, scale: float) -> bool:
    return abs(new - old) <= RTOL * max(abs(old), scale)


def test_the_reference_covers_every_kind():
    kinds = {s["doc"]["control.kind"] for s in REFERENCE["scenarios"].values()}
    assert kinds == {"conventional", "predictive", "kang_sul", "shyu", "svm", "deadbeat", "mptc"}
    assert {s["doc"].get("control.horizon", 1) for s in REFERENCE["scenarios"].values()} == {1, 2}


@pytest.mark.parametrize("name", sorted(REFERENCE["scenarios"]))
def test_results_equal_the_reference(name):
    ref = REFERENCE["scenarios"][name]
    new = numbers(ref["doc"])
    scales = _scales(ref)
    bad = []
    assert set(ref["metrics"]) <= set(new["metrics"])
    # metrics newer than the reference exist only for what its scenarios do not set (the datasheet
    # device's losses and junction temperatures): None in every one of them
    added = set(new["metrics"]) - set(ref["metrics"])
    assert added <= set(DEVICE_LOSS_KEYS + THERMAL_KEYS) and all(new["metrics"][k] is None for k in added)
    for key, old in ref["metrics"].items():
        value = new["metrics"][key]
        if key == "ripple_factor" and value is None and _below_the_ripple_floor(ref):
            continue
        if old is None or value is None:
            if old is not value:
                bad.append(f"{key}: {value} (reference {old})")
            continue
        if not _close(value, old, scales.get(_FAMILY.get(key), 0.0)):
            bad.append(f"{key}: {value!r} (reference {old!r}, rel. {abs(value - old) / max(abs(old), 1e-300):.2e})")
    for key in ("torque", "i_s", "psi_s"):
        old = np.asarray(ref[key], dtype=float).reshape(len(ref[key]), -1)
        value = np.asarray(new[key], dtype=float).reshape(old.shape)
        scale = float(np.max(np.hypot.reduce(old, axis=1)))
        err = np.max(np.abs(value - old)) / scale
        if not err <= RTOL:
            bad.append(f"{key} samples: max error {err:.2e} of their largest magnitude")
    assert not bad, f"{name}: " + "; ".join(bad)
