"""Shyu et al. 2010: Kang–Sul minimum-ripple vs "global minimum" duty-ratio DTC (§III, Figs. 5–10).

The paper does not state the DC-link voltage, the flux reference, the speed, the computation delay
or what its "rms current ripple" is; the assumptions below are written into ``results.json`` and
``table.md``. The 4 kW machine's parameters are not given either (see the ``shyu2010-4kW`` preset).
Hypotheses that could explain a miss are run as labelled variants, never as defaults.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import numpy as np

from ..control.duty import eq22_mean_square
from ..engine.result import Result
from .common import Batch, StudyProgress, markdown_table, run_study
from .shyu2010_figures import fig5, fig_transient, fig_torque_error

NAME = "shyu2010"
CONTROLLERS = ("kang_sul", "shyu")
TSP = 300e-6
SPEED = 500.0
SPEEDS = (250.0, 500.0, 1000.0, 1400.0)
MACHINES = {"0.37kW": ("shyu2010-0.37kW", 0.4), "4kW": ("shyu2010-4kW", 20.0)}
#: (machine, resistance scale) -> paper rms torque ripple [N·m] per controller, and where it comes from
PAPER = {
    ("0.37kW", 1.0): ({"kang_sul": 0.0342, "shyu": 0.0308}, "experiment, Fig. 6"),
    ("4kW", 1.0): ({"kang_sul": 1.676, "shyu": 1.543}, "simulation, Fig. 9"),
    ("4kW", 2.0): ({"kang_sul": 1.875, "shyu": 1.682}, "simulation, Fig. 10"),
}
PAPER_CURRENT_RIPPLE = {"kang_sul": 0.346, "shyu": 0.332}  # 0.37 kW, simulation (Fig. 7); experiment 0.346 / 0.331

BASE = {
    "inverter": {"vdc": 311.0},
    "control": {"ts": TSP, "delay": 0, "flux_ref": 0.5717, "flux_band": 0.005, "transient_threshold": 1.0,
                "estimator": "voltage_model"},
    "operation": {"speed_rpm": SPEED, "duration": 0.6, "settle": 0.2, "initial": "steady"},
    "output": {"dt": 0.0},
}

ASSUMPTIONS = {
    "control_period_s": TSP,
    "control_period_why": "the paper's 300 µs (stated for the experiments), used for both machines",
    "vdc_v": 311.0,
    "vdc_why": "not given; 311 V is the rectified 220 V line voltage of the 220 V machines",
    "flux_ref_wb": 0.5717,
    "flux_ref_why": "not given; nominal stator flux of a 220 V, 50 Hz machine: 220·√2/√3 / (2π·50)",
    "flux_band_wb": 0.005,
    "flux_band_why": "not given; ±0.005 Wb ≈ 1 % of ψ*; selects U_{k+1} / U_{k+2} (Table I)",
    "speed_rpm": SPEED,
    "speed_why": ("not given; 500 rpm, where the on-time does not saturate at Vdc = 311 V, so the comparison "
                  "tests the two designs rather than the voltage limit; a speed table shows 250–1400 rpm"),
    "computation_delay_periods": 0,
    "delay_why": ("not given; the derivation applies t_s in the period whose initial error T_t0 it uses (a "
                  "Simulink model without computation delay); delay = 1 with model-based compensation is a variant"),
    "torque_refs_nm": {"0.37kW": 0.4, "4kW": 20.0},
    "torque_ref_why": "'±0.4 N·m' and '±20 N·m' read as the magnitude of the torque command; −0.4 N·m is a variant",
    "resistance_scale": "plant Rs and Rr × 2 while the controller (slopes and flux estimator) keeps nominal values",
    "flux_estimator": ("voltage model with the controller's Rs; current integral = trapezoid of the samples plus "
                       "the plan's shape correction (the current bends at the switching instants inside the "
                       "period; without it the sawtooth of Kang–Sul biases the estimate)"),
    "transient_rule": "transient when |T_error_t0| > 1 × the steady ripple peak |S0 S1 t_sp / (2(S1 − S0))|, or t_s saturates",
    "current_ripple": ("phase rms of i_s minus its fundamental (least-squares rotating vector at the flux's "
                       "mean angular speed); the paper does not define its 'rms current ripple'"),
    "window_s": [0.2, 0.6],
    "machine_4kW": "Simscape 4 kW / 400 V / 50 Hz / 1430 rpm preset rescaled to 220 V (impedances × 0.3025)",
}


def eq22_rms(res: Result) -> tuple["float | None", float]:
    """Eq. (22) from the controller's per-period slopes over the metrics window, and the share of
    periods whose on-time saturated: ``(sqrt(mean of eq. 22 over unsaturated periods), saturated share)``."""
    lg = res.log
    sc = res.scenario
    inside = (lg["t"] >= sc.operation.settle) & (lg["t"] < sc.operation.duration)
    sat = lg["saturated"][inside] == 1
    ms = np.array([eq22_mean_square(a, b, sc.control.ts)
                   for a, b in zip(lg["slope_active"][inside][~sat], lg["slope_zero"][inside][~sat])])
    value = math.sqrt(float(ms.mean())) if ms.size else None
    return value, float(sat.mean()) if sat.size else 0.0


def _label(kind: str, machine: str, **tag) -> str:
    extra = ",".join(f"{k}={v}" for k, v in tag.items())
    return f"{kind}@{machine}" + (f"[{extra}]" if extra else "")


def _machine(machine: str, **over) -> dict:
    preset, tref = MACHINES[machine]
    return {"machine__preset": preset, "operation__torque_ref": tref, **over}


def plan_batch() -> Batch:
    """Every simulation of the study."""
    b = Batch(BASE)
    for kind in CONTROLLERS:
        for (machine, rscale) in PAPER:
            b.add(_label(kind, machine, R=rscale), control__kind=kind,
                  **_machine(machine, machine__scale__Rs=rscale, machine__scale__Rr=rscale))
        for machine in MACHINES:
            b.add(_label(kind, machine, delay=1), control__kind=kind, control__delay=1, **_machine(machine))
            b.add(_label(kind, machine, estimator="ideal"), control__kind=kind, control__estimator="ideal",
                  **_machine(machine))
            for speed in SPEEDS:
                b.add(_label(kind, machine, speed=speed), control__kind=kind, operation__speed_rpm=speed,
                      **_machine(machine))
            tref = MACHINES[machine][1]
            b.add(_label(kind, machine, step=1), control__kind=kind,
                  **_machine(machine, operation__torque_ref=tref / 2, operation__torque_steps=[[0.4, tref]],
                             operation__duration=0.45, operation__settle=0.4, output__dt=2e-6,
                             output__start=0.398))
            b.add(_label(kind, machine, fig=1), control__kind=kind,
                  **_machine(machine, operation__duration=0.23, operation__settle=0.2, output__dt=1e-6,
                             output__start=0.2))
        b.add(_label(kind, "4kW", R=2.0, estimator="ideal"), control__kind=kind, control__estimator="ideal",
              **_machine("4kW", machine__scale__Rs=2.0, machine__scale__Rr=2.0))
        b.add(_label(kind, "4kW", fig=1, R=2.0), control__kind=kind,
              **_machine("4kW", machine__scale__Rs=2.0, machine__scale__Rr=2.0, operation__duration=0.23,
                         operation__settle=0.2, output__dt=1e-6, output__start=0.2))
        b.add(_label(kind, "0.37kW", adc=10), control__kind=kind,
              **_machine("0.37kW", sensing__current_quantum=10.0 / 1024))
        b.add(_label(kind, "0.37kW", negative=1), control__kind=kind,
              **_machine("0.37kW", operation__torque_ref=-0.4))
    return b


def _metrics_row(res: Result) -> dict:
    m = res.metrics
    e22, sat = eq22_rms(res)
    return {"torque_rms_error": m["torque_rms_error"], "torque_std": m["torque_std"], "torque_bias": m["torque_bias"],
            "current_ripple_rms": m["current_ripple_rms"], "current_rms": m["current_rms"], "switching_frequency_hz": m["switching_frequency_hz"],
            "eq22_rms": e22, "saturated_share": sat}


def _vector_switch_share(res: Result) -> float:
    """Share of periods in the window whose active vector differs from the previous period's."""
    lg = res.log
    inside = lg["t"] >= res.scenario.operation.settle
    v = lg["vector"][inside]
    return float(np.mean(v[1:] != v[:-1])) if v.size > 1 else 0.0


def kang_sul_fixed_point(s1: float, s0: float, tsp: float) -> dict:
    """Kang–Sul with constant slopes (point 7): the iteration of eq. (9), its fixed point and its rms.

    ``e_{n+1} = e_n + (S1 − S0) t_s(e_n) + S0 t_sp`` with ``t_s`` from eq. (9) is affine with slope
    ``S0/(2 S1 − S0)`` (|·| < 1 for S1 > 0 > S0): it converges to ``e* = S0 S1 t_sp/(2(S1 − S0))``,
    where the sawtooth is a centred triangle whose mean square is exactly eq. (12).
    """
    from ..control.duty import kang_sul_on_time

    e = 0.0
    for _ in range(200):
        t_on, _ = kang_sul_on_time(e, s1, s0, tsp, True)
        e = e + (s1 - s0) * t_on + s0 * tsp
    t_on, _ = kang_sul_on_time(e, s1, s0, tsp, True)
    # mean square of the sawtooth at the fixed point, eq. (7) in closed form
    a, b = e, e + s1 * t_on
    msq = ((b**3 - a**3) / (3 * s1) + ((b + s0 * (tsp - t_on)) ** 3 - b**3) / (3 * s0)) / tsp
    return {"factor": s0 / (2 * s1 - s0), "e_fixed": e, "e_fixed_theory": s0 * s1 * tsp / (2 * (s1 - s0)),
            "rms_fixed": math.sqrt(msq), "rms_eq12": math.sqrt(eq22_mean_square(s1, s0, tsp))}


def _transient(res: Result, tref: float, t_step: float = 0.4) -> dict:
    ts = res.scenario.control.ts
    t = np.arange(t_step, t_step + 30 * ts, ts / 20)
    err = res.torque_at(t) - tref
    inside = np.abs(err) <= 0.05 * abs(tref)
    first = int(np.argmax(inside)) if inside.any() else len(t)
    return {"periods_to_5pct": float(t[min(first, len(t) - 1)] - t_step) / ts,
            "rms_error_30_periods": float(np.sqrt(np.mean(err**2)))}


def _summary(b: Batch) -> dict:
    cases = []
    for (machine, rscale), (paper, source) in PAPER.items():
        for kind in CONTROLLERS:
            res = b[_label(kind, machine, R=rscale)]
            row = {"controller": kind, "machine": MACHINES[machine][0], "machine_label": machine, "speed_rpm": SPEED,
                   "torque_ref": MACHINES[machine][1], "resistance_scale": rscale, **_metrics_row(res),
                   "paper_value": paper[kind], "paper_source": source}
            if machine == "0.37kW":
                row["paper_current_ripple"] = PAPER_CURRENT_RIPPLE[kind]
            cases.append(row)
    variants = []
    for kind in CONTROLLERS:
        for machine in MACHINES:
            variants.append({"variant": "computation delay 1, model-compensated", "controller": kind,
                             "machine": machine, **_metrics_row(b[_label(kind, machine, delay=1)])})
            variants.append({"variant": "ideal flux estimator (true flux)", "controller": kind,
                             "machine": machine, **_metrics_row(b[_label(kind, machine, estimator="ideal")])})
        variants.append({"variant": "Rs, Rr × 2, ideal flux estimator (true flux)", "controller": kind, "machine": "4kW",
                         **_metrics_row(b[_label(kind, "4kW", R=2.0, estimator="ideal")])})
        variants.append({"variant": "10-bit ADC, ±5 A range (9.8 mA steps)", "controller": kind, "machine": "0.37kW",
                         **_metrics_row(b[_label(kind, "0.37kW", adc=10)])})
        variants.append({"variant": "T* = −0.4 N·m", "controller": kind, "machine": "0.37kW",
                         **_metrics_row(b[_label(kind, "0.37kW", negative=1)])})
    speeds = [{"controller": kind, "machine": machine, "speed_rpm": speed,
               **_metrics_row(b[_label(kind, machine, speed=speed)]),
               "vector_switch_share": _vector_switch_share(b[_label(kind, machine, speed=speed)])}
              for machine in MACHINES for speed in SPEEDS for kind in CONTROLLERS]
    theory = {}
    for machine in MACHINES:
        lg = b[_label("shyu", machine, R=1.0)].log
        inside = lg["t"] >= BASE["operation"]["settle"]
        s1 = float(np.median(lg["slope_active"][inside]))
        s0 = float(np.median(lg["slope_zero"][inside]))
        theory[machine] = {"median_S1": s1, "median_S0": s0, **kang_sul_fixed_point(s1, s0, TSP),
                           "vector_switch_share": _vector_switch_share(b[_label("shyu", machine, R=1.0)])}
    transients = [{"controller": kind, "machine": machine, **_transient(b[_label(kind, machine, step=1)],
                                                                        MACHINES[machine][1])}
                  for machine in MACHINES for kind in CONTROLLERS]
    return {"cases": cases, "variants": variants, "speeds": speeds, "theory": theory, "transients": transients,
            "assumptions": ASSUMPTIONS}


def _fmt(x: "float | None", d: int = 4) -> str:
    return "–" if x is None else f"{x:.{d}f}"


def table_markdown(s: dict) -> str:
    """table.md: ours beside the paper's, eq. (22), theory, speeds, transients, variants."""
    lines = ["# Shyu et al. 2010 — Kang–Sul vs global-minimum duty-ratio DTC", "",
             f"rms torque ripple sqrt(mean((T − T*)²)) over 0.2–0.6 s at {SPEED:g} rpm, t_sp = 300 µs, Vdc = 311 V, "
             "ψ* = 0.5717 Wb, no computation delay (assumptions: see results.json).", ""]
    rows = []
    for c in s["cases"]:
        rows.append([c["machine_label"], f"{c['torque_ref']:g}", f"× {c['resistance_scale']:g}", c["controller"],
                     _fmt(c["torque_rms_error"]), _fmt(c["paper_value"]), c["paper_source"], _fmt(c["eq22_rms"]),
                     f"{100 * c['saturated_share']:.1f} %", _fmt(c["torque_bias"]), _fmt(c["current_ripple_rms"], 3),
                     f"{c['switching_frequency_hz']:.0f}"])
    lines.append(markdown_table(["machine", "T* [N·m]", "Rs, Rr (plant)", "controller", "rms ripple dtclab",
                                 "paper", "paper source", "eq. (22) from slopes", "t_s saturated", "bias",
                                 "current ripple [A]", "f_sw [Hz]"], rows))
    cs = {(c["machine_label"], c["resistance_scale"], c["controller"]): c for c in s["cases"]}
    gains = [(m, r, 1 - cs[(m, r, "shyu")]["torque_rms_error"] / cs[(m, r, "kang_sul")]["torque_rms_error"])
             for (m, r, k) in cs if k == "shyu"]
    lines += ["", "Shyu's rms ripple below Kang–Sul's: " + ", ".join(
        f"{m} (R × {r:g}): {100 * g:.1f} %" for m, r, g in gains) + " (paper: 10 %, 8 %, 10 %).", ""]
    # eq 22 closed form check
    lines += ["## Closed form: Shyu's measured rms equals eq. (22) where t_s does not saturate", ""]
    chk = []
    rows_in = [(f"{c['machine_label']}, R × {c['resistance_scale']:g}", c) for c in s["cases"]
               if c["resistance_scale"] == 1.0]
    rows_in += [(f"{r['machine']} @ {r['speed_rpm']:g} rpm", r) for r in s["speeds"]]
    for name, c in rows_in:
        if c["controller"] == "shyu" and c["eq22_rms"] is not None:
            chk.append([name, _fmt(c["torque_rms_error"]), _fmt(c["torque_std"]), _fmt(c["eq22_rms"]),
                        f"{100 * (c['torque_rms_error'] / c['eq22_rms'] - 1):+.2f} %",
                        f"{100 * c['saturated_share']:.1f} %"])
    lines.append(markdown_table(["case", "measured rms error", "measured std", "eq. (22)",
                                 "rms error vs eq. (22)", "t_s saturated"], chk))
    lines += ["", "Where no on-time saturates the measured rms error equals eq. (22) evaluated from the "
              "controller's per-period slopes to a fraction of a percent; where t_s saturates the pattern is lost. "
              "Eq. (22) is the ripple about the mean (the symmetric pattern has no bias of its own): with the "
              "plant's resistances doubled (not in this table) the rms error also carries the bias of the "
              "mismatched flux estimator.", ""]
    # theory
    lines += ["## What the theory implies", ""]
    for machine, th in s["theory"].items():
        lines.append(
            f"* **{machine}**: with the median slopes S1 = {th['median_S1']:.4g}, S0 = {th['median_S0']:.4g} N·m/s "
            f"held constant, Kang–Sul's eq. (9) iterates e_(n+1) = e_n + (S1 − S0) t_s + S0 t_sp, an affine map "
            f"with slope S0/(2S1 − S0) = {th['factor']:.3f}: it converges to e* = {th['e_fixed']:.4g} N·m "
            f"(theory S0 S1 t_sp / (2(S1 − S0)) = {th['e_fixed_theory']:.4g}), where the sawtooth is a centred "
            f"triangle of rms {th['rms_fixed']:.4g} N·m — exactly eq. (12) = {th['rms_eq12']:.4g} N·m.")
    lines += [
        "", "So with constant slopes **Kang–Sul's steady state also reaches the global minimum of eq. (12)**: the "
        "two designs produce triangles of the same peak-to-peak S1·t_s, one centred by its fixed point, the other "
        "by symmetric placement. They differ only where the slopes do not stay constant:",
        "",
        "* when the active vector changes (flux comparator toggling U_{k+1}/U_{k+2}, sector changes) S1 jumps; "
        "Kang–Sul's fixed point moves and it needs a few periods to settle, Shyu's deadbeat starts every period "
        f"from e = 0 (the active vector changed in {100 * s['theory']['4kW']['vector_switch_share']:.0f} % of the "
        "periods of the 4 kW case);",
        "* when t_s saturates (high speed, voltage limit): both lose the pattern and eq. (22) no longer "
        "applies — at 1400 rpm, where most on-times saturate, Kang–Sul is even slightly better on the 0.37 kW "
        "machine (speed table);",
        "* in transients: a reference step, below.", ""]
    # speeds
    lines += ["## Speed: where the two designs differ", ""]
    sp_rows = []
    for machine in MACHINES:
        for speed in SPEEDS:
            r = {x["controller"]: x for x in s["speeds"] if x["machine"] == machine and x["speed_rpm"] == speed}
            sp_rows.append([machine, f"{speed:g}", _fmt(r["kang_sul"]["torque_rms_error"]),
                            _fmt(r["shyu"]["torque_rms_error"]), _fmt(r["shyu"]["eq22_rms"]),
                            f"{100 * r['shyu']['saturated_share']:.1f} %", _fmt(r["kang_sul"]["torque_bias"]),
                            _fmt(r["shyu"]["torque_bias"])])
    lines.append(markdown_table(["machine", "speed [rpm]", "rms Kang–Sul", "rms Shyu", "eq. (22)",
                                 "t_s saturated (Shyu)", "bias Kang–Sul", "bias Shyu"], sp_rows))
    # transients
    lines += ["", "## Transients: a step of the torque reference (half to full T* at 0.4 s)", ""]
    tr_rows = [[t["machine"], t["controller"], f"{t['periods_to_5pct']:.2f}", _fmt(t["rms_error_30_periods"])]
               for t in s["transients"]]
    lines.append(markdown_table(["machine", "controller", "periods to reach ±5 % of T*",
                                 "rms error over the next 30 periods [N·m]"], tr_rows))
    # variants
    lines += ["", "## Labelled variants (not defaults)", ""]
    v_rows = [[v["variant"], v["machine"], v["controller"], _fmt(v["torque_rms_error"]), _fmt(v["torque_bias"]),
               _fmt(v["eq22_rms"])] for v in s["variants"]]
    lines.append(markdown_table(["variant", "machine", "controller", "rms ripple", "bias", "eq. (22)"], v_rows))
    c37 = cs[("0.37kW", 1.0, "shyu")]
    lines += ["", "## Where we differ from the paper, and why (measured)", "",
              f"* **0.37 kW**: the paper's values are *experimental* (0.0342 / 0.0308 N·m); the ideal simulation gives "
              f"{_fmt(cs[('0.37kW', 1.0, 'kang_sul')]['torque_rms_error'])} / {_fmt(c37['torque_rms_error'])} N·m, equal to "
              f"eq. (22) ({_fmt(c37['eq22_rms'])}): about half. The bound eq. (22) is set by the slopes and t_sp, "
              "so the gap must come from what this simulation leaves out of the experiment (measurement noise, dead "
              "time, the brake's load, the real machine's parameters); of those we tested only a 10-bit current ADC, "
              "which adds a few per cent (variants), not a factor two.",
              f"* **current ripple**: {_fmt(cs[('0.37kW', 1.0, 'kang_sul')]['current_ripple_rms'], 3)} / "
              f"{_fmt(c37['current_ripple_rms'], 3)} A against the paper's 0.346 / 0.332 A. The paper does not define "
              f"its measure: 0.346 A would be {100 * 0.346 / c37['current_rms']:.0f} % of the whole phase current "
              f"({_fmt(c37['current_rms'], 3)} A rms in our run). Ours is the rms of the current minus its fundamental; "
              "we report it and claim no match.",
              "* **4 kW**: the machine is our documented stand-in (the paper gives no parameters), so only the "
              "ordering and the rough size can be compared: same order of magnitude, Shyu below Kang–Sul.",
              "* **Rs, Rr × 2**: with the controller's nominal Rs the voltage-model flux estimate drifts, and the "
              "torque bias dominates the rms error; the paper's modest increase (1.676 → 1.875) is closer to the "
              "variant with the true flux, where only the slopes' parameters are wrong.", ""]
    lines += ["Figures: `fig5.png` (0.37 kW torque responses), `fig9.png` (4 kW torque and torque error), "
              "`fig10.png` (the same with the plant's Rs, Rr × 2), `fig_transient.png` (reference steps).", ""]
    return "\n".join(lines)


def _figures(b: Batch, stage: Path) -> None:
    fig5({k: b[_label(k, "0.37kW", fig=1)] for k in CONTROLLERS}, stage / "fig5.png")
    fig_torque_error({k: b[_label(k, "4kW", fig=1)] for k in CONTROLLERS}, stage / "fig9.png",
                     "4 kW, 20 N·m, nominal Rs, Rr (Fig. 9)")
    fig_torque_error({k: b[_label(k, "4kW", fig=1, R=2.0)] for k in CONTROLLERS}, stage / "fig10.png",
                     "4 kW, 20 N·m, plant Rs, Rr × 2 (Fig. 10)")
    fig_transient({(k, m): b[_label(k, m, step=1)] for k in CONTROLLERS for m in MACHINES},
                  stage / "fig_transient.png")


def run(out: "str | Path", progress: Optional[StudyProgress] = None) -> dict:
    """Run the study and write ``OUT/shyu2010/``; returns the summary."""
    return run_study(NAME, out, progress, plan_batch(), _summary, table_markdown, _figures)


def n_runs() -> int:
    """Number of simulations the study runs (for progress bars)."""
    return len(plan_batch().runs)
