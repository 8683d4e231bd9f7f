"""The compiled period engine (docs/theory/timeline.md): plans, samples, delay, exact propagation.

Period k runs ``[t_k, t_{k+1})``, ``t_k = k·Ts``, and executes plan k. Its segments are split at
the scheduled sample instants, every piece is propagated exactly and recorded (start state, length,
switching state, speed), and the samples are handed to the controller:

* ``delay = 1`` (a DSP): the samples of period k produce plan k+1;
* ``delay = 0`` (ideal): the single sample at ``t_k`` produces plan k, applied at once.

With a real inverter (:mod:`dtclab.model.converter`: dead time, threshold voltage) segments are
also split at every inverter event — each command and each end of blanking — so the voltage is
constant on every piece and propagation stays exact; each segment records the commanded state
(commutation counts are those of the commands) and the voltage actually applied. Leg pulses shorter
than ``inverter.min_pulse`` are suppressed in the plan before the period runs
(:mod:`dtclab.model.pulses`). With the ideal inverter the engine takes its original fast path.

With a finite ``inverter.current_limit`` every period is tested for an over-current trip after it
ran (:mod:`dtclab.model.overcurrent`: a bound test of its start state, and where that cannot rule
a trip out, the search of its segments on their exact solution); a trip ends the recording at its
instant and the loop (:data:`TRIP`).

The recorded segments *are* the exact piecewise solution: dense output and metrics are evaluated
from them afterwards (:mod:`dtclab.engine.trajectory`), so the hot loop does nothing else. Per-period
functions take records, not arrays (see :mod:`dtclab.common.records`).
"""

from __future__ import annotations

import math

import numba

from ..control.dispatch import controller_step
from ..control.fieldweakening import flux_reference, limited_flux, voltage_limit
from ..control.speed import pmsm_torque_limit, speed_torque_ref, speed_torque_ref_limited
from ..model.converter import drop_bound, next_blank_end, pole_voltage, shift_blanking, start_blanking, take_signs
from ..model.inverter import plan_segment_end, resolve_state, state_voltage
from ..model.mechanics import advance_coupled
from ..model.mtpa import mtpa_flux
from ..model.overcurrent import OMEGA_CAP_FACTOR, PSI_CAP_FACTOR, period_safe, segment_trip, trip_check
from ..model.propagation import equilibrium_gain, magnitude, modes, stator_current, step, transition_from
from ..model.pulses import drop_short_pulses
from ..model.sensing import measure_current, measure_rotor
from .borrow import borrowed
from .bundles import Transitions


@numba.njit(cache=True, inline="always")
def _record(
    p, seg, t0: float, h: float, state: int, u: complex, vdc: float, omega_e: float, new_s: complex, new_r: complex
) -> None:
    """Append the segment ``[t0, t0 + h)`` that starts from the state in ``p``, and move ``p`` to its end."""
    r = seg[p.n_segments]
    r.t = t0
    r.dt = h
    r.state = state
    r.vdc = vdc
    r.omega_e = omega_e
    r.u = u
    r.psi_s = p.psi_s
    r.psi_r = p.psi_r
    p.n_segments += 1
    p.psi_s = new_s
    p.psi_r = new_r


@numba.njit(cache=True, inline="always")
def length_transition(m, tr, h: float, ts: float):
    """Φ(h) at the speed of the :class:`~dtclab.engine.bundles.Transitions` ``tr``: one of its
    matrices when ``h`` [s] is one of its lengths (Ts first), else evaluated."""
    if h == ts:
        return tr.phi_ts
    if h == tr.dead:
        return tr.phi_dead
    if h == tr.dead_rest:
        return tr.phi_dead_rest
    if h == tr.split:
        return tr.phi_split
    if h == tr.split_rest:
        return tr.phi_split_rest
    return transition_from(m, tr.modes, h)


@numba.njit(cache=True, inline="always")
def _advance(plant, p, seg, t0: float, h: float, state: int, u: complex, tr) -> None:
    """Propagate the plant state ``p`` over [t0, t0 + h) under the voltage ``u`` (commanded ``state``)
    and record the segment; ``tr`` the speed's :class:`~dtclab.engine.bundles.Transitions`. With
    mechanics, a load step staged in ``p`` (:func:`stage_loads`) inside the interval splits it at
    its exact time (one within 1e-6 Ts of an end acts at that end)."""
    mech = plant.mech
    if mech.enabled:
        _advance_shaft(plant.model, mech, p, seg, t0, h, state, u, plant.vdc, plant.ts)
        return
    new_s, new_r = step(p.psi_s, p.psi_r, u, length_transition(plant.model, tr, h, plant.ts), tr.gain)
    _record(p, seg, t0, h, state, u, plant.vdc, mech.pp * p.omega_m, new_s, new_r)


@numba.njit(cache=True)
def _advance_shaft(m, mech, p, seg, t0: float, h: float, state: int, u: complex, vdc: float, ts: float) -> None:
    """:func:`_advance` with mechanics (a call, not inlined: it keeps the compiled loop small): the
    interval split at the staged load steps inside it, each piece advanced with the shaft and recorded."""
    tol = 1e-6 * ts
    while True:
        i = p.load_i
        h1 = h
        if i < p.load_n and p.load_t[i] < t0 + h - tol:
            if p.load_t[i] <= t0 + tol:  # at the start: the new setting from here
                p.load = p.load_v[i]
                p.load_i = i + 1
                continue
            h1 = p.load_t[i] - t0  # inside: the piece before it, under the old setting
        new_s, new_r, w_end, omega_e = advance_coupled(m, mech, p.psi_s, p.psi_r, p.omega_m, u, h1, p.load)
        p.omega_m = w_end
        _record(p, seg, t0, h1, state, u, vdc, omega_e, new_s, new_r)
        if h1 == h:
            return
        t0 += h1
        h -= h1
        p.load = p.load_v[i]
        p.load_i = i + 1


@numba.njit(cache=True)
def stage_loads(p, times, settings, t_end: float, ts: float) -> None:
    """Stage in ``p`` the load steps ``(times [s], settings [N·m])`` of the schedule that act before
    ``t_end`` [s] (the end of the period about to run; at most
    :data:`~dtclab.common.records.MAX_LOAD_STEPS`, a limit the scenario checks), for
    :func:`_advance`. One within 1e-6 Ts of ``t_end`` acts at the next period's start."""
    n = 0
    i = p.load_next
    while i < times.shape[0] and times[i] < t_end - 1e-6 * ts and n < p.load_t.shape[0]:
        p.load_t[n] = times[i]
        p.load_v[n] = settings[i]
        n += 1
        i += 1
    p.load_next = i
    p.load_n = n
    p.load_i = 0


#: The shaft has run away beyond this speed [rad/s]: the largest ``operation.speed_rpm`` a scenario
#: may give (1e5 rpm). A run stops there (:func:`plant_state_ok`).
RUNAWAY_SPEED = 1e5 * 2.0 * math.pi / 60.0


@numba.njit(cache=True, inline="always")
def plant_state_ok(p) -> bool:
    """False once the plant state is not finite (NaN compares false) or the speed is beyond
    :data:`RUNAWAY_SPEED`: the run has diverged."""
    x = (
        p.psi_s.real * p.psi_s.real
        + p.psi_s.imag * p.psi_s.imag
        + p.psi_r.real * p.psi_r.real
        + p.psi_r.imag * p.psi_r.imag
    )
    return x < math.inf and abs(p.omega_m) <= RUNAWAY_SPEED


@numba.njit(cache=True, inline="always")
def take_sample(m, sens, p, smp, j: int) -> None:
    """Sample j of the period: the measured current, (for the ideal estimator) the true flux, a
    PMSM's rotor position (the encoder, :func:`~dtclab.model.sensing.measure_rotor`), and with the
    first sample the speed."""
    smp.i_s[j] = measure_current(sens, stator_current(m, p.psi_s, p.psi_r))
    smp.psi_true[j] = p.psi_s
    if m.kind != 0.0:
        smp.rho[j] = measure_rotor(sens, smp, p.psi_r, m.psi_f)
    if j == 0:
        smp.omega_m = p.omega_m


@numba.njit(cache=True, inline="always")
def _ideal_segment(k: int, plant, smp, p, seg, t_in: float, t_end: float, j: int, state: int, tr):
    """One plan segment ``[t_in, t_end)`` with an ideal inverter, split at the sample instants only.
    Returns the new ``(t_in, j)`` (time reached, next sample)."""
    t_k = k * plant.ts
    ns = smp.n
    p.switch_state = state
    u = state_voltage(state, plant.vdc)
    while j < ns and smp.t[j] < t_end:
        if smp.t[j] > t_in:
            _advance(plant, p, seg, t_k + t_in, smp.t[j] - t_in, state, u, tr)
            t_in = smp.t[j]
        take_sample(plant.model, plant.sens, p, smp, j)
        j += 1
    if t_end > t_in:
        _advance(plant, p, seg, t_k + t_in, t_end - t_in, state, u, tr)
        t_in = t_end
    return t_in, j


@numba.njit(cache=True, inline="always")
def _event_segment(k: int, plant, smp, p, seg, t_in: float, t_end: float, j: int, state: int, tr):
    """One plan segment ``[t_in, t_end)`` with dead time and threshold voltage
    (:mod:`dtclab.model.converter`), split at every inverter event and sample instant.

    The command at ``t_in`` is an inverter event: the current signs are taken and the legs it
    changes are blanked (not at t = 0); every end of blanking is another (signs taken again).
    Between two events every pole voltage is constant. Blanking ends are offsets from the period
    start and may lie beyond it (carried into the next period). Returns the new ``(t_in, j)``.
    """
    m = plant.model
    inv = plant.inv
    t_k = k * plant.ts
    ns = smp.n
    take_signs(p, stator_current(m, p.psi_s, p.psi_r))
    if inv.dead_time > 0.0 and p.n_segments > 0:  # nothing is blanked at t = 0
        start_blanking(p, inv.dead_time, p.switch_state, state, t_in)
    p.switch_state = state
    while t_in < t_end:
        t_next = t_end
        t_blank = next_blank_end(p, t_in)
        if t_blank < t_next:
            t_next = t_blank
        if j < ns and smp.t[j] < t_next:
            t_next = smp.t[j]
        if t_next > t_in:
            u = pole_voltage(p, inv, plant.vdc, t_in)
            _advance(plant, p, seg, t_k + t_in, t_next - t_in, state, u, tr)
            t_in = t_next
        if t_blank == t_in:  # an end of blanking: an inverter event
            take_signs(p, stator_current(m, p.psi_s, p.psi_r))
        while j < ns and smp.t[j] <= t_in:
            take_sample(m, plant.sens, p, smp, j)
            j += 1
    return t_in, j


@numba.njit(cache=True, inline="always")
def execute_period(k: int, plant, smp, plan, p, seg, tr) -> None:
    """Apply ``plan`` over ``[t_k, t_{k+1})``, taking the scheduled samples when ``plant.delay = 1``.

    Parameters
    ----------
    k : int
        Period index.
    plant : Plant
        The drive (:class:`~dtclab.engine.bundles.Plant`); with ``delay = 0`` the samples were
        taken at t_k before the plan was made, and none are taken here.
    smp, plan, p : records
        Samples (written), the plan of period k (rewritten when ``inv.min_pulse`` drops a
        command), the plant state (advanced).
    seg : ndarray (SEGMENT_DTYPE)
        Segment recording, appended to.
    tr : Transitions
        Transition matrices, equilibrium gain and modes at constant speed (:func:`transitions`).
    """
    inv = plant.inv
    ts = plant.ts
    if inv.min_pulse > 0.0:
        drop_short_pulses(plan, ts, inv.min_pulse, p.switch_state)
    j = smp.n if plant.delay == 0 else 0
    t_in = 0.0
    for s in range(plan.n):
        t_end = plan_segment_end(plan, s, t_in, ts)
        if t_end <= t_in:
            continue  # an empty segment applies nothing and must not steer the zero-vector choice
        state = resolve_state(plan.vec[s], p.switch_state)
        if inv.events == 0:
            t_in, j = _ideal_segment(k, plant, smp, p, seg, t_in, t_end, j, state, tr)
        else:
            t_in, j = _event_segment(k, plant, smp, p, seg, t_in, t_end, j, state, tr)
    if inv.events != 0:
        shift_blanking(p, ts)


@numba.njit(cache=True)
def transitions(plant, omega_m: float, split: float = -1.0) -> Transitions:
    """The :class:`~dtclab.engine.bundles.Transitions` of a run at the constant speed ``omega_m``
    [rad/s]: Φ(Ts), the equilibrium gain and the modes of ``e^{At}``; the two pieces of a period
    whose command changes at its start (hysteresis DTC with dead time: t_d and Ts − t_d); the two
    pieces of a period split at a sample offset ``split`` [s] (a second sample, as the predictive
    controller takes); lengths −1 where there are none."""
    m = plant.model
    inv = plant.inv
    ts = plant.ts
    omega_e = plant.mech.pp * omega_m
    md = modes(m, omega_e)
    phi_ts = transition_from(m, md, ts)
    gain = equilibrium_gain(m, omega_e)
    phi0 = transition_from(m, md, 0.0)
    td = inv.dead_time
    dead = (-1.0, phi0, -1.0, phi0)
    if inv.events != 0 and 0.0 < td < ts:
        dead = (td, transition_from(m, md, td), ts - td, transition_from(m, md, ts - td))
    two = (-1.0, phi0, -1.0, phi0)
    if 0.0 < split < ts:
        two = (split, transition_from(m, md, split), ts - split, transition_from(m, md, ts - split))
    return Transitions(phi_ts, gain, md, dead[0], dead[1], dead[2], dead[3], two[0], two[1], two[2], two[3])


@numba.njit(cache=True, inline="always")
def _plan_fault(plan, ts: float, width: int) -> int:
    """0 if a compiled user controller's plan is valid, else a code for what is wrong with it:
    1 segment count outside 1…width, 2 a vector index outside 0…6 (0: a zero vector), 3 a duration negative or not
    finite, 4 durations that do not sum to ts."""
    n = plan.n
    if n < 1 or n > width:
        return 1
    total = 0.0
    for j in range(n):
        if plan.vec[j] < 0 or plan.vec[j] > 6:
            return 2
        d = plan.dur[j]
        if not (d >= 0.0 and d <= ts):
            return 3
        total += d
    if abs(total - ts) > 1e-9 * ts:
        return 4
    return 0


#: Fault code of :func:`_periods` for a shaft that ran away (codes 1–4: :func:`_plan_fault`).
RUNAWAY = 5
#: Code of :func:`_periods` for an over-current trip: the run ended inside period k, at the instant
#: in the plant-state record (``trip_t``, ``trip_phase``, ``trip_i``; :func:`check_trip`).
TRIP = 6
#: The least electrical-speed cap [rad/s] of a mechanical run's trip test (one from standstill).
_OMEGA_CAP_MIN = 10.0


@numba.njit(cache=True)
def trip_constants(plant, omega_m: float, psi_r: float, flux_ref: float):
    """The per-period over-current test of a run (:class:`~dtclab.model.overcurrent.TripCheck`) that
    starts at the speed ``omega_m`` [rad/s] with a rotor flux of ``psi_r`` [Wb] under the flux
    reference ``flux_ref`` [Wb]: the largest inverter voltage ``2/3 Vdc + 4/3 v0`` (``v0`` the largest pole
    drop, :func:`~dtclab.model.converter.drop_bound`), the flux cap
    :data:`~dtclab.model.overcurrent.PSI_CAP_FACTOR` times the larger flux, the speed cap the
    speed itself at constant speed, else :data:`~dtclab.model.overcurrent.OMEGA_CAP_FACTOR` times it."""
    inv = plant.inv
    w = abs(plant.mech.pp * omega_m)
    if plant.mech.enabled:
        w = max(OMEGA_CAP_FACTOR * w, _OMEGA_CAP_MIN)
    u_max = (2.0 / 3.0) * plant.vdc + (4.0 / 3.0) * drop_bound(inv)
    return trip_check(plant.model, inv.current_limit, u_max, plant.ts, PSI_CAP_FACTOR * max(psi_r, flux_ref), w)


@numba.njit(cache=True, inline="always")
def _speeds_within(seg, n0: int, n1: int, cap: float) -> bool:
    """Whether the segments ``n0 … n1 − 1`` ran at electrical speeds ``|ω_e| <= cap`` [rad/s]."""
    for i in range(n0, n1):
        if abs(seg[i].omega_e) > cap:
            return False
    return True


@numba.njit(cache=True, inline="always")
def _may_trip(plant, tc, seg, n0: int, n1: int) -> bool:
    """Whether the period recorded in segments ``n0 … n1 − 1`` must be searched for an
    over-current trip: its start state fails the cheap test of ``tc``, or (with mechanics) a
    segment ran faster than the test's speed cap."""
    return not (
        period_safe(plant.model, tc, seg[n0].psi_s, seg[n0].psi_r)
        and (plant.mech.enabled == 0 or _speeds_within(seg, n0, n1, tc.omega_cap))
    )


@numba.njit(cache=True)
def check_trip(plant, p, seg, n0: int, tc):
    """The over-current search of a period whose cheap test failed (:mod:`dtclab.model.overcurrent`):
    the segments ``n0 … p.n_segments − 1`` it recorded, each on its exact solution.

    A trip ends the recording at its instant: that segment shortened to it, the later ones dropped,
    the plant state moved to it (with mechanics, at the segment's speed) and the trip stored
    (``p.trip_t``, ``trip_phase``, ``trip_i``). Without one, the test's caps are raised where the
    period went beyond them (the flux of the next period's start, the segments' speeds).

    Returns ``(tripped, tc)``: whether it tripped, and the test for the next periods.
    """
    m = plant.model
    n1 = p.n_segments
    for i in range(n0, n1):
        r = seg[i]
        tau, q, ix, ps, pr = segment_trip(m, r.psi_s, r.psi_r, r.u, r.omega_e, r.dt, tc.limit)
        if tau >= 0.0:
            r.dt = tau
            p.n_segments = i + 1
            p.psi_s = ps
            p.psi_r = pr
            p.trip_t = r.t + tau
            p.trip_phase = q
            p.trip_i = ix
            if plant.mech.enabled:
                p.omega_m = r.omega_e / plant.mech.pp
            return True, tc
    psi = magnitude(p.psi_r)
    w = 0.0
    for i in range(n0, n1):
        w = max(w, abs(seg[i].omega_e))
    if psi * psi > tc.psi_cap2 or w > tc.omega_cap:
        u_max = (2.0 / 3.0) * plant.vdc + (4.0 / 3.0) * drop_bound(plant.inv)
        psi_cap = max(PSI_CAP_FACTOR * psi, math.sqrt(tc.psi_cap2))
        tc = trip_check(m, tc.limit, u_max, plant.ts, psi_cap, max(OMEGA_CAP_FACTOR * w, tc.omega_cap))
    return False, tc


@numba.njit(cache=True)
def _references(k: int, t_ref: float, sp, sst, speed_periods, speed_values, fw, smp, vdc: float) -> float:
    """The outer loops of period k, run after its samples: the field-weakening flux reference
    (written into ``smp.flux_ref``, :mod:`dtclab.control.fieldweakening`) and the speed loop's T*
    (:mod:`dtclab.control.speed`, state record ``sst``), which replaces the scheduled ``t_ref``;
    returns T* [N·m]. A call, not inlined: only runs with an outer loop on."""
    if fw.pmsm != 0:
        return _pmsm_references(k, t_ref, sp, sst, speed_periods, speed_values, fw, smp, vdc)
    if fw.enabled:
        smp.flux_ref = flux_reference(fw, vdc, smp.omega_m, t_ref)
    if sp.enabled:
        t_ref = speed_torque_ref(sp, sst, k, speed_periods, speed_values, smp.omega_m, smp.flux_ref)
    return t_ref


@numba.njit(cache=True, inline="always")
def _pmsm_references(k: int, t_ref: float, sp, sst, speed_periods, speed_values, fw, smp, vdc: float) -> float:
    """:func:`_references` of a PMSM: the speed loop's T* first, under its limit at the highest flux
    the period allows (:func:`~dtclab.control.speed.pmsm_torque_limit`), then ψ* for that T* (the
    MTPA flux under the voltage limit, :mod:`dtclab.control.fieldweakening`)."""
    if sp.enabled:
        psi_max = smp.flux_ref  # a constant flux reference
        if fw.enabled:
            psi_max = voltage_limit(fw, vdc, smp.omega_m)
            if fw.mtpa == 0:
                psi_max = min(psi_max, fw.flux_nom)
        limit = pmsm_torque_limit(sp, fw, psi_max)
        t_ref = speed_torque_ref_limited(sp, sst, k, speed_periods, speed_values, smp.omega_m, limit)
    if fw.enabled and fw.mtpa != 0:
        if sst.mtpa_flux == 0.0 or t_ref != sst.mtpa_torque:  # (the same flux as every period's solve)
            sst.mtpa_torque = t_ref
            sst.mtpa_flux = mtpa_flux(fw, t_ref)
        smp.flux_ref = limited_flux(fw, vdc, smp.omega_m, sst.mtpa_flux)
    elif fw.enabled:
        smp.flux_ref = flux_reference(fw, vdc, smp.omega_m, t_ref)
    return t_ref


@numba.njit(cache=True, inline="always")
def _periods(step, k_start: int, k_end: int, plant, drive, cp, cstate, buf, check_width: int):
    """The period loop of docs/theory/timeline.md for the controller ``step`` (the interface of
    :func:`~dtclab.control.dispatch.controller_step`), over the run's
    :class:`~dtclab.engine.bundles.Plant`, :class:`~dtclab.engine.bundles.Drive` and
    :class:`~dtclab.engine.bundles.Buffers`.

    The torque reference is ``drive.torque_values[i]`` from period ``drive.torque_periods[i]`` on
    (the first period that sees each step, :func:`dtclab.input.timeline.first_periods`), or the
    speed loop's (:func:`_references`); the load steps act at their exact times (:func:`_advance`).

    With ``check_width > 0`` (a user's compiled controller) every plan is checked
    (:func:`_plan_fault`) and the controller's log row gets its times and reference.

    With a finite ``plant.inv.current_limit`` each executed period is tested for an over-current
    trip (:mod:`dtclab.model.overcurrent`: a cheap test of its start state, and where that fails
    the exact search, :func:`check_trip`).

    Returns ``(-1, 0)``, or ``(k, code)``: the period whose plan was invalid (codes 1–4), the
    period after which the shaft ran away (:data:`RUNAWAY`: beyond :data:`RUNAWAY_SPEED`, or a NaN
    speed), or the period in which the inverter tripped (:data:`TRIP`) — the loop stops there; one
    comparison per period. A non-finite flux at constant speed
    harms nothing inside the loop (no index depends on it) and stays non-finite: the caller checks
    :func:`plant_state_ok` after each call.
    """
    ts = plant.ts
    delay = plant.delay
    mech = plant.mech
    samples = buf.samples
    plans = buf.plans
    log = buf.log
    ref_periods = drive.torque_periods
    ref_values = drive.torque_values
    # passed down through the inlined helpers without atomic reference counts (a numba intrinsic)
    seg = borrowed(buf.segments)  # type: ignore[call-arg,var-annotated]
    p = buf.plant_state[0]
    cs = cstate[0]
    smp = samples[0]
    tr = transitions(plant, p.omega_m, smp.t[1] if smp.n > 1 else -1.0)
    sp = drive.speed
    fw = drive.field_weakening
    speed_periods = drive.speed_periods
    speed_values = drive.speed_values
    sst = drive.speed_state[0]
    outer = sp.enabled != 0 or fw.enabled != 0
    mtpa_only = sp.enabled == 0 and fw.pmsm != 0 and fw.enabled != 0 and fw.mtpa != 0
    load_times = drive.load_times
    load_settings = drive.load_settings
    vdc = plant.vdc
    m = plant.model
    trips = plant.inv.current_limit < math.inf
    tc = trip_constants(plant, p.omega_m, magnitude(p.psi_r), smp.flux_ref)
    i_ref = 0
    for k in range(k_start, k_end):
        while i_ref + 1 < ref_periods.shape[0] and ref_periods[i_ref + 1] <= k:
            i_ref += 1
        t_ref = ref_values[i_ref]
        prev = plans[k - 1] if k > 0 else plans[0]
        # stage 0 before the period is executed, stage 1 after it; the controller decides in stage
        # ``delay`` (one call site: the dispatch, inlined with every built-in controller, is
        # compiled once, not once per delay)
        for stage in range(2):
            if stage == 1:
                if mech.enabled:
                    stage_loads(p, load_times, load_settings, (k + 1) * ts, ts)
                n0 = p.n_segments
                execute_period(k, plant, smp, plans[k], p, seg, tr)
                if trips and _may_trip(plant, tc, seg, n0, p.n_segments):
                    tripped, tc = check_trip(plant, p, seg, n0, tc)
                    if tripped:
                        return k, TRIP
                if not abs(p.omega_m) <= RUNAWAY_SPEED:
                    return k, RUNAWAY
            if stage == delay:
                if delay == 0:  # (with the delay, the samples are taken while the period executes)
                    for j in range(smp.n):
                        take_sample(m, plant.sens, p, smp, j)
                if outer:
                    if mtpa_only and t_ref == sst.mtpa_torque and sst.mtpa_flux != 0.0:
                        # a PMSM's MTPA flux for the T* it was solved for: the call's result, not its arguments
                        smp.flux_ref = limited_flux(fw, vdc, smp.omega_m, sst.mtpa_flux)
                    else:
                        t_ref = _references(k, t_ref, sp, sst, speed_periods, speed_values, fw, smp, vdc)
                step(cp, cs, k, t_ref, smp, vdc, smp.omega_m, prev, plans[k], plans[k + delay], log[k])
                if check_width > 0:
                    fault = _plan_fault(plans[k + delay], ts, check_width)
                    if fault != 0:
                        return k, fault
        log[k].flux_ref = smp.flux_ref
        if check_width > 0:
            r = log[k]
            r.t = k * ts + smp.t[smp.n - 1]
            r.t_apply = (k + delay) * ts
            r.torque_ref = t_ref
    return -1, 0


@numba.njit(cache=True)
def run_builtin(k_start: int, k_end: int, plant, drive, cp, cstate, buf):
    """Periods ``k_start … k_end − 1`` with a built-in controller: the period loop of docs/theory/timeline.md.

    ``plant``, ``drive``, ``buf``: the run's :class:`~dtclab.engine.bundles.Plant`,
    :class:`~dtclab.engine.bundles.Drive` and :class:`~dtclab.engine.bundles.Buffers`; ``cp`` the
    controller's parameters, ``cstate`` its one-record state array. Returns ``(-1, 0)``,
    ``(k, RUNAWAY)`` or ``(k, TRIP)`` (see :func:`_periods`).
    """
    return _periods(controller_step, k_start, k_end, plant, drive, cp, cstate, buf, 0)


@numba.njit(cache=True)
def run_user(step, k_start: int, k_end: int, plant, drive, cp, cstate, buf, width: int):
    """:func:`run_builtin` for a user's compiled controller ``step`` (a first-class function of the
    controller interface, :mod:`dtclab.control.compiled`), checking every plan it writes against
    ``width`` segments; returns ``(-1, 0)`` or ``(period, code)`` as :func:`_periods`."""
    return _periods(step, k_start, k_end, plant, drive, cp, cstate, buf, width)


@numba.njit(cache=True)
def references_at(k: int, t_ref: float, drive, samples, vdc: float) -> float:
    """:func:`_references` on a samples array (for the Python loop of user controllers)."""
    return _references(
        k,
        t_ref,
        drive.speed,
        drive.speed_state[0],
        drive.speed_periods,
        drive.speed_values,
        drive.field_weakening,
        samples[0],
        vdc,
    )


@numba.njit(cache=True)
def plant_state_ok_at(pst) -> bool:
    """:func:`plant_state_ok` on a one-record array (for Python callers)."""
    return plant_state_ok(pst[0])


@numba.njit(cache=True)
def take_samples_at(plant, buf) -> None:
    """Take every sample of the period now (delay = 0), on whole arrays (for Python callers)."""
    smp = buf.samples[0]
    for j in range(smp.n):
        take_sample(plant.model, plant.sens, buf.plant_state[0], smp, j)


@numba.njit(cache=True)
def execute_period_at(k: int, plant, drive, buf, tr, tc):
    """:func:`execute_period` on whole arrays, with the load steps of ``drive`` staged first, and
    the over-current test of :func:`_periods` with the test ``tc`` (for the Python loop of user
    controllers). Returns ``(tripped, tc)`` as :func:`check_trip`."""
    p = buf.plant_state[0]
    seg = buf.segments
    mech = plant.mech
    if mech.enabled:
        stage_loads(p, drive.load_times, drive.load_settings, (k + 1) * plant.ts, plant.ts)
    n0 = p.n_segments
    execute_period(k, plant, buf.samples[0], buf.plans[k], p, seg, tr)
    if plant.inv.current_limit < math.inf and _may_trip(plant, tc, seg, n0, p.n_segments):
        return check_trip(plant, p, seg, n0, tc)
    return False, tc
