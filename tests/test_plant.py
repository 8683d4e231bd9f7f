"""The machine model against independent truth: solve_ivp, a peer simulator, energy, phasors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from reference_models import current_ode, magnetic_energy
from scipy.integrate import solve_ivp
from scipy.special import roots_legendre

import dtclab
from dtclab.model.inverter import state_voltage
from dtclab.model.machine import machine_preset, preset_names, rpm_to_rad_s
from dtclab.model.propagation import propagate, rotor_current, stator_current, torque

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize("name", preset_names())
def test_plant_matches_solve_ivp_on_random_voltages(name):
    params = machine_preset(name)
    rng = np.random.default_rng(7)
    n, dt = 60, 97e-6
    u = (rng.uniform(-1, 1, n) + 1j * rng.uniform(-1, 1, n)) * 300.0
    speed = 1100.0
    res = dtclab.simulate_voltage(name, u, dt, speed, psi_s0=0.3 - 0.2j, psi_r0=0.1j)
    omega_e = params.pp * rpm_to_rad_s(speed)
    # reference: currents integrated across each hold interval, tight tolerances
    Ls, Lr, Lm = params.Ls, params.Lr, params.Lm
    s = params.sigma
    psi_s, psi_r = 0.3 - 0.2j, 0.1j
    i_s = (psi_s - Lm / Lr * psi_r) / (s * Ls)
    i_r = (psi_r - Lm / Ls * psi_s) / (s * Lr)
    y = np.array([i_s.real, i_s.imag, i_r.real, i_r.imag])
    ref = [complex(y[0], y[1])]
    for k in range(n):
        sol = solve_ivp(current_ode(params, omega_e, u[k]), (0, dt), y, method="DOP853", rtol=1e-12, atol=1e-14)
        y = sol.y[:, -1]
        ref.append(complex(y[0], y[1]))
    ref = np.array(ref)
    err = np.max(np.abs(res.i_s - ref)) / np.max(np.abs(ref))
    assert err <= 1e-13, err  # measured ≤ 1.8e-14 (solve_ivp's rtol 1e-12)


@pytest.mark.parametrize(
    "fname, preset, speed, f, psi",
    [
        ("gem_kaboli2008_sin1300rpm.csv", "kaboli2008", 1300.0, 45.333333, 0.65),
        ("gem_shyu2010-0.37kW_sin1000rpm.csv", "shyu2010-0.37kW", 1000.0, 36.333333, 0.9),
    ],
)
def test_plant_matches_peer_simulator(fname, preset, speed, f, psi):
    """gym-electric-motor trajectories (dopri5, rtol 1e-11), stored with 7 significant digits."""
    d = np.loadtxt(DATA / fname, delimiter=",", skiprows=1)
    U = 2 * math.pi * f * psi
    dt = 1e-6
    n = int(round(d[-1, 0] / dt))
    t_mid = (np.arange(n) + 0.5) * dt
    res = dtclab.simulate_voltage(preset, U * np.exp(1j * 2 * math.pi * f * t_mid), dt, speed)
    idx = np.round(d[:, 0] / dt).astype(int)
    i_ref = d[:, 3] + 1j * d[:, 4]
    psi_ref = d[:, 5] + 1j * d[:, 6]
    # measured ≤ 6.5e-7 of the peak: the data's 7 significant digits
    for ours, theirs in ((res.i_s[idx], i_ref), (res.psi_s[idx], psi_ref), (res.torque[idx], d[:, 7])):
        assert np.max(np.abs(ours - theirs)) <= 2e-6 * np.max(np.abs(theirs))


def _segment_integrals(params, omega_e, psi_s, psi_r, u, h, nodes, weights):
    """∫ of input power, copper losses, mechanical power over one interval (Gauss–Legendre)."""
    m = params.model()
    omega_m = omega_e / params.pp
    p_in = p_cu = p_mech = 0.0
    for x, w in zip(nodes, weights):
        tau = 0.5 * h * (x + 1.0)
        ps, pr = propagate(m, omega_e, psi_s, psi_r, u, tau)
        i_s = stator_current(m, ps, pr)
        i_r = rotor_current(m, ps, pr)
        p_in += w * 1.5 * (u * np.conj(i_s)).real
        p_cu += w * 1.5 * (params.Rs * abs(i_s) ** 2 + params.Rr * abs(i_r) ** 2)
        p_mech += w * torque(m, ps, pr) * omega_m
    return 0.5 * h * p_in, 0.5 * h * p_cu, 0.5 * h * p_mech


@pytest.mark.parametrize("name", preset_names())
def test_energy_balance_over_random_switching(name):
    """Electrical input = copper losses + mechanical output + change of magnetic energy."""
    params = machine_preset(name)
    rng = np.random.default_rng(3)
    n, dt, vdc = 400, 61e-6, 311.0
    states = rng.integers(0, 8, n)
    u = np.array([state_voltage(int(s), vdc) for s in states])
    speed = 900.0
    res = dtclab.simulate_voltage(name, u, dt, speed)
    omega_e = params.pp * rpm_to_rad_s(speed)
    nodes, weights = roots_legendre(10)
    e_in = e_cu = e_mech = 0.0
    for k in range(n):
        a, b, c = _segment_integrals(params, omega_e, res.psi_s[k], res.psi_r[k], u[k], dt, nodes, weights)
        e_in += a
        e_cu += b
        e_mech += c
    d_mag = magnetic_energy(params, res.psi_s[-1], res.psi_r[-1]) - magnetic_energy(params, 0j, 0j)
    residual = e_in - e_cu - e_mech - d_mag
    scale = abs(e_in) + abs(e_cu) + abs(e_mech) + abs(d_mag)
    assert abs(residual) <= 2e-13 * scale, residual / scale  # rounding: measured ≤ 3.0e-14


@pytest.mark.parametrize("name", preset_names())
def test_sinusoidal_steady_state_matches_phasor_solution(name):
    """After the transient, torque and current equal the T-equivalent circuit's phasor solution."""
    params = machine_preset(name)
    f1, speed, U = 43.0, 1200.0, 150.0
    w1 = 2 * math.pi * f1
    omega_e = params.pp * rpm_to_rad_s(speed)
    slip = (w1 - omega_e) / w1
    # phasor solution, peak-value phasors (amplitude-invariant space vectors)
    zs = params.Rs + 1j * w1 * (params.Ls - params.Lm)
    zm = 1j * w1 * params.Lm
    zr = params.Rr / slip + 1j * w1 * (params.Lr - params.Lm)
    i_s = U / (zs + zm * zr / (zm + zr))
    i_r = -i_s * zm / (zm + zr)
    t_ref = 1.5 * abs(i_r) ** 2 * params.Rr / slip * params.pp / w1
    dt = 2e-6
    n = int(1.5 / dt)
    t_mid = (np.arange(n) + 0.5) * dt
    res = dtclab.simulate_voltage(name, U * np.exp(1j * w1 * t_mid), dt, speed)
    tail = slice(-2000, None)
    # measured ≤ 4.6e-9 (torque; the hold's (ω₁dt)²/24 is 1.2e-8) and ≤ 6.4e-8 (|i_s|, which also
    # carries the current's ripple within each hold) of the phasor values
    assert np.max(np.abs(res.torque[tail] - t_ref)) <= 2e-8 * abs(t_ref)
    assert np.max(np.abs(np.abs(res.i_s[tail]) - abs(i_s))) <= 3e-7 * abs(i_s)


def test_simulate_voltage_rejects_bad_input():
    with pytest.raises(dtclab.DtclabInputError, match="dt"):
        dtclab.simulate_voltage("kaboli2008", [1.0], -1.0, 100.0)
    with pytest.raises(dtclab.DtclabInputError, match="machine.preset"):
        dtclab.simulate_voltage("nope", [1.0], 1e-6, 100.0)
    with pytest.raises(dtclab.DtclabInputError, match="u"):
        dtclab.simulate_voltage("kaboli2008", [np.nan], 1e-6, 100.0)
    with pytest.raises(dtclab.DtclabInputError, match="speed_rpm"):
        dtclab.simulate_voltage("kaboli2008", [1.0], 1e-6, float("inf"))


def test_machine_validation_names_field():
    with pytest.raises(dtclab.DtclabInputError, match="machine.Lm"):
        dtclab.MachineParams(Rs=1, Rr=1, Ls=0.1, Lr=0.1, Lm=0.2)
    with pytest.raises(dtclab.DtclabInputError, match="machine.Rs"):
        dtclab.MachineParams(Rs=-1, Rr=1, Ls=0.1, Lr=0.1, Lm=0.05)
    with pytest.raises(dtclab.DtclabInputError, match="machine.pp"):
        dtclab.MachineParams(Rs=1, Rr=1, Ls=0.1, Lr=0.1, Lm=0.05, pp=0)


def test_transition_exact_with_coincident_eigenvalues():
    """Cayley–Hamilton form stays exact when the two eigenvalues coincide (a11 = a22, ω = 2√(a12 a21))."""
    params = dtclab.MachineParams(Rs=1.0, Rr=1.0, Ls=0.1, Lr=0.1, Lm=0.09)
    m = params.model()
    omega_e = 2 * math.sqrt(m.a12 * m.a21)
    from scipy.linalg import expm

    from dtclab.model.propagation import transition

    A = np.array([[m.a11, m.a12], [m.a21, m.a22 + 1j * omega_e]])
    ev = np.linalg.eigvals(A)
    # a double eigenvalue: eigvals resolves it to ~√eps (measured 2.6e-8)
    assert abs(ev[0] - ev[1]) < 1e-7 * abs(ev[0])
    for dt in (1e-5, 1e-3, 0.05):
        p = np.array(transition(m, omega_e, dt))[:4].reshape(2, 2)
        ref = expm(A * dt)
        # rounding: measured ≤ 1.1e-15 of the largest entry
        assert np.abs(p - ref).max() <= 1e-14 * np.abs(ref).max(), dt


@pytest.mark.parametrize("preset", dtclab.preset_names())
def test_transition_matches_expm_on_both_sides_of_its_series_switch(preset):
    """Φ = e^{A dt} against scipy's expm, for intervals from 0 to 1 s and across the |d·dt| = 0.05
    switch between the series and the two-exponential evaluation, forwards and backwards."""
    from scipy.linalg import expm

    from dtclab.model.propagation import modes, transition

    m = dtclab.machine_preset(preset).model()
    for omega_e in (-2000.0, -314.0, 0.0, 50.0, 314.0, 3000.0):
        A = np.array([[m.a11, m.a12], [m.a21, m.a22 + 1j * omega_e]])
        d = abs(modes(m, omega_e)[2])
        switch = 0.05 / d
        for dt in (0.0, 1e-9, 1e-6, 37e-6, 133e-6, switch * (1 - 1e-9), switch * (1 + 1e-9), 2e-3, 0.1, 1.0):
            ref = expm(A * dt)
            p = np.array(transition(m, omega_e, dt))[:4].reshape(2, 2)
            # (over a second, e^{λt} carries the rounding of λt ~ 1e3: relative 1e-13; measured ≤ 3.5e-13)
            assert np.abs(p - ref).max() <= 1e-12 * np.abs(ref).max(), (omega_e, dt)
