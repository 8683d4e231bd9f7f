"""Scenario files: the schema, TOML loading, ``--set`` overrides and validation.

A scenario has the sections ``machine``, ``inverter``, ``control``, ``operation``, ``sensing`` and
``output``. Every field has a default, a unit and a range; the dotted key names are a contract
(other tools drive dtclab through them). Errors are :class:`~dtclab.common.errors.DtclabInputError` with
one line naming the key and the allowed range.

Speeds are in rpm here, at the user-facing edge, and converted once to rad/s by the simulation.
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Literal, Optional

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, model_validator

from ..common.errors import DtclabInputError
from ..model.losses import E_SW_DEFAULT
from ..model.machine import MachineParams, machine_preset, preset_names, rpm_to_rad_s
from ..model.steady import steady_state

_CONFIG = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, validate_default=True, frozen=True)

#: Upper bound on simulated periods in one run (memory guard: ~0.5 GB of records at most).
MAX_PERIODS = 1_000_000
#: Upper bound on dense-output points in one run.
MAX_DENSE_POINTS = 5_000_000


def _f(default: Any, unit: str, **constraints: Any) -> Any:
    return Field(default, json_schema_extra={"unit": unit}, **constraints)


class Scale(BaseModel):
    """Factors on circuit parameters (plant: relative to nominal; controller model: relative to nominal)."""

    model_config = _CONFIG
    Rs: float = _f(1.0, "-", ge=0.01, le=100)
    Rr: float = _f(1.0, "-", ge=0.01, le=100)
    Ls: float = _f(1.0, "-", ge=0.01, le=100)
    Lr: float = _f(1.0, "-", ge=0.01, le=100)
    Lm: float = _f(1.0, "-", ge=0.01, le=100)


class MachineSection(BaseModel):
    """``[machine]``: a preset, optional parameter overrides, and plant scale factors."""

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
    scale: Scale = Scale()


class InverterSection(BaseModel):
    """``[inverter]``: two-level VSI."""

    model_config = _CONFIG
    vdc: float = _f(540.0, "V", gt=0, le=1e5)
    e_sw: float = _f(E_SW_DEFAULT, "J/(A·V)", ge=0, le=1e-3)  # switching energy per commutation / (|i|·Vdc)


class ControlSection(BaseModel):
    """``[control]``: the controller and its estimator."""

    model_config = _CONFIG
    kind: Literal["conventional", "predictive", "kang_sul", "shyu"] = "conventional"
    ts: float = _f(133e-6, "s", ge=1e-6, le=0.1)
    delay: int = _f(1, "periods", ge=0, le=1)
    torque_band: float = _f(1.0, "N·m", gt=0, le=1e6)
    flux_band: float = _f(0.01, "Wb", gt=0, le=100)
    flux_ref: Optional[float] = _f(None, "Wb", gt=0, le=1e3)
    table: Literal["A", "B", "C", "D"] = "A"
    comparator: Literal["two_level", "three_level"] = "two_level"
    estimator: Literal["voltage_model", "ideal"] = "voltage_model"
    sample_times: Optional[list[float]] = _f(None, "s")
    flux_prediction: Literal["summarized", "basic", "none"] = "summarized"
    current_predictor: Literal["extrapolation", "model"] = "extrapolation"
    transient_threshold: float = _f(1.0, "-", gt=0, le=1e6)
    model_scale: Scale = Scale()


class OperationSection(BaseModel):
    """``[operation]``: operating point, run length and start."""

    model_config = _CONFIG
    speed_rpm: float = _f(1300.0, "rpm", ge=-1e5, le=1e5)
    torque_ref: float = _f(10.0, "N·m", ge=-1e7, le=1e7)
    torque_steps: list[list[float]] = _f([], "[s, N·m]")
    duration: float = _f(0.3, "s", gt=0, le=1e4)
    settle: float = _f(0.2, "s", ge=0, le=1e4)
    initial: Literal["steady", "zero"] = "steady"
    mechanics: bool = False
    load_torque: float = _f(0.0, "N·m", ge=-1e7, le=1e7)


class SensingSection(BaseModel):
    """``[sensing]``: current-sensor non-idealities (off by default)."""

    model_config = _CONFIG
    current_gain: float = _f(1.0, "-", gt=0, le=10)
    current_offset_a: float = _f(0.0, "A", ge=-1e4, le=1e4)
    current_offset_b: float = _f(0.0, "A", ge=-1e4, le=1e4)
    current_noise: float = _f(0.0, "A", ge=0, le=1e4)
    current_quantum: float = _f(0.0, "A", ge=0, le=1e4)
    seed: int = _f(0, "-", ge=0, le=2**32 - 1)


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
        took its address.)"""
        sections = (self.machine, self.control.model_scale)
        derived = self._derived  # (a private attribute: each access goes through pydantic)
        entry = derived.get(key)
        if entry is None or entry[0][0] is not sections[0] or entry[0][1] is not sections[1]:
            entry = (sections, make())
            derived[key] = entry
        return entry[1]

    def nominal_machine(self) -> MachineParams:
        """The machine the controller believes in: the preset with the section's overrides."""
        return self._once("nominal", lambda: _nominal_machine(self.machine))

    def plant_machine(self) -> MachineParams:
        """The simulated machine: nominal parameters × ``machine.scale``."""
        return self._once("plant", lambda: self.nominal_machine().scaled(**self.machine.scale.model_dump()))

    def controller_machine(self) -> MachineParams:
        """The controller's model: nominal parameters × ``control.model_scale``."""
        return self._once("controller",
                          lambda: self.nominal_machine().scaled(**self.control.model_scale.model_dump()))

    def resolved(self) -> "Scenario":
        """This scenario with every derived default (flux reference, sample times, output start) filled in."""
        if (self.control.flux_ref is not None and self.control.sample_times is not None
                and self.output.start is not None):
            return self
        # the derived values are valid by construction: no second validation needed
        control = self.control.model_copy(update={"flux_ref": self.flux_ref, "sample_times": list(self.sample_times)})
        output = self.output.model_copy(update={"start": self.output_start})
        return self.model_copy(update={"control": control, "output": output})

    @property
    def flux_ref(self) -> float:
        """Flux reference [Wb]: ``control.flux_ref`` or the machine's nominal flux."""
        c = self.control.flux_ref
        return c if c is not None else self.nominal_machine().psi_nom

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
    def n_periods(self) -> int:
        """Number of control periods simulated."""
        return int(math.ceil(self.operation.duration / self.control.ts - 1e-9))

    def to_toml(self) -> str:
        """The fully resolved scenario as TOML text."""
        return tomli_w.dumps(_drop_none(self.resolved().model_dump()))


def _nominal_machine(sec: MachineSection) -> MachineParams:
    base = machine_preset(sec.preset)
    overrides = {k: getattr(sec, k) for k in ("Rs", "Rr", "Ls", "Lr", "Lm", "pp", "J", "B", "psi_nom", "T_nom")
                 if getattr(sec, k) is not None}
    if not overrides:
        return base
    fields = base.to_dict()
    fields.update(overrides)
    fields["name"] = f"{sec.preset}+overrides"
    return MachineParams(**fields)


def _check_cross(sc: Scenario) -> None:
    """Checks that involve more than one field; raise DtclabInputError naming the key."""
    c, op = sc.control, sc.operation
    if sc.machine.preset not in preset_names():
        raise DtclabInputError("machine.preset", f"unknown preset {sc.machine.preset!r}; allowed: {', '.join(preset_names())}")
    sc.nominal_machine()  # validates overrides (e.g. Lm² < Ls·Lr)
    for key, build in (("machine.scale", sc.plant_machine), ("control.model_scale", sc.controller_machine)):
        try:
            build()
        except DtclabInputError as exc:
            raise DtclabInputError(key, f"gives invalid machine parameters ({exc})") from None
    if op.initial == "steady":  # the start needs a steady state at (ψ*, T*, speed): below pull-out
        plant = sc.plant_machine()
        steady_state(plant, sc.flux_ref, op.torque_ref, plant.pp * rpm_to_rad_s(op.speed_rpm))
    if op.settle >= op.duration:
        raise DtclabInputError("operation.settle", f"must be < operation.duration = {op.duration} s, got {op.settle}")
    if sc.n_periods > MAX_PERIODS:
        raise DtclabInputError("operation.duration", f"gives {sc.n_periods} periods of {c.ts} s; allowed: at most {MAX_PERIODS} periods")
    if c.kind == "predictive" and c.delay != 1:
        raise DtclabInputError("control.delay", "must be 1 for control.kind = 'predictive' (it predicts for the next period)")
    st = sc.sample_times
    if len(st) == 0 or len(st) > 4:
        raise DtclabInputError("control.sample_times", f"must hold 1 to 4 instants [s], got {len(st)}")
    if any(not (0.0 <= t < c.ts) for t in st):
        raise DtclabInputError("control.sample_times", f"every instant must lie in the period, 0 <= t < control.ts = {c.ts} s; got {list(st)}")
    if any(b <= a for a, b in zip(st, st[1:])):
        raise DtclabInputError("control.sample_times", f"must be strictly increasing, got {list(st)}")
    if c.delay == 0 and st != (0.0,):
        raise DtclabInputError("control.sample_times", f"with control.delay = 0 the only sample is at t_k: must be [0.0], got {list(st)}")
    if c.kind == "predictive":
        if c.current_predictor == "extrapolation" and len(st) != 2:
            raise DtclabInputError("control.sample_times", f"the predictive controller extrapolates from exactly 2 samples, got {list(st)}")
    if c.kind in ("kang_sul", "shyu", "conventional") and st[0] != 0.0:
        raise DtclabInputError("control.sample_times", f"the {c.kind} controller samples at t_k: the first instant must be 0.0, got {list(st)}")
    for i, stp in enumerate(op.torque_steps):
        if len(stp) != 2:
            raise DtclabInputError(f"operation.torque_steps[{i}]", f"must be a pair [time s, torque N·m], got {stp}")
        if not (0.0 <= stp[0] <= op.duration):
            raise DtclabInputError(f"operation.torque_steps[{i}]", f"time must lie in [0, operation.duration = {op.duration}] s, got {stp[0]}")
        if abs(stp[1]) > 1e7:
            raise DtclabInputError(f"operation.torque_steps[{i}]", f"torque must lie in [-1e7, 1e7] N·m, got {stp[1]}")
    times = [s[0] for s in op.torque_steps]
    if any(b <= a for a, b in zip(times, times[1:])):
        raise DtclabInputError("operation.torque_steps", f"times must be strictly increasing, got {times}")
    out = sc.output
    if out.dt > 0:
        if out.dt < 1e-8:
            raise DtclabInputError("output.dt", f"must be 0 (off) or >= 1e-8 s, got {out.dt}")
        start = sc.output_start
        if start >= op.duration:
            raise DtclabInputError("output.start", f"must be < operation.duration = {op.duration} s, got {start}")
        n = (op.duration - start) / out.dt
        if n > MAX_DENSE_POINTS:
            raise DtclabInputError("output.dt", f"gives {n:.3g} dense points; allowed: at most {MAX_DENSE_POINTS} (raise output.dt or output.start)")


def _drop_none(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    return d


# -- loading ----------------------------------------------------------------------------------

def default_scenario_dict() -> dict:
    """The embedded default scenario: Kaboli's 5.5 kW machine, conventional DTC, 1300 rpm, 10 N·m."""
    text = resources.files("dtclab").joinpath("presets/default.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def _read(source: "str | Path | dict | None") -> dict:
    if source is None:
        return default_scenario_dict()
    if isinstance(source, dict):
        return copy.deepcopy(source)
    path = Path(source)
    if not path.is_file():
        raise DtclabInputError("scenario", f"file not found: {path}")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise DtclabInputError("scenario", f"{path} is not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise DtclabInputError("scenario", f"{path} is not a UTF-8 text file") from None


def parse_override(item: str) -> tuple[str, Any]:
    """Parse one ``--set key=value``: the value is read as a TOML value, else kept as a string."""
    if "=" not in item:
        raise DtclabInputError("--set", f"expected key=value, got {item!r}")
    key, raw = item.split("=", 1)
    key = key.strip()
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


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


def validate_document(data: Any) -> Scenario:
    """Validate a parsed document, translating pydantic's report into one named-key line."""
    if not isinstance(data, dict):
        raise DtclabInputError("scenario", f"must be a table of sections, got {type(data).__name__}")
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
