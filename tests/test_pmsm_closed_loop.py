"""The PMSM in the closed loop (issue #27's acceptance): every controller kind on ``pmsm-2.2kW`` at
750 rpm and 7 N·m, the MTPA flux reference at 1.43× rated torque against an independent
minimisation of the current, and a speed loop from standstill to rated speed through a load step.

The references here are independent of dtclab's PMSM kernels: the least current for a torque is a
numerical minimisation (scipy) of ``|i|`` on the torque curve written from the dq equations, its
flux the dq flux equations; the speed loop's dip after a load step the continuous-time double pole
of the PI's design (:mod:`dtclab.control.speed`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import dtclab
from dtclab.model.pmsm import pmsm_preset

IPM = pmsm_preset("pmsm-2.2kW")
AT_750 = {
    "machine.preset": "pmsm-2.2kW",
    "operation.speed_rpm": 750.0,
    "operation.torque_ref": 7.0,
    "operation.duration": 0.3,
    "operation.settle": 0.1,
    "output.dt": 0.0,
}
#: The issue's bounds on the mean torque (relative to T*) and, beside them, 10× what was measured
#: (the runs are deterministic): DTC-SVM and deadbeat 3.0e-5, MPTC 5.0e-4, conventional 1.8e-2
#: and predictive 1.9e-2 at Ts = 25 µs (their bands' asymmetry with table D, no delay for
#: conventional); the duty-ratio controllers (not in the issue's list) 1.3e-3 and 8.6e-5.
KINDS = {
    "svm": ({"control.kind": "svm"}, 0.02, 3e-4),
    "deadbeat": ({"control.kind": "deadbeat"}, 0.02, 3e-4),
    "mptc": ({"control.kind": "mptc"}, 0.05, 5e-3),
    "conventional": ({"control.kind": "conventional", "control.ts": 25e-6, "control.delay": 0}, 0.10, 0.10),
    "predictive": ({"control.kind": "predictive", "control.ts": 25e-6}, 0.10, 0.10),
    "kang_sul": ({"control.kind": "kang_sul"}, 0.02, 1.3e-2),
    "shyu": ({"control.kind": "shyu"}, 0.02, 1e-3),
}
#: The mean flux's bound against the MTPA flux of 7 N·m, about 5× what was measured (svm 3.7e-5,
#: deadbeat 7.6e-5, conventional 9.2e-5, predictive 9.6e-5, MPTC 6.1e-4); for the duty-ratio
#: controllers, Shyu 5.9e-3 and Kang–Sul 9.7e-3, the 2 % stated is 3.4× and 2× that.
FLUX_BOUNDS = {
    "svm": 2e-4, "deadbeat": 4e-4, "conventional": 4e-4, "predictive": 4e-4, "mptc": 3e-3, "shyu": 0.02,
    "kang_sul": 0.02,
}  # fmt: skip
#: The surface-PM variant's bound beside the 2 % (10 % hysteresis) stated, about 5× what was measured:
#: svm 5.3e-5, deadbeat 5.3e-5, Shyu 4.8e-5, Kang–Sul 2.2e-3, MPTC 2.7e-3 (conventional 2.5e-2 and
#: predictive 2.7e-2 within their 10 %).
SURFACE_VARIANT_BOUNDS = {
    "svm": 3e-4, "deadbeat": 3e-4, "shyu": 3e-4, "kang_sul": 1e-2, "mptc": 1e-2, "conventional": 0.10,
    "predictive": 0.10,
}  # fmt: skip


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_kind_holds_the_torque_at_750_rpm(kind):
    """DTC-SVM and deadbeat with a compensated one-period delay within 2 % of T*, MPTC within 5 %,
    at Ts = 25 µs the switching table (no delay, its default band) and Kaboli's predictive
    controller (delay 1) within 10 % — the issue's bounds; and within 10× of what was measured."""
    overrides, issue_bound, measured_bound = KINDS[kind]
    res = dtclab.simulate(dtclab.load_scenario(None, {**AT_750, **overrides}))
    m = res.metrics
    err = abs(m["torque_mean"] / 7.0 - 1.0)
    assert err <= issue_bound and err <= measured_bound, (kind, err)
    assert m["valid"], m["invalid_reason"]
    assert res.trip is None and m["warnings"] == []
    # the flux follows the default reference, the MTPA flux of 7 N·m (0.5562 Wb, from the independent
    # minimisation), within 2 % (the validity asks 5 %; the hysteresis controllers' band is 0.01 Wb)
    # and within its measured bound
    flux_err = abs(m["flux_mean"] / _least_current(IPM, 7.0)[1] - 1.0)
    assert flux_err <= 0.02 and flux_err <= FLUX_BOUNDS[kind], (kind, flux_err)


def _least_current(machine, torque: float):
    """The least current magnitude [A] that gives ``torque`` [N·m] and the stator-flux magnitude [Wb]
    it makes, by a bounded scalar minimisation of ``|i|`` over ``i_d`` with ``i_q`` from
    ``T = 1.5 pp (ψ_f i_q + (L_d − L_q) i_d i_q)`` — not dtclab's closed form."""
    k = 1.5 * machine.pp

    def current(i_d):
        i_q = torque / (k * (machine.psi_f + (machine.Ld - machine.Lq) * i_d))
        return math.hypot(i_d, i_q)

    best = minimize_scalar(current, bounds=(-20.0, 0.0), method="bounded", options={"xatol": 1e-12})
    i_d = float(best.x)
    i_q = torque / (k * (machine.psi_f + (machine.Ld - machine.Lq) * i_d))
    return math.hypot(i_d, i_q), abs(complex(machine.psi_f + machine.Ld * i_d, machine.Lq * i_q))


def test_mtpa_flux_reference_gives_the_least_current_at_1_43_times_rated_torque():
    """With the default flux reference (MTPA) at T* = 20 N·m (1.43× rated: 7.97 A, 1.31× the rated
    peak current, which the default trip level of 8× the rated peak admits) and 750 rpm, DTC-SVM's
    stator current is within 1.5 % of the least current that gives its mean torque and its mean
    flux within 1 % of the MTPA flux for that torque (the issue's bounds); measured 1.5e-5 and
    9.7e-6, and the current of i_d = 0 (the surface-PM law) is 2.3 % above the least: the test
    tells the two apart, the tighter bounds 10× the measured errors."""
    res = dtclab.simulate(dtclab.load_scenario(None, {**AT_750, "operation.torque_ref": 20.0, "control.kind": "svm"}))
    m = res.metrics
    assert m["valid"], m["invalid_reason"]
    assert res.scenario.current_limit >= 1.31 * math.sqrt(2.0) * IPM.I_nom
    least, flux = _least_current(IPM, m["torque_mean"])
    current = math.sqrt(2.0) * m["current_rms"]  # the rms of |i_s| over the window (ripple included)
    i_d_zero = m["torque_mean"] / (1.5 * IPM.pp * IPM.psi_f)
    assert i_d_zero / least - 1.0 > 0.02  # what the test must resolve
    assert abs(current / least - 1.0) <= 0.015 and abs(current / least - 1.0) <= 1.5e-4
    assert abs(m["flux_mean"] / flux - 1.0) <= 0.01 and abs(m["flux_mean"] / flux - 1.0) <= 1e-4
    assert m["torque_mean"] == pytest.approx(20.0, rel=2e-4)  # measured 4.1e-5


def test_speed_loop_from_standstill_to_rated_speed_holds_it_through_a_load_step():
    """``pmsm-2.2kW`` from standstill to its rated 1500 rpm (T* limited to T_nom), then a 7 N·m load
    step at 0.4 s: from 0.3 s on the speed stays within 1 % of the reference (the issue's bound;
    measured 0.82 %). The speed PI's bandwidth is stated, ω_c = 300 rad/s (the default 75 rad/s
    of this period dips by 3 %): the dip is that of the design's double pole at ω_c/2 — for an ideal
    torque actuator ``2 ΔT/(J ω_c e)`` = 10.9 rpm — within 15 % (measured 12.3 rpm: the speed loop's
    sampling and the torque's one-period delay)."""
    sc = dtclab.load_scenario(
        None,
        {
            "machine.preset": "pmsm-2.2kW",
            "control.kind": "svm",
            "control.speed_control": "pi",
            "control.speed_bandwidth": 300.0,
            "operation.speed_rpm": 0.0,
            "operation.speed_ref_rpm": 1500.0,
            "operation.load_steps": [[0.4, 7.0]],
            "operation.duration": 0.7,
            "operation.settle": 0.3,
            "output.dt": 0.0,
        },
    )
    res = dtclab.simulate(sc)
    t = np.linspace(0.3, 0.7, 40001)
    n = res.speed_at(t) * 30.0 / math.pi
    dev = np.max(np.abs(n - 1500.0))
    assert dev <= 15.0, dev
    dip = 1500.0 - np.min(n[t > 0.4])
    ideal = 2.0 * 7.0 / (IPM.J * 300.0 * math.e) * 30.0 / math.pi
    assert dip == pytest.approx(ideal, rel=0.15), (dip, ideal)
    assert res.metrics["valid"], res.metrics["invalid_reason"]
    # it started from standstill and got there: below 1 % of the reference before 0.17 s, not before 0.1 s
    early = res.speed_at(np.linspace(0.0, 0.1, 101)) * 30.0 / math.pi
    assert early[0] < 1.0 and np.all(early < 1485.0)


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_the_surface_pm_variant_runs_every_kind(kind):
    """``dataclasses.replace(p, Lq=p.Ld)`` as a custom machine (``machine.Lq``): every kind holds the
    torque within 2 % (the hysteresis controllers 10 %) on the machine without saliency, and within
    the measured bounds."""
    overrides, issue_bound, _ = KINDS[kind]
    spm = dataclasses.replace(IPM, Lq=IPM.Ld)
    res = dtclab.simulate(dtclab.load_scenario(None, {**AT_750, **overrides, "machine.Lq": spm.Lq}))
    assert res.plant.surface and res.plant.Lq == IPM.Ld
    err = abs(res.metrics["torque_mean"] / 7.0 - 1.0)
    assert err <= max(issue_bound, 0.02) and err <= SURFACE_VARIANT_BOUNDS[kind], (kind, err)
    assert res.metrics["valid"], res.metrics["invalid_reason"]


#: Each kind's overrides and its bound on the mean torque (relative to T*), about 5× what was measured:
#: svm 4.0e-6, MPTC 5.8e-4; the switching table's 4.26e-2 (its 9 N·m band's asymmetry) within 5 %.
SPM_KINDS = {
    "svm": ({"control.kind": "svm"}, 2e-5),
    "mptc": ({"control.kind": "mptc"}, 3e-3),
    # a band of 5 % of T_nom (the default 1 N·m is 0.6 % of this machine's 181 N·m)
    "conventional": ({"control.kind": "conventional", "control.delay": 0, "control.torque_band": 9.0}, 0.05),
}


@pytest.mark.parametrize("kind", sorted(SPM_KINDS))
def test_the_surface_pm_preset_runs(kind):
    """``spmsm-28.5kW`` (a surface PM whose no-load voltage exceeds its rated voltage) at 750 rpm and
    half its rated torque."""
    res = dtclab.simulate(
        dtclab.load_scenario(
            None,
            {
                "machine.preset": "spmsm-28.5kW",
                **SPM_KINDS[kind][0],
                "control.ts": 50e-6,
                "operation.speed_rpm": 750.0,
                "operation.torque_ref": 90.0,
                "operation.duration": 0.1,
                "operation.settle": 0.05,
                "output.dt": 0.0,
            },
        )
    )
    assert res.metrics["valid"], res.metrics["invalid_reason"]
    err = abs(res.metrics["torque_mean"] / 90.0 - 1.0)
    assert err <= SPM_KINDS[kind][1], (kind, err)
