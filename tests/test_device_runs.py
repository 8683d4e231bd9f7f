"""A datasheet device in a run (inverter.device): the scenario keys and their errors, the machine's
and the controller's resistance, the notices, the metrics, the validity criterion and
``dtclab devices``.

The checks are against numbers worked out here from the library's TOML (read with tomllib, not
through dtclab's device code), against invariants of the metrics (the four device losses sum to
``inverter_loss_w``; the steady start's mean junction temperatures are ``T_hs + R_th·P̄``), or
against a second run that differs in one key only.
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources

import pytest
from _cli import invoke

import dtclab
from dtclab.common.errors import DtclabInputError
from dtclab.engine.metrics import DEVICE_LOSS_KEYS, THERMAL_KEYS

BASE = {
    "control.kind": "svm",
    "control.ts": 100e-6,
    "control.deadtime_compensation": True,
    "operation.speed_rpm": 700.0,
    "operation.torque_ref": 20.0,
    "operation.duration": 0.14,
    "operation.settle": 0.06,
    "output.dt": 0.0,
    "inverter.dead_time": 2e-6,
}


def _library() -> dict:
    return tomllib.loads(resources.files("dtclab").joinpath("presets/devices.toml").read_text(encoding="utf-8"))


def _at(table: dict, key: str, t_j: float) -> float:
    """A library value at ``t_j`` [°C]: linear between 25 °C and ``t_hot`` (the TOML's own numbers)."""
    cold = table[key]
    if "t_hot" not in table:
        return cold
    hot = table.get(key + "_hot", cold)
    return cold + (hot - cold) * (t_j - 25.0) / (table["t_hot"] - 25.0)


@pytest.fixture(scope="module")
def runs():
    """The same drive with the stgw40h120df2 at 70 °C, and with the sct3030al."""
    out = {}
    for name in ("stgw40h120df2", "sct3030al"):
        sc = dtclab.load_scenario(None, {**BASE, "inverter.device": name, "inverter.heatsink_temperature": 70.0})
        out[name] = dtclab.simulate(sc)
    return out


# -- the scenario keys -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "device, key",
    [
        ({"transistor": "igbt"}, "inverter.device.v_t0"),  # a required key missing
        ("stgw40h120df2x", "inverter.device"),  # not in the library
    ],
)
def test_a_bad_device_is_one_line_naming_the_key(device, key):
    with pytest.raises(DtclabInputError) as info:
        dtclab.load_scenario(None, {"inverter.device": device})
    assert info.value.key == key and "\n" not in str(info.value)


def test_a_custom_table_with_a_bad_value_names_its_key_from_toml(tmp_path):
    table = dict(_library()["stgw40h120df2"])
    table.pop("sources")
    lines = ["[inverter.device]"]
    for k, v in table.items():
        lines.append(f"{k} = {v!r}".replace("'", '"'))
    good = "\n".join(lines) + "\n"
    path = tmp_path / "good.toml"
    path.write_text(good, encoding="utf-8")
    assert dtclab.load_scenario(path).device.r_t == table["r_t"]
    path.write_text(good.replace("k_v = 1.35", "k_v = 7.0"), encoding="utf-8")
    with pytest.raises(DtclabInputError) as info:
        dtclab.load_scenario(path)
    assert str(info.value).startswith("inverter.device.k_v: must be in [0, 3]") and "7.0" in str(info.value)
    path.write_text(good.replace("e_rr = [0.0, 9.5e-06, 0.0]", "e_rr = [1e-4, -1e-4, 1e-6]"), encoding="utf-8")
    with pytest.raises(DtclabInputError, match=r"^inverter\.device\.e_rr: must give E\(i\) = a \+ b·i \+ c·i² >= 0"):
        dtclab.load_scenario(path)


@pytest.mark.parametrize("key, value", [("inverter.heatsink_temperature", 250.0), ("inverter.thermal_start", "warm")])
def test_the_device_keys_are_checked(key, value):
    with pytest.raises(DtclabInputError) as info:
        dtclab.load_scenario(None, {key: value})
    assert info.value.key == key


def test_the_machine_and_the_controller_see_the_mean_resistance():
    """R̂s = (Rs + r̄)·model_scale.Rs with r̄ = (r_t + r_d)/2 at the heatsink's temperature (a MOSFET:
    its channel's r_t), as inverter.on_resistance adds; the controller's threshold the mean of the
    two an IGBT's current meets, (v_t0 + v_d0)/2."""
    lib = _library()
    for name, t_hs in (("stgw40h120df2", 80.0), ("sl40t65fl1", 25.0), ("sct3030al", 100.0)):
        t = lib[name]
        sc = dtclab.load_scenario(
            None, {"inverter.device": name, "inverter.heatsink_temperature": t_hs, "control.model_scale.Rs": 1.5}
        )
        rs = sc.nominal_machine().Rs
        if t["transistor"] == "mosfet":
            r_mean, v_mean = _at(t, "r_t", t_hs), 0.0
        else:
            r_mean = 0.5 * (_at(t, "r_t", t_hs) + _at(t, "r_d", t_hs))
            v_mean = 0.5 * (_at(t, "v_t0", t_hs) + _at(t, "v_d0", t_hs))
        # rounding: measured 0, the bounds ~10 ulp
        assert sc.plant_machine().Rs == pytest.approx(rs + r_mean, rel=2e-15, abs=0)
        assert sc.controller_machine().Rs == pytest.approx(1.5 * (rs + r_mean), rel=2e-15, abs=0)
        off = dtclab.load_scenario(
            None, {"inverter.device": name, "inverter.heatsink_temperature": t_hs, "control.model_on_resistance": False}
        )
        assert off.controller_machine().Rs == rs
        from dtclab.engine.simulation import inverter_of

        assert inverter_of(sc).v_th == pytest.approx(v_mean, rel=2e-15, abs=0)


def test_the_keys_a_device_replaces_are_named_once(runs):
    sc = dtclab.load_scenario(None, {**BASE, "inverter.device": "sl40t65fl1", "inverter.threshold_voltage": 0.9})
    res = dtclab.simulate(sc)
    notes = [w for w in res.metrics["warnings"] if "inverter.threshold_voltage" in w]
    assert len(notes) == 1 and "sl40t65fl1" in notes[0]
    assert not any("inverter." in w for w in runs["stgw40h120df2"].metrics["warnings"])
    plain = dtclab.simulate(dtclab.load_scenario(None, {**BASE, "inverter.heatsink_temperature": 90.0}))
    assert any("inverter.heatsink_temperature" in w and "inverter.device" in w for w in plain.metrics["warnings"])


# -- the metrics --------------------------------------------------------------------------------


def test_without_a_device_the_device_metrics_are_none():
    res = dtclab.simulate(dtclab.load_scenario(None, {**BASE, "inverter.threshold_voltage": 1.0}))
    assert all(res.metrics[k] is None for k in DEVICE_LOSS_KEYS + THERMAL_KEYS)
    assert res.metrics["inverter_loss_w"] > 0.0


@pytest.mark.parametrize("name", ["stgw40h120df2", "sct3030al"])
def test_the_device_losses_add_up_and_the_means_are_the_networks_steady_state(runs, name):
    m = runs[name].metrics
    parts = [m[k] for k in DEVICE_LOSS_KEYS]
    assert all(p is not None and p >= 0.0 for p in parts) and parts[0] > 0 and parts[2] > 0
    # accounting identities (the same energies summed two ways): they only catch a mis-sliced sum
    # (rounding: measured 0, 1.5e-16, 2.1e-16)
    assert m["inverter_loss_w"] == pytest.approx(sum(parts), rel=2e-15, abs=0)
    assert m["switching_loss_w"] == pytest.approx(parts[1] + parts[3], rel=2e-15, abs=0)
    assert m["conduction_loss_w"] == pytest.approx(parts[0] + parts[2], rel=2e-15, abs=0)
    t = _library()[name]
    r_t = sum(r for r, _ in t["zth_t"])
    t_hs = 70.0
    # the means against T_hs + R_th·P̄: the window mean's accumulated rounding, measured ≤ 1.6e-13 K
    if t["transistor"] == "mosfet":  # one die per switch: its transistor's and body diode's losses
        expected = t_hs + r_t * (parts[0] + parts[1] + parts[2] + parts[3]) / 6
        assert m["junction_temperature_transistor_mean_c"] == pytest.approx(expected, abs=1e-12)
        assert m["junction_temperature_diode_mean_c"] == m["junction_temperature_transistor_mean_c"]
    else:
        r_d = sum(r for r, _ in t["zth_d"])
        # the mean over the six of T_hs + R_th·P̄ is T_hs + R_th·(the six's total)/6
        assert m["junction_temperature_transistor_mean_c"] == pytest.approx(
            t_hs + r_t * (parts[0] + parts[1]) / 6, abs=1e-12
        )
        assert m["junction_temperature_diode_mean_c"] == pytest.approx(
            t_hs + r_d * (parts[2] + parts[3]) / 6, abs=1e-12
        )
    assert m["junction_temperature_max_c"] > max(
        m["junction_temperature_transistor_mean_c"], m["junction_temperature_diode_mean_c"]
    )
    assert 0.0 < m["junction_swing_k"] < m["junction_temperature_max_c"] - t_hs


def test_a_hotter_heatsink_raises_the_losses_of_a_temperature_dependent_part(runs):
    hot = dtclab.simulate(
        dtclab.load_scenario(None, {**BASE, "inverter.device": "stgw40h120df2", "inverter.heatsink_temperature": 110.0})
    )
    cool = runs["stgw40h120df2"].metrics
    assert hot.metrics["transistor_switching_loss_w"] > 1.1 * cool["transistor_switching_loss_w"]
    assert hot.metrics["junction_temperature_max_c"] > cool["junction_temperature_max_c"] + 40.0


# -- validity: beyond T_vj,max -------------------------------------------------------------------


def test_a_run_beyond_the_devices_maximum_junction_temperature_is_invalid_and_only_that_flips(runs):
    """validity.junction_margin moves the limit T_vj,max − margin across the run's peak: the same
    run (the same metrics) is valid below it and invalid above it, for that criterion alone."""
    peak = runs["stgw40h120df2"].metrics["junction_temperature_max_c"]
    t_max = _library()["stgw40h120df2"]["t_j_max"]
    below = dict(BASE, **{"inverter.device": "stgw40h120df2", "inverter.heatsink_temperature": 70.0})
    ok = dtclab.simulate(dtclab.load_scenario(None, {**below, "validity.junction_margin": t_max - peak - 1.0}))
    bad = dtclab.simulate(dtclab.load_scenario(None, {**below, "validity.junction_margin": t_max - peak + 1.0}))
    assert runs["stgw40h120df2"].metrics["valid"] and ok.metrics["valid"]
    assert not bad.metrics["valid"]
    assert bad.metrics["invalid_reason"].startswith(
        "junction temperature beyond T_vj,max: the hottest junction peaks at"
    )
    assert ";" not in bad.metrics["invalid_reason"]  # the only failed criterion
    assert bad.metrics["junction_temperature_max_c"] == ok.metrics["junction_temperature_max_c"] == peak


def test_a_thermal_runaway_is_an_invalid_run_with_cold_start_metrics():
    table = dict(_library()["stgw40h120df2"])
    table.pop("sources")
    table.update(r_t_hot=3.0, r_d_hot=3.0, zth_t=[[3.0, 1e-2]], zth_d=[[3.0, 1e-2]])  # losses that outrun the network
    res = dtclab.simulate(dtclab.load_scenario(None, {**BASE, "inverter.device": table}))
    assert not res.metrics["valid"]
    assert "no thermal steady state" in res.metrics["invalid_reason"]
    assert any("no steady state" in w and "cold start" in w for w in res.metrics["warnings"])
    assert math.isfinite(res.metrics["junction_temperature_max_c"])


# -- dtclab devices ------------------------------------------------------------------------------


def test_dtclab_devices_lists_every_number_of_the_library_with_its_source():
    code, out, err = invoke("devices")
    assert code == 0 and not err
    lib = _library()
    for name, table in lib.items():
        assert name in out and table["title"] in " ".join(out.split())
        for key, where in table["sources"].items():
            assert f"  {key}: {where}" in out, (name, key)  # each number's source, under its part
    for value in ("30 mΩ → 47.75 mΩ at 175 °C", "2.7 V → 2.5 V at 150 °C", "R_th 0.64 K/W", "1.35"):
        assert value in out


def test_dtclab_devices_name_gives_one_part_and_a_bad_name_one_line():
    code, out, _ = invoke("devices", "sct3030al")
    assert code == 0 and "sct3030al" in out and "R_DS(on) = 43 mΩ typ." in out and "stgw40h120df2 " not in out
    code, _, err = invoke("devices", "nope")
    assert code == 2 and len(err) == 1 and err[0].startswith("error: inverter.device: unknown device 'nope'")
