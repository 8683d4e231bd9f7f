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
    doc = {"control.kind": kind, "operation.speed_rpm": 0.0, "operation.initial": "zero",
           "control.estimator_init": "zero", "operation.magnetize": magnetize, "operation.mechanics": True,
           "operation.duration": 0.3, "operation.settle": 0.2, "operation.torque_ref": T_REF, "output.dt": 0.0}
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
    lag = np.where(t <= t_ramp, k * (1 - np.exp(-t / tau)), k * (1 - math.exp(-t_ramp / tau)) * np.exp(-(t - t_ramp) / tau))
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
    assert np.max(np.abs(T)) <= 1e-9 * p.T_nom
    log = res.log[res.log["t"] < MAG]
    assert np.all(log["torque_ref"] == 0.0)
    # the magnetising current follows the circuit's ramp response (window means; measured within 2.5 %)
    for a, b in ((0.02, 0.03), (0.04, 0.05), (0.06, 0.1)):
        w = (t >= a) & (t < b)
        ours = np.abs(res.current_at(t[w])).mean()
        assert ours == pytest.approx(ramp_current(p, psi_ref, 0.5 * MAG, t[w]).mean(), rel=0.05), (a, b)
    # at the end the rotor is magnetised: the DC steady state ψ_r = (Lm/Ls) ψ_s, within 3 %
    assert abs(pr[-1]) == pytest.approx(p.Lm / p.Ls * abs(ps[-1]), rel=0.03)
    # the estimator, started from zero like the plant, knows the flux
    ps_log, _ = res.state_at(log["t"])
    assert np.max(np.abs(log["flux_est"] - np.abs(ps_log))) < 1e-3
    # then the torque: the shaft accelerates from standstill
    after = np.linspace(MAG + 0.02, 0.3, 20000)
    if kind == "shyu":  # deadbeat duty ratio: mean torque on T* (measured 0.016 %)
        assert res.torque_at(after).mean() == pytest.approx(T_REF, rel=2e-3)
    else:  # hysteresis at a one-period delay: above T*, inside the band's reach
        assert T_REF < res.torque_at(after).mean() < T_REF + 4 * res.scenario.control.torque_band
    assert res.final_speed > 50.0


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
    with pytest.raises(dtclab.DtclabInputError, match="control.estimator_init"):
        dtclab.load_scenario(None, {"control.estimator_init": "half"})
