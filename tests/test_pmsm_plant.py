"""The PMSM plant against independent truth: a peer simulator (motulator 0.18), an own stationary-
frame ``solve_ivp`` model, the matrix exponential, an energy balance derived with sympy."""

from __future__ import annotations

import cmath
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from pmsm_reference import current, field_energy, trajectory
from scipy.linalg import expm
from scipy.special import roots_legendre

import dtclab
from dtclab.model import pmsm_propagation as pmp
from dtclab.model import propagation
from dtclab.model.inverter import state_voltage
from dtclab.model.machine import ElectricalModel, rpm_to_rad_s
from dtclab.model.pmsm import PMSMParams, pmsm_preset, pmsm_preset_names

DATA = Path(__file__).parent / "data"
IPM = pmsm_preset("pmsm-2.2kW")
#: Machines that exercise every branch: interior (L_d < L_q), its surface-PM variant, the surface
#: preset, and a flux-intensifying one (L_d > L_q).
MACHINES = {
    "pmsm-2.2kW": IPM,
    "pmsm-2.2kW, Lq = Ld": dataclasses.replace(IPM, Lq=IPM.Ld),
    "spmsm-28.5kW": pmsm_preset("spmsm-28.5kW"),
    "Ld > Lq": dataclasses.replace(IPM, Ld=0.06, Lq=0.03),
}


def _half_unit(text: str) -> float:
    """Half a unit in the last printed digit of a number written with up to 7 significant digits."""
    x = float(text)
    if x == 0.0:
        return 0.0
    digits = len(text.split("e")[0].replace("-", "").replace(".", "").lstrip("0"))
    return 0.5 * 10.0 ** (math.floor(math.log10(abs(x))) - digits + 1)


def test_open_loop_matches_motulator_to_its_rounding():
    """motulator 0.18's SynchronousMachine (DOP853, rtol 1e-11), stored with 7 significant digits:
    every value within half a unit of its last printed digit (plus 1e-10 of the peak for the peer's
    solver), i.e. within 1e-6 of each signal's peak (the issue asks 1e-5)."""
    path = DATA / "motulator_pmsm2.2kW_inv750rpm.csv"
    lines = path.read_text().split("\n")[1:]
    raw = [ln.split(",") for ln in lines if ln]
    d = np.array([[float(x) for x in r] for r in raw])
    seq = [1, 2, 0, 3, 4, 0, 5, 6, 0]
    holds = np.array([0j if k == 0 else 2 / 3 * 540.0 * cmath.exp(1j * (k - 1) * math.pi / 3) for k in seq * 56])
    u = np.repeat(holds[:500], 10)  # the 100 µs holds, evaluated on the file's 10 µs grid
    res = dtclab.simulate_voltage("pmsm-2.2kW", u, 1e-5, 750.0)
    assert np.allclose(res.t, d[:, 0], rtol=0, atol=1e-16)  # rounding: measured 6.9e-18 s
    assert np.max(np.abs(u - (d[:-1, 1] + 1j * d[:-1, 2]))) <= 1e-4  # the file's voltages are these
    ours = {3: res.i_s.real, 4: res.i_s.imag, 5: res.psi_s.real, 6: res.psi_s.imag, 7: res.torque}
    peaks = {3: np.abs(d[:, 3] + 1j * d[:, 4]).max(), 5: np.abs(d[:, 5] + 1j * d[:, 6]).max(), 7: np.abs(d[:, 7]).max()}
    peaks[4], peaks[6] = peaks[3], peaks[5]
    assert peaks[3] > 19.0  # the near-short-circuit current the README describes
    for col, value in ours.items():
        err = np.abs(value - d[:, col])
        bound = np.array([_half_unit(r[col]) for r in raw]) * (1 + 1e-6) + 1e-10 * peaks[col]
        assert np.all(err <= bound), (col, np.max(err / bound))
        assert np.max(err) <= 1e-6 * peaks[col], (col, np.max(err) / peaks[col])


@pytest.mark.parametrize("label", MACHINES)
@pytest.mark.parametrize("speed", [750.0, -1300.0, 0.0, 20.0])
def test_open_loop_matches_solve_ivp_of_the_stationary_frame_model(label, speed):
    """Random voltages, a random start (flux and rotor angle): the closed form against an own
    stationary-frame integration with the rotor-angle-dependent inductance matrix (rtol 1e-12).
    20 rpm puts the 2.2 kW machine below ω = Rs|b| (real eigenvalues: the cosh branch)."""
    p = MACHINES[label]
    rng = np.random.default_rng(11)
    n, dt = 40, 83e-6
    u = (rng.uniform(-1, 1, n) + 1j * rng.uniform(-1, 1, n)) * 300.0
    theta0 = rng.uniform(-math.pi, math.pi)
    psi0 = p.psi_f * cmath.exp(1j * theta0) + complex(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1))
    res = dtclab.simulate_voltage(p, u, dt, speed, psi_s0=psi0, theta0=theta0)
    omega_e = p.pp * rpm_to_rad_s(speed)
    ref = trajectory(p, omega_e, theta0, psi0, u, dt)
    i_ref = np.array([current(p, x, theta0 + omega_e * k * dt) for k, x in enumerate(ref)])
    # measured: ≤ 2.1e-14 (flux), ≤ 5.1e-14 (current) of the peak
    assert np.max(np.abs(res.psi_s - ref)) <= 2e-13 * np.max(np.abs(ref))
    assert np.max(np.abs(res.i_s - i_ref)) <= 5e-13 * np.max(np.abs(i_ref))
    # the reported rotor angle is that of the magnet's flux vector the kernel rotated segment by segment
    # (rounding: measured 2.8e-15 of ψ_f, 40 rotations of a unit vector)
    assert np.max(np.abs(res.psi_r - p.psi_f * np.exp(1j * res.theta))) <= 3e-14 * p.psi_f


@pytest.mark.parametrize(
    "omega_e",
    [0.0, 5.0, 14.7058, 14.70588235, 14.705882352941176, 14.72, 40.0, 235.6, -3000.0],
)
@pytest.mark.parametrize("dt", [1e-7, 1e-5, 133e-6, 3e-3, 0.5, 40.0])
def test_homogeneous_part_is_the_matrix_exponential(omega_e, dt):
    """``e^{At}`` of the rotor-frame matrix on every branch: the series near ``ω = Rs|b|``
    (= 14.7059 rad/s for the 2.2 kW machine), cosh below, cos above, long intervals (measured: ≤ 6.2e-15)."""
    m = IPM.model()
    a = np.array([[-IPM.Rs / IPM.Ld, omega_e], [-omega_e, -IPM.Rs / IPM.Lq]])
    ref = expm(a * dt)
    sc = pmp.speed_constants(m, omega_e)
    phi = pmp.transition(m, sc, dt)
    r, phi2r = phi[3], phi[4] * IPM.psi_f**2  # the rotation and φ₂r (module docstring)
    for z in (1.0 + 0j, 1j, 0.3 - 0.7j):
        ours = (phi[0] * z + phi2r * z.conjugate()) / r  # the operator itself, without the rotation
        x = ref @ np.array([z.real, z.imag])
        assert abs(ours - complex(x[0], x[1])) <= 2e-14 * max(1.0, np.abs(ref).max())


@pytest.mark.parametrize("label", MACHINES)
@pytest.mark.parametrize("speed", [750.0, -2000.0, 0.0])
def test_transitions_compose(label, speed):
    """``compose(Φ(a), Φ(b)) = Φ(a + b)`` entry by entry, and composed steps equal the step of the
    whole interval (the closed form is a flow): what the quadrature nodes and the centred sequences
    of the closed loop need (their ``product`` for the induction machine)."""
    p = MACHINES[label]
    m = p.model()
    sc = pmp.speed_constants(m, p.pp * rpm_to_rad_s(speed))
    gain = pmp.equilibrium_gain(sc)
    for a, b in ((13e-6, 40e-6), (133e-6, 133e-6), (1e-7, 2e-3)):
        whole = pmp.transition(m, sc, a + b)
        both = pmp.compose(pmp.transition(m, sc, a), pmp.transition(m, sc, b), p.psi_f**2)
        # each entry on the scale of what it multiplies (ψ_s, ψ_m ~ ψ_f; ψ_m² ~ ψ_f²; u ~ 1e3 V per Wb/ms):
        # measured ≤ 7e-16 of it
        scale = [1.0, p.psi_f, 1.0, 1.0, 1.0 / p.psi_f**2, 1e-3 / p.psi_f**2, 1e-3]
        for x, y, s in zip(both, whole, scale):
            assert abs(x - y) <= 3e-15 * s, (x, y)
        x0, m0, u = 0.4 - 0.3j, p.psi_f * cmath.exp(0.9j), 300.0 * cmath.exp(2.0j)
        x1 = propagation.step(
            *propagation.step(x0, m0, u, pmp.transition(m, sc, a), gain), u, pmp.transition(m, sc, b), gain
        )
        x2 = propagation.step(x0, m0, u, both, gain)
        # measured ≤ 3.9e-15 and 1.1e-16 of ψ_f
        assert abs(x1[0] - x2[0]) <= 1e-14 * p.psi_f and abs(x1[1] - x2[1]) <= 1e-15 * p.psi_f


def test_constant_voltage_reaches_the_equivalent_circuits_steady_state():
    """A voltage rotating with the rotor, ``U e^{jθ}`` (held 1 µs each, sampled mid-interval), drives
    the machine to the dq steady state ``U = Rs i + jω ψ`` — solved here as a 2×2 real system."""
    p = IPM
    speed, U = 900.0, 150.0 * cmath.exp(0.4j)
    w = p.pp * rpm_to_rad_s(speed)
    # steady state in dq: 0 = U − Rs i − jω(ψ_f + L_d i_d + j L_q i_q)
    a = np.array([[p.Rs, -w * p.Lq], [w * p.Ld, p.Rs]])
    i_d, i_q = np.linalg.solve(a, [U.real, U.imag - w * p.psi_f])
    t_ref = 1.5 * p.pp * (p.psi_f * i_q + (p.Ld - p.Lq) * i_d * i_q)
    dt = 1e-6
    n = int(0.3 / dt)
    t_mid = (np.arange(n) + 0.5) * dt
    res = dtclab.simulate_voltage(p, U * np.exp(1j * w * t_mid), dt, speed)
    tail = slice(-1000, None)
    i_dq = res.i_s[tail] * np.exp(-1j * res.theta[tail])
    # the hold: over a hold the rotating voltage's mean is sinc(ω dt/2) ≈ 1 − (ω dt)²/24 of it, the
    # relative error the steady state carries (measured 3.3e-9 for both, the formula 3.3e-9); 3× that
    hold = 3.0 * (w * dt) ** 2 / 24.0
    assert np.max(np.abs(i_dq - complex(i_d, i_q))) <= hold * abs(complex(i_d, i_q))
    assert np.max(np.abs(res.torque[tail] - t_ref)) <= hold * abs(t_ref)


def test_field_energy_and_torque_from_the_co_energy():
    """sympy: with ``ψ = L(θ)i + ψ_f(cos θ, sin θ)`` in the stationary frame and the co-energy
    ``W' = (3/2)(½ iᵀL(θ)i + ψ_f (cos θ, sin θ)·i)``, the torque ``pp ∂W'/∂θ`` (at constant i) is
    ``1.5 pp Im(conj(ψ) i)``, and the field energy ``W = (3/2) ψ·i − W' = (3/4) iᵀL(θ)i`` closes the
    balance ``1.5 u·i = 1.5 Rs|i|² + dW/dt + T ω_m`` along the machine's equations."""
    th, ia, ib, ld, lq, pf, rs, w, pp, t = sp.symbols("theta i_a i_b L_d L_q psi_f R_s omega p_p t", real=True)
    rot = sp.Matrix([[sp.cos(th), -sp.sin(th)], [sp.sin(th), sp.cos(th)]])
    L = rot * sp.diag(ld, lq) * rot.T
    i = sp.Matrix([ia, ib])
    mag = pf * sp.Matrix([sp.cos(th), sp.sin(th)])
    psi = L * i + mag
    co = sp.Rational(3, 2) * ((i.T * L * i)[0] / 2 + (mag.T * i)[0])
    T = 1.5 * pp * (psi[0] * ib - psi[1] * ia)
    assert sp.simplify(pp * sp.diff(co, th) - T) == 0
    W = sp.Rational(3, 2) * (psi.T * i)[0] - co
    assert sp.simplify(W - sp.Rational(3, 4) * (i.T * L * i)[0]) == 0
    # along the dynamics: θ = ωt, i(t) arbitrary; u = Rs i + dψ/dt
    ia_t, ib_t = sp.Function("ia")(t), sp.Function("ib")(t)
    sub = {ia: ia_t, ib: ib_t, th: w * t}
    psi_t = psi.subs(sub)
    u = rs * sp.Matrix([ia_t, ib_t]) + psi_t.diff(t)
    p_in = sp.Rational(3, 2) * (u[0] * ia_t + u[1] * ib_t)
    p_cu = sp.Rational(3, 2) * rs * (ia_t**2 + ib_t**2)
    residual = p_in - p_cu - sp.diff(W.subs(sub), t) - T.subs(sub) * w / pp
    assert sp.simplify(sp.expand(residual)) == 0


def _segment_energies(p, omega_e, psi, psi_m, u, h, nodes, weights):
    """∫ input power, copper losses and mechanical power over one hold (Gauss–Legendre on the exact
    closed form at the nodes)."""
    m = p.model()
    e_in = e_cu = e_mech = 0.0
    for x, wt in zip(nodes, weights):
        ps, pm = propagation.propagate(m, omega_e, psi, psi_m, u, 0.5 * h * (x + 1.0))
        i = propagation.stator_current(m, ps, pm)
        e_in += wt * 1.5 * (u * i.conjugate()).real
        e_cu += wt * 1.5 * p.Rs * abs(i) ** 2
        e_mech += wt * propagation.torque(m, ps, pm) * omega_e / p.pp
    return 0.5 * h * e_in, 0.5 * h * e_cu, 0.5 * h * e_mech


@pytest.mark.parametrize("label", MACHINES)
def test_energy_balance_over_random_switching(label):
    """Electrical input = copper losses + mechanical output + change of the field energy."""
    p = MACHINES[label]
    rng = np.random.default_rng(5)
    n, dt = 300, 71e-6
    u = np.array([state_voltage(int(s), 540.0) for s in rng.integers(0, 8, n)])
    speed = 1100.0
    theta0 = 0.7
    res = dtclab.simulate_voltage(p, u, dt, speed, theta0=theta0)
    omega_e = p.pp * rpm_to_rad_s(speed)
    nodes, weights = roots_legendre(10)
    totals = np.zeros(3)
    for k in range(n):
        totals += _segment_energies(p, omega_e, res.psi_s[k], res.psi_r[k], u[k], dt, nodes, weights)
    e_in, e_cu, e_mech = totals
    d_w = field_energy(p, res.psi_s[-1], res.theta[-1]) - field_energy(p, res.psi_s[0], res.theta[0])
    residual = e_in - e_cu - e_mech - d_w
    scale = abs(e_in) + abs(e_cu) + abs(e_mech) + abs(d_w)
    assert abs(residual) <= 3e-14 * scale, residual / scale  # measured ≤ 3.4e-15


@pytest.mark.parametrize("speed", [750.0, -300.0, 0.0])
def test_surface_pmsm_is_the_induction_machine_kernel_with_a_lossless_rotor(speed):
    """With ``L_d = L_q = L`` the stationary-frame model is the induction machine's state space with
    the magnet's flux vector ``ψ_f e^{jθ}`` as the rotor flux: ``a11 = −Rs/L``, ``a12 = Rs/L``,
    ``a21 = a22 = 0`` (it only rotates), ``i_s = (ψ_s − ψ_m)/L``, ``k_T = 1.5 pp/L``: the induction
    machine's own kernels (Cayley–Hamilton) reproduce the PMSM kernel to rounding."""
    p = MACHINES["spmsm-28.5kW"]
    L = p.Ld
    im = ElectricalModel(
        a11=-p.Rs / L, a12=p.Rs / L, a21=0.0, a22=0.0, cs_s=1 / L, cs_r=-1 / L, cr_s=0.0, cr_r=0.0,
        kt=1.5 * p.pp / L, pp=float(p.pp), Rs=p.Rs, Rr=0.0,
    )  # fmt: skip
    rng = np.random.default_rng(2)
    omega_e = p.pp * rpm_to_rad_s(speed)
    m = p.model()
    psi, pm = p.psi_f * cmath.exp(0.3j) + 0.05, p.psi_f * cmath.exp(0.3j)
    psi_im, psi_m = psi, pm
    for _ in range(50):
        u = complex(*rng.uniform(-200, 200, 2))
        dt = rng.uniform(1e-6, 2e-4)
        psi, pm = propagation.propagate(m, omega_e, psi, pm, u, dt)
        phi = propagation.transition(im, omega_e, dt)
        # the equilibrium of the IM form has ψ_r = 0 here (a22 + jω = 0 at standstill: a 0/0)
        g_s = -1.0 / im.a11
        psi_im, psi_m = propagation.step(psi_im, psi_m, u, phi, (g_s, 0.0))
        # rounding: measured ≤ 2.0e-14, 1.1e-15, 1.9e-14, 2.3e-14 of the scales (the bounds 10–13×)
        assert abs(psi_im - psi) <= 2e-13 * p.psi_f and abs(psi_m - pm) <= 1e-14 * p.psi_f
        i_im = propagation.stator_current(im, psi_im, psi_m)
        assert abs(i_im - propagation.stator_current(m, psi, pm)) <= 2e-13 * p.psi_f / L
        assert abs(propagation.torque(im, psi_im, psi_m) - propagation.torque(m, psi, pm)) <= 3e-13 * p.T_nom


def test_presets_are_frozen_validated_dataclasses():
    assert set(pmsm_preset_names()) == {"pmsm-2.2kW", "spmsm-28.5kW"}
    p = dtclab.machine_preset("pmsm-2.2kW")
    assert isinstance(p, PMSMParams)
    assert (p.Rs, p.Ld, p.Lq, p.psi_f, p.pp, p.J) == (3.6, 0.036, 0.051, 0.545, 3, 0.015)
    assert (p.T_nom, p.I_nom, p.V_nom, p.f_nom) == (14.0, 4.3, 370.0, 75.0)
    assert not p.surface and dataclasses.replace(p, Lq=p.Ld).surface
    assert dtclab.machine_preset("spmsm-28.5kW").surface
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.Rs = 1.0  # type: ignore[misc]
    assert p.speed_nom_rpm == pytest.approx(1500.0)
    assert "motulator" in dtclab.model.machine.preset_source("pmsm-2.2kW")
    assert "Modelica" in dtclab.model.machine.preset_source("spmsm-28.5kW")


@pytest.mark.parametrize(
    "change, key, fragment",
    [
        ({"Ld": 0.0}, "machine.Ld", "> 0"),
        ({"Lq": -1e-3}, "machine.Lq", "> 0"),
        ({"psi_f": math.nan}, "machine.psi_f", "finite"),
        ({"Rs": True}, "machine.Rs", "finite number > 0, got True"),
        ({"pp": 2.0}, "machine.pp", "integer >= 1"),
        ({"B": -0.1}, "machine.B", ">= 0"),
        ({"T_nom": 0.0}, "machine.T_nom", "> 0"),
        ({"J": math.inf}, "machine.J", "finite"),
    ],
)
def test_bad_parameters_give_one_line_errors_naming_the_key(change, key, fragment):
    with pytest.raises(dtclab.DtclabInputError) as err:
        dataclasses.replace(IPM, **change)
    assert err.value.key == key and fragment in err.value.message and "\n" not in str(err.value)


def test_scaled_copies_and_their_errors():
    q = IPM.scaled(Ld=2.0, psi_f=0.5)
    assert (q.Ld, q.psi_f, q.Lq) == (0.072, 0.2725, IPM.Lq)
    assert IPM.scaled(Rs=1.0) is IPM
    with pytest.raises(dtclab.DtclabInputError, match=r"scale\.Lm: unknown parameter; allowed: Rs, Ld, Lq, psi_f"):
        IPM.scaled(Lm=2.0)
    with pytest.raises(dtclab.DtclabInputError, match=r"scale\.Rs: must be a finite factor > 0"):
        IPM.scaled(Rs=0.0)


def test_simulate_voltage_pmsm_defaults_and_argument_errors():
    """ψ_s starts at the magnet's flux (zero current) and the d axis on α unless given."""
    res = dtclab.simulate_voltage("pmsm-2.2kW", [0.0], 1e-4, 0.0)
    assert res.psi_r[0] == IPM.psi_f and res.psi_s[0] == IPM.psi_f
    # zero current and torque, to the rounding of the stationary-frame form (1e-16 of ψ_f/L_d)
    assert abs(res.i_s[0]) <= 1e-14 and abs(res.torque[0]) <= 1e-14
    assert abs(res.i_s[1]) <= 1e-14  # at standstill with zero voltage nothing moves
    turned = dtclab.simulate_voltage("pmsm-2.2kW", [0.0], 1e-4, 0.0, theta0=1.0)
    assert turned.psi_s[0] == pytest.approx(IPM.psi_f * cmath.exp(1j), abs=1e-16)
    with pytest.raises(dtclab.DtclabInputError) as err:
        dtclab.simulate_voltage("pmsm-2.2kW", [0.0], 1e-4, 0.0, psi_r0=0.1)
    assert err.value.key == "psi_r0" and "must be 0" in err.value.message
    with pytest.raises(dtclab.DtclabInputError) as err:
        dtclab.simulate_voltage("kaboli2008", [0.0], 1e-4, 0.0, theta0=0.5)
    assert err.value.key == "theta0" and "must be 0" in err.value.message
    with pytest.raises(dtclab.DtclabInputError) as err:
        dtclab.simulate_voltage("pmsm-2.2kW", [0.0], 1e-4, 0.0, theta0=1e9)
    assert err.value.key == "theta0" and "<= 1e+06 [rad]" in err.value.message
    with pytest.raises(dtclab.DtclabInputError) as err:
        dtclab.machine_preset("pmsm-3kW")
    assert err.value.key == "machine.preset" and "pmsm-2.2kW, spmsm-28.5kW" in err.value.message
