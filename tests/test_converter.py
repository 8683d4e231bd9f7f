"""The inverter's dead time, threshold voltage, on-resistance and minimum pulse (issue #11) against
independent references: a solve_ivp integration of the discontinuous model split at every
blanking edge, motulator 0.18's converter, the analytic volt-second error, the energy balance."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from reference_models import A, Legs, bits, evaluate, magnetic_energy, phase_currents, pole_pieces, replay
from scipy.special import roots_legendre

import dtclab

DATA = Path(__file__).parent / "data"
TS = 100e-6
STATE_OF = {1: 0b100, 2: 0b110, 3: 0b010, 4: 0b011, 5: 0b001, 6: 0b101}


def resolve(vec, prev):
    """docs/theory/conventions.md: the state of u_k; a zero vector as 000 or 111, fewer commutations from prev."""
    if vec in (0, 7):
        return 0b000 if bin(prev).count("1") <= 1 else 0b111
    return STATE_OF[vec]


class PlanReplay:
    """A plain-Python controller that issues a fixed list of plans, plan k for period k."""

    def __init__(self, plans, delay=1, sample_times=(0.0,)):
        self.plans, self.delay, self.sample_times = plans, delay, sample_times
        self.seen = []  # (sample instants, measured currents) of every period

    def reset(self, ts, n_periods):
        self.seen = []

    def plan(self, m):
        self.seen.append((m.t + np.asarray(m.sample_times), m.i_s))
        return self.plans[min(m.k + self.delay, len(self.plans) - 1)]


def commands_of(plans, ts=TS):
    """Command instants and states of a plan list (plan k in period k), zero vectors resolved."""
    out, prev = [], 0
    for k, plan in enumerate(plans):
        t = k * ts
        for vec, d in plan:
            if d > 0:
                prev = resolve(vec, prev)
                out.append((t, prev))
                t += d
    return out


def random_plans(n, td, rng, sample=None):
    """Plans of 1–6 segments with cuts placed to provoke every case of blanking: a leg changed again
    while blanked, a blanking across a sample instant and across the period end."""
    plans = [[(0, TS)]]
    for _ in range(1, n):
        cuts = set(rng.uniform(0.05, 0.95, rng.integers(0, 3)) * TS)
        if rng.random() < 0.4:
            cuts.add(TS - rng.uniform(0.1, 0.9) * td)  # blanking into the next period
        if rng.random() < 0.4 and cuts:
            c = min(cuts)
            cuts.add(c + rng.uniform(0.1, 0.9) * td)  # a new command while blanked
        if sample is not None and rng.random() < 0.4:
            cuts.add(sample - rng.uniform(0.1, 0.9) * td)  # blanking across the sample
        edges = [0.0] + sorted(c for c in cuts if 0.0 < c < TS) + [TS]
        vecs = rng.integers(0, 7, len(edges) - 1)
        plans.append([(int(v), b - a) for v, a, b in zip(vecs, edges, edges[1:])])
    return plans


def scenario(**over):
    base = {
        "control.ts": TS,
        "operation.duration": 0.012,
        "operation.settle": 0.006,
        "output.dt": 0.0,
        "inverter.dead_time": 3e-6,
        "inverter.threshold_voltage": 1.5,
    }
    base.update(over)
    return dtclab.load_scenario(None, base)


def start_currents(res):
    p = res.plant
    ps, pr = res.segments["psi_s"][0], res.segments["psi_r"][0]
    s = p.sigma
    return (ps - p.Lm / p.Lr * pr) / (s * p.Ls), (pr - p.Lm / p.Ls * ps) / (s * p.Lr)


def reference_current(res, commands, machine=None):
    """solve_ivp of the same commands through the reference legs; returns (pieces, evaluator)."""
    sc = res.scenario
    params = machine or res.plant
    legs = Legs(sc.inverter.vdc, sc.inverter.dead_time, sc.inverter.threshold_voltage)
    i_s0, i_r0 = start_currents(res)
    pieces, _ = replay(
        params, sc.operation.speed_rpm * 2 * math.pi / 60, commands, sc.operation.duration, legs, i_s0, i_r0
    )
    return pieces


@pytest.mark.parametrize("delay, samples, r_on", [(1, (0.0, 37e-6), 0.0), (0, (0.0,), 0.05)])
def test_dead_time_and_threshold_match_solve_ivp(delay, samples, r_on):
    """Random multi-segment plans with commands inside blanking intervals, blanking across sample
    instants and across period ends: the engine's exact solution against solve_ivp (DOP853,
    rtol 1e-12) of the leg-by-leg model, split at every command and end of blanking."""
    rng = np.random.default_rng(11 + delay)
    td = 3e-6
    plans = random_plans(120, td, rng, sample=samples[-1] if len(samples) > 1 else None)
    sc = scenario(**{"control.delay": delay, "control.sample_times": list(samples), "inverter.on_resistance": r_on})
    replay_ctl = PlanReplay(plans, delay, samples)
    res = dtclab.simulate(sc, controller=replay_ctl)
    commands = commands_of(plans)
    base = dtclab.machine_preset("kaboli2008")
    pieces = reference_current(res, commands, machine=replace(base, Rs=base.Rs + r_on))
    t = np.union1d(np.arange(0, sc.operation.duration, 1e-6), [p[0] for p in pieces])
    ours = res.current_at(t)
    theirs = evaluate(pieces, t)
    err = np.max(np.abs(ours - theirs)) / np.max(np.abs(theirs))
    # (the issue asks for 1e-8; measured 9.2e-14 and 7.8e-14: solve_ivp's rtol 1e-12)
    assert err <= 5e-13, err
    # the applied voltage of every segment is the reference legs' voltage on that piece
    seg = res.segments
    starts = np.array([p[0] for p in pieces])
    k = np.searchsorted(starts, seg["t"] + 1e-12, side="right") - 1
    u_ref = np.array([pieces[i][2] for i in k])
    assert np.max(np.abs(seg["u"] - u_ref)) <= 4e-15 * sc.inverter.vdc  # measured 3.8e-16·Vdc (rounding)
    # the controller measured the current at its sample instants (also inside blanking intervals)
    t_s = np.concatenate([ts for ts, _ in replay_ctl.seen])
    i_meas = np.concatenate([i for _, i in replay_ctl.seen])
    assert np.max(np.abs(i_meas - evaluate(pieces, t_s))) <= 5e-13 * np.max(np.abs(theirs))  # measured 8.9e-14
    # coverage: the cases the plans were made to provoke did occur
    changes = [(t_c, st ^ prev) for (t_c, st), (_, prev) in zip(commands[1:], commands) if st != prev]
    offsets = [t_c - math.floor(t_c / TS + 1e-9) * TS for t_c, _ in changes]
    across_period = sum(1 for off in offsets if off + td > TS + 1e-12)
    same_leg_again = sum(
        1 for x in range(3) for a, b in _pairs([t for t, c in changes if (c >> (2 - x)) & 1]) if b - a < td
    )
    assert across_period >= 10 and same_leg_again >= 10, (across_period, same_leg_again)
    if len(samples) > 1:
        across_sample = sum(1 for off in offsets if off < samples[1] < off + td)
        assert across_sample >= 10, across_sample


def _pairs(xs):
    return zip(xs, xs[1:])


def test_builtin_controller_gets_the_same_inverter():
    """Conventional DTC (compiled loop) with dead time and threshold: its trajectory is the
    reference legs' response to the plans it issued."""
    sc = scenario(**{"control.kind": "conventional", "control.ts": 50e-6, "operation.duration": 0.01})
    res = dtclab.simulate(sc)
    plans = [[(int(p["vec"][0]), 50e-6)] for p in res.plans[: sc.n_periods]]
    pieces = reference_current(res, commands_of(plans, 50e-6))
    t = np.arange(0, 0.01, 1e-6)
    err = np.max(np.abs(res.current_at(t) - evaluate(pieces, t))) / np.max(np.abs(res.current_at(t)))
    assert err <= 8e-13, err  # measured 1.6e-13 (solve_ivp's rtol 1e-12)
    # commutation counts stay those of the commands: an end of blanking adds a segment, no switching
    states = res.segments["state"]
    cmd = [st for _, st in commands_of(plans, 50e-6)]
    n_changes = sum(1 for a, b in _pairs(cmd) if a != b)
    assert sum(bin(int(a ^ b)).count("1") for a, b in _pairs(states)) == sum(
        bin(a ^ b).count("1") for a, b in _pairs(cmd)
    )
    assert res.segments.size == sc.n_periods + n_changes


def _motulator_replay():
    seq = [1, 2, 0, 3, 4, 0, 5, 6, 0]

    class Replay:
        delay = 0
        sample_times = (0.0,)

        def reset(self, ts, n_periods):
            self.ts = ts

        def plan(self, m):
            return [(seq[m.k % len(seq)], self.ts)]

    return Replay()


def test_dead_time_and_threshold_match_motulator():
    """motulator 0.18 VoltageSourceConverter(540 V, t_d = 2 µs, u_th = 1 V) + CarrierComparison,
    Kaboli's machine at 700 rpm from zero flux, the switching sequence of tests/data/README-reference.md (7-digit data).
    The ideal inverter misses the current by 3 % of its peak here, dead time alone by 2.4 %."""
    d = np.loadtxt(DATA / "motulator_kaboli2008_inv700rpm_td2us.csv", delimiter=",", skiprows=1)
    sc = dtclab.load_scenario(
        None,
        {
            "control.ts": 100e-6,
            "operation.duration": 0.02,
            "operation.settle": 0.01,
            "operation.speed_rpm": 700.0,
            "operation.initial": "zero",
            "control.delay": 0,
            "inverter.dead_time": 2e-6,
            "inverter.threshold_voltage": 1.0,
            "output.dt": 0.0,
        },
    )
    res = dtclab.simulate(sc, controller=_motulator_replay())
    t = d[:, 0]
    i_ref = d[:, 3] + 1j * d[:, 4]
    # measured 4.2e-7 and 1.3e-7 of the peak: the data's 7 significant digits
    assert np.max(np.abs(res.current_at(t) - i_ref)) <= 1e-6 * np.max(np.abs(i_ref))
    assert np.max(np.abs(res.torque_at(t) - d[:, 7])) <= 5e-7 * np.max(np.abs(d[:, 7]))
    # the applied voltage from each output instant on is motulator's (printed to 7 digits; measured 5.7e-5 V)
    # (the output instants lie on the events: 1 ns later is unambiguous)
    assert np.max(np.abs(res.voltage_at(t[:-1] + 1e-9) - (d[:-1, 1] + 1j * d[:-1, 2]))) <= 1e-4
    ideal = dtclab.simulate(
        sc.model_copy(update={"inverter": sc.inverter.model_copy(update={"dead_time": 0.0, "threshold_voltage": 0.0})}),
        controller=_motulator_replay(),
    )
    assert np.max(np.abs(ideal.current_at(t) - i_ref)) >= 1e-2 * np.max(np.abs(i_ref))


def test_volt_second_error_per_blanked_leg_is_analytic():
    """Closed-loop conventional DTC with dead time only: over each blanking interval the applied
    minus commanded volt-seconds of the leg that changed is Vdc·t_d·((1 − sign i)/2 − q_new), i.e.
    −Vdc·t_d·(1 + sign i)/2 on a rising edge, +Vdc·t_d·(1 − sign i)/2 on a falling one (i > 0 out of
    the leg), and −t_d·Vdc·sign(i) over a switching cycle of the leg."""
    td, vdc = 3e-6, 540.0
    sc = scenario(**{"control.kind": "conventional", "inverter.threshold_voltage": 0.0, "operation.duration": 0.02})
    res = dtclab.simulate(sc)
    seg = res.segments
    from dtclab.model.inverter import state_voltage

    err = np.array([(r["u"] - state_voltage(int(r["state"]), vdc)) * r["dt"] for r in seg])
    starts = seg["t"]
    n_checked = 0
    cycles = {0: [], 1: [], 2: []}
    vs = 4e-15 * vdc * td  # rounding: measured ≤ 8.5e-19 V·s (≈ 4 ulp of Vdc·t_d)
    for i in range(1, seg.size):
        changed = int(seg["state"][i] ^ seg["state"][i - 1])
        if changed == 0:
            continue
        t_e = starts[i]
        inside = (starts >= t_e - 1e-15) & (starts < t_e + td - 1e-12)
        e_vec = err[inside].sum()
        i_abc = phase_currents(res.current_at([t_e])[0])
        expected = 0j
        legs = [x for x in range(3) if (changed >> (2 - x)) & 1]
        for x in legs:
            q_new = bits(int(seg["state"][i]))[x]
            e_x = vdc * td * ((1 - np.sign(i_abc[x])) / 2 - q_new)
            expected += 2 / 3 * A**x * e_x
            cycles[x].append((q_new, np.sign(i_abc[x]), e_x))
        assert abs(e_vec - expected) <= vs, (t_e, e_vec, expected)
        if len(legs) == 1:  # one leg: its own (real) error is 3/2 a^{-x} × the space vector's
            e_leg = 1.5 * e_vec / A ** legs[0]
            assert abs(e_leg.imag) <= vs
            q_new = bits(int(seg["state"][i]))[legs[0]]
            s = np.sign(i_abc[legs[0]])
            ref = -vdc * td * (1 + s) / 2 if q_new == 1 else vdc * td * (1 - s) / 2
            assert e_leg.real == pytest.approx(ref, rel=0, abs=vs)
            n_checked += 1
    assert n_checked > 40
    # a switching cycle (rising + falling edge at the same current sign): −t_d·Vdc·sign(i)
    pairs = 0
    for edges in cycles.values():
        for (q1, s1, e1), (q2, s2, e2) in zip(edges, edges[1:]):
            if q1 == 1 and q2 == 0 and s1 == s2 != 0:
                assert e1 + e2 == pytest.approx(-td * vdc * s1, rel=0, abs=vs)
                pairs += 1
    assert pairs > 20


def test_energy_balance_with_inverter_losses():
    """DC-link energy = device losses (threshold v_th·sign(i)·i and on-resistance R_on·i² per phase)
    + copper losses + mechanical work + change of magnetic energy, to 1e-10, with the poles' states
    (blanking included) from the reference legs and the machine's state from the engine."""
    td, vth, r_on, vdc = 3e-6, 1.5, 0.08, 540.0
    sc = scenario(
        **{
            "control.kind": "shyu",
            "control.delay": 1,
            "inverter.on_resistance": r_on,
            "operation.duration": 0.01,
            "control.ts": 100e-6,
        }
    )
    res = dtclab.simulate(sc)
    machine = dtclab.machine_preset("kaboli2008")
    assert res.plant.Rs == pytest.approx(machine.Rs + r_on, rel=1e-15, abs=0)
    omega_m = sc.operation.speed_rpm * 2 * math.pi / 60
    # commands: every plan segment start (the plans as executed)
    plans = [[(int(p["vec"][j]), float(p["dur"][j])) for j in range(int(p["n"]))] for p in res.plans[: sc.n_periods]]
    commands = commands_of(plans)
    legs = Legs(vdc, td, vth)
    x, w = roots_legendre(6)
    e_dc = e_dev = e_cu = e_mech = 0.0
    m = machine.model()
    T = sc.operation.duration
    for t, t_next, q, sgn in pole_pieces(res.current_at, commands, legs, T):
        tn = t + 0.5 * (t_next - t) * (x + 1)
        ps, pr = res.state_at(tn)
        i_s = m.cs_s * ps + m.cs_r * pr
        i_r = m.cr_s * ps + m.cr_r * pr
        i_abc = np.array(phase_currents(i_s))
        hw = 0.5 * (t_next - t) * w
        e_dc += hw @ (vdc * q @ i_abc)
        e_dev += hw @ (vth * sgn @ i_abc + r_on * (i_abc**2).sum(axis=0))
        e_cu += hw @ (1.5 * (machine.Rs * np.abs(i_s) ** 2 + machine.Rr * np.abs(i_r) ** 2))
        e_mech += hw @ (m.kt * (ps * np.conj(pr)).imag * omega_m)
    ps0, pr0 = res.state_at([0.0])
    ps1, pr1 = res.state_at([T])
    d_mag = magnetic_energy(machine, ps1[0], pr1[0]) - magnetic_energy(machine, ps0[0], pr0[0])
    residual = e_dc - e_dev - e_cu - e_mech - d_mag
    assert e_dev > 1e-3 * e_dc  # the device losses are not negligible here
    # (issue #11 asks for 1e-6; rounding: measured 1.2e-14)
    assert abs(residual) <= 1e-13 * abs(e_dc), residual / e_dc


def leg_intervals(res):
    """Per leg, the lengths [s] of the intervals between two consecutive changes of its commanded
    level in the executed segments."""
    seg = res.segments
    out = []
    for x in range(3):
        level = (seg["state"] >> (2 - x)) & 1
        edges = seg["t"][np.flatnonzero(np.diff(level) != 0) + 1]
        out.append(np.diff(edges))
    return out


def test_min_pulse_suppresses_short_leg_pulses():
    """A leg's on or off interval shorter than inverter.min_pulse is suppressed (both its edges),
    as a gate driver does; short space-vector segments whose legs all have long pulses are kept.
    The run equals one of the hand-computed plans without a minimum pulse (TS = 100 µs,
    min_pulse = 1 µs; states S_aS_bS_c)."""
    mp = 1e-6
    us = 1e-6
    short = 0.4 * us
    plans = [
        [(0, TS)],
        # DTC-SVM at low modulation, 000–100–110–111–110–100–000: segments of 0.6–0.8 µs, but
        # the legs' pulses last 40, 38.4 and 37.2 µs → unchanged
        [(0, 30 * us), (1, 0.8 * us), (2, 0.6 * us), (0, 37.2 * us), (2, 0.6 * us), (1, 0.8 * us), (0, 30 * us)],
        [(0, 40 * us), (1, short), (0, TS - 40 * us - short)],  # leg a on for 0.4 µs → suppressed
        [(3, TS)],  # 010
        [(3, 50 * us), (0, short), (3, TS - 50 * us - short)],  # leg b off for 0.4 µs (000) → suppressed
        # 011–001–000: legs b and c fall 0.4 µs apart, each pulse long → unchanged
        [(4, 50 * us), (5, short), (0, TS - 50 * us - short)],
        [(0, TS - short), (1, short)],  # leg a up 0.4 µs before the end: not started here …
        [(1, TS)],  # … the next plan starts it (0.4 µs late)
        # near the hexagon: 000 (0.3 µs) – 100 – 110 – 111 (0.3 µs) after 100: leg a's off-pulse
        # across the period start (0.3 µs) is suppressed, leg c's rise 0.3 µs before the end not started
        [(0, 0.3 * us), (1, 49.7 * us), (2, 49.7 * us), (0, 0.3 * us)],
        # from 110: leg c on for 0.3 µs at the start (111) → suppressed; at the end → not started
        [(0, 0.3 * us), (2, 99.4 * us), (0, 0.3 * us)],
    ]
    executed = [
        [(0, TS)],
        plans[1],
        [(0, TS)],
        [(3, TS)],
        [(3, TS)],
        plans[5],
        [(0, TS)],
        [(1, TS)],
        [(1, 50 * us), (2, 50 * us)],
        [(2, TS)],
    ]
    n = len(plans)
    kw = {
        "operation.duration": n * TS,
        "operation.settle": 0.0,
        "control.delay": 0,
        "inverter.dead_time": 0.0,
        "inverter.threshold_voltage": 0.0,
    }
    a = dtclab.simulate(scenario(**kw, **{"inverter.min_pulse": mp}), controller=PlanReplay(plans, 0))
    b = dtclab.simulate(scenario(**kw), controller=PlanReplay(executed, 0))
    t = np.linspace(0, n * TS, 4001)
    assert np.array_equal(a.segments["state"], b.segments["state"])
    # rounding: measured 0 and 0 (10 ulp of 1 ms and of the peak current)
    assert np.allclose(a.segments["t"], b.segments["t"], rtol=0, atol=2e-18)
    assert np.allclose(a.current_at(t), b.current_at(t), rtol=0, atol=10 * np.spacing(np.abs(b.current_at(t)).max()))
    assert a.metrics["switching_frequency_hz"] == b.metrics["switching_frequency_hz"]
    # every leg's executed pulse lasts at least min_pulse
    assert min(iv.min() for iv in leg_intervals(a)) >= mp
    # the plans as executed (what the estimator integrates) are the hand-computed ones
    for k, plan in enumerate(executed):
        p = a.plans[k]
        assert list(p["vec"][: p["n"]]) == [v for v, _ in plan], k
        # rounding: measured ≤ 6.8e-21 s (half an ulp of 100 µs)
        assert np.allclose(p["dur"][: p["n"]], [d for _, d in plan], rtol=0, atol=6e-20), k
    # without the minimum pulse the short pulses switch
    c = dtclab.simulate(scenario(**kw), controller=PlanReplay(plans, 0))
    assert c.metrics["switching_frequency_hz"] > a.metrics["switching_frequency_hz"]


def test_min_pulse_leaves_no_short_leg_pulse_in_random_plans():
    """Random multi-segment plans (1–6 segments, cuts microseconds apart and near the period end):
    with min_pulse = 3 µs no leg's executed interval between two edges is shorter, where without
    it hundreds are (measured over 400 periods: 0 of 1106 against 217 of 1550)."""
    mp = 3e-6
    plans = random_plans(400, 3e-6, np.random.default_rng(5))
    kw = {
        "control.delay": 0,
        "operation.duration": 400 * TS,
        "operation.settle": 0.0,
        "inverter.dead_time": 0.0,
        "inverter.threshold_voltage": 0.0,
    }
    res = dtclab.simulate(scenario(**kw, **{"inverter.min_pulse": mp}), controller=PlanReplay(plans, 0))
    raw = dtclab.simulate(scenario(**kw), controller=PlanReplay(plans, 0))
    assert min(iv.min() for iv in leg_intervals(res)) >= mp
    assert sum(int((iv < mp).sum()) for iv in leg_intervals(raw)) > 100


@pytest.mark.parametrize("kind", ["conventional", "predictive"])
def test_min_pulse_leaves_one_state_plans_unchanged(kind):
    """Hysteresis DTC commands one state per period, so every pulse lasts at least a period
    (≥ 4·min_pulse): with the largest allowed min_pulse and dead time the run is the run without
    the minimum pulse, segment for segment, and each executed plan is its issued state."""
    kw = {
        "control.kind": kind,
        "operation.duration": 0.02,
        "operation.settle": 0.01,
        "control.ts": 133e-6,
        "inverter.dead_time": 2e-6,
        "inverter.threshold_voltage": 1.0,
    }
    ref = dtclab.simulate(scenario(**kw))
    res = dtclab.simulate(scenario(**kw, **{"inverter.min_pulse": 0.999 * 133e-6 / 4}))
    for field in ("state", "t", "dt", "psi_s", "psi_r", "u"):
        assert np.array_equal(res.segments[field], ref.segments[field]), field
    assert np.all(res.plans["n"][1:-1] == 1) and np.all(res.plans["dur"][1:-1, 0] == 133e-6)


def test_min_pulse_leaves_an_svm_run_whose_legs_have_long_pulses_unchanged():
    """DTC-SVM at 100 rpm: segments as short as 1.1 µs, every leg's pulse ≥ 59 µs. With
    min_pulse = 2 µs the run is the run without it, segment for segment."""
    kw = {
        "control.kind": "svm",
        "operation.speed_rpm": 100.0,
        "operation.duration": 0.02,
        "operation.settle": 0.01,
        "inverter.dead_time": 0.0,
        "inverter.threshold_voltage": 0.0,
        "control.ts": 133e-6,
    }
    ref = dtclab.simulate(scenario(**kw))
    assert np.diff(ref.segments["t"]).min() < 2e-6  # short segments …
    assert min(iv.min() for iv in leg_intervals(ref)) > 50e-6  # … long leg pulses
    res = dtclab.simulate(scenario(**kw, **{"inverter.min_pulse": 2e-6}))
    assert np.array_equal(res.segments["state"], ref.segments["state"])
    assert np.array_equal(res.segments["t"], ref.segments["t"])
    assert np.array_equal(res.segments["psi_s"], ref.segments["psi_s"])


def test_dead_time_longer_than_the_leg_pulses_warns():
    """DTC-SVM with a 20 µs dead time (Ts = 133 µs, 1300 rpm): a fifth of the leg changes come while
    the leg is still blanked, which the per-change dead-time model (and its compensation) does not
    describe: the run says so, with the share counted here leg by leg from the recorded commands.
    At 3 µs no change comes that early: no warning."""
    kw = {
        "control.kind": "svm",
        "control.ts": 133e-6,
        "operation.duration": 0.05,
        "operation.settle": 0.025,
        "inverter.threshold_voltage": 0.0,
        "control.deadtime_compensation": True,
    }
    res = dtclab.simulate(scenario(**kw, **{"inverter.dead_time": 20e-6}))
    last = [None, None, None]
    changes = early = 0
    prev = int(res.segments["state"][0])
    for t, st in zip(res.segments["t"][1:], res.segments["state"][1:]):
        for x in range(3):
            if (int(st) ^ prev) >> (2 - x) & 1:
                if t >= 0.025:
                    changes += 1
                    early += last[x] is not None and t - last[x] < 20e-6
                last[x] = t
        prev = int(st)
    assert early > 0.1 * changes
    warned = [w for w in res.metrics["warnings"] if w.startswith("inverter.dead_time = 2e-05 s")]
    assert len(warned) == 1 and f"{early / changes:.1%} of the leg changes" in warned[0], (warned, early, changes)
    ok = dtclab.simulate(scenario(**kw, **{"inverter.dead_time": 3e-6}))
    assert not any("inverter.dead_time" in w for w in ok.metrics["warnings"])


def test_python_loop_gets_the_same_inverter_as_the_compiled_loop():
    """A built-in controller driven through the plain-Python protocol sees the same inverter."""
    from dtclab.control.builtin import BuiltinController, control_params

    sc = scenario(**{"control.kind": "shyu", "control.ts": 133e-6, "operation.duration": 0.01}).resolved()
    fast = dtclab.simulate(sc)
    slow = dtclab.simulate(
        sc, controller=BuiltinController(control_params(sc, fast.segments["psi_s"][0]), sc.sample_times)
    )
    assert np.array_equal(fast.segments["state"], slow.segments["state"])
    assert np.array_equal(fast.segments["u"], slow.segments["u"])
    assert np.allclose(fast.segments["psi_s"], slow.segments["psi_s"], rtol=0, atol=1e-15)  # rounding: measured 0


def test_inverter_keys_are_validated():
    with pytest.raises(dtclab.DtclabInputError, match="inverter.dead_time"):
        scenario(**{"inverter.dead_time": 2e-4, "control.ts": 100e-6})
    with pytest.raises(dtclab.DtclabInputError, match="inverter.min_pulse"):
        scenario(**{"inverter.min_pulse": -1e-6})
    with pytest.raises(dtclab.DtclabInputError, match=r"inverter.min_pulse: must be < control.ts/4 = 2.5e-05 s"):
        scenario(**{"inverter.min_pulse": 25e-6})
    assert scenario(**{"inverter.min_pulse": 24e-6}).inverter.min_pulse == 24e-6
    with pytest.raises(dtclab.DtclabInputError, match="inverter.threshold_voltage"):
        scenario(**{"inverter.threshold_voltage": 600.0})
    with pytest.raises(dtclab.DtclabInputError, match="inverter.on_resistance"):
        scenario(**{"inverter.on_resistance": "high"})
