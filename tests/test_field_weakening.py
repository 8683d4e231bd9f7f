"""Field weakening (issue #11, part 2): the law, the per-period flux reference every built-in
controller reads, and the drive holding its torque at 2× base speed where nominal flux cannot."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dtclab
from dtclab.control.fieldweakening import base_speed, field_weakening, flux_reference

KINDS = ["conventional", "predictive", "kang_sul", "shyu", "svm", "deadbeat", "mptc"]
T_REF = 8.75  # a quarter of the 5.5 kW machine's T_nom [N·m]
#: The default scenario's nominal flux [Wb], field-weakening margin [-], DC link [V] and pole pairs
#: (the 5.5 kW machine of Kaboli 2008; checked against the scenario below)
PSI_NOM, MARGIN, VDC, PP = 0.65, 0.9, 540.0, 2


def run(fw: bool, kind: str = "shyu", rpm: float = 3000.0, **kw):
    doc = {
        "control.kind": kind,
        "control.delay": 1,
        "operation.speed_rpm": rpm,
        "operation.torque_ref": T_REF,
        "control.field_weakening": fw,
        "output.dt": 0.0,
        "operation.duration": 0.3,
        "operation.settle": 0.1,
    }
    doc.update(kw)
    return dtclab.simulate(dtclab.load_scenario(None, doc))


def law(psi_nom, margin, vdc, pp, rpm):
    """ψ* = min(ψ_nom, k_u Vdc / (√3 pp |ω_m|)), written out independently of the module."""
    w = pp * abs(rpm) * 2 * math.pi / 60
    return min(psi_nom, margin * vdc / (math.sqrt(3) * w)) if w > 0 else psi_nom


#: ψ* at 3000 rpm, twice the rated speed: 0.9·540 V / (√3 · 2 · 314.16 rad/s) = 0.4466 Wb
PSI_3000 = law(PSI_NOM, MARGIN, VDC, PP, 3000.0)


def test_at_twice_base_speed_the_drive_holds_its_torque_only_with_field_weakening():
    """3000 rpm on the 5.5 kW machine (2× its rated 1500 rpm), T* = T_nom/4, Shyu's controller with a
    one-period delay, compensated: with field weakening the mean torque is within 10 % of T*
    (measured 4.4 % below); without, the flux cannot be held at 0.65 Wb (its back-EMF, 408 V,
    exceeds six-step's 344 V) and the torque is lost (measured −90.6 N·m), with a warning. The flux
    is the law's: ψ* = 0.4466 Wb every period, its mean within 2 % of the gap to the nominal flux
    (measured 0.32 % below)."""
    with_fw, without = run(True), run(False)
    assert with_fw.metrics["torque_mean"] == pytest.approx(T_REF, rel=0.10)
    assert np.all(with_fw.log["flux_ref"] == pytest.approx(PSI_3000, rel=1e-15, abs=0))
    assert abs(with_fw.metrics["flux_mean"] - PSI_3000) < 0.02 * (PSI_NOM - PSI_3000)
    assert with_fw.metrics["warnings"] == []
    assert without.metrics["torque_mean"] < -T_REF  # not reduced: reversed
    assert any("more than the inverter can give" in w for w in without.metrics["warnings"])


def test_the_flux_reference_is_the_law_at_the_measured_speed():
    sc = dtclab.load_scenario(None, {"control.field_weakening": True}).resolved()
    fw = field_weakening(sc)
    psi, pp, vdc = sc.flux_ref, sc.controller_machine().pp, sc.inverter.vdc
    assert (psi, sc.control.field_weakening_margin, vdc, pp) == (PSI_NOM, MARGIN, VDC, PP)
    assert PSI_3000 == pytest.approx(0.4466, abs=5e-5)  # the docstrings' value (Vdc/2 for Vdc/√3: 0.387)
    w_base = base_speed(fw, vdc)
    # rounding: measured 1.3e-16 and ≤ 2.0e-16 (the law written out here against the module's)
    assert w_base == pytest.approx(0.9 * vdc / (math.sqrt(3) * psi), rel=1e-15, abs=0)
    for rpm in (0.0, 500.0, -1800.0, 2400.0, 3000.0, -6000.0):
        assert flux_reference(fw, vdc, rpm * math.pi / 30, 0.0) == pytest.approx(
            law(psi, 0.9, vdc, pp, rpm), rel=1e-15, abs=0
        )
    for rpm in (1000.0, 3000.0):  # below and above base speed (2061 rpm): what the engine gives the controller
        res = run(True, "conventional", rpm, **{"operation.duration": 0.02, "operation.settle": 0.01})
        assert np.all(res.log["flux_ref"] == pytest.approx(law(psi, 0.9, vdc, pp, rpm), rel=1e-15, abs=0))
    res = run(False, "conventional", 3000.0, **{"operation.duration": 0.02, "operation.settle": 0.01})
    assert np.all(res.log["flux_ref"] == psi)


@pytest.mark.parametrize("kind", KINDS)
def test_every_builtin_controller_follows_the_per_period_flux_reference(kind):
    """At 3000 rpm ψ* = 0.4466 Wb (the law, computed here) instead of 0.65 in every period: each
    controller's mean flux is within 15 % (conventional) or 3 % (the others) of the gap from ψ*
    (measured: conventional 7.9 % above, the others 0.1–0.7 % below), and the metrics' flux error is
    taken against the reference each period had (measured ≤ 0.2 of the gap: conventional 0.040 Wb,
    the others 0.002–0.020 Wb; against the nominal flux it would exceed the gap)."""
    res = run(True, kind, **{"operation.duration": 0.2})
    ref, nominal = PSI_3000, res.scenario.flux_ref
    assert np.all(res.log["flux_ref"] == pytest.approx(ref, rel=1e-15, abs=0))
    assert abs(res.metrics["flux_mean"] - ref) < (0.15 if kind == "conventional" else 0.03) * (nominal - ref)
    assert res.metrics["flux_rms_error"] < 0.25 * (nominal - ref)
    if kind == "svm":  # the metric against a sampled integral of (|ψ_s| − ψ*_k)²
        t = np.linspace(0.1, 0.2, 400001)[:-1] + 0.125e-6
        k = np.floor(t / res.scenario.control.ts + 1e-9).astype(int)
        ps, _ = res.state_at(t)
        brute = math.sqrt(np.mean((np.abs(ps) - res.log["flux_ref"][k]) ** 2))
        assert res.metrics["flux_rms_error"] == pytest.approx(brute, rel=1.4e-7, abs=0)  # measured 2.7e-8


def test_magnetising_ramps_to_the_flux_reference_of_the_samples():
    """A flying start at 3000 rpm: the pre-magnetisation builds the weakened flux (0.4466 Wb), not
    the nominal one: the mean |ψ_s| over the hold is within 10 % of the gap from it (measured
    0.455 Wb, 4.3 %; a law with 2 for √3, ψ* = 0.387 Wb, leaves it 26 % below)."""
    res = run(
        True,
        "shyu",
        **{
            "operation.initial": "zero",
            "control.estimator_init": "zero",
            "operation.magnetize": 0.05,
            "operation.duration": 0.1,
            "operation.settle": 0.06,
        },
    )
    ref, nominal = PSI_3000, res.scenario.flux_ref
    assert np.all(res.log["flux_ref"] == pytest.approx(ref, rel=1e-15, abs=0))
    ps, _ = res.state_at(np.linspace(0.03, 0.05, 2001))
    assert abs(np.abs(ps).mean() - ref) < 0.10 * (nominal - ref)  # measured 0.043


def test_a_plain_python_controller_sees_the_flux_reference():
    seen = []

    class Recorder:
        sample_times = (0.0,)
        delay = 1

        def plan(self, m):
            seen.append(m.flux_ref)
            return [(0, 133e-6)]

    sc = dtclab.load_scenario(
        None,
        {
            "control.field_weakening": True,
            "operation.speed_rpm": 3000.0,
            "operation.torque_ref": 0.0,
            "operation.duration": 0.002,
            "operation.settle": 0.001,
            "output.dt": 0.0,
        },
    )
    dtclab.simulate(sc, controller=Recorder())
    assert seen and all(x == pytest.approx(PSI_3000, rel=1e-15, abs=0) for x in seen)
