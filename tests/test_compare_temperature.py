"""Comparisons at equal junction temperature (``compare.at_temperature_c``): refused without a
datasheet device in every run, in one line naming the key; with one, the hottest junction's peak is
a third basis whose fronts are the non-dominated runs (checked by brute force) and whose readings
are linear in the temperature between the front's neighbours (checked by hand on the stored rows);
the automatic table values and the linear reading on made-up numbers."""

from __future__ import annotations

import json

import pytest

from dtclab.common.errors import DtclabInputError
from dtclab.input.comparespec import load_compare
from dtclab.runs.compare import run_compare
from dtclab.runs.comparison import build_tables
from dtclab.runs.tradeoff import BASES, TEMPERATURE_BASIS, TRADE_METRICS, linear_levels, read

DEVICE = "stgw40h120df2"
BASE = {"operation": {"duration": 0.04, "settle": 0.02, "torque_ref": 10.0}, "control": {"delay": 1}}
DUTY = {"control.kind": "kang_sul", "knob": "control.ts", "range": [3e-5, 2e-3]}
BAND = {"control.kind": "conventional", "control.ts": 25e-6, "knob": "control.torque_band", "range": [0.05, 2.0]}


def _doc(base: dict = BASE, controllers: tuple = (DUTY,), **compare) -> dict:
    return {
        "base": base,
        "compare": {"switching_frequency_hz": [800.0, 4000.0], "initial": 5, "max_runs": 8, "resolution": 6, **compare},
        "controllers": [dict(c) for c in controllers],
        "axes": {"operation.speed_rpm": [700]},
    }


def _with_device(base: dict = BASE, heatsink: float = 80.0) -> dict:
    return {**base, "inverter": {"device": DEVICE, "heatsink_temperature": heatsink}}


def _refusal(doc: dict) -> DtclabInputError:
    with pytest.raises(DtclabInputError) as info:
        load_compare(doc)
    assert "\n" not in str(info.value), str(info.value)
    return info.value


def test_a_temperature_basis_without_a_device_is_refused_naming_the_key():
    exc = _refusal(_doc(at_temperature_c=[100.0]))
    assert exc.key == "compare.at_temperature_c" and "inverter.device" in exc.message
    # a device in one controller only: the other's runs have no junction temperature
    doc = _doc(controllers=(dict(DUTY, **{"inverter.device": DEVICE}), BAND), at_temperature_c=[100.0])
    assert _refusal(doc).key == "compare.at_temperature_c"
    for bad in ([], [500.0], [-60.0], "hot", [True]):
        exc = _refusal(_doc(_with_device(), at_temperature_c=bad))
        assert exc.key == "compare.at_temperature_c" and "[-40, 400]" in exc.message


def test_the_temperature_is_a_basis_exactly_where_every_run_has_a_device():
    assert load_compare(_doc()).bases == BASES  # no device: no junction temperatures to compare at
    assert load_compare(_doc(_with_device())).bases == (*BASES, TEMPERATURE_BASIS)
    both = (dict(DUTY, **{"inverter.device": DEVICE}), dict(BAND, **{"inverter.device": "sl40t65fl1"}))
    assert load_compare(_doc(controllers=both)).bases == (*BASES, TEMPERATURE_BASIS)
    one = (dict(DUTY, **{"inverter.device": DEVICE}), BAND)
    assert load_compare(_doc(controllers=one)).bases == BASES


def test_linear_levels_are_multiples_of_a_1_2_5_step():
    assert linear_levels(61.3, 74.8) == [65.0, 70.0]  # steps 1 and 2 give 13 and 7 values, 5 gives two
    assert linear_levels(60.0, 100.0) == [60.0, 70.0, 80.0, 90.0, 100.0]  # the ends count
    # rounding: measured 7.1e-15 (1 ulp at 60) and 0, the bound 7–14 ulp
    assert linear_levels(60.2, 60.9) == pytest.approx([60.2, 60.4, 60.6, 60.8], abs=1e-13)  # steps 0.1: 8
    assert linear_levels(81.01, 81.04) == pytest.approx([81.01, 81.02, 81.03, 81.04], abs=1e-13)
    assert linear_levels(70.0, 70.0) == [70.0]  # no span: the one value
    assert linear_levels(75.0, 70.0) == []


def test_a_temperature_reading_is_linear_in_x():
    xs, ys, runs = [80.0, 90.0, 120.0], [3.0, 1.0, 0.5], [4, 5, 6]
    # rounding: measured 0, the bounds ~10 ulp
    assert read(xs, ys, runs, 85.0, log=False).value == pytest.approx(2.0, rel=2e-15, abs=0)
    assert read(xs, ys, runs, 100.0, log=False).value == pytest.approx(1.0 - 0.5 / 3.0, rel=2e-15, abs=0)
    assert read(xs, ys, runs, 100.0).value != pytest.approx(1.0 - 0.5 / 3.0, rel=1e-3)  # the log reading differs


@pytest.fixture(scope="module")
def hot(tmp_path_factory):
    """Kang–Sul at 700 rpm with a 1200 V discrete IGBT on an 80 °C heatsink, eight runs."""
    out = tmp_path_factory.mktemp("compare-temperature") / "c"
    # up to 12 kHz: the peak temperature is nearly flat in the frequency here (conduction dominates),
    # and its front's runs lie at the top of the range
    return run_compare(load_compare(_doc(_with_device(), switching_frequency_hz=[800.0, 12000.0])), out, workers=2)


def _dominates(a: dict, b: dict, x: str, y: str) -> bool:
    return a[x] <= b[x] and a[y] <= b[y] and (a[x] < b[x] or a[y] < b[y])


def test_the_temperature_fronts_are_the_non_dominated_runs_and_every_run_is_above_the_heatsink(hot):
    runs = [r for r in hot.rows if r["valid"]]
    assert len(runs) >= 4
    # in the periodic steady state a junction's window mean is T_hs + R_th·P̄ (R_th the sum of its
    # Foster terms: 0.64 K/W transistor, 1.14 K/W diode, presets/devices.toml), each device taking a
    # sixth of its kind's loss; the peak is above both means
    for r in runs:
        p_t = (r["transistor_conduction_loss_w"] + r["transistor_switching_loss_w"]) / 6.0
        p_d = (r["diode_conduction_loss_w"] + r["diode_recovery_loss_w"]) / 6.0
        # the window mean's accumulated rounding: measured ≤ 9.9e-14 K
        assert r["junction_temperature_transistor_mean_c"] == pytest.approx(80.0 + 0.64 * p_t, abs=1e-12)
        assert r["junction_temperature_diode_mean_c"] == pytest.approx(80.0 + 1.14 * p_d, abs=1e-12)
        assert r[TEMPERATURE_BASIS] > max(
            r["junction_temperature_transistor_mean_c"], r["junction_temperature_diode_mean_c"]
        )
    for y in TRADE_METRICS:
        front = hot.front(0, TEMPERATURE_BASIS, y)
        expected = {a["run"] for a in runs if not any(_dominates(b, a, TEMPERATURE_BASIS, y) for b in runs)}
        assert {r["run"] for r in front} == expected
        assert [r[TEMPERATURE_BASIS] for r in front] == sorted(r[TEMPERATURE_BASIS] for r in front)


def test_a_reading_at_a_temperature_between_two_front_runs_is_their_linear_interpolation(hot):
    runs = [r for r in hot.rows if r["valid"]]
    x = TEMPERATURE_BASIS
    checked = 0
    for metric in TRADE_METRICS:
        front = sorted(
            (a for a in runs if not any(_dominates(b, a, x, metric) for b in runs)), key=lambda r: (r[x], r[metric])
        )
        if len(front) < 2:
            continue
        left, right = front[0], front[1]
        at = left[x] + 0.3 * (right[x] - left[x])
        tables = build_tables(hot.meta, hot.rows, hot.fronts, None, None, (at,))
        block = next(b for b in tables["bases"] if b["basis"] == x)
        assert block["at"] == [at] and not block["automatic"]
        cell = next(c for t in block["tables"] if t["metric"] == metric for c in t["cells"])
        got = cell["readings"]["kang_sul"]
        expected = left[metric] + 0.3 * (right[metric] - left[metric])
        assert got["value"] == pytest.approx(expected, rel=2e-13, abs=0)  # rounding: measured 3.4e-14
        assert (got["left"], got["right"]) == (left["run"], right["run"])
        assert got["lo"] == min(left[metric], right[metric]) and got["hi"] == max(left[metric], right[metric])
        checked += 1
    assert checked >= 2


def test_the_stored_tables_and_figures_have_the_temperature_basis(hot):
    tables = json.loads((hot.directory / "table.json").read_text())
    assert [b["basis"] for b in tables["bases"]] == [*BASES, TEMPERATURE_BASIS]
    block = tables["bases"][2]
    assert block["automatic"] and block["at"]
    lo, hi = hot.meta["f_range"]  # automatic: inside the span of the front's runs in the frequency range
    span = [
        r[TEMPERATURE_BASIS]
        for r in hot.fronts
        if r["front_x"] == TEMPERATURE_BASIS and lo <= r["switching_frequency_hz"] <= hi
    ]
    assert all(min(span) - 1e-9 <= t <= max(span) + 1e-9 for t in block["at"])
    assert "## At equal junction temperature" in (hot.directory / "table.md").read_text()
