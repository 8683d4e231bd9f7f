"""The family comparison (issue #13): `examples/compare-family.toml` on two local workers.

Runs the whole comparison (range check, every round through the sweep store, the tables and the
six figures) into a fresh directory, timed from start to finish, first on two workers and then
on one; prints the wall times (goal on two workers: at most 10 minutes), the runs, the
simulation time they took (the sum of the runs' own wall times), and two ratios:

- the speed-up from one worker to two;
- the two-worker wall time against the runs' simulation time shared by two (what the rounds, the
  store, the range check in this process, the tables and the figures add).

    python benchmarks/bench_compare.py [--workers 2] [--skip-serial]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from dtclab.figures.tradeoff import write_figures
from dtclab.input.comparespec import load_compare
from dtclab.runs.compare import run_compare
from dtclab.runs.sweep import _warm_up

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "compare-family.toml"


def _timed(spec, workers: int) -> tuple[float, list]:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        comp = run_compare(spec, Path(tmp) / "family", workers=workers)
        write_figures(comp)
        return time.perf_counter() - t0, comp.rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--skip-serial", action="store_true", help="do not also time one worker")
    args = parser.parse_args()
    spec = load_compare(EXAMPLE)
    _warm_up(spec.base)  # the kernels compiled and loaded before the clock starts
    wall, rows = _timed(spec, args.workers)
    sim = sum(r["wall_s"] for r in rows)
    print(f"{EXAMPLE.name}: {len(rows)} runs in {len(spec.curves)} curves, {max(r['round'] for r in rows) + 1} rounds")
    print(f"  {args.workers} workers: {wall:7.1f} s wall (goal <= 600 s); the runs simulated for {sim:.1f} s")
    print(f"  wall / (simulation time / {args.workers}): {wall / (sim / args.workers):.2f}")
    if not args.skip_serial:
        serial, _ = _timed(spec, 1)
        print(f"  1 worker:  {serial:7.1f} s wall; speed-up 1 -> {args.workers} workers: {serial / wall:.2f}x")


if __name__ == "__main__":
    main()
