"""Cost of one sweep point per controller, and of the exact propagator.

Part 1 times ``compute_points`` (what a sweep worker runs: scenario, engine, metrics) for the
points of ``bench_sweep.py`` (0.2 s runs, 0.1 s settle), per controller kind, and prints the
cost per point and per simulated period, with the ratio to conventional DTC.

Part 2 times the transition matrix ``e^{A dt}`` (:func:`dtclab.model.propagation.transition_from`,
one or two complex exponentials) against the textbook Cayley–Hamilton evaluation with
``exp``, ``cosh`` and ``sinh`` written here as the reference, on the same random intervals.

    python benchmarks/bench_points.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import cmath
import time

import numba
import numpy as np

from dtclab.model.machine import machine_preset
from dtclab.model.propagation import modes, transition, transition_from
from dtclab.runs.sweep import _warm_up, compute_points
from dtclab.input.sweepspec import load_sweep

KINDS = ("conventional", "predictive", "kang_sul", "shyu")


@numba.njit(cache=True)
def _textbook(m, omega_e, dt):
    """Cayley–Hamilton e^{A dt} with cosh and sinh (the reference of part 2)."""
    a22 = m.a22 + 1j * omega_e
    mu = 0.5 * (m.a11 + a22)
    delta = 0.5 * (m.a11 - a22)
    d = cmath.sqrt(delta * delta + m.a12 * m.a21)
    z = d * dt
    emu = cmath.exp(mu * dt)
    ch = emu * cmath.cosh(z)
    sh = emu * dt * (cmath.sinh(z) / z if abs(z) > 1e-4 else 1.0 + z * z / 6.0)
    return ch + sh * delta, sh * m.a12, sh * m.a21, ch - sh * delta


@numba.njit(cache=True)
def _loop(m, omega_e, dts, how: int):
    """Σ trace(e^{A dt}) over ``dts``: 0 textbook, 1 ``transition``, 2 ``transition_from`` with the
    modes computed once."""
    acc = 0j
    md = modes(m, omega_e)
    for dt in dts:
        if how == 0:
            p = _textbook(m, omega_e, dt)
        elif how == 1:
            p = transition(m, omega_e, dt)
        else:
            p = transition_from(m, md, dt)
        acc += p[0] + p[3]
    return acc


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()

    speeds = [50.0 + 1350.0 * i / 49 for i in range(50)]
    print("part 1: one sweep point (0.2 s run) per controller, best of", args.repeat)
    ref = None
    for kind in KINDS:
        sweep = load_sweep({"base": {"operation": {"duration": 0.2, "settle": 0.1}, "control": {"delay": 1}},
                            "axes": {"operation.speed_rpm": speeds, "control.kind": [kind]}})
        _warm_up(sweep.base)
        items = [(p.index, p.key, p.overrides) for p in sweep.points]
        compute_points(sweep.base, items[:2])
        per_point = _best(lambda sweep=sweep, items=items: compute_points(sweep.base, items), args.repeat) / len(items)
        periods = sweep.points[0].periods
        ref = ref or per_point
        print(f"  {kind:12s}: {per_point * 1e3:6.3f} ms per point, {per_point / periods * 1e6:5.2f} us per period "
              f"({per_point / ref:4.2f}x conventional)")

    m = machine_preset("kaboli2008").model()
    dts = np.random.default_rng(1).uniform(0.0, 133e-6, 200_000)
    omega_e = 2 * np.pi * 43.0
    for how in range(3):
        _loop(m, omega_e, dts[:10], how)
    t_ref = _best(lambda: _loop(m, omega_e, dts, 0), args.repeat) / dts.size
    print("part 2: e^{A dt} on random intervals 0-133 us, best of", args.repeat)
    print(f"  textbook exp/cosh/sinh (reference): {t_ref * 1e9:6.1f} ns")
    for name, how in (("transition (modes each call)", 1), ("transition_from (modes once) ", 2)):
        t = _best(lambda how=how: _loop(m, omega_e, dts, how), args.repeat) / dts.size
        print(f"  {name}      : {t * 1e9:6.1f} ns  ({t_ref / t:4.2f}x faster)")


if __name__ == "__main__":
    main()
