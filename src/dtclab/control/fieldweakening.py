"""Field weakening: the stator-flux reference lowered above base speed so the inverter keeps a
voltage margin for the torque loop.

**The law.** With ``control.field_weakening = true`` the flux reference of period k is::

    ψ*_k = ψ_nom · min(1, ω_base / |ω_e|),     ω_base = k_u · Vdc / (√3 · ψ_nom)

with ``ω_e = pp · ω_m`` the measured electrical speed, Vdc the measured DC-link voltage,
``ψ_nom`` the flux reference below base speed (``control.flux_ref`` or the machine's nominal flux)
and ``k_u = control.field_weakening_margin``. Equivalently ``ψ*_k = min(ψ_nom, k_u Vdc/(√3 |ω_e|))``.

**Derivation.** In the sinusoidal steady state at the stator frequency ω_1 the stator flux is
``ψ_s = |ψ_s| e^{jω_1 t}`` and the stator equation (docs/theory/conventions.md) gives
``u_s = Rs i_s + dψ_s/dt = Rs i_s + jω_1 ψ_s``, so ``|u_s| ≈ |ω_1| |ψ_s|`` once the back-EMF
dominates the resistive drop (above base speed ``Rs |i_s| ≪ |ω_1| |ψ_s|``: 2 % on the 5.5 kW
machine at rated current and 1500 rpm); at the light and medium loads of a field-weakened drive
the slip is small, ``ω_1 ≈ ω_e``. A two-level inverter produces a circular voltage of amplitude up
to the radius of the circle inscribed in its hexagon, ``(2/3) Vdc cos 30° = Vdc/√3`` (beyond it,
up to six-step's ``(2/π) Vdc``, only with a distorted, hexagonal flux path that leaves no margin).
A torque loop needs volt-seconds beyond those that hold the flux — to raise the torque the flux
must turn faster than the rotor — so only ``k_u Vdc/√3`` is given to the flux:
``|ω_e| ψ* ≤ k_u Vdc/√3``. Below the base speed ``ω_base`` the nominal flux fits; above it the
flux falls as ``1/|ω_e|`` (constant voltage, the constant-power region). The torque a flux can
produce falls with ``ψ²`` (pull-out), which is why the drive holds a reduced torque at 2× base
speed, and no torque at nominal flux, whose back-EMF exceeds every voltage the inverter has.

**A PMSM** (:mod:`dtclab.model.pmsm`): its default flux reference (``control.flux_ref`` not given)
is the flux of maximum torque per ampere for the period's T* below base speed, and the same
voltage limit above it::

    ψ*_k = min(ψ_MTPA(T*_k), k_u · Vdc / (√3 · |ω_e|))

(:func:`dtclab.model.mtpa.mtpa_flux`, closed form). The voltage limit is the induction machine's
law with ψ_nom replaced by the MTPA flux, which rises with the torque: base speed falls as the
load rises. At a weakened flux the torque the machine can give is its largest at that flux
(maximum torque per volt, :func:`dtclab.model.loadangle.max_torque`), which bounds the speed
loop's torque limit (:mod:`dtclab.control.speed`); a torque reference beyond it cannot be held and
the scenario warns (:func:`dtclab.engine.health.operating_point_warnings`). With a constant
``control.flux_ref`` a PMSM takes the induction machine's law (``control.field_weakening``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba

from ..model.mtpa import mtpa_flux


class FieldWeakening(NamedTuple):
    """The field-weakening law as the compiled engine reads it.

    Attributes
    ----------
    enabled : int
        1: the engine writes ``ψ*_k`` into the samples each period; 0: ψ* stays ``flux_nom``.
    flux_nom : float
        ψ_nom, the flux reference below base speed [Wb].
    volts_per_vdc : float
        Usable stator voltage per volt of DC link, ``k_u/√3`` [-].
    pp : float
        Pole pairs [-] (``ω_e = pp ω_m``).
    mtpa : int
        1: a PMSM's MTPA flux for the period's T* in place of ``flux_nom`` (module docstring).
    pmsm : int
        1: the machine is a PMSM (its largest torque at a flux bounds the speed loop's limit).
    k_pp, psi_f, Ld, Lq, inv_dif : float
        A PMSM's ``1.5 pp`` [-], magnet flux [Wb], inductances [H] and ``(1/L_d − 1/L_q)/2`` [1/H]
        (the fields :mod:`dtclab.model.mtpa` and :mod:`dtclab.model.loadangle` read).
    """

    enabled: int
    flux_nom: float
    volts_per_vdc: float
    pp: float
    mtpa: int = 0
    pmsm: int = 0
    k_pp: float = 0.0
    psi_f: float = 0.0
    Ld: float = 0.0
    Lq: float = 0.0
    inv_dif: float = 0.0


def field_weakening(scenario) -> FieldWeakening:
    """The law of a resolved scenario (``control.field_weakening``, ``control.field_weakening_margin``;
    a PMSM's MTPA law where ``control.flux_ref`` is not given, :attr:`Scenario.mtpa`), built once per
    control and operation sections and controller model."""
    machine = scenario.controller_machine()
    sources = (scenario.control, scenario.operation, machine)
    return scenario.memo("field_weakening", sources, lambda: _law(scenario, machine))


def _law(scenario, machine) -> FieldWeakening:
    c = scenario.control
    pmsm = {} if machine.kind != "pmsm" else _pmsm_fields(machine)
    if not c.field_weakening and not scenario.mtpa:
        return NO_FIELD_WEAKENING if not pmsm else NO_FIELD_WEAKENING._replace(pmsm=1, **pmsm)
    return FieldWeakening(
        1,
        float(scenario.flux_ref),
        float(c.field_weakening_margin) / math.sqrt(3.0),
        float(machine.pp),
        int(scenario.mtpa),
        1 if pmsm else 0,
        **pmsm,
    )


def _pmsm_fields(machine) -> dict:
    """The PMSM fields of :class:`FieldWeakening` from its controller's model."""
    m = machine.model()
    return {"k_pp": m.k_pp, "psi_f": m.psi_f, "Ld": m.Ld, "Lq": m.Lq, "inv_dif": m.inv_dif}


#: The law off (ψ* stays the nominal flux; the flux field is not read).
NO_FIELD_WEAKENING = FieldWeakening(0, 1.0, 1.0, 1.0)


def scenario_flux(scenario, omega_m: float, torque: "float | None" = None) -> float:
    """ψ* [Wb] of a resolved scenario at the mechanical speed ``omega_m`` [rad/s] and its Vdc: the
    flux reference, lowered by the law when ``control.field_weakening`` is on, a PMSM's MTPA flux
    for ``torque`` [N·m] (default ``operation.torque_ref``) under its voltage limit (for set-up
    code: the initial state, the first samples, the warnings)."""
    if not scenario.control.field_weakening and not scenario.mtpa:
        return float(scenario.flux_ref)
    t = scenario.operation.torque_ref if torque is None else torque
    return flux_reference(field_weakening(scenario), float(scenario.inverter.vdc), omega_m, t)


def base_speed(fw: FieldWeakening, vdc: float) -> float:
    """ω_base = k_u Vdc / (√3 ψ_nom) [rad/s, electrical]: the speed above which the flux is weakened."""
    return fw.volts_per_vdc * vdc / fw.flux_nom


@numba.njit(cache=True)
def flux_reference(fw, vdc: float, omega_m: float, torque_ref: float) -> float:
    """ψ* [Wb] at the measured speed ``omega_m`` [rad/s] and DC-link voltage ``vdc`` [V] (module
    docstring), a PMSM's MTPA flux for ``torque_ref`` [N·m] under the same limit; ``fw.flux_nom``
    when the law is off."""
    if fw.enabled == 0:
        return fw.flux_nom
    return limited_flux(fw, vdc, omega_m, fw.flux_nom if fw.mtpa == 0 else mtpa_flux(fw, torque_ref))


@numba.njit(cache=True)
def limited_flux(fw, vdc: float, omega_m: float, psi: float) -> float:
    """The flux ``psi`` [Wb] under the voltage limit ``k_u Vdc/(√3 |ω_e|)`` at ``omega_m`` [rad/s]
    and ``vdc`` [V] (module docstring)."""
    w = abs(fw.pp * omega_m)
    u = fw.volts_per_vdc * vdc
    if w * psi <= u:
        return psi
    return u / w


@numba.njit(cache=True)
def voltage_limit(fw, vdc: float, omega_m: float) -> float:
    """The flux the voltage allows at ``omega_m`` [rad/s] and ``vdc`` [V], ``k_u Vdc/(√3 |ω_e|)``
    [Wb] (``inf`` at standstill)."""
    w = abs(fw.pp * omega_m)
    u = fw.volts_per_vdc * vdc
    return u / w if w > 0.0 else math.inf
