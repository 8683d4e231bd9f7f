"""A controller compiled with numba, run by dtclab at compiled speed: finite-set MPTC.

An example of `dtclab.CompiledController` (the plain-Python version of the same controller is
`examples/mpc_python.py`; dtclab's built-in, with horizon N and a switching penalty, is
`control.kind = "mptc"`). The controller is one `@numba.njit` function with the arguments every
built-in controller takes, over a state record declared here; it uses dtclab's compiled building
blocks (the voltage-model flux estimator, the exact propagator) and sees only what a DSP sees.

Each period: estimate the flux at the sample, predict the model state to the start of the
applied period through the vector in flight (``delay = 1``), then try the seven vectors for one
period and keep the one of lowest ``((T* − T̂)/T_nom)² + λ_ψ ((ψ* − |ψ̂_s|)/ψ_nom)²``
(``λ_ψ = control.flux_weight``). The one-period transition matrix of the controller's model is
computed once per speed and kept in the state record.

    python examples/mpc_controller.py      # compares it with dtclab's built-in MPTC and conventional DTC
"""

from __future__ import annotations

import time

import numba
import numpy as np

import dtclab
from dtclab.control.estimators import estimate_flux, rotor_flux_from
from dtclab.model.inverter import vector_voltage
from dtclab.model.propagation import equilibrium_gain, modes, transition_from

#: The controller's memory. The first three fields are those dtclab's flux estimator works on.
MPC_STATE = np.dtype([
    ("started", np.int64), ("psi_hat", np.complex128), ("i_prev", np.complex128),
    ("ready", np.int64), ("omega_e", np.float64),  # speed the matrices below belong to [rad/s]
    ("phi", np.complex128, (4,)),  # e^{A Ts} of the controller's model
    ("force", np.complex128, (2,)),  # end fluxes per volt of a voltage held for Ts [Wb/V]
    ("u_flight", np.complex128),  # voltage of the plan in flight [V]
])


@numba.njit(cache=True)
def mpc_step(cp, cs, k, torque_ref, smp, vdc, omega_m, plan_prev, plan_cur, plan_out, log_row):
    """One period of FS-MPTC; ``cp`` is dtclab's ``ControlParams`` of the scenario."""
    m = cp.model
    i_s = smp.i_s[0]
    psi_s = estimate_flux(cp, cs, smp, vdc, plan_prev, plan_cur)
    psi_r = rotor_flux_from(m, psi_s, i_s)
    w = m.pp * omega_m
    if cs.ready == 0 or cs.omega_e != w:
        p = transition_from(m, modes(m, w), cp.ts)
        g = equilibrium_gain(m, w)
        for j in range(4):
            cs.phi[j] = p[j]
        cs.force[0] = (1.0 - p[0]) * g[0] - p[1] * g[1]
        cs.force[1] = -p[2] * g[0] + (1.0 - p[3]) * g[1]
        cs.omega_e = w
        cs.ready = 1
    if cp.delay == 1:  # through the vector in flight
        psi_s, psi_r = (cs.phi[0] * psi_s + cs.phi[1] * psi_r + cs.force[0] * cs.u_flight,
                        cs.phi[2] * psi_s + cs.phi[3] * psi_r + cs.force[1] * cs.u_flight)
    free_s = cs.phi[0] * psi_s + cs.phi[1] * psi_r
    free_r = cs.phi[2] * psi_s + cs.phi[3] * psi_r
    best = 0
    best_cost = np.inf
    for v in range(7):
        u = vector_voltage(v, vdc)
        ps = free_s + cs.force[0] * u
        pr = free_r + cs.force[1] * u
        e_t = (torque_ref - m.kt * (ps * np.conj(pr)).imag) / cp.torque_nom
        e_f = (cp.flux_ref - abs(ps)) / cp.flux_nom
        cost = e_t * e_t + cp.flux_weight * e_f * e_f
        if cost < best_cost:
            best = v
            best_cost = cost
    plan_out.vec[0] = best
    plan_out.dur[0] = cp.ts
    plan_out.n = 1
    cs.u_flight = vector_voltage(best, vdc)
    log_row.vector = best
    log_row.cost = best_cost


#: The controller, ready for ``dtclab.simulate(scenario, controller=COMPILED_MPC)``.
COMPILED_MPC = dtclab.CompiledController(step=mpc_step, state_dtype=MPC_STATE, plan_segments=1)


def main() -> None:
    sc = dtclab.load_scenario(None, {"operation.duration": 0.2, "operation.settle": 0.1, "output.dt": 0.0})
    runs = {"conventional DTC": lambda: dtclab.simulate(sc),
            "built-in MPTC (N = 1)": lambda: dtclab.simulate(sc.model_copy(
                update={"control": sc.control.model_copy(update={"kind": "mptc"})})),
            "compiled user MPC": lambda: dtclab.simulate(sc, controller=COMPILED_MPC)}
    for name, run in runs.items():
        m = run().metrics  # (compiles or loads the cache)
        per_period = np.inf
        for _ in range(5):  # best of five: the machine may be shared
            t0 = time.perf_counter()
            run()
            per_period = min(per_period, (time.perf_counter() - t0) / sc.n_periods)
        print(f"{name:22s} ripple factor {100 * m['ripple_factor']:5.1f} %  mean torque {m['torque_mean']:6.2f} N·m  "
              f"switching {m['switching_frequency_hz']:6.0f} Hz  {per_period * 1e6:5.2f} us per period (with metrics)")


if __name__ == "__main__":
    main()
