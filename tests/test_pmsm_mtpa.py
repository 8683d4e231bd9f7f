"""MTPA of the PMSM against an independent numerical minimisation of the current at given torque."""

from __future__ import annotations

import dataclasses
import math

import pytest
import sympy as sp
from scipy.optimize import brentq, minimize_scalar

import dtclab
from dtclab.model.mtpa import mtpa
from dtclab.model.pmsm import pmsm_preset

IPM = pmsm_preset("pmsm-2.2kW")
MACHINES = {
    "pmsm-2.2kW": IPM,
    "strongly salient": dataclasses.replace(IPM, Ld=0.012, Lq=0.06, psi_f=0.2),
    "Ld > Lq": dataclasses.replace(IPM, Ld=0.06, Lq=0.03),
    "nearly surface": dataclasses.replace(IPM, Lq=IPM.Ld * (1 + 1e-9)),
    "surface": pmsm_preset("spmsm-28.5kW"),
}


def _objective(p):
    """|i|² along the curve of constant torque, parametrised by i_d (i_q = T/(k(ψ_f + Δ i_d))),
    and its derivative in i_d — built with sympy, independently of the quartic."""
    i_d, T = sp.symbols("i_d T", real=True)
    k = sp.Rational(3, 2) * p.pp
    i_q = T / (k * (p.psi_f + (p.Ld - p.Lq) * i_d))
    j = i_d**2 + i_q**2
    return sp.lambdify((i_d, T), j), sp.lambdify((i_d, T), sp.diff(j, i_d)), sp.lambdify((i_d, T), i_q)


@pytest.mark.parametrize("label", MACHINES)
@pytest.mark.parametrize("torque", [0.3, 7.0, 14.0, 20.0, 45.0, -11.0])
def test_mtpa_is_the_least_current_for_the_torque(label, torque):
    p = MACHINES[label]
    torque = torque * (p.T_nom / 14.0)  # the same share of rated torque on every machine
    j, dj, iq_of = _objective(p)
    delta = p.Ld - p.Lq
    # |i_d| <= |i| <= the current with i_d = 0; and the active flux keeps the magnet's sign
    i_q0 = abs(torque) / (1.5 * p.pp * p.psi_f)
    lo, hi = -i_q0, i_q0
    if delta < 0:
        hi = min(hi, 0.999 * p.psi_f / -delta)
    elif delta > 0:
        lo = max(lo, -0.999 * p.psi_f / delta)
    # a numerical minimisation of |i| (Brent), then the stationary point to full precision (brentq)
    res = minimize_scalar(lambda x: j(x, torque), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
    width = 1e-5 * i_q0
    i_d = brentq(lambda x: dj(x, torque), res.x - width, res.x + width, xtol=1e-300, rtol=8.9e-16, maxiter=500)
    i_ref = complex(i_d, iq_of(i_d, torque))
    assert abs(i_d - res.x) <= 1e-7 * abs(i_ref)  # Brent's minimiser agrees where |i| is flat (1.5e-8)
    got = mtpa(p, torque)
    # measured ≤ 6.7e-16 (current) and 2.2e-16 (flux) relative on every machine and torque
    assert abs(got.i_dq - i_ref) <= 5e-15 * abs(i_ref)
    assert got.current <= math.sqrt(res.fun) * (1 + 4e-15)  # rounding: measured excess 3.4e-16
    # the flux is |ψ| of the minimiser's current, from the dq flux equations
    psi_ref = abs(complex(p.psi_f + p.Ld * i_ref.real, p.Lq * i_ref.imag))
    assert abs(got.flux - psi_ref) <= 2e-15 * psi_ref
    t_back = 1.5 * p.pp * (p.psi_f * got.i_dq.imag + delta * got.i_dq.real * got.i_dq.imag)
    assert t_back == pytest.approx(torque, rel=4e-15, abs=0)  # rounding: measured 3.6e-16


def test_mtpa_of_the_surface_machine_is_zero_d_current():
    p = MACHINES["surface"]
    got = mtpa(p, 100.0)
    # rounding: measured 2.2e-16, the bound ~10 ulp
    assert got.i_dq.real == 0.0 and got.i_dq.imag == pytest.approx(100.0 / (1.5 * p.pp * p.psi_f), rel=2e-15, abs=0)
    assert mtpa(IPM, 0.0) == (0j, complex(IPM.psi_f), 0.0, IPM.psi_f)


def test_saliency_of_the_2kw_machine_saves_2_percent_at_20_nm():
    """The issue's remark: at 20 N·m (1.43× rated) MTPA saves about 2 % of current over i_d = 0,
    so the closed-loop MTPA test (phase 2) needs a tolerance below that."""
    got = mtpa(IPM, 20.0)
    i_q0 = 20.0 / (1.5 * IPM.pp * IPM.psi_f)
    saving = 1.0 - got.current / i_q0
    assert 0.015 < saving < 0.03, saving
    assert got.current / IPM.i_peak == pytest.approx(1.31, abs=0.01)  # the current limit must admit it


def test_mtpa_rejects_a_torque_that_is_not_a_number():
    with pytest.raises(dtclab.DtclabInputError, match="torque: must be a finite number"):
        mtpa(IPM, float("nan"))
    with pytest.raises(dtclab.DtclabInputError, match="torque"):
        mtpa(IPM, True)
