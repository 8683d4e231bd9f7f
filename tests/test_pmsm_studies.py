"""The studies on a PMSM: a sweep is the direct simulation point by point, ``tune`` finds the speed
of a stator frequency, and the family comparison of ``examples/compare-family-pmsm.toml`` — its
curves, the readings between valid runs only, the switching table's limit near base speed and the
family's ranking (pinned: a change of physics that flips it fails here), and its report.

The independent reference of the first two: a synchronous machine's stator frequency is its
rotor's electrical frequency, ``f₁ = pp·n/60``, at every load (no slip).
"""

from __future__ import annotations

from pathlib import Path

import pyarrow.parquet as pq
import pytest

import dtclab
from dtclab.edge.report import write_report
from dtclab.engine.metrics import METRIC_KEYS
from dtclab.input.comparespec import load_compare
from dtclab.input.sweepspec import load_sweep
from dtclab.model.pmsm import pmsm_preset
from dtclab.runs.compare import run_compare
from dtclab.runs.sweep import run_sweep
from dtclab.runs.tuning import tune
from dtclab.studies.family import COMMAND, PMSM, family_ranking, readme_section
from dtclab.studies.readme import PAGES, extract

ROOT = Path(__file__).resolve().parent.parent
IPM = pmsm_preset("pmsm-2.2kW")
BASE = {
    "machine": {"preset": "pmsm-2.2kW"},
    "operation": {"torque_ref": 7.0, "duration": 0.1, "settle": 0.04},
    "output": {"dt": 0.0},
}


def test_a_pmsm_sweep_is_the_direct_simulation_at_the_rotors_frequency(tmp_path):
    """Every point of a sweep over speed and kind on ``pmsm-2.2kW`` has the metrics of its direct
    simulation, bit for bit, is valid, and its stator frequency is ``pp·n/60`` within 1e-3 (measured:
    DTC-SVM 8.3e-7, MPTC 2.9e-4 — its flux ripple over a window of less than one period at 300 rpm)."""
    sweep = load_sweep({"base": BASE, "axes": {"operation.speed_rpm": [300.0, 900.0], "control.kind": ["svm", "mptc"]}})
    run_sweep(sweep, tmp_path / "s", workers=0)
    rows = {r["point"]: r for r in pq.read_table(tmp_path / "s" / "results.parquet").to_pylist()}
    assert sorted(rows) == [0, 1, 2, 3]
    for p in sweep.points:
        direct = dtclab.simulate(dtclab.load_scenario(tmp_path / "s" / "base.toml", p.overrides)).metrics
        row = rows[p.index]
        assert {k: row[k] for k in METRIC_KEYS} == {k: direct[k] for k in METRIC_KEYS}
        assert row["valid"], row["invalid_reason"]
        f1 = IPM.pp * p.overrides["operation.speed_rpm"] / 60.0
        assert abs(row["stator_frequency_hz"] / f1 - 1.0) <= 1e-3, (p.overrides, row["stator_frequency_hz"])


def test_tune_finds_the_speed_of_a_stator_frequency_on_a_pmsm():
    """The speed tuned for f₁ = 50 Hz is 60·50/pp = 1000 rpm, within the search's tolerance
    (rtol 1e-3: 0.05 Hz, 1 rpm)."""
    sc = dtclab.load_scenario(
        None,
        {
            "machine.preset": "pmsm-2.2kW",
            "control.kind": "svm",
            **{f"operation.{k}": v for k, v in BASE["operation"].items()},
            "output.dt": 0.0,
        },
    )
    found = tune(sc, "operation.speed_rpm", (300.0, 1400.0), "stator_frequency_hz", 50.0, rtol=1e-3)
    assert found.within_tolerance  # the search's verdict: |f₁ − 50 Hz| ≤ 1e-3 · 50 Hz
    # independently, the speed of 50 Hz: the search's tolerance allows 1 rpm (measured 7e-4 rpm)
    assert found.value == pytest.approx(60.0 * 50.0 / IPM.pp, abs=1.0)


@pytest.fixture(scope="module")
def family(tmp_path_factory):
    return run_compare(
        load_compare(ROOT / PMSM.example),
        tmp_path_factory.mktemp("family-pmsm") / PMSM.name,
        workers=2,
    )


F = "switching_frequency_hz"


@pytest.mark.slow
def test_the_pmsm_study_page_section_is_what_a_fresh_run_renders(family):
    page = ROOT / PAGES / PMSM.page
    assert extract(page.read_text(encoding="utf-8"), PMSM.name, PMSM.begin) == readme_section(family, PMSM), (
        f"{page.relative_to(ROOT)}'s section is stale: run `{COMMAND}`"
    )


@pytest.mark.slow
def test_the_pmsm_family_comparison_reads_between_valid_runs_and_reaches_the_range(family):
    lo, hi = family.meta["f_range"]
    for c in family.tables["coverage"]:
        assert c["f_max"] >= lo and c["f_min"] <= hi, c
    by_run = {r["run"]: r for r in family.rows}
    for block in family.tables["bases"]:
        for t in block["tables"]:
            for cell in t["cells"]:
                for name, reading in cell["readings"].items():
                    if reading is not None:
                        runs = [by_run[reading["left"]], by_run[reading["right"]]]
                        assert all(r["valid"] and r["controller"] == name for r in runs), (cell, name)


@pytest.mark.slow
def test_the_switching_table_loses_the_torque_near_base_speed(family):
    """Conventional DTC with table D holds 7 N·m at 100 and 750 rpm (valid runs at every band but
    the widest) but at 1300 rpm, near base speed, no band holds it within the validity's 5 %: the
    vector for "torque up, flux down" no longer raises the torque where the back-EMF exceeds its
    tangential part (``tests/test_pmsm_table.py``), and every run there is invalid by its torque."""
    by_op: dict = {}
    for r in family.rows:
        if r["controller"] == "conventional":
            by_op.setdefault(r["operation.speed_rpm"], []).append(r)
    assert {n: any(r["valid"] for r in rows) for n, rows in by_op.items()} == {100: True, 750: True, 1300: False}
    assert all(r["invalid_reason"].startswith("mean torque off T*") for r in by_op[1300])


@pytest.mark.slow
def test_the_pmsm_familys_ranking_is_pinned(family):
    """At equal switching frequency (the cells every controller reads: 2 kHz at 100 and 750 rpm) the
    duty-ratio controllers have the least torque ripple and rms error on the PMSM — unlike on the
    induction machine, where MPTC does — and Kaboli's predictive controller the most."""
    for metric in ("ripple_factor", "torque_rms_error"):
        r = family_ranking(family.tables, F, metric)
        order = [name for name, _ in r["order"]]
        assert len(order) == 7 and r["cells"] == 2, (metric, r)
        assert set(order[:2]) == {"kang_sul", "shyu"} and order[-1] == "predictive", (metric, r)


@pytest.mark.slow
def test_the_report_of_a_pmsm_comparison(family):
    path = write_report(family.directory)
    assert path.is_file() and "pmsm-2.2kW" in path.read_text(encoding="utf-8")
