"""Start-up from standstill (issue #11): pre-magnetisation with the flux loop, torque held at zero,
then T*; checked against the T-equivalent circuit's response to a ramped stator flux."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dtclab

MAG = 0.1  # [s]: ramp over the first half, hold over the second
T_REF = 17.5  # half the 5.5 kW machine's T_nom [N·m]


def start(kind, magnetize=MAG, **kw):
    doc = {
        "control.kind": kind,
        "operation.speed_rpm": 0.0,
        "operation.initial": "zero",
        "control.estimator_init": "zero",
        "operation.magnetize": magnetize,
        "operation.mechanics": True,
        "operation.duration": 0.3,
        "operation.settle": 0.2,
        "operation.torque_ref": T_REF,
        "output.dt": 0.0,
    }
    doc.update(kw)
    return dtclab.simulate(dtclab.load_scenario(None, doc))


def ramp_current(p, psi_ref, t_ramp, t):
    """|i_s| [A] of the T-equivalent circuit at standstill when the stator flux follows ψ* t/t_ramp
    along a fixed axis: the rotor flux lags with τ' = σLr/Rr, so
    i_s = ψ_s/Ls + (1 − σ)(Lr/Ls)(r/Rr)(1 − e^{−t/τ'}), r = ψ*/t_ramp (and decays with τ' once
    the flux is held)."""
    s = p.sigma
    tau = s * p.Lr / p.Rr
    r = psi_ref / t_ramp
    k = (1 - s) * p.Lr / p.Ls * r / p.Rr
    lag = np.where(
        t <= t_ramp, k * (1 - np.exp(-t / tau)), k * (1 - math.exp(-t_ramp / tau)) * np.exp(-(t - t_ramp) / tau)
    )
    return np.minimum(r * t, psi_ref) / p.Ls + lag


@pytest.mark.parametrize("kind", ["conventional", "shyu"])
def test_premagnetisation_from_standstill(kind):
    res = start(kind)
    p = res.plant
    psi_ref = res.scenario.flux_ref
    t = np.linspace(0.0, MAG, 20001)[:-1]
    T = res.torque_at(t)
    ps, pr = res.state_at(t)
    # torque held at zero (the flux grows along one axis, the rotor flux parallel to it): exactly
    assert np.max(np.abs(T)) <= 1e-15 * p.T_nom  # measured 0
    log = res.log[res.log["t"] < MAG]
    assert np.all(log["torque_ref"] == 0.0)
    # the magnetising current follows the circuit's ramp response (window means; measured within 2.7 %)
    for a, b in ((0.02, 0.03), (0.04, 0.05), (0.06, 0.1)):
        w = (t >= a) & (t < b)
        ours = np.abs(res.current_at(t[w])).mean()
        assert ours == pytest.approx(ramp_current(p, psi_ref, 0.5 * MAG, t[w]).mean(), rel=0.05), (a, b)
    # at the end the rotor is magnetised: the DC steady state ψ_r = (Lm/Ls) ψ_s, within 3 %
    assert abs(pr[-1]) == pytest.approx(p.Lm / p.Ls * abs(ps[-1]), rel=0.03)
    # the estimator, started from zero like the plant, knows the flux
    ps_log, _ = res.state_at(log["t"])
    assert np.max(np.abs(log["flux_est"] - np.abs(ps_log))) < 5e-6  # measured 1.05e-6 Wb
    # then the torque: the shaft accelerates from standstill
    after = np.linspace(MAG + 0.02, 0.3, 20000)
    if kind == "shyu":  # deadbeat duty ratio: mean torque on T* (measured 0.016 %)
        assert res.torque_at(after).mean() == pytest.approx(T_REF, rel=8e-4)
    else:  # hysteresis at a one-period delay: each active period overshoots the band's upper edge
        band = res.scenario.control.torque_band
        assert T_REF + band < res.torque_at(after).mean() < T_REF + 3 * band  # measured T* + 2.61 band
    # the shaft from standstill follows Newton's law on the run's own torque (no load):
    # ω(T) = ∫ e^{−B(T−τ)/J} T_e(τ) dτ / J; the engine advances the speed with the trapezoid of T_e over
    # each segment (model/mechanics.py, O(h³) locally): measured 3.2e-4 (conventional), 2.6e-4 (shyu)
    tt = np.linspace(0.0, 0.3, 300001)
    newton = np.trapezoid(np.exp(-p.B * (0.3 - tt) / p.J) * res.torque_at(tt), tt) / p.J
    assert res.final_speed == pytest.approx(newton, rel=1e-3)
    assert res.final_speed > 100.0  # (it did accelerate: 135 and 115 rad/s)


def test_without_magnetisation_the_flux_step_draws_psi_over_sigma_ls():
    """From zero flux with T* at once the controllers snap the stator flux to ψ* while the rotor
    flux is zero: the current peaks at ψ*/(σ Ls) (111 A on the 5.5 kW machine, 10× rated);
    the magnetising ramp keeps it under 45 % of that (measured 39 %)."""
    p = dtclab.machine_preset("kaboli2008")
    step = 0.65 / (p.sigma * p.Ls)
    t = np.linspace(0, 0.3, 30001)
    for kind in ("conventional", "shyu"):
        cold = np.abs(start(kind, magnetize=0.0).current_at(t)).max()
        assert cold == pytest.approx(step, rel=0.1)
        ramped = np.abs(start(kind).current_at(t)).max()
        assert ramped < 0.45 * step


def test_magnetize_is_validated():
    with pytest.raises(dtclab.DtclabInputError, match="operation.magnetize"):
        dtclab.load_scenario(None, {"operation.magnetize": 0.05})  # needs initial = zero
    with pytest.raises(dtclab.DtclabInputError, match="operation.magnetize"):
        dtclab.load_scenario(None, {"operation.magnetize": 0.5, "operation.initial": "zero"})
    with pytest.raises(dtclab.DtclabInputError, match="control.estimator_init: must be one of 'true' or 'zero'"):
        dtclab.load_scenario(None, {"control.estimator_init": "half"})
    # the metrics window may not include the pre-magnetisation: settle >= magnetize (equal is allowed)
    with pytest.raises(dtclab.DtclabInputError, match=r"operation.settle: must be >= operation.magnetize = 0.15 s"):
        dtclab.load_scenario(None, {"operation.magnetize": 0.15, "operation.initial": "zero", "operation.settle": 0.1})
    assert (
        dtclab.load_scenario(
            None, {"operation.magnetize": 0.1, "operation.initial": "zero", "operation.settle": 0.1}
        ).operation.settle
        == 0.1
    )


def test_estimator_init_reads_a_toml_boolean(tmp_path):
    """``estimator_init = true`` (TOML, ``--set``) is the string it spells; ``false`` is "zero"."""
    from dtclab.input.scenario import parse_override

    for raw, expected in (("true", "true"), ("false", "zero"), ("zero", "zero"), ('"true"', "true")):
        key, value = parse_override(f"control.estimator_init={raw}")
        assert dtclab.load_scenario(None, {key: value}).control.estimator_init == expected, raw
    path = tmp_path / "s.toml"
    path.write_text("[control]\nestimator_init = true\n", encoding="utf-8")
    sc = dtclab.load_scenario(path)
    assert sc.control.estimator_init == "true"
    assert 'estimator_init = "true"' in sc.to_toml()
    with pytest.raises(dtclab.DtclabInputError, match="control.estimator_init"):
        dtclab.load_scenario(None, {"control.estimator_init": 1})


@pytest.mark.parametrize("delay", [0, 1])
def test_the_hand_over_is_the_first_period_at_or_after_magnetize(delay):
    """ts = 300 µs, magnetize = 3 ms: 3 ms / 300 µs is 10.000000000000002 and 10·300 µs is
    0.0029999999999999996 in floating point; period 10 starts at 3 ms (input/timeline, 1e-6 Ts), so
    plans 0…9 magnetise and plan 10 is the controller's. At standstill the magnetising torque is
    exactly zero: with delay 0 the torque then rises inside period 10 (T* = 10 N·m is seen there)."""
    from dtclab.control.builtin import control_params

    ts = 300e-6
    res = start(
        "conventional",
        magnetize=0.003,
        **{
            "control.ts": ts,
            "control.delay": delay,
            "operation.duration": 0.006,
            "operation.settle": 0.003,
            "operation.torque_ref": 10.0,
            "operation.mechanics": False,
        },
    )
    assert control_params(res.scenario).magnetize_periods == 10
    assert np.all(res.log["torque_ref"][:10] == 0.0)
    assert res.log["torque_ref"][10] == 10.0
    t = np.linspace(0.0, 10 * ts, 3001)[:-1]
    assert np.max(np.abs(res.torque_at(t))) <= 1e-15 * res.plant.T_nom  # measured 0
    if delay == 0:
        inside = np.linspace(10 * ts, 11 * ts, 301)[1:-1]
        assert np.max(np.abs(res.torque_at(inside))) > 0.1
        assert res.log["torque_cmp"][10] == 1  # the torque comparator's decision, T* = 10 > T̂ = 0


@pytest.mark.parametrize("speed, delay", [(700.0, 1), (-1300.0, 1), (1300.0, 0)])
def test_magnetising_a_turning_rotor_turns_the_flux_with_it(speed, delay):
    """On a turning rotor the magnetising flux turns at the measured electrical speed ω_e: in the
    rotor's frame it is a DC flux, the rotor flux follows parallel to it (slip zero) and the mean
    torque is zero — the T-equivalent circuit's zero-slip steady state, ψ_r = (Lm/Ls) ψ_s and T = 0.
    (A flux held on a fixed axis brakes the rotor instead: −61 N·m mean at 1300 rpm, 120 A.)
    Measured here: |mean T| ≤ 0.165 N·m (asserted 0.5), the flux's speed within 5.3e-4 of ω_e
    (asserted 2.5e-3), the rotor flux within 0.65 % of (Lm/Ls)|ψ_s| (asserted 3 %); the torque's
    hysteresis ripple stays within ±13.3 N·m (asserted 0.45·T_nom = 15.75 N·m)."""
    res = start(
        "shyu",
        **{
            "operation.speed_rpm": speed,
            "control.delay": delay,
            "operation.mechanics": False,
            "operation.duration": 0.12,
            "operation.settle": 0.1,
        },
    )
    p = res.plant
    t = np.linspace(0.0, MAG, 200001)[:-1]
    T = res.torque_at(t)
    ps, pr = res.state_at(t)
    assert abs(T.mean()) <= 0.5
    assert np.max(np.abs(T)) <= 0.45 * p.T_nom
    hold = t >= 0.06
    omega = np.polyfit(t[hold], np.unwrap(np.angle(ps[hold])), 1)[0]
    assert omega == pytest.approx(p.pp * speed * math.pi / 30.0, rel=2.5e-3)
    last = t >= 0.09
    assert np.abs(pr[last]).mean() == pytest.approx(p.Lm / p.Ls * np.abs(ps[last]).mean(), rel=0.03)
    assert np.abs(ps[last]).mean() == pytest.approx(res.scenario.flux_ref, abs=2 * res.scenario.control.flux_band)


@pytest.mark.parametrize("speed, delay", [(0.0, 1), (0.0, 0), (700.0, 1)])
def test_mptc_counts_commutations_from_the_state_the_magnetising_plans_left(speed, delay):
    """MPTC's switching-state memory (``cs.sw_state``, what its first commutation count starts from)
    after every magnetising decision is the state the inverter is in at the end of that plan."""
    from dtclab.common.records import CONTROLLER_STATE_DTYPE
    from dtclab.control.builtin import control_params
    from dtclab.engine.loop import run_builtin
    from dtclab.engine.simulation import _Run
    from dtclab.model.inverter import resolve_state

    sc = dtclab.load_scenario(
        None,
        {
            "control.kind": "mptc",
            "control.switching_weight": 0.01,
            "control.delay": delay,
            "operation.speed_rpm": speed,
            "operation.initial": "zero",
            "control.estimator_init": "zero",
            "operation.magnetize": 0.02,
            "operation.duration": 0.03,
            "operation.settle": 0.02,
            "output.dt": 0.0,
        },
    ).resolved()
    run = _Run(sc, 1, log_written=True)
    cs = np.zeros(1, CONTROLLER_STATE_DTYPE)
    cp = control_params(run.sc, run.psi_hat0)
    changes = 0
    previous = 0
    for k in range(cp.magnetize_periods - delay):  # every magnetising decision (it issued plan k + delay)
        run_builtin(k, k + 1, run.plant, run.drive, cp, cs, run.buffers)
        in_force = int(run.pst[0]["switch_state"])
        ends_in = in_force if delay == 0 else resolve_state(int(run.plans[k + 1]["vec"][0]), in_force)
        assert cs[0]["sw_state"] == ends_in, k
        changes += ends_in != previous
        previous = ends_in
    assert changes > 10


@pytest.mark.parametrize("kind", ["kang_sul", "shyu", "svm", "deadbeat", "mptc"])
def test_hand_over_from_the_magnetising_plans_to_a_model_controller(kind):
    """The first decision after the pre-magnetisation predicts through a magnetising plan in flight
    (delay 1): with the true flux, an exact model and the rotor held (the model's speed is the
    plant's) its predicted torque at the start of the applied period is the plant's, to rounding
    (measured ≤ 2.5e-11 N·m; a stale forced response ``pc_plan`` misses by a whole period's
    volt-seconds); MPTC's switching-state memory is the state the last magnetising plan left the
    inverter in."""
    res = start(
        kind,
        **{
            "control.estimator": "ideal",
            "operation.mechanics": False,
            "operation.duration": 0.15,
            "operation.settle": 0.12,
        },
    )
    ts = res.scenario.control.ts
    k0 = int(math.ceil(MAG / ts - 1e-6)) - 1  # the first period whose decision applies after MAG
    lg = res.log[k0 : k0 + 20]
    assert lg["t_apply"][0] >= MAG > lg["t_apply"][0] - ts
    predicted = lg["torque_ctl"]
    true = res.torque_at(lg["t_apply"])
    assert np.max(np.abs(predicted - true)) < 2e-10
    assert np.max(np.abs(true)) > 1.0  # the torque did start
    if kind == "mptc":
        from dtclab.common.records import CONTROLLER_STATE_DTYPE
        from dtclab.control.builtin import control_params
        from dtclab.engine.loop import run_builtin
        from dtclab.engine.simulation import _Run
        from dtclab.model.inverter import resolve_state

        run = _Run(res.scenario, 1, log_written=True)
        cs = np.zeros(1, CONTROLLER_STATE_DTYPE)
        cp = control_params(run.sc, run.psi_hat0)
        active = 0
        for k in range(k0):  # after each magnetising decision (it issued plan k + 1)
            run_builtin(k, k + 1, run.plant, run.drive, cp, cs, run.buffers)
            applied = resolve_state(int(run.plans[k + 1]["vec"][0]), int(run.pst[0]["switch_state"]))
            assert cs[0]["sw_state"] == applied, k
            active += applied not in (0, 7)
        assert active > 10


def _readme_start_up_command():
    """The ``--set`` pairs of the user guide's start-up command (docs/user-guide/real-drive.md,
    section "Start-up from standstill")."""
    import shlex
    from pathlib import Path

    from dtclab.input.scenario import parse_override

    text = (Path(__file__).resolve().parents[1] / "docs" / "user-guide" / "real-drive.md").read_text(encoding="utf-8")
    section = text[text.index("## Start-up from standstill") :]
    section = section[: section.index("\n## ")]
    block = section[section.index("```bash") + len("```bash") :]
    block = block[: block.index("```")]
    args = shlex.split(block.replace("\\\n", " "))
    assert args[:2] == ["dtclab", "run"]
    return dict(parse_override(args[i + 1]) for i, a in enumerate(args) if a == "--set"), section


def test_the_user_guide_start_up_command_holds_its_torque():
    """The user guide's start-up command (dead time and drops, compensated) holds T* = 17.5 N·m after
    the pre-magnetisation without a warning (measured 17.445 N·m, −0.3 %: asserted within 3 %;
    δ 4.9 %), and the page states its numbers and those of the same run without the compensation
    (the voltage model drifts: 9.24 N·m, δ 69 %)."""
    sets, section = _readme_start_up_command()
    assert sets["control.deadtime_compensation"] is True and sets["inverter.dead_time"] > 0
    res = dtclab.simulate(dtclab.load_scenario(None, sets))
    m = res.metrics
    assert m["torque_mean"] == pytest.approx(sets["operation.torque_ref"], rel=0.03)
    assert m["ripple_factor"] < 0.1 and m["warnings"] == []
    raw = dtclab.simulate(dtclab.load_scenario(None, {**sets, "control.deadtime_compensation": False})).metrics
    assert raw["torque_mean"] < 0.7 * sets["operation.torque_ref"] and raw["ripple_factor"] > 0.5
    for stated in (
        f"holds {m['torque_mean']:.2f} N·m",
        f"δ {100 * m['ripple_factor']:.1f} %",
        f"{res.final_speed * 30 / math.pi:.0f} rpm at 0.3 s",
        f"{raw['torque_mean']:.2f} N·m with δ {100 * raw['ripple_factor']:.0f} %",
    ):
        assert stated in section.replace("\n", " "), stated
