"""The family comparison (examples/compare-family.toml): the README's section is what a fresh run
renders, the verdicts on Kaboli's and Shyu's claims are pinned (a change of physics that flips
one fails here), the claim rule on made-up tables, every curve covers the requested range, and
the range error the README quotes is the command's."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from dtclab.common.errors import DtclabInputError
from dtclab.input.comparespec import load_compare
from dtclab.runs.compare import run_compare
from dtclab.studies.family import BEGIN, CLAIMS, EXAMPLE, NAME, claim_verdict, readme_section
from dtclab.studies.readme import extract

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"

#: The published verdicts (README, "The DTC family at equal switching frequency").
PINNED = {"kaboli2008": "holds in 1 of 12 cells", "shyu2010": "holds in 5 of 12 cells"}


@pytest.fixture(scope="module")
def family(tmp_path_factory):
    return run_compare(load_compare(ROOT / EXAMPLE), tmp_path_factory.mktemp("family") / NAME, workers=2)


def test_the_readme_section_is_what_a_fresh_run_renders(family):
    assert extract(README.read_text(encoding="utf-8"), NAME, BEGIN) == readme_section(family), (
        "README.md's compare-family section is stale: run `python -m dtclab.studies.family README.md`")


def test_the_verdicts_on_the_papers_claims_are_pinned(family):
    assert {c.key: claim_verdict(family.tables, c)["status"] for c in CLAIMS} == PINNED
    kaboli = claim_verdict(family.tables, CLAIMS[0])
    assert kaboli["counts"] == {"lower": 1, "equal": 5, "higher": 6}
    # at 1300 rpm, where the delay matters most, predictive is higher at every frequency
    assert {c["word"] for c in kaboli["cells"] if family.meta["operating_points"][c["op"]]["operation.speed_rpm"] == 1300} \
        == {"higher"}


def test_every_curve_of_the_family_covers_the_requested_range(family):
    lo, hi = family.meta["f_range"]
    for c in family.tables["coverage"]:
        assert c["f_min"] <= lo and c["f_max"] >= hi, c
    block = family.tables["bases"][0]
    assert all(r is not None for t in block["tables"] for cell in t["cells"] for r in cell["readings"].values())


def _tables(cells: list) -> dict:
    """A made-up table at equal switching frequency: cells of (better's value, worse's value)."""
    out = []
    for i, (a, b) in enumerate(cells):
        out.append({"op": 0, "at": 1000.0 * (i + 1), "readings": {
            "predictive": None if a is None else {"value": a}, "conventional": None if b is None else {"value": b}}})
    return {"bases": [{"basis": "switching_frequency_hz", "tables": [{"metric": "ripple_factor", "cells": out}]}]}


@pytest.mark.parametrize("cells, status", [
    ([(0.9, 1.0), (0.5, 1.0)], "holds"),
    ([(0.96, 1.0), (1.2, 1.0)], "does not hold"),  # 4 % lower is equal within 5 %
    ([(0.94, 1.0), (1.0, 1.0), (None, 1.0)], "holds in 1 of 2 cells"),
    ([(None, 1.0)], "undecided"),
])
def test_the_claim_rule_on_made_up_numbers(cells, status):
    assert claim_verdict(_tables(cells), CLAIMS[0])["status"] == status


def test_the_range_error_the_readme_quotes_is_the_commands(tmp_path):
    raw = tomllib.loads((ROOT / EXAMPLE).read_text(encoding="utf-8"))
    raw["controllers"][0] = {"control.kind": "conventional", "knob": "control.torque_band", "range": [0.05, 8.0]}
    with pytest.raises(DtclabInputError) as info:
        run_compare(load_compare(raw), tmp_path / "never", workers=0)
    assert not (tmp_path / "never").exists()
    quoted = " ".join(README.read_text(encoding="utf-8").split())  # the README wraps it
    assert f"`{info.value}`" in quoted
