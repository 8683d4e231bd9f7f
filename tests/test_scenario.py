"""Scenario validation: one named-key line for every kind of bad input; a fuzz test."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dtclab
from dtclab.common.errors import DtclabInputError
from dtclab.input.scenario import load_scenario, parse_override


@pytest.mark.parametrize(
    "overrides, key, fragment",
    [
        ({"control.torque_band": -1.0}, "control.torque_band", "> 0"),
        ({"control.flux_band": 0.0}, "control.flux_band", "> 0"),
        ({"control.foo": 1}, "control.foo", "unknown key"),
        ({"nonsense": {"a": 1}}, "nonsense", "unknown key"),
        ({"control.ts": "fast"}, "control.ts", "valid number"),
        ({"control.delay": 2}, "control.delay", "<= 1"),
        ({"control.kind": "fancy"}, "control.kind", "one of"),
        ({"machine.preset": "unknown-motor"}, "machine.preset", "allowed: kaboli2008"),
        ({"control.sample_times": [0.0, 2e-4]}, "control.sample_times", "0 <= t < control.ts"),
        ({"control.sample_times": [3e-5, 1e-5]}, "control.sample_times", "increasing"),
        ({"control.kind": "predictive", "control.delay": 0}, "control.delay", "must be 1"),
        ({"operation.settle": 1.0, "operation.duration": 0.5}, "operation.settle", "< operation.duration"),
        ({"inverter.vdc": float("nan")}, "inverter.vdc", "finite"),
        ({"machine.Lm": 1.0}, "machine.Lm", "Lm² < Ls·Lr"),
        ({"machine.scale.Lm": 1.2}, "machine.scale", "Lm² < Ls·Lr"),
        ({"operation.torque_ref": 1e6}, "operation.torque_ref", "pull-out"),
        ({"operation.torque_steps": [[0.1, 5.0, 3.0]]}, "operation.torque_steps[0]", "pair"),
        ({"output.dt": 1e-12}, "output.dt", ">= 1e-8"),
        ({"operation.duration": 500.0, "control.ts": 1e-6}, "operation.duration", "at most"),
    ],
)
def test_bad_input_names_the_key_and_the_range(overrides, key, fragment):
    with pytest.raises(DtclabInputError) as info:
        sc = load_scenario(None, overrides)
        dtclab.simulate(sc)  # some checks (pull-out torque) need the operating point
    assert info.value.key == key
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_defaults_are_kaboli_conventional_1300rpm():
    sc = load_scenario().resolved()
    assert sc.machine.preset == "kaboli2008"
    assert sc.control.kind == "conventional" and sc.control.delay == 1
    assert sc.operation.speed_rpm == 1300.0 and sc.operation.torque_ref == 10.0
    assert sc.control.ts == 133e-6 and sc.flux_ref == 0.65
    assert load_scenario(None, {"control.kind": "predictive"}).sample_times == (0.0, 40e-6)


def test_resolved_scenario_round_trips_through_toml(tmp_path):
    sc = load_scenario(None, {"control.kind": "shyu", "control.delay": 0, "machine.scale.Rs": 2.0}).resolved()
    path = tmp_path / "s.toml"
    path.write_text(sc.to_toml())
    again = load_scenario(path)
    assert again == sc


def test_parse_override_reads_toml_values():
    assert parse_override("control.ts=1e-4") == ("control.ts", 1e-4)
    assert parse_override("control.kind=predictive") == ("control.kind", "predictive")
    assert parse_override("control.sample_times=[0, 3e-5]") == ("control.sample_times", [0, 3e-5])
    with pytest.raises(DtclabInputError):
        parse_override("no-equals-sign")


_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.integers(-(10**6), 10**6),
    st.text(max_size=6),
    st.booleans(),
    st.lists(st.floats(-1e-3, 1e-3), max_size=3),
    st.none(),
)
_keys = st.sampled_from(
    [
        "machine.preset",
        "machine.Rs",
        "machine.Lm",
        "machine.scale.Rr",
        "machine.pp",
        "inverter.vdc",
        "control.kind",
        "control.ts",
        "control.delay",
        "control.torque_band",
        "control.flux_band",
        "control.flux_ref",
        "control.table",
        "control.estimator",
        "control.sample_times",
        "control.comparator",
        "control.flux_prediction",
        "control.current_predictor",
        "control.model_scale.Lm",
        "operation.speed_rpm",
        "operation.torque_ref",
        "operation.settle",
        "operation.initial",
        "operation.torque_steps",
        "sensing.current_noise",
        "sensing.current_quantum",
        "output.dt",
        "control.unknown",
        "bogus",
    ]
)
_choices = {
    "control.kind": st.sampled_from(["conventional", "predictive", "kang_sul", "shyu", "x"]),
    "control.table": st.sampled_from(["A", "B", "C", "D", "E"]),
    "machine.preset": st.sampled_from(["kaboli2008", "shyu2010-0.37kW", "shyu2010-4kW", "?"]),
    "control.delay": st.sampled_from([0, 1, 2]),
    "control.ts": st.sampled_from([1e-4, 133e-6, 2e-4, 0.0, -1.0]),
    "output.dt": st.sampled_from([0.0, 1e-5, -1.0, 1e-3]),
    "operation.initial": st.sampled_from(["steady", "zero", "warm"]),
}


@st.composite
def documents(draw):
    doc = {
        "operation": {"duration": draw(st.sampled_from([0.004, 0.01, -1.0, 0.0])), "settle": 0.002},
        "output": {"dt": 0.0},
    }
    for _ in range(draw(st.integers(0, 6))):
        key = draw(_keys)
        value = draw(_choices.get(key, _values))
        node = doc
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                break
        else:
            node[leaf] = value
    return doc


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents())
def test_fuzzed_documents_give_a_result_or_a_named_error(doc):
    try:
        res = dtclab.simulate(load_scenario(doc))
    except DtclabInputError as exc:
        assert exc.key and "\n" not in str(exc)
        return
    warnings = res.metrics.pop("warnings")
    assert isinstance(warnings, list) and all(isinstance(w, str) and "\n" not in w for w in warnings)
    valid, reason = res.metrics.pop("valid"), res.metrics.pop("invalid_reason")  # the run's validity
    assert isinstance(valid, bool) and isinstance(reason, str) and (reason == "") is valid and "\n" not in reason
    for key, value in res.metrics.items():
        assert value is None or math.isfinite(value), key


def test_error_survives_pickling_and_stays_on_one_line():
    import pickle

    exc = pickle.loads(pickle.dumps(DtclabInputError("axes.a", "bad\nvalue")))
    assert exc.key == "axes.a" and str(exc) == "axes.a: bad\\nvalue"


def test_derived_values_follow_a_replaced_section():
    from dtclab.input.scenario import MachineSection

    sc = load_scenario()
    assert sc.plant_machine().name == "kaboli2008"
    other = sc.model_copy(update={"machine": MachineSection(preset="shyu2010-4kW")})
    assert other.plant_machine().name == "shyu2010-4kW" and sc.plant_machine().name == "kaboli2008"


def test_derived_values_follow_a_section_that_took_a_freed_sections_place():
    """Copies share the cache of derived values; a copy's machine section that is freed and
    replaced by a new one (often at the same address) must not hand its values to the new one."""
    sc = load_scenario()
    for _ in range(50):
        section = sc.machine.model_copy(update={"Rs": 0.3})
        c = sc.model_copy(update={"machine": section})
        assert c.plant_machine().Rs == 0.3
        del c, section
        d = sc.model_copy(update={"machine": sc.machine.model_copy(update={"Rs": 0.7})})
        assert d.plant_machine().Rs == 0.7
        del d
    assert sc.plant_machine().Rs == dtclab.machine_preset("kaboli2008").Rs


def test_the_field_weakening_law_follows_a_replaced_control_or_operation_section():
    """The law is kept per scenario while its control and operation sections and its controller
    model are the ones in place; copies share that memo, so each must get its own law back."""
    from dtclab.control.fieldweakening import field_weakening

    sc = load_scenario(None, {"machine.preset": "pmsm-2.2kW", "operation.torque_ref": 7.0}).resolved()
    given = sc.model_copy(update={"control": sc.control.model_copy(update={"flux_ref": 0.6})})
    heavier = sc.model_copy(update={"operation": sc.operation.model_copy(update={"torque_ref": 14.0})})
    for _ in range(2):  # alternately: each copy finds the other's law in the shared memo
        assert field_weakening(sc).mtpa == 1 and field_weakening(sc).flux_nom == sc.flux_ref
        assert field_weakening(given).mtpa == 0 and field_weakening(given).enabled == 0
        assert field_weakening(heavier).flux_nom == heavier.flux_ref > sc.flux_ref
