"""The speed loop and the load (issue #11, part 2): the discrete PI against the closed-form solution
of the linear loop it makes with an ideal torque actuator, anti-windup, start-up and a load step on
every preset, load models and load steps against solve_ivp, the references the metrics use."""

from __future__ import annotations

import json
import math
import tomllib

import numba
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import dtclab
from dtclab.common.records import SPEED_STATE_DTYPE
from dtclab.control.speed import SpeedParams, pullout_torque, speed_torque_ref
from dtclab.model.inverter import state_voltage
from dtclab.model.speed_defaults import default_bandwidth, default_speed_gains

TS = 133e-6
N = 10  # control periods per speed-loop period
J = 0.03


@numba.njit(cache=True)
def _ideal_actuator(sp, sstate, ref_periods, ref_values, omega0, load, inertia, n_periods):
    """The PI on an ideal torque actuator: T = T*_k held over period k, J dω/dt = T − T_L (B = 0),
    integrated exactly (the torque is constant on a period). Returns the speed at every period
    start and T* of every period."""
    w = np.empty(n_periods + 1)
    t_ref = np.empty(n_periods)
    w[0] = omega0
    for k in range(n_periods):
        t_ref[k] = speed_torque_ref(sp, sstate[0], k, ref_periods, ref_values, w[k], 1.0)
        w[k + 1] = w[k] + sp.ts / inertia * (t_ref[k] - load)
    return w, t_ref


def closed_form(kp, ki, t_sp, inertia, w_ref, load, z0, n):
    """Speed error ω_n − ω* of the linear discrete loop after n updates, in closed form.

    With the actuator holding T*_n = K_p e_n + I_n over T_sp: ω_{n+1} = ω_n + (T_sp/J)(T*_n − T_L),
    I_{n+1} = I_n + K_i T_sp e_n, e_n = ω* − ω_n. The deviation z = (ω − ω*, I − T_L) obeys
    z_{n+1} = A z_n, A = [[1 − a K_p, a], [−K_i T_sp, 1]], a = T_sp/J; by Cayley–Hamilton
    A^n = c1 A + c0 I with, for the roots λ1 ≠ λ2 of λ² − tr A λ + det A,
    c1 = (λ1^n − λ2^n)/(λ1 − λ2), c0 = −λ1 λ2 (λ1^(n−1) − λ2^(n−1))/(λ1 − λ2),
    and for a double root λ: c1 = n λ^(n−1), c0 = −(n − 1) λ^n.
    """
    a = t_sp / inertia
    A = np.array([[1 - a * kp, a], [-ki * t_sp, 1.0]])
    tr, det = A[0, 0] + A[1, 1], A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    disc = complex(tr * tr - 4 * det)
    l1, l2 = (tr + disc**0.5) / 2, (tr - disc**0.5) / 2
    out = []
    for m in range(n):
        if abs(l1 - l2) < 1e-7:
            lam = (l1 + l2) / 2
            c1, c0 = m * lam ** (m - 1) if m else 0.0, -(m - 1) * lam**m
        else:
            c1 = (l1**m - l2**m) / (l1 - l2)
            c0 = -l1 * l2 * (l1 ** (m - 1) - l2 ** (m - 1)) / (l1 - l2) if m else 1.0
        out.append(((c1 * A + c0 * np.eye(2)) @ z0)[0].real)
    return np.array(out)


def _run_ideal(kp, ki, limit, w_ref, load, n_updates, w0=0.0, integral0=0.0):
    sp = SpeedParams(1, kp, ki, limit, N, TS, 0)
    ss = np.zeros(1, SPEED_STATE_DTYPE)
    ss[0]["integral"] = integral0
    w, t_ref = _ideal_actuator(sp, ss, np.array([0], dtype=np.int64), np.array([w_ref]), w0, load, J, n_updates * N)
    return w[::N][:n_updates], t_ref


@pytest.mark.parametrize("gains", ["default", "underdamped"])
def test_pi_on_an_ideal_torque_source_is_the_closed_form(gains):
    t_sp = N * TS
    if gains == "default":  # the design of control/speed.py: a double pole at 1 − ω_c T_sp / 2
        kp, ki = default_speed_gains(J, default_bandwidth(TS, N))
    else:
        kp, ki = 1.5, 400.0  # complex poles
    w_ref, load = 50.0, 5.0
    w, t_ref = _run_ideal(kp, ki, 1e9, w_ref, load, 300)
    ref = closed_form(kp, ki, t_sp, J, w_ref, load, np.array([0.0 - w_ref, 0.0 - load]), 300) + w_ref
    assert np.max(np.abs(w - ref)) < 5e-14 * w_ref  # measured 3e-15, 4.5e-15
    assert abs(w[-1] - w_ref) < 1e-3 * w_ref  # it settles (the closed form decays)
    assert np.all(t_ref.reshape(-1, N) == t_ref[::N, None])  # T* held between updates


def test_default_gains_give_a_double_pole():
    """K_p = J ω_c, K_i = J ω_c²/4: the discrete loop's characteristic polynomial is (λ − (1 − ω_c T_sp/2))²."""
    t_sp = N * TS
    wc = default_bandwidth(TS, N)
    assert wc == pytest.approx(0.1 / t_sp, rel=1e-15, abs=0)  # rounding: measured 0
    kp, ki = default_speed_gains(J, wc)
    a = t_sp / J
    poles = np.roots([1.0, -(2 - a * kp), 1 - a * kp + a * ki * t_sp])
    # a double root: np.roots resolves it to ~√eps (measured 1.45e-8)
    assert np.allclose(poles, 1 - wc * t_sp / 2, rtol=0, atol=4 * math.sqrt(np.finfo(float).eps))


@pytest.mark.parametrize("side", [1.0, -1.0], ids=["upper", "lower"])
def test_anti_windup_holds_the_integrator_while_saturated(side):
    """A step the torque limit cuts — up to +T_lim (``side`` = +1), or a reversal down to −T_lim
    (``side`` = −1, the load then helping the deceleration): the shaft accelerates at
    (±T_lim − T_L)/J exactly, the integrator stays where it was, and from the first unsaturated
    update on the loop is the closed form from that state — no wind-up to unwind. (An integrator
    that ran on while saturated leaves the limit later and from another state: the closed form
    from the held one misses it by 12 rad/s at the lower limit.)"""
    kp, ki = default_speed_gains(J, default_bandwidth(TS, N))
    limit, load, i0 = 35.0, 5.0, 2.0
    w_ref = side * 100.0
    w, t_ref = _run_ideal(kp, ki, limit, w_ref, load, 400, integral0=i0)
    assert np.max(np.abs(t_ref)) <= limit
    upd = t_ref[::N]
    n_exit = int(np.argmax(side * upd < limit))
    assert n_exit > 10 and np.all(upd[:n_exit] == side * limit)
    k = np.arange(n_exit * N + 1)
    ramp = (k * TS * (side * limit - load) / J)[::N]
    w_sat = _run_ideal(kp, ki, limit, w_ref, load, n_exit + 1, integral0=i0)[0][: n_exit + 1]
    # rounding: measured ≤ 1.1e-14 of the ramp's end (the speed summed update by update)
    assert np.max(np.abs(w_sat - ramp)) <= 1e-13 * np.max(np.abs(ramp))
    rest = closed_form(kp, ki, N * TS, J, w_ref, load, np.array([w[n_exit] - w_ref, i0 - load]), 400 - n_exit) + w_ref
    assert np.max(np.abs(w[n_exit:] - rest)) < 2e-14 * abs(w_ref)  # measured 2.1e-15 (upper), 2.4e-15 (lower)


def _start(preset, kind, **kw):
    p = dtclab.machine_preset(preset)
    vdc = 540.0 if preset == "kaboli2008" else 311.0
    psi = 0.65 if preset == "kaboli2008" else 0.5717
    limit = min(p.T_nom, 0.8 * pullout_torque(p, psi))
    doc = {
        "machine.preset": preset,
        "inverter.vdc": vdc,
        "control.flux_ref": psi,
        "control.kind": kind,
        "operation.speed_rpm": 0.0,
        "operation.initial": "zero",
        "control.estimator_init": "zero",
        "operation.magnetize": 0.1,
        "control.speed_control": "pi",
        "operation.speed_ref_rpm": 1000.0,
        "operation.load_steps": [[0.5, 0.5 * limit]],
        "operation.duration": 0.9,
        "operation.settle": 0.8,
        "output.dt": 0.0,
        **kw,
    }
    return dtclab.simulate(dtclab.load_scenario(None, doc)), limit


@pytest.mark.parametrize(
    "preset,kind",
    [
        ("kaboli2008", "shyu"),
        ("kaboli2008", "conventional"),
        ("shyu2010-0.37kW", "shyu"),
        ("shyu2010-0.37kW", "svm"),
        ("shyu2010-4kW", "shyu"),
        ("shyu2010-4kW", "mptc"),
    ],
)
def test_start_up_speed_step_and_load_step_on_every_preset(preset, kind):
    """From standstill: magnetise (T* = 0, the integrator held), accelerate to 1000 rpm at the
    torque limit, take a load step of half the limit at 0.5 s: the speed over the last 50 ms is
    within 1 % of the reference (the issue's criterion), T* never beyond the limit (measured: within
    0.0003–0.1 % for shyu, svm, mptc; conventional DTC at a one-period delay cycles within ±0.27 %
    on the 5.5 kW machine)."""
    res, limit = _start(preset, kind)
    lg = res.log
    pp = res.plant.pp
    assert np.max(np.abs(lg["torque_ref"])) <= limit * (1 + 1e-15)
    assert np.all(lg["torque_ref"][lg["t_apply"] < 0.1] == 0.0)  # magnetising: no torque asked
    seg = res.segments
    late = seg["t"] >= 0.85
    rpm = seg["omega_e"][late] / pp * 30 / math.pi
    assert np.all(np.abs(rpm - 1000.0) <= 10.0), (rpm.min(), rpm.max())
    assert abs(res.final_speed * 30 / math.pi - 1000.0) <= 10.0
    # the acceleration used the limit (rounding: measured 0)
    assert np.max(lg["torque_ref"]) == pytest.approx(limit, rel=1e-15, abs=0)
    assert res.metrics["speed_rms_error"] is not None


def test_the_integrator_is_held_while_magnetising():
    """A 10 rpm reference from standstill: during the 0.1 s of magnetisation the shaft does not move
    (the torque is exactly zero) and T* = 0; the first update afterwards is K_p·ω* alone — an
    integrator running through the phase would have added K_i·0.1 s·ω* = 4.4 N·m."""
    res, _ = _start("kaboli2008", "shyu", **{"operation.speed_ref_rpm": 10.0, "operation.load_steps": []})
    sc = res.scenario
    kp, _ = default_speed_gains(sc.controller_machine().J, default_bandwidth(sc.control.ts, sc.control.speed_divider))
    k0 = int(math.ceil(0.1 / sc.control.ts - 1e-6))
    assert np.all(res.log["torque_ref"][:k0] == 0.0)
    assert res.log["torque_ref"][k0] == pytest.approx(kp * 10.0 * math.pi / 30.0, rel=1e-15, abs=0)  # measured 0


def test_metrics_compare_with_the_torque_reference_the_controller_was_given():
    res, _ = _start("kaboli2008", "shyu", **{"operation.settle": 0.4, "operation.duration": 0.6})
    sc = res.scenario
    ts, (t_a, t_b) = sc.control.ts, (sc.operation.settle, sc.operation.duration)
    k = np.arange(res.log.size)
    overlap = np.clip(np.minimum((k + 1) * ts, t_b) - np.maximum(k * ts, t_a), 0.0, None)
    mean_ref = float(np.sum(res.log["torque_ref"] * overlap) / (t_b - t_a))
    m = res.metrics
    assert m["torque_mean"] - m["torque_bias"] == pytest.approx(mean_ref, rel=3e-14, abs=0)  # rounding: 3.1e-15
    times, values = res.torque_reference
    assert len(times) > 10 and set(values) <= set(res.log["torque_ref"])


def test_speed_rms_error_against_a_sampled_integral():
    res, _ = _start(
        "kaboli2008",
        "svm",
        **{"operation.speed_ref_steps": [[0.62, 900.0]], "operation.settle": 0.45, "operation.duration": 0.75},
    )
    seg = res.segments
    t = np.linspace(0.45, 0.75, 600001)[:-1] + 0.25e-6
    i = np.searchsorted(seg["t"], t, side="right") - 1
    n = seg["omega_e"][i] / res.plant.pp * 30 / math.pi
    ref = np.where(t < 0.62, 1000.0, 900.0)
    brute = math.sqrt(np.mean((n - ref) ** 2))
    assert res.metrics["speed_rms_error"] == pytest.approx(brute, rel=1.7e-8, abs=0)  # measured 3.5e-9
    assert res.metrics["speed_rms_error"] > 5.0  # the step shows


@pytest.mark.parametrize("model", ["constant", "linear", "quadratic"])
def test_load_steps_and_models_against_solve_ivp(model):
    """Load steps at times that are no period boundary act there (a segment edge at each), and the
    speed with T_L = L·(1, ω/ω_L, ω|ω|/ω_L²) follows a tight solve_ivp of the 5-state model over the
    recorded segments: measured 1.7–1.9e-6 relative after 0.04 s, the second-order shaft
    integration's own error (1.3–1.4e-6 without the steps); a step rounded to the next period
    start would be off by ~3e-4."""
    steps = [[0.0123 + 0.37 * TS, 12.0], [0.0301 + 0.61 * TS, -4.0]]
    sc = dtclab.load_scenario(
        None,
        {
            "operation.mechanics": True,
            "operation.speed_rpm": 600.0,
            "operation.load_torque": 3.0,
            "operation.load_steps": steps,
            "operation.load_model": model,
            "operation.load_speed_rpm": 500.0,
            "operation.duration": 0.04,
            "operation.settle": 0.03,
            "output.dt": 0.0,
            "control.kind": "shyu",
        },
    )
    res = dtclab.simulate(sc)
    seg = res.segments
    for t_step, _ in steps:
        assert np.any(seg["t"] == t_step)
    p = res.plant
    m = p.model()
    w_l = 500.0 * math.pi / 30

    def load(setting, w):
        return {"constant": setting, "linear": setting * w / w_l, "quadratic": setting * w * abs(w) / w_l**2}[model]

    def f(_t, y, u, setting):
        ps, pr, w = complex(y[0], y[1]), complex(y[2], y[3]), y[4]
        i_s = m.cs_s * ps + m.cs_r * pr
        i_r = m.cr_s * ps + m.cr_r * pr
        dps = u - p.Rs * i_s
        dpr = -p.Rr * i_r + 1j * p.pp * w * pr
        dw = (m.kt * (ps * np.conj(pr)).imag - load(setting, w) - p.B * w) / p.J
        return [dps.real, dps.imag, dpr.real, dpr.imag, dw]

    y = [seg["psi_s"][0].real, seg["psi_s"][0].imag, seg["psi_r"][0].real, seg["psi_r"][0].imag, 600.0 * math.pi / 30]
    for r in seg:
        u = state_voltage(int(r["state"]), float(r["vdc"]))
        mid = float(r["t"]) + 0.5 * float(r["dt"])  # the setting in force on the segment
        setting = 3.0 if mid < steps[0][0] else (12.0 if mid < steps[1][0] else -4.0)
        y = solve_ivp(f, (0.0, float(r["dt"])), y, args=(u, setting), method="DOP853", rtol=1e-11, atol=1e-12).y[:, -1]
    assert abs(y[4] - res.final_speed) < 1e-5 * abs(y[4])
    assert abs(res.final_speed - 600.0 * math.pi / 30) > 1.0  # the load did move the shaft


def test_one_line_errors_for_the_speed_loop_keys():
    bad = [
        ({"operation.speed_ref_rpm": 100.0}, "operation.speed_ref_rpm"),
        ({"operation.speed_ref_steps": [[0.1, 10.0]]}, "operation.speed_ref_steps"),
        ({"control.speed_control": "pi", "operation.torque_steps": [[0.1, 5.0]]}, "operation.torque_steps"),
        ({"operation.load_steps": [[0.1, 5.0]]}, "operation.load_steps"),
        ({"operation.mechanics": True, "operation.load_steps": [[0.1, 5.0], [0.05, 1.0]]}, "operation.load_steps"),
        ({"operation.mechanics": True, "operation.load_steps": [[0.1]]}, "operation.load_steps[0]"),
        (
            {"operation.mechanics": True, "operation.load_steps": [[0.1 + 1e-6 * i, 1.0] for i in range(5)]},
            "operation.load_steps",
        ),  # five steps within one control period
        ({"control.speed_control": "pi", "operation.speed_ref_steps": [[0.5, 2e5]]}, "operation.speed_ref_steps[0]"),
        (
            {
                "operation.mechanics": True,
                "operation.load_model": "quadratic",
                "operation.speed_rpm": 0.0,
                "operation.initial": "zero",
            },
            "operation.load_speed_rpm",
        ),
        ({"control.speed_divider": 0}, "control.speed_divider"),
        ({"control.torque_limit": -1.0}, "control.torque_limit"),
        ({"control.speed_control": "PI"}, "control.speed_control"),
        ({"control.field_weakening_margin": 0.0}, "control.field_weakening_margin"),
    ]
    for doc, key in bad:
        with pytest.raises(dtclab.DtclabInputError) as err:
            dtclab.load_scenario(None, doc)
        assert err.value.key == key, (doc, err.value.key)
        assert "\n" not in str(err.value)


def test_a_speed_loop_implies_mechanics_and_resolves_its_reference():
    sc = dtclab.load_scenario(None, {"control.speed_control": "pi", "operation.speed_rpm": 700.0}).resolved()
    assert sc.operation.mechanics is True and sc.operation.speed_ref_rpm == 700.0
    again = dtclab.load_scenario(tomllib.loads(sc.to_toml()))
    assert again == sc


def test_several_load_steps_inside_one_period_each_split_it():
    k = 200
    times = [(k + f) * TS for f in (0.1, 0.45, 0.8, 0.95)]
    sc = dtclab.load_scenario(
        None,
        {
            "operation.mechanics": True,
            "operation.load_steps": [[t, 5.0 * i] for i, t in enumerate(times)],
            "operation.duration": 0.04,
            "operation.settle": 0.03,
            "output.dt": 0.0,
        },
    )
    seg = dtclab.simulate(sc).segments
    inside = seg["t"][(seg["t"] > k * TS) & (seg["t"] < (k + 1) * TS)]
    assert np.all(np.isin(np.array(times), inside))


def test_the_scenario_of_a_speed_loop_run_states_every_derived_value(tmp_path):
    """`dtclab run` of a speed-loop run writes the speed PI's bandwidth, gains and torque limit into
    scenario.toml, as it writes DTC-SVM's torque PI: ω_c = 0.1/(N·Ts), K_p = J ω_c, K_i = J ω_c²/4
    (the design of control/speed.py, written out here), T_lim = T_nom (the kaboli2008 preset: J =
    0.03 kg·m², T_nom = 35 N·m). Running that file gives the same run bit for bit, and the gains
    written there are the ones the run reads: with K_p halved in the file, the first update's
    proportional part halves."""
    from _cli import invoke

    from dtclab.engine.metrics import METRIC_KEYS

    args = ["--set", "control.speed_control=pi", "--set", "operation.speed_rpm=700"]
    args += ["--set", "operation.speed_ref_rpm=710"]
    args += ["--set", "operation.duration=0.03", "--set", "operation.settle=0.02"]
    code, _, err = invoke("run", *args, "--out", tmp_path / "run")
    assert code == 0, err
    text = (tmp_path / "run" / "scenario.toml").read_text(encoding="utf-8")
    written = tomllib.loads(text)["control"]
    wc = 0.1 / (10 * 133e-6)
    # rounding: measured 0
    assert written["speed_bandwidth"] == pytest.approx(wc, rel=1e-15, abs=0)
    assert written["speed_kp"] == pytest.approx(0.03 * wc, rel=1e-15, abs=0)
    assert written["speed_ki"] == pytest.approx(0.03 * wc**2 / 4, rel=1e-15, abs=0)
    assert written["torque_limit"] == 35.0
    code, _, err = invoke("run", tmp_path / "run" / "scenario.toml", "--out", tmp_path / "again")
    assert code == 0, err
    first, again = (json.loads((tmp_path / d / "metrics.json").read_text()) for d in ("run", "again"))
    assert {m: first[m] for m in METRIC_KEYS} == {m: again[m] for m in METRIC_KEYS}
    assert (tmp_path / "again" / "scenario.toml").read_text(encoding="utf-8") == text  # nothing left to fill in
    doc = tomllib.loads(text)
    first_ref = {}
    for label, kp in (("written", written["speed_kp"]), ("halved", written["speed_kp"] / 2)):
        doc["control"]["speed_kp"] = kp
        first_ref[label] = dtclab.simulate(dtclab.load_scenario(doc, {"output.dt": 0.0})).log["torque_ref"][0]
    # the first update: T* = K_p (ω* − ω) + I_0, the integrator at the steady start's 10 N·m
    error = (710.0 - 700.0) * math.pi / 30.0
    # rounding: measured 1.2e-15 and 6.4e-16
    assert first_ref["written"] == pytest.approx(10.0 + written["speed_kp"] * error, rel=1e-14, abs=0)
    assert first_ref["halved"] == pytest.approx(10.0 + written["speed_kp"] / 2 * error, rel=1e-14, abs=0)


def test_a_resolved_speed_loop_keeps_the_values_given_and_reloads_at_the_extremes():
    """Given gains are kept, the rest derived (a given bandwidth sets the gains); and the derived
    gains of the largest inertia and bandwidth a scenario allows are within their keys' bounds, so
    that every resolved scenario reloads."""
    sc = dtclab.load_scenario(
        None, {"control.speed_control": "pi", "control.speed_kp": 1.5, "control.torque_limit": 20.0}
    ).resolved()
    c = sc.control
    # rounding: measured 0, 0, 0, 1.5e-16 and 2e-16 (approx's default rel=1e-6 was 1e9 ulp)
    exact = {"rel": 1e-15, "abs": 0}
    assert (c.speed_kp, c.torque_limit) == (1.5, 20.0)
    assert c.speed_ki == pytest.approx(0.03 * c.speed_bandwidth**2 / 4, **exact)
    c = dtclab.load_scenario(None, {"control.speed_control": "pi", "control.speed_bandwidth": 10.0}).resolved().control
    assert (c.speed_bandwidth, c.speed_kp, c.speed_ki) == (
        10.0,
        pytest.approx(0.3, **exact),
        pytest.approx(0.75, **exact),
    )
    extreme = {"control.speed_control": "pi", "machine.J": 1e6, "control.ts": 1e-6, "control.speed_divider": 1}
    extreme.update({"operation.duration": 1e-4, "operation.settle": 5e-5})
    sc = dtclab.load_scenario(None, extreme).resolved()
    assert sc.control.speed_bandwidth == pytest.approx(1e5, **exact) and sc.control.speed_ki == pytest.approx(
        2.5e15, **exact
    )
    assert dtclab.load_scenario(tomllib.loads(sc.to_toml())) == sc
