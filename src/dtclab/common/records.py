"""Record layouts shared by the engine, the built-in controllers and the results.

They are numpy structured dtypes so that the numba kernels can read and write named fields and the
results can be saved as they are.
"""

from __future__ import annotations

import numpy as np

#: Most segments a plan may have in one period (built-in controllers use at most 3: zero–active–zero).
MAX_PLAN_SEGMENTS = 8
#: Most sample instants per period.
MAX_SAMPLES = 4

# The compiled kernels pass records (rows of these arrays), not arrays, between per-period
# functions: numba reference-counts every array argument of a call (~20 ns each), records are free.

#: A switching plan: ``n`` segments ``(vec[j], dur[j])`` filling one period; vec 0 = a zero vector.
PLAN_DTYPE = np.dtype(
    [
        ("vec", np.int64, (MAX_PLAN_SEGMENTS,)),
        ("dur", np.float64, (MAX_PLAN_SEGMENTS,)),
        ("n", np.int64),
    ]
)

#: The samples of one period: instants after t_k, measured current, true flux (ideal sensor).
SAMPLES_DTYPE = np.dtype(
    [
        ("t", np.float64, (MAX_SAMPLES,)),
        ("n", np.int64),
        ("i_s", np.complex128, (MAX_SAMPLES,)),
        ("psi_true", np.complex128, (MAX_SAMPLES,)),
        ("omega_m", np.float64),  # measured mechanical speed at the first sample [rad/s]
    ]
)

#: One constant-voltage piece of the exact solution: the state at its start and what held on it.
SEGMENT_DTYPE = np.dtype(
    [
        ("t", np.float64),  # start time [s]
        ("dt", np.float64),  # duration [s]
        ("state", np.int64),  # commanded switching state 0…7 (4·Sa + 2·Sb + Sc)
        ("vdc", np.float64),  # DC-link voltage [V]
        ("omega_e", np.float64),  # electrical rotor speed used on the segment [rad/s]
        ("u", np.complex128),  # stator voltage actually applied [V]: the state's, or with dead time and drops
        ("psi_s", np.complex128),  # stator flux at the start [Wb]
        ("psi_r", np.complex128),  # rotor flux at the start [Wb]
    ]
)

#: What a controller decided in one period and what it saw (Kaboli Figs. 7–8, Shyu Figs. 5, 9).
LOG_DTYPE = np.dtype(
    [
        ("t", np.float64),  # decision instant: last sample of the period [s]
        ("t_apply", np.float64),  # start of the period the decision applies to [s]
        ("torque_ref", np.float64),  # T* seen [N·m]
        ("torque_est", np.float64),  # estimated torque at the first sample [N·m]
        ("flux_est", np.float64),  # |estimated stator flux| at the first sample [Wb]
        ("torque_ctl", np.float64),  # torque the decision used (estimated or predicted) [N·m]
        ("flux_ctl", np.float64),  # flux magnitude the decision used [Wb]
        ("torque_cmp", np.int64),  # torque comparator output (1 up, 0 down/hold, -1 reverse)
        ("flux_cmp", np.int64),  # flux comparator output (1 up, 0 down)
        ("sector", np.int64),  # sector 1…6 of the flux used
        ("vector", np.int64),  # active vector chosen 1…6, or 0 for a zero vector only
        ("on_time", np.float64),  # on-time of the active vector [s]
        ("slope_active", np.float64),  # duty-ratio DTC: torque slope S1 under the active vector [N·m/s]
        ("slope_zero", np.float64),  # duty-ratio DTC: torque slope S0 under a zero vector [N·m/s]
        ("saturated", np.int64),  # duty-ratio DTC: 1 when the on-time was clipped to [0, Ts]
        ("i_meas", np.complex128),  # stator current at the first sample [A]
        ("i_pred", np.complex128),  # current the decision used (predicted for t_apply) [A]
    ]
)

#: Internal state of the built-in controllers (one record; fields unused by a kind stay zero).
CONTROLLER_STATE_DTYPE = np.dtype(
    [
        ("started", np.int64),  # 0 until the first sample
        ("psi_hat", np.complex128),  # estimated stator flux at the last first-sample instant [Wb]
        ("i_prev", np.complex128),  # current at the previous first-sample instant [A]
        ("torque_cmp", np.int64),
        ("flux_cmp", np.int64),
        ("cmd_state", np.int64),  # dead-time compensation: commanded state at the start of the last plan walked
        ("cmd_walked", np.int64),  # 0 until the first plan has been walked
    ]
)

#: Plant state carried between periods by the engine.
PLANT_STATE_DTYPE = np.dtype(
    [
        ("psi_s", np.complex128),
        ("psi_r", np.complex128),
        ("omega_m", np.float64),  # mechanical speed [rad/s]
        ("switch_state", np.int64),  # commanded switching state in force
        ("n_segments", np.int64),
        # the inverter's non-idealities (model.converter), per leg a, b, c
        ("blank_end", np.float64, (3,)),  # end of the leg's blanking, offset from the period start [s]
        ("blank_q", np.float64, (3,)),  # the leg's state while blanked: 0, 1/2 or 1
        ("sign", np.float64, (3,)),  # phase-current signs taken at the last inverter event
    ]
)
