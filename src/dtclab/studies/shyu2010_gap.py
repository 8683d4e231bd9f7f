"""Shyu et al. 2010 against its experiments (0.37 kW, Fig. 6: Kang–Sul 0.0342 N·m, Shyu 0.0308 N·m):
the settings of a real drive's non-idealities, with their stated ranges (:mod:`dtclab.studies.experiments`).

The paper's hardware (§III): a MOSFET inverter driven by fast optocouplers, two Hall-effect current
transducers, a 20 MHz fixed-point TMS320F240 DSP with its on-chip 10-bit A/D converters, t_sp = 300 µs.
Stated ranges: dead time 0–4 µs (MOSFET modules with optocoupler drives: 1–3 µs); a threshold voltage
0.7–1.5 V (a MOSFET conducts resistively; its body diode drops ~0.7 V while the leg free-wheels); the
current ADC 10–12 bit over ±5 A (the machine's phase current is 0.9 A peak at 0.4 N·m, its rated
current ~1.9 A rms); Hall-transducer noise 5–20 mA rms on each phase sample; one period of
computation delay (with or without the model's compensation); the estimator from zero.
"""

from __future__ import annotations

from .experiments import GapDesign, Setting

CONTROLLERS = ("kang_sul", "shyu")
NAMES = {"kang_sul": "Kang–Sul", "shyu": "Shyu"}
CASE = {"machine__preset": "shyu2010-0.37kW", "operation__torque_ref": 0.4}
EXPERIMENT = {"kang_sul": 0.0342, "shyu": 0.0308}
#: The current sensor's range [A]: ±5 A, so a b-bit ADC resolves 10 A / 2^b.
ADC_SPAN = 10.0


def _dead(us: float, comp: bool = False) -> Setting:
    over = {"inverter__dead_time": us * 1e-6}
    if comp:
        over["control__deadtime_compensation"] = True
    return Setting("dead time", f"{us:g} µs" + (", compensated" if comp else ""), over)


def _vth(v: float) -> Setting:
    return Setting("threshold voltage", f"{v:g} V", {"inverter__threshold_voltage": v})


def _adc(bits: int) -> Setting:
    return Setting("ADC", f"{bits} bit", {"sensing__current_quantum": ADC_SPAN / 2**bits})


def _noise(ma: float) -> Setting:
    return Setting("current noise", f"{ma:g} mA", {"sensing__current_noise": ma * 1e-3})


NONE = {"dead time": Setting("dead time", "none", {}), "threshold voltage": Setting("threshold voltage", "none", {}),
        "ADC": Setting("ADC", "ideal", {}), "current noise": Setting("current noise", "none", {})}
DELAY = Setting("computation delay", "1 period, model-compensated", {"control__delay": 1})
DELAY_PLAIN = Setting("computation delay", "1 period, uncompensated",
                      {"control__delay": 1, "control__delay_compensation": False})
R_ON = Setting("on-resistance", "0.3 Ω", {"inverter__on_resistance": 0.3})
ESTIMATOR_ZERO = Setting("estimator start", "from zero, machine running", {"control__estimator_init": "zero"})
#: The speed loop holding 500 rpm against a fan load of 0.4 N·m at 500 rpm (T* from the loop),
#: from the steady state; the reference of :data:`STANDSTILL`.
LOAD = {"control__speed_control": "pi", "operation__load_model": "quadratic", "operation__load_torque": 0.4}
SPEED_LOOP = Setting("speed loop", "at 500 rpm, fan load 0.4 N·m", LOAD)
#: The same from standstill: 0.1 s of pre-magnetisation with the estimator from zero, the speed
#: loop up to 500 rpm; window 0.3–0.6 s.
STANDSTILL = Setting("estimator start", "from standstill: magnetised, speed loop",
                     {**LOAD, "operation__speed_rpm": 0.0, "operation__initial": "zero", "control__estimator_init": "zero",
                      "operation__magnetize": 0.1, "operation__speed_ref_rpm": 500.0, "operation__settle": 0.3})
#: The paper's hardware as stated, with plausible values for what it does not state.
F240 = (_dead(2), _adc(10), _noise(10), R_ON, DELAY)

DESIGN = GapDesign(
    study="shyu2010", controllers=CONTROLLERS, names=NAMES, metric="torque_rms_error", quantity="rms ripple",
    unit="N·m", cases={"0.37 kW": CASE}, experiment={"0.37 kW": EXPERIMENT}, level=("relative", 0.10),
    ratio_points=2.0,
    effects=(_dead(1), _dead(2), _dead(3), _dead(4), _dead(4, True), _vth(0.7), _vth(1.5), _adc(12), _adc(11), _adc(10),
             _noise(5), _noise(10), _noise(20), R_ON, DELAY, DELAY_PLAIN, SPEED_LOOP, ESTIMATOR_ZERO, STANDSTILL),
    grid={"dead time": (NONE["dead time"], _dead(1), _dead(2), _dead(3), _dead(4)),
          "threshold voltage": (NONE["threshold voltage"], _vth(0.7), _vth(1.5)),
          "ADC": (NONE["ADC"], _adc(12), _adc(10)),
          "current noise": (NONE["current noise"], _noise(5), _noise(10), _noise(20))},
    combinations={"the paper's hardware (TMS320F240, MOSFETs)": F240,
                  "the same, delay uncompensated": F240[:-1] + (DELAY_PLAIN,),
                  "the same, dead time compensated": (_dead(2, True),) + F240[1:],
                  "the same, in the speed loop": F240 + (SPEED_LOOP,),
                  "the same, from standstill": F240 + (STANDSTILL,)},
    grid_keys={"operation__duration": 0.4},
)
