"""Scenario files: the schema, TOML loading, ``--set`` overrides and validation.

A scenario has the sections ``machine``, ``inverter``, ``control``, ``operation``, ``sensing``,
``validity`` and ``output``. Every field has a default, a unit and a range; the dotted key names are a contract
(other tools drive dtclab through them). Errors are :class:`~dtclab.common.errors.DtclabInputError` with
one line naming the key and the allowed range.

Speeds are in rpm here, at the user-facing edge, and converted once to rad/s by the simulation.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
import typing
from dataclasses import replace
from importlib import resources
from pathlib import Path
from typing import Any, Callable, Literal, Optional, TypeVar, Union

import numpy as np
import tomli_w
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator, model_validator

from ..common.errors import DtclabInputError
from ..common.records import MAX_HORIZON, MAX_LOAD_STEPS
from ..model.devices import Device, resolve_device
from ..model.losses import E_SW_DEFAULT
from ..model.machine import SCALABLE, MachineParams, default_torque_pi, machine_preset, preset_names, rpm_to_rad_s
from ..model.mtpa import mtpa_flux
from ..model.overcurrent import LIMIT_PER_RATED_PEAK
from ..model.pmsm import PMSM_SCALABLE, PMSMParams, is_pmsm_preset, pmsm_preset_names
from ..model.speed_defaults import default_speed_pi
from ..model.steady import steady_state
from .timeline import first_period

_T = TypeVar("_T")

_CONFIG = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, validate_default=True, frozen=True)

#: Upper bound on simulated periods in one run (memory guard: ~0.5 GB of records at most).
MAX_PERIODS = 1_000_000
#: Upper bound on dense-output points in one run.
MAX_DENSE_POINTS = 5_000_000
#: ``inverter.min_pulse`` must stay below this share of the control period [-].
MIN_PULSE_SHARE = 0.25


def _f(default: Any, unit: str, **constraints: Any) -> Any:
    return Field(default, json_schema_extra={"unit": unit}, **constraints)


class Scale(BaseModel):
    """Factors on circuit parameters (plant: relative to nominal; controller model: relative to
    nominal): an induction machine's ``Rs, Rr, Ls, Lr, Lm``, a PMSM's ``Rs, Ld, Lq, psi_f``."""

    model_config = _CONFIG
    Rs: float = _f(1.0, "-", ge=0.01, le=100)
    Rr: float = _f(1.0, "-", ge=0.01, le=100)
    Ls: float = _f(1.0, "-", ge=0.01, le=100)
    Lr: float = _f(1.0, "-", ge=0.01, le=100)
    Lm: float = _f(1.0, "-", ge=0.01, le=100)
    Ld: Optional[float] = _f(None, "-", ge=0.01, le=100)
    Lq: Optional[float] = _f(None, "-", ge=0.01, le=100)
    psi_f: Optional[float] = _f(None, "-", ge=0.01, le=100)

    def factors(self, machine) -> dict:
        """The factors that apply to ``machine`` (its kind's parameters; the others must stay at 1)."""
        if machine.kind == "pmsm":
            return {k: (1.0 if getattr(self, k) is None else getattr(self, k)) for k in PMSM_SCALABLE}
        return {k: getattr(self, k) for k in SCALABLE}


class MachineSection(BaseModel):
    """``[machine]``: a preset, optional parameter overrides, and plant scale factors. An induction
    machine's parameters are ``Rs, Rr, Ls, Lr, Lm`` (and ``psi_nom``), a PMSM's ``Rs, Ld, Lq, psi_f``
    (and its rated ``V_nom, f_nom, P_nom``); both have ``pp, J, B, T_nom, I_nom``."""

    model_config = _CONFIG
    preset: str = "kaboli2008"
    Rs: Optional[float] = _f(None, "Ω", ge=1e-6, le=1e4)
    Rr: Optional[float] = _f(None, "Ω", ge=1e-6, le=1e4)
    Ls: Optional[float] = _f(None, "H", ge=1e-6, le=1e3)
    Lr: Optional[float] = _f(None, "H", ge=1e-6, le=1e3)
    Lm: Optional[float] = _f(None, "H", ge=1e-6, le=1e3)
    pp: Optional[int] = _f(None, "-", ge=1, le=50)
    J: Optional[float] = _f(None, "kg·m²", ge=1e-8, le=1e6)
    B: Optional[float] = _f(None, "N·m·s/rad", ge=0, le=1e6)
    psi_nom: Optional[float] = _f(None, "Wb", gt=0, le=1e3)
    T_nom: Optional[float] = _f(None, "N·m", gt=0, le=1e7)
    I_nom: Optional[float] = _f(
        None,
        "A",
        gt=0,
        le=1e6,
        description="Rated phase current (rms), overriding the preset's: sets the default inverter.current_limit.",
    )
    Ld: Optional[float] = _f(None, "H", ge=1e-7, le=1e3)
    Lq: Optional[float] = _f(None, "H", ge=1e-7, le=1e3)
    psi_f: Optional[float] = _f(None, "Wb", gt=0, le=1e3)
    V_nom: Optional[float] = _f(None, "V", gt=0, le=1e6)
    f_nom: Optional[float] = _f(None, "Hz", gt=0, le=1e5)
    P_nom: Optional[float] = _f(None, "W", gt=0, le=1e9)
    scale: Scale = Scale()


class InverterSection(BaseModel):
    """``[inverter]``: two-level VSI and its non-idealities (all off by default; ``model.converter``)."""

    model_config = _CONFIG
    vdc: float = _f(540.0, "V", gt=0, le=1e5)
    dead_time: float = _f(0.0, "s", ge=0, le=1e-3)
    threshold_voltage: float = _f(0.0, "V", ge=0, le=1e4)
    on_resistance: float = _f(0.0, "Ω", ge=0, le=1e3)
    min_pulse: float = _f(0.0, "s", ge=0, le=1e-3)
    e_sw: float = _f(E_SW_DEFAULT, "J/(A·V)", ge=0, le=1e-3)  # switching energy per commutation / (|i|·Vdc)
    # over-current trip [A, phase peak]; default LIMIT_PER_RATED_PEAK·√2·machine.I_nom (Scenario.current_limit)
    current_limit: Optional[float] = _f(
        None,
        "A",
        gt=0,
        le=1e7,
        description="Over-current trip (phase peak): the run ends at the exact instant a phase current reaches "
        "it, and is invalid.",
    )
    # a datasheet transistor + diode (model.devices): a library name or an [inverter.device] table
    device: Optional[Union[str, dict]] = _f(
        None,
        "-",
        description="The inverter's devices from a datasheet: a library name (dtclab devices) or an "
        "[inverter.device] table. They replace threshold_voltage, on_resistance and e_sw: the machine sees the "
        "conducting device's threshold and the mean slope resistance, the losses and junction temperatures are "
        "the devices'.",
    )
    heatsink_temperature: float = _f(
        60.0,
        "°C",
        ge=-40,
        le=200,
        description="With inverter.device: the heatsink's temperature T_hs, under every device's Foster network; "
        "also the temperature of the drops the machine sees.",
    )
    thermal_start: Literal["steady", "cold"] = _f(
        "steady",
        "-",
        description="With inverter.device: the thermal networks at the window's start — the periodic steady "
        "state of the window's losses (steady), or every device at the heatsink's temperature (cold).",
    )

    @field_validator("device")
    @classmethod
    def _device(cls, value: Any) -> Any:
        if value is not None:
            resolve_device(value, "inverter.device")  # one-line errors naming inverter.device.<key>
        return value

    def resolved_device(self) -> "Device | None":
        """The datasheet device of ``inverter.device`` (None without one)."""
        return None if self.device is None else resolve_device(self.device, "inverter.device")


class ControlSection(BaseModel):
    """``[control]``: the controller and its estimator."""

    model_config = _CONFIG
    kind: Literal["conventional", "predictive", "kang_sul", "shyu", "svm", "deadbeat", "mptc"] = "conventional"
    ts: float = _f(133e-6, "s", ge=1e-6, le=0.1)
    delay: int = _f(1, "periods", ge=0, le=1)
    torque_band: float = _f(1.0, "N·m", gt=0, le=1e6)
    flux_band: float = _f(0.01, "Wb", gt=0, le=100)
    flux_ref: Optional[float] = _f(None, "Wb", gt=0, le=1e3)
    table: Optional[Literal["A", "B", "C", "D"]] = None
    comparator: Literal["two_level", "three_level"] = "two_level"
    estimator: Optional[Literal["voltage_model", "ideal", "current_model", "blend"]] = None
    estimator_crossover: Optional[float] = _f(None, "Hz", gt=0, le=1e5)
    estimator_init: Literal["true", "zero"] = "true"
    deadtime_compensation: bool = False
    sample_times: Optional[list[float]] = _f(None, "s")
    flux_prediction: Literal["summarized", "basic", "none"] = "summarized"
    current_predictor: Literal["extrapolation", "model"] = "extrapolation"
    transient_threshold: float = _f(1.0, "-", gt=0, le=1e6)
    model_scale: Scale = Scale()
    # the controller's model R̂s includes inverter.on_resistance (false: the machine's Rs alone)
    model_on_resistance: bool = _f(
        True,
        "-",
        description="The controller's model resistance is R̂s = (Rs + inverter.on_resistance) × model_scale.Rs; "
        "false: Rs × model_scale.Rs, the machine's alone (the labelled variant).",
    )
    delay_compensation: bool = True
    torque_kp: Optional[float] = _f(None, "rad/(N·m)", gt=0, le=1e3)
    torque_ti: Optional[float] = _f(None, "s", gt=0, le=1e3)
    horizon: int = _f(1, "periods", ge=1, le=MAX_HORIZON)
    flux_weight: float = _f(1.0, "-", ge=0, le=1e6)
    # MPTC: the cost of one commutation per unit time [s] (control/mptc.py)
    switching_weight: float = _f(
        0.0,
        "s",
        ge=0,
        le=1.0,
        description="MPTC: the cost λ_sw of one commutation per unit time — as much as λ_sw seconds of a 1-p.u. "
        "squared torque or flux error, at every period and horizon.",
    )
    speed_control: Literal["none", "pi"] = "none"
    # (bounds above the defaults 0.1/(N·Ts), J·ω_c, J·ω_c²/4 of any allowed J, Ts, ω_c: a resolved
    # scenario reloads)
    speed_kp: Optional[float] = _f(None, "N·m·s/rad", gt=0, le=1e12)
    speed_ki: Optional[float] = _f(None, "N·m/rad", gt=0, le=1e17)
    speed_bandwidth: Optional[float] = _f(None, "rad/s", gt=0, le=2e5)
    speed_divider: int = _f(10, "periods", ge=1, le=10_000)
    torque_limit: Optional[float] = _f(None, "N·m", gt=0, le=1e7)
    field_weakening: bool = False
    field_weakening_margin: float = _f(0.9, "-", gt=0, le=1.2)

    @field_validator("estimator_init", mode="before")
    @classmethod
    def _estimator_init_bool(cls, value: Any) -> Any:
        """A TOML boolean (``estimator_init = true``, ``--set control.estimator_init=true``) reads as
        the string it spells: ``true`` starts from the plant's true flux, ``false`` does not, i.e.
        from zero."""
        if value is True:
            return "true"
        if value is False:
            return "zero"
        return value


class OperationSection(BaseModel):
    """``[operation]``: operating point, run length and start."""

    model_config = _CONFIG
    speed_rpm: float = _f(1300.0, "rpm", ge=-1e5, le=1e5)
    torque_ref: float = _f(10.0, "N·m", ge=-1e7, le=1e7)
    torque_steps: list[list[float]] = _f([], "[s, N·m]")
    duration: float = _f(0.3, "s", gt=0, le=1e4)
    settle: float = _f(0.2, "s", ge=0, le=1e4)
    initial: Literal["steady", "zero"] = "steady"
    magnetize: float = _f(0.0, "s", ge=0, le=1e4)
    mechanics: bool = False
    load_torque: float = _f(0.0, "N·m", ge=-1e7, le=1e7)
    load_steps: list[list[float]] = _f([], "[s, N·m]")
    load_model: Literal["constant", "linear", "quadratic"] = "constant"
    load_speed_rpm: Optional[float] = _f(None, "rpm", gt=0, le=1e5)
    speed_ref_rpm: Optional[float] = _f(None, "rpm", ge=-1e5, le=1e5)
    speed_ref_steps: list[list[float]] = _f([], "[s, rpm]")


class SensingSection(BaseModel):
    """``[sensing]``: current-sensor non-idealities (off by default)."""

    model_config = _CONFIG
    current_gain: float = _f(1.0, "-", gt=0, le=10)
    current_offset_a: float = _f(0.0, "A", ge=-1e4, le=1e4)
    current_offset_b: float = _f(0.0, "A", ge=-1e4, le=1e4)
    current_noise: float = _f(0.0, "A", ge=0, le=1e4)
    current_quantum: float = _f(0.0, "A", ge=0, le=1e4)
    seed: int = _f(0, "-", ge=0, le=2**32 - 1)
    encoder_lines: Optional[int] = _f(None, "-", ge=0, le=10**7)
    encoder_offset: Optional[float] = _f(None, "rad", ge=-math.pi, le=math.pi)


class ValiditySection(BaseModel):
    """``[validity]``: when a run counts as one that held its operating point (the criteria of
    :mod:`dtclab.engine.validity`; shares, not absolute values)."""

    model_config = _CONFIG
    torque_rtol: float = _f(
        0.05,
        "-",
        ge=0,
        le=10,
        description="A run is valid only with its mean torque within max(torque_rtol·|T̄*|, torque_floor·T_nom) of "
        "the mean reference.",
    )
    torque_floor: float = _f(
        0.02, "-", ge=0, le=10, description="The torque allowance's floor, a share of the machine's T_nom."
    )
    flux_rtol: float = _f(
        0.05, "-", ge=0, le=10, description="A run is valid only with its mean stator flux within flux_rtol·ψ* of ψ*."
    )
    speed_rtol: float = _f(
        0.02,
        "-",
        ge=0,
        le=10,
        description="With the speed loop, a run is valid only with its mean speed within "
        "speed_rtol·max(|n̄*|, speed_floor·n_rated) of the mean speed reference.",
    )
    speed_floor: float = _f(
        0.1,
        "-",
        ge=0,
        le=10,
        description="The speed allowance's floor, a share of the preset's rated speed P_nom / T_nom.",
    )
    ripple_floor: float = _f(
        0.1,
        "-",
        ge=0,
        le=1,
        description="The ripple factor δ (which divides by the mean torque) is undefined where |T̄| < "
        "ripple_floor·T_nom; such a run is invalid where |T̄*| is at least that large or T̄ has the wrong sign.",
    )
    junction_margin: float = _f(
        0.0,
        "K",
        ge=-1000,
        le=500,
        description="With a datasheet device that states its T_vj,max: a run is valid only with its hottest "
        "junction's peak at most T_vj,max − junction_margin (a derating; negative: beyond the rating).",
    )


class OutputSection(BaseModel):
    """``[output]``: dense waveforms for figures (metrics never depend on them)."""

    model_config = _CONFIG
    dt: float = _f(1e-6, "s", ge=0, le=1.0)
    start: Optional[float] = _f(None, "s", ge=0, le=1e4)


class Scenario(BaseModel):
    """A complete, validated scenario. Build it with :func:`load_scenario`."""

    model_config = _CONFIG
    machine: MachineSection = MachineSection()
    inverter: InverterSection = InverterSection()
    control: ControlSection = ControlSection()
    operation: OperationSection = OperationSection()
    sensing: SensingSection = SensingSection()
    validity: ValiditySection = ValiditySection()
    output: OutputSection = OutputSection()
    _derived: dict = PrivateAttr(default_factory=dict)

    @model_validator(mode="after")
    def _cross_checks(self) -> "Scenario":
        _check_cross(self)
        return self

    # -- derived, resolved values -------------------------------------------------------------
    def __eq__(self, other: object) -> bool:
        # equal when the documents are equal (the cache of derived values does not count)
        return isinstance(other, Scenario) and self.model_dump() == other.model_dump()

    def __hash__(self) -> int:
        return hash(json.dumps(self.model_dump(), sort_keys=True, default=str))

    def _once(self, key: str, make):
        """Derived values are computed once (the scenario is immutable). ``model_copy`` shares this
        cache between copies, so each value is stored with the very section objects it was derived
        from and reused only while they are the ones in place: a copy that replaces a section
        recomputes. (Keys of ``id()``s alone went stale once a section was freed and a new one
        took its address.) Of the inverter and control sections only the two values the machines
        depend on count, compared by value: ``resolved()`` replaces both sections, and their
        machines need not be built again."""
        control = self.control
        inverter = self.inverter
        derived = self._derived  # (a private attribute: each access goes through pydantic)
        entry = derived.get(key)
        sections = (self.machine, control.model_scale)
        if entry is not None and entry[3] is inverter and entry[4] is control:
            if entry[0][0] is sections[0] and entry[0][1] is sections[1]:
                return entry[2]  # the very sections the two values were read from: they are the same
        values = (self.series_resistance, control.model_on_resistance)
        if entry is None or entry[1] != values or any(a is not b for a, b in zip(entry[0], sections)):
            entry = (sections, values, make(), inverter, control)
        else:
            entry = (entry[0], values, entry[2], inverter, control)
        derived[key] = entry
        return entry[2]

    def nominal_machine(self) -> "MachineParams | PMSMParams":
        """The machine the controller believes in: the preset with the section's overrides (an
        induction machine's :class:`~dtclab.model.machine.MachineParams` or a PMSM's
        :class:`~dtclab.model.pmsm.PMSMParams`)."""
        return self._once("nominal", lambda: _nominal_machine(self.machine))

    def memo(self, key: str, sources: tuple, make: Callable[[], _T]) -> _T:
        """``make()``, computed once while the objects in ``sources`` (the sections and derived
        values it reads) are the very ones it was computed from: a copy that replaces one of them
        computes again. The entry holds those objects, so none of them is freed and its address
        taken by a new one while the entry stands."""
        derived = self._derived
        entry = derived.get(key)
        if entry is None or len(entry[0]) != len(sources) or any(a is not b for a, b in zip(entry[0], sources)):
            entry = (sources, make())
            derived[key] = entry
        return entry[1]

    @property
    def device(self) -> "Device | None":
        """The datasheet device of ``inverter.device`` (None without one), resolved once per
        inverter section."""
        inverter = self.inverter
        return self.memo("device", (inverter,), inverter.resolved_device)

    @property
    def series_resistance(self) -> float:
        """The inverter's resistance in series with each phase's Rs [Ω]: ``inverter.on_resistance``,
        or with ``inverter.device`` the device's mean slope resistance at the heatsink's temperature
        (:meth:`~dtclab.model.devices.Device.mean_resistance`: ``(r_t + r_d)/2``, a MOSFET's
        ``r_t``)."""
        dev = self.device
        if dev is None:
            return self.inverter.on_resistance
        return dev.mean_resistance(self.inverter.heatsink_temperature)

    def plant_machine(self) -> "MachineParams | PMSMParams":
        """The simulated machine: nominal parameters × ``machine.scale``, with the inverter's
        resistance (:attr:`series_resistance`) in series with ``Rs`` (what the poles drive)."""
        nominal = self.nominal_machine()
        return self._once(
            "plant",
            lambda: _with_on_resistance(nominal.scaled(**self.machine.scale.factors(nominal)), self.series_resistance),
        )

    def controller_machine(self) -> "MachineParams | PMSMParams":
        """The controller's model: nominal parameters × ``control.model_scale``, its stator
        resistance ``R̂s = (Rs + R_on) × control.model_scale.Rs`` with ``R_on`` the inverter's
        resistance (:attr:`series_resistance`: ``inverter.on_resistance``, or the device's mean
        ``(r_t + r_d)/2``) — the resistance the poles drive, as the plant's (:meth:`plant_machine`) —
        or, with ``control.model_on_resistance = false`` (the labelled variant), ``Rs × model_scale.Rs``."""
        c = self.control
        r_on = self.series_resistance if c.model_on_resistance else 0.0
        nominal = self.nominal_machine()
        return self._once(
            "controller",
            lambda: _with_on_resistance(nominal, r_on).scaled(**c.model_scale.factors(nominal)),
        )

    @property
    def is_pmsm(self) -> bool:
        """Whether the machine is a PMSM (``machine.preset`` names one)."""
        return is_pmsm_preset(self.machine.preset)

    @property
    def mtpa(self) -> bool:
        """Whether the flux reference is a PMSM's maximum torque per ampere under its voltage limit
        (its default: ``control.flux_ref`` not given; :mod:`dtclab.control.fieldweakening`)."""
        return self.control.flux_ref is None and self.is_pmsm

    def machine_default(self, key: str):
        """The default of a ``control`` key whose default depends on the machine (``estimator``,
        ``table``), or the section's own default of any other key."""
        if key == "estimator":
            return "current_model" if self.is_pmsm else "voltage_model"
        if key == "table":
            return "D" if self.is_pmsm else "A"
        return ControlSection.model_fields[key].default

    def resolved(self) -> "Scenario":
        """This scenario with every derived default filled in: flux reference, sample times, output
        start; for DTC-SVM the torque-PI gains of the controller's model; with a speed loop, the
        mechanics it implies, its speed reference, its bandwidth, gains and torque limit
        (:mod:`dtclab.model.speed_defaults`); the load speed of a speed-dependent load."""
        op = self.operation
        c = self.control
        pi = c.speed_control == "pi"
        gains = c.kind == "svm" and (c.torque_kp is None or c.torque_ti is None)
        speed_pi = pi and None in (c.speed_kp, c.speed_ki, c.speed_bandwidth, c.torque_limit)
        mtpa = self.mtpa
        blend = c.estimator == "blend"
        if (
            (c.flux_ref is not None or mtpa)
            and c.estimator is not None
            and c.table is not None
            and (not blend or c.estimator_crossover is not None)
            and c.sample_times is not None
            and self.output.start is not None
            and not gains
            and not speed_pi
            and (not pi or (op.mechanics and op.speed_ref_rpm is not None))
            and (op.load_model == "constant" or op.load_speed_rpm is not None)
            and self.inverter.current_limit is not None
        ):
            return self
        # the derived values are valid by construction: no second validation needed
        update: dict[str, Any] = {
            "sample_times": list(self.sample_times),
            "estimator": self.estimator,
            "table": self.table,
        }
        if not mtpa:  # (a PMSM's MTPA flux follows T*: the law, not one value)
            update["flux_ref"] = self.flux_ref
        if blend:
            update["estimator_crossover"] = self.estimator_crossover
        if gains:
            kp, ti = default_torque_pi(self.controller_machine(), self.flux_ref, c.ts)
            update.update(
                torque_kp=kp if c.torque_kp is None else c.torque_kp,
                torque_ti=ti if c.torque_ti is None else c.torque_ti,
            )
        if speed_pi:
            derived = default_speed_pi(self.controller_machine(), c.ts, c.speed_divider, c.speed_bandwidth)
            update.update({k: v for k, v in derived.items() if getattr(c, k) is None})
        control = c.model_copy(update=update)
        output = self.output.model_copy(update={"start": self.output_start})
        update = {}
        if pi:
            update.update(
                mechanics=True, speed_ref_rpm=op.speed_ref_rpm if op.speed_ref_rpm is not None else op.speed_rpm
            )
        if op.load_model != "constant":
            update["load_speed_rpm"] = self.load_speed_rpm
        operation = op.model_copy(update=update) if update else op
        inverter = self.inverter
        if inverter.current_limit is None and math.isfinite(self.current_limit):
            inverter = inverter.model_copy(update={"current_limit": self.current_limit})
        return self.model_copy(
            update={"control": control, "output": output, "operation": operation, "inverter": inverter}
        )

    @property
    def flux_ref(self) -> float:
        """Flux reference [Wb]: ``control.flux_ref`` or the machine's nominal flux; a PMSM's MTPA
        flux at ``operation.torque_ref`` (:attr:`mtpa`: it follows T* from period to period)."""
        c = self.control.flux_ref
        if c is not None:
            return c
        machine = self.nominal_machine()
        if isinstance(machine, PMSMParams):
            t = float(self.operation.torque_ref)
            return self._once(f"mtpa_flux:{t!r}", lambda: float(mtpa_flux(self.controller_machine().model(), t)))
        return machine.psi_nom

    @property
    def estimator(self) -> str:
        """``control.estimator``, or the machine's default: the voltage model for an induction
        machine, the current model for a PMSM (which knows its rotor angle)."""
        e = self.control.estimator
        return e if e is not None else self.machine_default("estimator")

    @property
    def table(self) -> str:
        """``control.table``, or the machine's default: Kaboli's A for an induction machine,
        D for a PMSM (Zhong, Rahman, Hu & Lim 1997's table: no zero vectors)."""
        t = self.control.table
        return t if t is not None else self.machine_default("table")

    @property
    def estimator_crossover(self) -> float:
        """The blend's crossover frequency [Hz]: ``control.estimator_crossover``, or a PMSM's
        ``f_nom/20`` (1 Hz without a rated frequency)."""
        f = self.control.estimator_crossover
        if f is not None:
            return f
        f_nom = getattr(self.nominal_machine(), "f_nom", None)
        return f_nom / 20.0 if f_nom else 1.0

    @property
    def current_limit(self) -> float:
        """The over-current trip level [A, phase peak]: ``inverter.current_limit``, else
        :data:`~dtclab.model.overcurrent.LIMIT_PER_RATED_PEAK` times the rated peak current
        ``√2·machine.I_nom``; ``inf`` for a machine without a rated current."""
        given = self.inverter.current_limit
        if given is not None:
            return given
        rated = self.machine.I_nom
        if rated is None:  # (the preset's: what nominal_machine() would give, without building it)
            rated = machine_preset(self.machine.preset).I_nom
        return math.inf if rated is None else LIMIT_PER_RATED_PEAK * math.sqrt(2.0) * rated

    @property
    def mechanics(self) -> bool:
        """Whether the shaft's speed is simulated: ``operation.mechanics``, implied by a speed loop."""
        return self.operation.mechanics or self.control.speed_control == "pi"

    @property
    def load_speed_rpm(self) -> float:
        """The speed [rpm] at which the load settings are the load (linear and quadratic models):
        ``operation.load_speed_rpm``, else the magnitude of the speed reference (with a speed loop)
        or of the initial speed."""
        op = self.operation
        if op.load_speed_rpm is not None:
            return op.load_speed_rpm
        ref = op.speed_ref_rpm if op.speed_ref_rpm is not None else op.speed_rpm
        if ref == 0.0:
            raise DtclabInputError(
                "operation.load_speed_rpm",
                f"must be given (> 0 rpm) for operation.load_model = {op.load_model!r}: the speed reference is 0 rpm",
            )
        return abs(ref)

    @property
    def sample_times(self) -> tuple[float, ...]:
        """Sample instants after t_k [s]: given, or [0] ([0, 40 µs] for the predictive controller)."""
        if self.control.sample_times is not None:
            return tuple(self.control.sample_times)
        if self.control.kind == "predictive" and self.control.current_predictor == "extrapolation":
            return (0.0, min(40e-6, 0.5 * self.control.ts))
        return (0.0,)

    @property
    def output_start(self) -> float:
        """Start of the dense output [s]: ``output.start`` or ``operation.settle``."""
        s = self.output.start
        return s if s is not None else self.operation.settle

    @property
    def magnetize_periods(self) -> int:
        """Periods of pre-magnetisation: the index of the first period that starts at or after
        ``operation.magnetize`` (:func:`~dtclab.input.timeline.first_period`, within 1e-6 Ts), 0
        without it."""
        return first_period(self.operation.magnetize, self.control.ts) if self.operation.magnetize > 0.0 else 0

    @property
    def n_periods(self) -> int:
        """Number of control periods simulated."""
        return int(math.ceil(self.operation.duration / self.control.ts - 1e-9))

    def to_toml(self) -> str:
        """The fully resolved scenario as TOML text."""
        return tomli_w.dumps(_drop_none(self.resolved().model_dump()))


#: The ``machine`` keys of an induction machine and of a PMSM (beyond ``preset`` and ``scale``).
INDUCTION_KEYS = ("Rs", "Rr", "Ls", "Lr", "Lm", "pp", "J", "B", "psi_nom", "T_nom", "I_nom")
PMSM_KEYS = ("Rs", "Ld", "Lq", "psi_f", "pp", "J", "B", "T_nom", "I_nom", "V_nom", "f_nom", "P_nom")


def _nominal_machine(sec: MachineSection) -> "MachineParams | PMSMParams":
    base = machine_preset(sec.preset)
    pmsm = isinstance(base, PMSMParams)
    overrides = {k: getattr(sec, k) for k in (PMSM_KEYS if pmsm else INDUCTION_KEYS) if getattr(sec, k) is not None}
    if not overrides:
        return base
    fields = base.to_dict()
    fields.update(overrides)
    fields["name"] = f"{sec.preset}+overrides"
    return (PMSMParams if pmsm else MachineParams)(**fields)


def _with_on_resistance(machine: "MachineParams | PMSMParams", r_on: float) -> "MachineParams | PMSMParams":
    """The conducting device's resistance adds to every phase's Rs exactly (one device per leg
    conducts at any time, both devices taken equal)."""
    return machine if r_on == 0.0 else replace(machine, Rs=machine.Rs + r_on)


def _check_cross(sc: Scenario) -> None:
    """Checks that involve more than one field; raise DtclabInputError naming the key."""
    c, op = sc.control, sc.operation
    if sc.machine.preset not in preset_names() and not sc.is_pmsm:
        raise DtclabInputError(
            "machine.preset",
            f"unknown preset {sc.machine.preset!r}; allowed: {', '.join([*preset_names(), *pmsm_preset_names()])}",
        )
    _check_machine_kind(sc)
    if not sc.is_pmsm:
        _check_leakage(sc.machine)
    sc.nominal_machine()  # validates overrides
    for key, build in (("machine.scale", sc.plant_machine), ("control.model_scale", sc.controller_machine)):
        try:
            build()
        except DtclabInputError as exc:
            raise DtclabInputError(key, f"gives invalid machine parameters ({exc})") from None
    if op.initial == "steady":  # the start needs a steady state at (ψ*, T*, speed): below pull-out
        plant = sc.plant_machine()
        steady_state(plant, sc.flux_ref, op.torque_ref, plant.pp * rpm_to_rad_s(op.speed_rpm))
    inv = sc.inverter
    if inv.dead_time >= c.ts:
        raise DtclabInputError("inverter.dead_time", f"must be < control.ts = {c.ts} s, got {inv.dead_time}")
    if inv.min_pulse >= MIN_PULSE_SHARE * c.ts:
        raise DtclabInputError(
            "inverter.min_pulse",
            f"must be < control.ts/{1 / MIN_PULSE_SHARE:g} = "
            f"{MIN_PULSE_SHARE * c.ts:.6g} s (a gate driver's minimum pulse is a small fraction "
            f"of the period), got {inv.min_pulse}",
        )
    if sc.device is not None:
        drop = max(sc.device.plant_drops(inv.heatsink_temperature)[:3])
        if drop >= inv.vdc:
            raise DtclabInputError("inverter.device", f"its threshold {drop:g} V must be < inverter.vdc = {inv.vdc} V")
    if inv.threshold_voltage >= inv.vdc:
        raise DtclabInputError(
            "inverter.threshold_voltage", f"must be < inverter.vdc = {inv.vdc} V, got {inv.threshold_voltage}"
        )
    if op.magnetize >= op.duration:
        raise DtclabInputError(
            "operation.magnetize", f"must be < operation.duration = {op.duration} s, got {op.magnetize}"
        )
    if op.magnetize > 0.0 and op.initial != "zero":
        raise DtclabInputError(
            "operation.magnetize", "pre-magnetisation starts from zero flux: needs operation.initial = 'zero'"
        )
    if op.settle >= op.duration:
        raise DtclabInputError("operation.settle", f"must be < operation.duration = {op.duration} s, got {op.settle}")
    if op.settle < op.magnetize:
        raise DtclabInputError(
            "operation.settle",
            f"must be >= operation.magnetize = {op.magnetize} s (the metrics "
            f"window must not include the pre-magnetisation), got {op.settle}",
        )
    if sc.n_periods > MAX_PERIODS:
        raise DtclabInputError(
            "operation.duration", f"gives {sc.n_periods} periods of {c.ts} s; allowed: at most {MAX_PERIODS} periods"
        )
    if c.kind == "predictive" and c.delay != 1:
        raise DtclabInputError(
            "control.delay", "must be 1 for control.kind = 'predictive' (it predicts for the next period)"
        )
    st = sc.sample_times
    if len(st) == 0 or len(st) > 4:
        raise DtclabInputError("control.sample_times", f"must hold 1 to 4 instants [s], got {len(st)}")
    if any(not (0.0 <= t < c.ts) for t in st):
        raise DtclabInputError(
            "control.sample_times",
            f"every instant must lie in the period, 0 <= t < control.ts = {c.ts} s; got {list(st)}",
        )
    if any(b <= a for a, b in zip(st, st[1:])):
        raise DtclabInputError("control.sample_times", f"must be strictly increasing, got {list(st)}")
    if c.delay == 0 and st != (0.0,):
        raise DtclabInputError(
            "control.sample_times", f"with control.delay = 0 the only sample is at t_k: must be [0.0], got {list(st)}"
        )
    if c.kind == "predictive":
        if c.current_predictor == "extrapolation" and len(st) != 2:
            raise DtclabInputError(
                "control.sample_times", f"the predictive controller extrapolates from exactly 2 samples, got {list(st)}"
            )
    if c.kind in ("kang_sul", "shyu", "conventional", "svm", "deadbeat", "mptc") and st[0] != 0.0:
        raise DtclabInputError(
            "control.sample_times",
            f"the {c.kind} controller samples at t_k: the first instant must be 0.0, got {list(st)}",
        )
    _check_steps(op.torque_steps, "operation.torque_steps", "torque", "N·m", 1e7, op.duration)
    _check_steps(op.load_steps, "operation.load_steps", "load torque", "N·m", 1e7, op.duration)
    _check_steps(op.speed_ref_steps, "operation.speed_ref_steps", "speed", "rpm", 1e5, op.duration)
    if c.speed_control == "pi":
        if op.torque_steps:
            raise DtclabInputError(
                "operation.torque_steps",
                "the speed loop sets T* (control.speed_control = 'pi'): "
                "give operation.speed_ref_steps or operation.load_steps instead",
            )
    else:
        for key, given in (
            ("operation.speed_ref_rpm", op.speed_ref_rpm is not None),
            ("operation.speed_ref_steps", bool(op.speed_ref_steps)),
        ):
            if given:
                raise DtclabInputError(key, "is the speed loop's reference: needs control.speed_control = 'pi'")
    times = [float(x[0]) for x in op.load_steps]
    for i in range(len(times) - MAX_LOAD_STEPS):
        if times[i + MAX_LOAD_STEPS] - times[i] < c.ts:
            raise DtclabInputError(
                "operation.load_steps",
                f"at most {MAX_LOAD_STEPS} steps within one control period "
                f"(control.ts = {c.ts} s): steps {i}…{i + MAX_LOAD_STEPS} lie within "
                f"{times[i + MAX_LOAD_STEPS] - times[i]:.3g} s",
            )
    if op.load_steps and not sc.mechanics:
        raise DtclabInputError(
            "operation.load_steps",
            "acts on the shaft: needs operation.mechanics = true (or control.speed_control = 'pi', which implies it)",
        )
    if op.load_model != "constant":
        sc.load_speed_rpm  # noqa: B018 - raises when there is no speed to give the load at
    out = sc.output
    if out.dt > 0:
        if out.dt < 1e-8:
            raise DtclabInputError("output.dt", f"must be 0 (off) or >= 1e-8 s, got {out.dt}")
        start = sc.output_start
        if start >= op.duration:
            raise DtclabInputError("output.start", f"must be < operation.duration = {op.duration} s, got {start}")
        n = (op.duration - start) / out.dt
        if n > MAX_DENSE_POINTS:
            raise DtclabInputError(
                "output.dt",
                f"gives {n:.3g} dense points; allowed: at most {MAX_DENSE_POINTS} (raise output.dt or output.start)",
            )


def _check_machine_kind(sc: Scenario) -> None:
    """The keys of the other kind of machine are refused (one line naming the key and the ones allowed),
    and what only a PMSM has (its estimators, its encoder) on an induction machine."""
    sec = sc.machine
    pmsm = sc.is_pmsm
    kind, own = ("a PMSM", PMSM_KEYS) if pmsm else ("an induction machine", INDUCTION_KEYS)
    for key in dict.fromkeys(INDUCTION_KEYS + PMSM_KEYS):
        if key not in own and getattr(sec, key) is not None:
            raise DtclabInputError(
                f"machine.{key}",
                f"is not a parameter of {kind} (machine.preset = {sec.preset!r}); its keys: {', '.join(own)}",
            )
    scalable = PMSM_SCALABLE if pmsm else SCALABLE
    for where, scale in (("machine.scale", sec.scale), ("control.model_scale", sc.control.model_scale)):
        for key in dict.fromkeys(SCALABLE + PMSM_SCALABLE):
            value = getattr(scale, key)
            if key not in scalable and value is not None and value != 1.0:
                raise DtclabInputError(
                    f"{where}.{key}",
                    f"is not a factor of {kind}'s parameters (machine.preset = {sec.preset!r}); "
                    f"its factors: {', '.join(scalable)}",
                )
    if pmsm:
        if sc.operation.magnetize > 0.0:
            raise DtclabInputError(
                "operation.magnetize", "a PMSM's flux is its magnet's, there is nothing to pre-magnetise: must be 0"
            )
        return
    if sc.control.estimator in ("current_model", "blend"):
        raise DtclabInputError(
            "control.estimator",
            f"{sc.control.estimator!r} needs a PMSM's rotor angle and magnet; an induction machine's are "
            "'voltage_model', 'ideal'",
        )
    for key in ("encoder_lines", "encoder_offset"):
        if getattr(sc.sensing, key) is not None:
            raise DtclabInputError(f"sensing.{key}", "is a PMSM's rotor position encoder: not for an induction machine")
    if sc.control.estimator_crossover is not None:
        raise DtclabInputError("control.estimator_crossover", "is the PMSM blend's: not for an induction machine")


def _check_steps(steps: list, key: str, what: str, unit: str, bound: float, duration: float) -> None:
    """A schedule ``[[time s, value], …]``: pairs, times in [0, duration] and strictly increasing,
    values within ±bound."""
    for i, stp in enumerate(steps):
        if len(stp) != 2:
            raise DtclabInputError(f"{key}[{i}]", f"must be a pair [time s, {what} {unit}], got {stp}")
        if not (0.0 <= stp[0] <= duration):
            raise DtclabInputError(
                f"{key}[{i}]", f"time must lie in [0, operation.duration = {duration}] s, got {stp[0]}"
            )
        if abs(stp[1]) > bound:
            raise DtclabInputError(f"{key}[{i}]", f"{what} must lie in [{-bound:g}, {bound:g}] {unit}, got {stp[1]}")
    times = [s[0] for s in steps]
    if any(b <= a for a, b in zip(times, times[1:])):
        raise DtclabInputError(key, f"times must be strictly increasing, got {times}")


def _check_leakage(sec: MachineSection) -> None:
    """``Lm² < Ls·Lr`` (positive leakage), reported on the inductance the scenario sets."""
    base = machine_preset(sec.preset)
    ind = {k: getattr(sec, k) if getattr(sec, k) is not None else getattr(base, k) for k in ("Ls", "Lr", "Lm")}
    if ind["Lm"] ** 2 < ind["Ls"] * ind["Lr"]:
        return
    given = [k for k in ("Ls", "Lr", "Lm") if getattr(sec, k) is not None] or ["Lm"]
    k = given[0]
    if k == "Lm":
        bound = f"Lm < sqrt(Ls·Lr) = {math.sqrt(ind['Ls'] * ind['Lr']):.6g} H"
    else:
        other = "Lr" if k == "Ls" else "Ls"
        bound = f"{k} > Lm²/{other} = {ind['Lm'] ** 2 / ind[other]:.6g} H"
    values = ", ".join(f"{n} = {ind[n]:g} H" for n in ("Ls", "Lr", "Lm"))
    others = [n for n in ("Ls", "Lr", "Lm") if getattr(sec, n) is None]
    source = f" ({' and '.join(others)} of the {sec.preset} preset)" if others else ""
    raise DtclabInputError(
        f"machine.{k}", f"must keep Lm² < Ls·Lr (positive leakage); got {values}{source}; allowed: {bound}"
    )


def _drop_none(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    return d


# -- loading ----------------------------------------------------------------------------------


def default_scenario_dict() -> dict:
    """The embedded default scenario: Kaboli's 5.5 kW machine, conventional DTC, 1300 rpm, 10 N·m."""
    text = resources.files("dtclab").joinpath("presets/default.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def read_toml(path: "str | Path", key: str, what: str) -> dict:
    """A TOML file as a document (a UTF-8 byte-order mark is allowed); one-line errors naming
    ``key`` for a missing file, a directory, a device, an unreadable or invalid file."""
    path = Path(path)
    if not path.exists():
        raise DtclabInputError(key, f"file not found: {path}")
    if path.is_dir():
        raise DtclabInputError(key, f"{path} is a directory, not a {what} file")
    if not path.is_file():
        raise DtclabInputError(key, f"{path} is not a regular file (a device, a pipe or a socket): give a {what} file")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise DtclabInputError(key, f"{path} is not a UTF-8 text file") from None
    except OSError as exc:
        raise DtclabInputError(key, f"cannot read {path}: {exc.strerror or type(exc).__name__}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DtclabInputError(key, f"{path} is not valid TOML: {exc}") from None


def _read(source: "str | Path | dict | None") -> dict:
    if source is None:
        return default_scenario_dict()
    if isinstance(source, dict):
        return copy.deepcopy(source)
    if not isinstance(source, (str, Path)):
        raise DtclabInputError("scenario", f"must be a TOML file path, a dict or None, got {type(source).__name__}")
    return read_toml(source, "scenario", "scenario")


_PLAIN = (str, int, float, bool, type(None))


def plain(value: Any) -> Any:
    """A document with numpy scalars as Python numbers and tuples and arrays as lists (the schema
    is strict about types: ``np.int64(2)`` is an integer here, ``(0.0, 4e-5)`` a list). A
    document that holds none is returned as it is (no copy: sweeps validate every point)."""
    kind = type(value)
    if kind in _PLAIN:
        return value
    if kind is dict:
        out = None
        for k, v in value.items():
            if type(v) in _PLAIN:
                continue
            p = plain(v)
            if p is not v:
                out = dict(value) if out is None else out
                out[k] = p
        return value if out is None else out
    if kind is list:
        items = [plain(v) for v in value]
        return value if all(a is b for a, b in zip(items, value)) else items
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def _has_dotted(doc: dict) -> bool:
    for k, v in doc.items():
        if (type(k) is str and "." in k) or (type(v) is dict and _has_dotted(v)):
            return True
    return False


def expand_dotted(doc: dict, where: str = "") -> dict:
    """A document with quoted dotted keys (``"operation.duration" = 0.05``, at any level) written
    out as the nested tables they name; a key given both ways is an error. A document without
    any is returned as it is."""
    if not _has_dotted(doc):
        return doc
    out: dict = {}
    for key, value in doc.items():
        if isinstance(value, dict):
            value = expand_dotted(value, f"{where}{key}.")
        parts = key.split(".") if isinstance(key, str) else [key]
        if any(p == "" for p in parts):
            raise DtclabInputError(f"{where}{key}", "is not a scenario key: write dotted keys such as control.ts")
        node = out
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            here = f"{where}{'.'.join(str(p) for p in parts[: i + 1])}"
            if last and not isinstance(value, dict):
                if part in node:
                    raise DtclabInputError(here, "is set twice (as a table entry and as a quoted dotted key); keep one")
                node[part] = value
            else:
                child = node.setdefault(part, {})
                if not isinstance(child, dict):
                    raise DtclabInputError(here, "is set twice (as a value and as a table); keep one")
                if last:
                    for k, v in value.items():
                        if k in child:
                            raise DtclabInputError(
                                f"{here}.{k}", "is set twice (as a table entry and as a quoted dotted key); keep one"
                            )
                        child[k] = v
                node = child
    return out


def parse_override(item: str) -> tuple[str, Any]:
    """Parse one ``--set key=value``: the value is read as a TOML value, else kept as a string;
    ``none`` for a key whose default is derived (``control.torque_kp=none``) is None: the
    automatic value again (as leaving the key out)."""
    if "=" not in item:
        raise DtclabInputError("--set", f"expected key=value, got {item!r}")
    key, raw = item.split("=", 1)
    key = key.strip()
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
        if raw == "none" and _default_is_none(key):  # back to the automatic value (TOML has no null)
            value = None
    return key, value


def _default_is_none(key: str) -> bool:
    """Whether a dotted key names a field whose default is None, i.e. derived when not given
    (``control.torque_kp``, ``control.flux_ref``, ``machine.Rs``)."""
    model: Any = Scenario
    info = None
    for part in key.split("."):
        if not isinstance(model, type) or not issubclass(model, BaseModel) or part not in model.model_fields:
            return False
        info = model.model_fields[part]
        model = info.annotation
    return info is not None and info.default is None


def dotted_get(doc: dict, key: str) -> Any:
    """The value at a dotted key of a document (``"control.kind"``), or None where it is absent."""
    node: Any = doc
    for part in key.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return node


def with_overrides(doc: dict, overrides: "dict[str, Any]") -> dict:
    """A copy of ``doc`` with dotted keys set (``{"control.kind": "shyu"}``), tables created as needed.

    Only the tables on the keys' paths are copied (shallowly); ``doc`` itself is never modified.
    """
    out = dict(doc)
    for key, value in overrides.items():
        parts = key.split(".") if isinstance(key, str) else [""]
        if any(not p for p in parts):
            raise DtclabInputError(str(key) or "--set", "is not a dotted scenario key such as control.ts")
        node = out
        for i, part in enumerate(parts[:-1]):
            child = node.get(part)
            if child is None:
                child = {}
            elif not isinstance(child, dict):
                raise DtclabInputError(".".join(parts[: i + 1]), "is a value, not a table")
            else:
                child = dict(child)
            node[part] = child
            node = child
        node[parts[-1]] = value
    return out


def load_scenario(source: "str | Path | dict | None" = None, overrides: "dict[str, Any] | None" = None) -> Scenario:
    """Read and validate a scenario.

    Parameters
    ----------
    source : str, Path, dict or None
        A TOML file, an already-parsed document, or None for the embedded default scenario.
        A file or dict need only hold the keys it changes; the others take their defaults.
    overrides : dict, optional
        Dotted keys to set on top, e.g. ``{"control.kind": "predictive"}``.

    Raises
    ------
    DtclabInputError
        One line naming the offending key and the allowed values.
    """
    return validate_document(with_overrides(_read(source), overrides or {}))


def validate_document(data: Any, normalised: bool = False) -> Scenario:
    """Validate a parsed document, translating pydantic's report into one named-key line.

    ``normalised``: the document is known to hold only Python values and no quoted dotted keys
    (:func:`plain`, :func:`expand_dotted`; a sweep's points, checked once when it is loaded).
    """
    if not isinstance(data, dict):
        raise DtclabInputError("scenario", f"must be a table of sections, got {type(data).__name__}")
    if not normalised:
        data = expand_dotted(plain(data))
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise _translate(exc) from None


def _field_info(loc: tuple) -> Any:
    model: Any = Scenario
    info = None
    for part in loc:
        if not isinstance(part, str) or not hasattr(model, "model_fields") or part not in model.model_fields:
            return info
        info = model.model_fields[part]
        ann = info.annotation
        model = ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None
    return info


def field_type(key: str) -> "type | None":
    """The Python type of a dotted scenario key's values (``float`` for ``control.torque_band``,
    ``int`` for ``control.delay``; the inner type of an optional one), None for an unknown key or a
    table."""
    info = _field_info(tuple(key.split(".")))
    if info is None or info.annotation is None:
        return None
    ann = info.annotation
    if typing.get_origin(ann) is typing.Union:  # Optional[X]
        args = [a for a in typing.get_args(ann) if a is not type(None)]
        ann = args[0] if len(args) == 1 else ann
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return None
    return ann


def field_bounds(key: str) -> dict:
    """The bounds of a dotted scenario key: ``{"ge"/"gt": lo, "le"/"lt": hi, "unit": unit}``."""
    info = _field_info(tuple(key.split(".")))
    out = {}
    for meta in getattr(info, "metadata", ()):
        for attr in ("gt", "ge", "lt", "le"):
            if getattr(meta, attr, None) is not None:
                out[attr] = getattr(meta, attr)
    extra = getattr(info, "json_schema_extra", None)
    out["unit"] = extra.get("unit", "") if isinstance(extra, dict) else ""
    return out


def _allowed(info: Any) -> str:
    if info is None:
        return ""
    bounds = []
    for meta in info.metadata:
        for attr, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            v = getattr(meta, attr, None)
            if v is not None:
                bounds.append(f"{sym} {v:g}")
    unit = (info.json_schema_extra or {}).get("unit", "") if isinstance(info.json_schema_extra, dict) else ""
    text = " and ".join(bounds)
    if unit and unit != "-":
        text = f"{text} [{unit}]" if text else f"[{unit}]"
    return text


def _translate(exc: ValidationError) -> DtclabInputError:
    err = exc.errors()[0]
    loc = tuple(err["loc"])
    key = ".".join(str(p) for p in loc)
    etype = err["type"]
    if etype == "value_error" and isinstance(err.get("ctx", {}).get("error"), DtclabInputError):
        return err["ctx"]["error"]
    if etype == "extra_forbidden":
        parent = _field_info(loc[:-1])
        model = Scenario if len(loc) == 1 else (parent.annotation if parent is not None else None)
        allowed = ", ".join(model.model_fields) if isinstance(model, type) and issubclass(model, BaseModel) else ""
        return DtclabInputError(key, f"unknown key; allowed here: {allowed}")
    info = _field_info(loc)
    allowed = _allowed(info)
    got = err.get("input")
    msg = err["msg"][0].lower() + err["msg"][1:]
    if etype == "literal_error":
        return DtclabInputError(key, f"must be one of {err['ctx']['expected']}, got {got!r}")
    text = f"{msg}"
    if allowed:
        text += f"; allowed: {allowed}"
    if not isinstance(got, dict):
        text += f"; got {got!r}"
    return DtclabInputError(key, text)
