"""The DTC family on trade-off curves (``examples/compare-family.toml``): the papers' claims at
equal switching frequency, decided from the comparison's table, and the README's section.

The claims, each in its paper's own metric:

* Kaboli et al. 2008: the predictive controller has a lower ripple factor δ (eq. 14) than
  conventional DTC;
* Shyu et al. 2010: Shyu's two-step duty-ratio design has a lower rms torque ripple than Kang &
  Sul's.

In every cell of the table at equal switching frequency (an operating point and a table
frequency) where both controllers reach that frequency, their interpolated values are ordered
with :func:`dtclab.studies.verdicts.ordering` — equal within the claim's tolerance (5 % for δ, as
the Kaboli study's "two δ are equal"; 1 % for the rms ripple, as the Shyu study's) — and the
claim's status is computed: ``holds`` (lower in every cell), ``does not hold`` (lower in none),
``holds in k of n cells`` otherwise, ``undecided`` where no cell has both.

Regenerate the README section (and ``docs/img/compare-family-ripple.png``) after a change of
physics — this runs the comparison, about ten seconds on two cores::

    python -m dtclab.studies.family README.md
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..common.outdir import atomic_file
from ..figures.tradeoff import write_figures
from ..input.comparespec import load_compare
from ..runs.comparison import Comparison, figure_name
from ..runs.compare import run_compare
from .readme import begin_marker, regenerate, splice
from .verdicts import ordering

NAME = "compare-family"
COMMAND = "python -m dtclab.studies.family README.md"
BEGIN = begin_marker(NAME, COMMAND, "the comparison's table.json")
#: The example, relative to the repository (the README's folder).
EXAMPLE = Path("examples") / "compare-family.toml"
#: The README's figure: ripple factor against switching frequency.
FIGURE = Path("docs") / "img" / "compare-family-ripple.png"


@dataclass(frozen=True)
class Claim:
    """A paper's claim that one controller beats another in one metric."""

    key: str
    who: str
    text: str
    better: str
    worse: str
    metric: str
    rtol: float


CLAIMS = (
    Claim("kaboli2008", "Kaboli et al. 2008", "predictive DTC has a lower ripple factor δ than conventional DTC",
          "predictive", "conventional", "ripple_factor", 0.05),
    Claim("shyu2010", "Shyu et al. 2010", "Shyu's design has a lower rms torque ripple than Kang–Sul's",
          "shyu", "kang_sul", "torque_rms_error", 0.01),
)


def claim_verdict(tables: dict, claim: Claim) -> dict:
    """The claim's status at equal switching frequency and the ordering in every cell (module
    docstring): ``{"status", "cells": [{"op", "at", "better", "worse", "word"}], "counts"}``."""
    block = next(b for b in tables["bases"] if b["basis"] == "switching_frequency_hz")
    table = next(t for t in block["tables"] if t["metric"] == claim.metric)
    cells = []
    for cell in table["cells"]:
        a, b = cell["readings"].get(claim.better), cell["readings"].get(claim.worse)
        if a is not None and b is not None:
            cells.append({"op": cell["op"], "at": cell["at"], "better": a["value"], "worse": b["value"],
                          "word": ordering(a["value"], b["value"], claim.rtol)})
    counts = {w: sum(c["word"] == w for c in cells) for w in ("lower", "equal", "higher")}
    if not cells:
        status = "undecided"
    elif counts["lower"] == len(cells):
        status = "holds"
    elif counts["lower"] == 0:
        status = "does not hold"
    else:
        status = f"holds in {counts['lower']} of {len(cells)} cells"
    return {"status": status, "cells": cells, "counts": counts}


def _op(tables: dict, j: int) -> str:
    op = tables["operating_points"][j]
    return ", ".join(f"{v:g} rpm" if k == "operation.speed_rpm" else f"{k} = {v}" for k, v in op.items()) or "–"


def _value(metric: str, v: "float | None") -> str:
    if v is None:
        return "–"
    return f"{100 * v:.2f} %" if metric in ("ripple_factor", "current_thd") else f"{v:.3g}"


def _table(tables: dict, metric: str) -> str:
    names = [c["name"] for c in tables["controllers"]]
    block = next(b for b in tables["bases"] if b["basis"] == "switching_frequency_hz")
    cells = next(t for t in block["tables"] if t["metric"] == metric)["cells"]
    lines = ["| speed | f_sw [Hz] | " + " | ".join(names) + " | ranking (lowest first) |",
             "|" + "|".join(" --- " for _ in range(len(names) + 3)) + "|"]
    for c in cells:
        vals = [_value(metric, (c["readings"][n] or {}).get("value")) for n in names]
        lines.append(f"| {_op(tables, c['op'])} | {c['at']:g} | " + " | ".join(vals) + f" | {c['ranking'] or '–'} |")
    return "\n".join(lines)


def _verdict_line(tables: dict, claim: Claim) -> str:
    v = claim_verdict(tables, claim)
    parts = []
    for word in ("lower", "equal", "higher"):
        where = [f"{_op(tables, c['op'])} {c['at']:g} Hz" for c in v["cells"] if c["word"] == word]
        if where:
            parts.append(f"{word} at {', '.join(where)}")
    return (f"* **{claim.who}** ({claim.text}): at equal switching frequency the claim **{v['status']}** — "
            f"{claim.better}'s {claim.metric} against {claim.worse}'s: {'; '.join(parts) or 'no common frequency'} "
            f"(equal = within {100 * claim.rtol:g} %).")


def readme_section(comp: Comparison) -> str:
    """The README's section of the family comparison, generated from its tables."""
    t = comp.tables
    runs = len(comp.rows)
    lines = ["```bash", "dtclab compare examples/compare-family.toml --out out/compare-family   # ~10 s on two cores",
             "dtclab report out/compare-family", "```", "",
             "Conventional, predictive (Kaboli), Kang–Sul and Shyu DTC on the 5.5 kW machine, T* = 10 N·m, one-period",
             "delay, Vdc = 540 V, at three speeds; each controller's knob is its control period `control.ts`",
             "(hysteresis controllers with a torque band of 0.05 N·m), sampled until every curve covers 500–5000 Hz",
             f"({runs} runs). Ripple factor δ at equal switching frequency (read along each curve's Pareto front):", "",
             _table(t, "ripple_factor"), "", "Rms torque error (Shyu's rms torque ripple) at equal switching frequency:",
             "", _table(t, "torque_rms_error"), "",
             f"![ripple factor against switching frequency, one panel per speed]({FIGURE.as_posix()})", "",
             "The verdicts, computed from these tables (tolerances as in the studies above):", ""]
    lines += [_verdict_line(t, c) for c in CLAIMS]
    lines += ["", "The same at equal switching loss, the current THD, and the bands between the neighbouring runs are "
              "in `out/compare-family/table.md`."]
    return "\n".join(lines) + "\n"


def update(readme: Path, workers: int = 2) -> None:
    """Run the family comparison, rewrite the README's section and copy its figure."""
    root = readme.resolve().parent
    with tempfile.TemporaryDirectory() as tmp:
        comp = run_compare(load_compare(root / EXAMPLE), Path(tmp) / NAME, workers=workers)
        write_figures(comp)
        text = splice(readme.read_text(encoding="utf-8"), NAME, readme_section(comp), BEGIN)
        if (root / FIGURE).parent.is_dir():
            shutil.copyfile(comp.directory / figure_name("switching_frequency_hz", "ripple_factor"), root / FIGURE)
    with atomic_file(readme) as tmp_file:
        tmp_file.write_text(text, encoding="utf-8")


def main(argv: "list[str] | None" = None) -> int:
    return regenerate(argv, COMMAND, update)


if __name__ == "__main__":
    raise SystemExit(main())
