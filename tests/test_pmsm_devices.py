"""A PMSM with a datasheet inverter device (``inverter.device``): the machine and the controller see
the device's mean slope resistance in Rs as an induction machine does, and a run's device losses
add up and its junctions' means are their Foster networks' steady state (the checks of
``tests/test_device_runs.py``, on ``pmsm-2.2kW``)."""

from __future__ import annotations

import pytest
from test_device_runs import _at, _library

import dtclab
from dtclab.engine.metrics import DEVICE_LOSS_KEYS
from dtclab.model.pmsm import pmsm_preset

IPM = pmsm_preset("pmsm-2.2kW")
BASE = {
    "machine.preset": "pmsm-2.2kW",
    "control.kind": "svm",
    "control.deadtime_compensation": True,
    "inverter.dead_time": 2e-6,
    "inverter.device": "stgw40h120df2",
    "inverter.heatsink_temperature": 70.0,
    "operation.speed_rpm": 750.0,
    "operation.torque_ref": 7.0,
    "operation.duration": 0.14,
    "operation.settle": 0.06,
    "output.dt": 0.0,
}


def test_a_pmsms_plant_and_controller_see_the_devices_mean_resistance():
    t = _library()["stgw40h120df2"]
    r_mean = 0.5 * (_at(t, "r_t", 70.0) + _at(t, "r_d", 70.0))
    sc = dtclab.load_scenario(None, {**BASE, "control.model_scale.Rs": 1.5})
    # rounding: measured 0, the bounds ~10 ulp
    assert sc.plant_machine().Rs == pytest.approx(IPM.Rs + r_mean, rel=2e-15, abs=0)
    assert sc.controller_machine().Rs == pytest.approx(1.5 * (IPM.Rs + r_mean), rel=2e-15, abs=0)
    assert sc.plant_machine().kind == "pmsm" and sc.plant_machine().Ld == IPM.Ld


def test_a_pmsm_runs_with_a_datasheet_device_its_losses_add_up_at_the_networks_steady_state():
    res = dtclab.simulate(dtclab.load_scenario(None, BASE))
    m = res.metrics
    assert m["valid"], m["invalid_reason"]
    assert m["torque_mean"] == pytest.approx(7.0, rel=3e-3)  # measured 8.9e-4
    parts = [m[k] for k in DEVICE_LOSS_KEYS]
    assert all(p is not None and p > 0.0 for p in parts)
    # an accounting identity (the same energies summed two ways): it only catches a mis-sliced sum
    assert m["inverter_loss_w"] == pytest.approx(sum(parts), rel=2e-15, abs=0)
    t = _library()["stgw40h120df2"]
    r_t = sum(r for r, _ in t["zth_t"])
    r_d = sum(r for r, _ in t["zth_d"])
    # the window mean's accumulated rounding: measured 1.4e-14 K here, ≤ 1.6e-13 K in test_device_runs
    assert m["junction_temperature_transistor_mean_c"] == pytest.approx(
        70.0 + r_t * (parts[0] + parts[1]) / 6, abs=1e-12
    )
    assert m["junction_temperature_diode_mean_c"] == pytest.approx(70.0 + r_d * (parts[2] + parts[3]) / 6, abs=1e-12)
