"""The inverter's over-current trip (``inverter.current_limit``): the run ends at the exact instant a
phase current reaches the limit, checked against the recorded solution and against an independent
``solve_ivp`` of the same drive (the machine in currents, ``reference_models.current_ode``, fed
the recorded voltages, with the crossing as an integration event)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _cli import invoke
from reference_models import current_ode, phase_currents
from scipy.integrate import solve_ivp

import dtclab
from dtclab.common.errors import DtclabInputError
from dtclab.engine.metrics import METRIC_KEYS
from dtclab.engine.trajectory import GAUSS_W, GAUSS_X, gauss_nodes
from dtclab.model.machine import machine_preset, preset_names, preset_source
from dtclab.model.overcurrent import LIMIT_PER_RATED_PEAK

SHORT = {"operation.duration": 0.05, "operation.settle": 0.01, "output.dt": 0.0}
STEP = {**SHORT, "operation.torque_steps": [[0.02, 60.0]], "inverter.current_limit": 40.0}
#: Runs that trip: the issue's (a 10 ms period, the default limit, before the window), a torque
#: step beyond the limit (conventional DTC; DTC-SVM with dead time and threshold voltage, whose
#: segments are split at inverter events; with the shaft's speed changing), a start from standstill.
TRIPS = {
    "ts=10ms": {"control.ts": 0.01},
    "step": STEP,
    "svm-deadtime": {
        **STEP,
        "control.kind": "svm",
        "inverter.dead_time": 2e-6,
        "inverter.threshold_voltage": 1.0,
        "inverter.on_resistance": 0.02,
    },
    "step-mechanics": {**STEP, "operation.mechanics": True},
    "magnetising": {
        "control.speed_control": "pi",
        "operation.speed_rpm": 0.0,
        "operation.speed_ref_rpm": 1000.0,
        "operation.initial": "zero",
        "control.estimator_init": "zero",
        "operation.magnetize": 0.1,
        "operation.settle": 0.1,
        "operation.duration": 0.5,
        "inverter.current_limit": 30.0,
        "output.dt": 0.0,
    },
}
#: ``|i_x| = limit`` at the trip to this relative error: the search stops within 1e-12
#: (``model.overcurrent.TRIP_TOLERANCE``); measured at most 1.7e-13 on these runs.
AT_LIMIT = 1e-12


def _phases(i_s: np.ndarray) -> np.ndarray:
    return np.stack(phase_currents(np.asarray(i_s)))


@pytest.fixture(scope="module", params=sorted(TRIPS))
def tripped(request):
    return request.param, dtclab.simulate(dtclab.load_scenario(None, TRIPS[request.param]))


def test_the_run_ends_where_a_phase_current_reaches_the_limit(tripped):
    name, res = tripped
    trip = res.trip
    assert trip is not None, name
    assert res.end_time == trip.time
    assert trip.limit == res.scenario.inverter.current_limit
    x = "abc".index(trip.phase)
    i_x = _phases(res.current_at([trip.time]))[:, 0]
    assert i_x[x] == pytest.approx(trip.current, rel=5e-14, abs=0)  # rounding: measured 7.3e-15
    assert abs(trip.current) == pytest.approx(trip.limit, rel=AT_LIMIT)
    assert np.max(np.abs(i_x)) <= trip.limit * (1 + AT_LIMIT)
    # below the limit everywhere before: a fine grid and every quadrature node of the solution
    grid = np.linspace(0.0, trip.time, 200_001)[:-1]
    assert np.max(np.abs(_phases(res.current_at(grid)))) < trip.limit
    m = res.plant.model()
    t, _, _, _, _, i_s = gauss_nodes(m, res.segments, 0.0, trip.time, GAUSS_X, GAUSS_W)
    assert np.max(np.abs(_phases(i_s))) < trip.limit
    assert res.segments["t"][-1] < trip.time or res.segments["dt"][-1] == 0.0


@pytest.mark.parametrize("name", ["ts=10ms", "step"])
def test_the_trip_instant_agrees_with_solve_ivp_of_the_same_drive(name):
    """The recorded voltages replayed through the machine written in currents (DOP853, rtol 1e-12),
    each segment from the replay's own state, with ``|i_x| = limit`` as a terminal event: the first
    event is the trip (measured 1.7e-13 and 2.8e-15 relative apart; 8e-13 allows for the
    reference's own rtol)."""
    res = dtclab.simulate(dtclab.load_scenario(None, TRIPS[name]))
    trip = res.trip
    p = res.plant
    seg = res.segments
    m = p.model()
    ps, pr = seg["psi_s"][0], seg["psi_r"][0]
    i_s, i_r = m.cs_s * ps + m.cs_r * pr, m.cr_s * ps + m.cr_r * pr
    y = np.array([i_s.real, i_s.imag, i_r.real, i_r.imag])
    events = []
    for x in range(3):
        for sign in (1.0, -1.0):

            def hit(_t, v, x=x, sign=sign):
                return sign * phase_currents(complex(v[0], v[1]))[x] - trip.limit

            hit.terminal = True
            hit.direction = 1.0
            events.append(hit)
    found = None
    for n, r in enumerate(seg):
        t0 = float(r["t"])
        t1 = t0 + float(r["dt"]) * (1.0 if n + 1 < seg.size else 2.0)  # the last one: on past the trip
        sol = solve_ivp(
            current_ode(p, float(r["omega_e"]), complex(r["u"])),
            (t0, t1),
            y,
            method="DOP853",
            rtol=1e-12,
            atol=1e-10,
            events=events,
        )
        hits = [e[0] for e in sol.t_events if e.size]
        if hits:
            found = min(hits)
            break
        y = sol.y[:, -1]
    assert found is not None
    assert found == pytest.approx(trip.time, rel=8e-13, abs=0)


def test_the_window_ends_at_the_trip():
    """A trip after ``operation.settle``: the metrics cover [settle, trip] — the mean torque is the
    recorded torque's mean there (a trapezoid on 400,001 points: measured 2.4e-11 apart) — and the log and plans
    hold the periods run."""
    res = dtclab.simulate(dtclab.load_scenario(None, STEP))
    trip = res.trip
    settle = res.scenario.operation.settle
    assert trip.time > settle
    t = np.linspace(settle, trip.time, 400_001)
    mean = np.trapezoid(res.torque_at(t), t) / (trip.time - settle)
    assert res.metrics["torque_mean"] == pytest.approx(mean, rel=1.2e-10, abs=0)
    assert res.metrics["switching_frequency_hz"] > 0.0
    ts = res.scenario.control.ts
    k = int(trip.time // ts)  # the period it tripped in
    assert res.log.size == k and res.plans.size == k + 1
    assert any("over-current trip at t =" in w for w in res.metrics["warnings"])


def test_a_trip_before_the_window_leaves_every_window_metric_none():
    res = dtclab.simulate(dtclab.load_scenario(None, TRIPS["ts=10ms"]))
    assert res.trip.time < res.scenario.operation.settle
    assert all(res.metrics[k] is None for k in METRIC_KEYS)
    assert res.dense is None  # (it would start at operation.settle)
    with pytest.raises(DtclabInputError, match="times"):
        res.current_at([res.trip.time * 1.0001])


def test_a_run_that_does_not_trip_is_unchanged():
    """The default limit on a run that stays below it: the same solution, bit for bit, as with a
    limit far away."""
    doc = {**SHORT, "control.kind": "svm"}
    near = dtclab.simulate(dtclab.load_scenario(None, doc))
    far = dtclab.simulate(dtclab.load_scenario(None, {**doc, "inverter.current_limit": 1e7}))
    assert near.trip is None and far.trip is None
    for key in near.segments.dtype.names:
        assert np.array_equal(near.segments[key], far.segments[key]), key
    assert {k: near.metrics[k] for k in METRIC_KEYS} == {k: far.metrics[k] for k in METRIC_KEYS}


def test_the_python_loop_and_a_compiled_user_controller_trip_at_the_same_instant():
    """The built-in controller through the plain-Python protocol, and the built-in MPTC as a
    compiled user controller, trip where the compiled loop does (the same plant code)."""
    from dtclab.control.builtin import BuiltinController, control_params
    from dtclab.control.mptc import mptc_step
    from dtclab.engine.simulation import initial_state

    sc = dtclab.load_scenario(None, STEP).resolved()
    compiled = dtclab.simulate(sc)
    own = BuiltinController(control_params(sc, initial_state(sc)[0]), sc.sample_times)
    python = dtclab.simulate(sc, controller=own)
    assert python.trip == compiled.trip
    assert np.array_equal(python.segments["psi_s"], compiled.segments["psi_s"])
    mp = dtclab.load_scenario(None, {**STEP, "control.kind": "mptc", "inverter.current_limit": 25.0}).resolved()
    builtin = dtclab.simulate(mp)
    user = dtclab.simulate(mp, controller=dtclab.CompiledController(step=mptc_step))
    assert builtin.trip is not None
    assert user.trip == builtin.trip


def test_the_default_limit_is_a_multiple_of_the_rated_peak_and_a_given_one_wins():
    for name in preset_names():
        rated = machine_preset(name).I_nom
        assert rated > 0 and "I_nom" in preset_source(name)
        sc = dtclab.load_scenario(None, {"machine.preset": name, "operation.initial": "zero"})
        # rounding: measured 0
        assert sc.current_limit == pytest.approx(LIMIT_PER_RATED_PEAK * math.sqrt(2.0) * rated, rel=1e-15, abs=0)
        assert sc.resolved().inverter.current_limit == sc.current_limit
    assert dtclab.load_scenario(None, {"inverter.current_limit": 12.5}).resolved().inverter.current_limit == 12.5
    assert dtclab.load_scenario(None, {"machine.I_nom": 10.0}).current_limit == pytest.approx(
        LIMIT_PER_RATED_PEAK * math.sqrt(2.0) * 10.0, rel=1e-15, abs=0
    )


@pytest.mark.parametrize(
    "key, value", [("inverter.current_limit", 0.0), ("inverter.current_limit", -3.0), ("machine.I_nom", 0.0)]
)
def test_a_bad_limit_is_refused_in_one_line(key, value):
    with pytest.raises(DtclabInputError) as info:
        dtclab.load_scenario(None, {key: value})
    text = str(info.value)
    assert key in text and "\n" not in text and "0" in text


def test_dtclab_run_exits_0_and_prints_the_trip(tmp_path):
    code, out, err = invoke("run", "--set", "control.ts=0.01", "--out", tmp_path / "run")
    assert code == 0
    assert any("over-current trip at t =" in line for line in err)
    assert "no metrics" in out
    assert (tmp_path / "run" / "torque.png").exists()
