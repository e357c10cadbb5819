"""Actuator configs: TOML in, validated frozen dataclasses out.

Every key carries its unit in its name (``_m``, ``_A``, ``_s`` ...). Validation happens here, once;
an `InputError` names the offending key as ``section.key``, the value and the allowed range.
Missing optional sections take the defaults below; unknown keys and unknown tables are rejected so
a typo never silently falls back to a default.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mract.errors import InputError, require_file

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs"


def _spec(default, lo=None, hi=None, choices=None, lo_open=False, doc=""):
    return field(default=default, metadata={"lo": lo, "hi": hi, "choices": choices, "lo_open": lo_open, "doc": doc})


@dataclass(frozen=True)
class Fluid:
    model: str = _spec("mrf132dg", choices=("mrf132dg", "linear"))
    linear_c_Pa_per_T: float = _spec(56.135e3, lo=0.0, lo_open=True)
    viscosity_Pa_s: float = _spec(0.092, lo=0.0)
    viscosity_ref_temp_C: float = _spec(40.0, lo=-50.0, hi=250.0)
    viscosity_temp_coeff_per_K: float = _spec(0.02, lo=0.0, hi=0.2)
    yield_ref_temp_C: float = _spec(25.0, lo=-50.0, hi=250.0)
    yield_temp_coeff_per_K: float = _spec(0.0015, lo=0.0, hi=0.05)
    response_time_s: float = _spec(0.002, lo=0.0, hi=1.0)
    temperature_C: float = _spec(25.0, lo=-50.0, hi=250.0)


@dataclass(frozen=True)
class Clutch:
    count: int = _spec(1, choices=(1, 2))
    faces: int = _spec(2, lo=1, hi=200)
    r_inner_m: float = _spec(0.02, lo=0.0, lo_open=True, hi=1.0)
    r_outer_m: float = _spec(0.04, lo=0.0, lo_open=True, hi=1.0)
    gap_m: float = _spec(0.5e-3, lo=0.0, lo_open=True, hi=0.01)
    drag_torque_Nm: float = _spec(0.0, lo=0.0)
    # fraction of T_m the clutch transmits while braking (output faster than its input); 1 is the
    # Bingham law (paper B eq. 5, paper C eq. 2), below 1 a fault model for testing the safety checks
    braking_torque_fraction: float = _spec(1.0, lo=0.0, lo_open=True, hi=1.0)


@dataclass(frozen=True)
class Coil:
    resistance_ohm: float = _spec(4.0, lo=0.0, lo_open=True)
    inductance_H: float = _spec(0.02, lo=0.0, lo_open=True)
    supply_voltage_V: float = _spec(24.0, lo=0.0, lo_open=True)
    current_limit_A: float = _spec(3.0, lo=0.0, lo_open=True)
    amplifier_bandwidth_Hz: float = _spec(500.0, lo=1.0, hi=1e5)


@dataclass(frozen=True)
class Field:
    gain_T_per_A: float = _spec(0.5, lo=0.0, lo_open=True)
    saturation_T: float = _spec(1.4, lo=0.0, lo_open=True, hi=3.0)
    eddy_time_constant_s: float = _spec(0.0, lo=0.0, hi=1.0)
    # magnetic after-effect: a fraction of the field follows the static map only over seconds
    creep_fraction: float = _spec(0.0, lo=0.0, hi=0.5)
    creep_time_constant_s: float = _spec(0.0, lo=0.0, hi=1000.0)
    hysteresis: str = _spec("none", choices=("none", "bouc-wen", "preisach"))
    # Bouc-Wen on the coil current (units of A): dz = A dx - beta |dx| |z|^(n-1) z - gamma dx |z|^n
    hysteresis_alpha: float = _spec(0.9, lo=0.0, hi=1.0)
    bw_A: float = _spec(1.0, lo=0.0)
    bw_beta: float = _spec(5.0, lo=0.0)
    bw_gamma: float = _spec(1.0)
    bw_n: float = _spec(1.0, lo=1.0, hi=4.0)
    # discrete Preisach: relays on a grid of switching currents in [-span, span], Gaussian weights
    preisach_span_A: float = _spec(3.0, lo=0.0, lo_open=True)
    preisach_cells: int = _spec(16, lo=2, hi=64)
    preisach_width_A: float = _spec(0.1, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class Mechanics:
    mode: str = _spec("free", choices=("free", "locked", "prescribed"))
    inertia_kg_m2: float = _spec(1.0, lo=0.0, lo_open=True)
    damping_Nm_s_per_rad: float = _spec(0.0, lo=0.0)
    gravity_torque_Nm: float = _spec(0.0, lo=0.0)
    backlash_rad: float = _spec(0.0, lo=0.0, hi=0.5)


@dataclass(frozen=True)
class Motor:
    beta: float = _spec(0.02, lo=0.0, lo_open=True, hi=1.0)
    speed_limit_rpm: float = _spec(3000.0, lo=0.0, lo_open=True)
    speed_rpm: float = _spec(50.0, lo=0.0)


@dataclass(frozen=True)
class Sensors:
    hall_gain_V_per_T: float = _spec(0.0, lo=0.0)
    hall_offset_V: float = _spec(0.0)
    hall_noise_V: float = _spec(0.0, lo=0.0)
    hall_adc_bits: int = _spec(12, lo=4, hi=24)
    hall_adc_range_V: float = _spec(5.0, lo=0.0, lo_open=True)
    # first-order low-pass of the Hall sensor's analog output; 0 means ideal (reads the field as it is).
    # Default: datasheet-style (chosen, not one part's figure: linear Hall ICs of the TLE4990 class give an
    # analog bandwidth of a few kHz)
    hall_bandwidth_Hz: float = _spec(2000.0, lo=0.0, hi=1e6)
    torque_noise_Nm: float = _spec(0.0, lo=0.0)
    torque_bandwidth_Hz: float = _spec(0.0, lo=0.0)
    encoder_bits: int = _spec(17, lo=8, hi=32)
    # the rig's current monitor (physics.sensors.current_monitor), applied where a bench records;
    # defaults: the datasheet-style values of physics.sensors.CURRENT_MONITOR_DATASHEET (0, 0, 0: ideal)
    current_noise_A: float = _spec(0.003, lo=0.0)
    current_offset_A: float = _spec(0.005)
    current_adc_bits: int = _spec(12, lo=0, hi=24)  # 0: no ADC (the reading is not quantized)
    current_adc_range_A: float = _spec(5.0, lo=0.0, lo_open=True)  # bipolar: -range .. +range


@dataclass(frozen=True)
class Control:
    rate_Hz: float = _spec(1000.0, lo=1.0, hi=1e5)


@dataclass(frozen=True)
class Sim:
    plant_rate_Hz: float = _spec(10000.0, lo=1000.0, hi=1e7)
    seed: int = _spec(0, lo=0)


SECTIONS: dict[str, type] = {
    "fluid": Fluid,
    "clutch": Clutch,
    "coil": Coil,
    "field": Field,
    "mechanics": Mechanics,
    "motor": Motor,
    "sensors": Sensors,
    "control": Control,
    "sim": Sim,
}


# tables beyond SECTIONS that the project writes into actuator configs and reads back, kept verbatim:
# `mract design` writes [design] (the design point) and [thermal] (the clutch's thermal network)
EXTRA_TABLES = ("design", "thermal")


@dataclass(frozen=True)
class Actuator:
    name: str
    description: str = ""
    fluid: Fluid = Fluid()
    clutch: Clutch = Clutch()
    coil: Coil = Coil()
    field: Field = Field()
    mechanics: Mechanics = Mechanics()
    motor: Motor = Motor()
    sensors: Sensors = Sensors()
    control: Control = Control()
    sim: Sim = Sim()
    extra: dict = dataclasses.field(default_factory=dict)  # other tables (e.g. [design], [thermal]) kept verbatim

    def replace(self, **changes) -> "Actuator":
        """A copy with dotted keys changed, e.g. replace(**{"coil.resistance_ohm": 3.0}); validated again."""
        data = set_dotted(to_dict(self), changes)
        return from_dict(data, source=f"{self.name} (modified)")


def set_dotted(data: dict, changes: dict) -> dict:
    """Apply {"section.key": value} changes to parsed config tables (in place); a key of a table
    that is not there is an InputError, so a typo cannot create a silent new table."""
    for dotted, value in changes.items():
        section, _, key = dotted.partition(".")
        if not key:
            data[section] = value
        elif isinstance(data.get(section), dict):
            data[section][key] = value
        else:
            tables = ", ".join(k for k, v in data.items() if isinstance(v, dict))
            raise InputError(dotted, value, "a key of one of the tables: " + tables)
    return data


def as_antagonistic_pair(act: Actuator) -> Actuator:
    """The config's clutch as an antagonistic pair on a free joint (paper C eq. 3-5).

    Paper C experiments need two clutches driven by one motor on a joint that moves; a config of
    one clutch on a locked bench (paper B's, or a `mract design` result) gets a second identical
    clutch and its joint is freed, keeping the configured inertia, damping and motor.
    """
    if act.clutch.count == 2 and act.mechanics.mode == "free":
        return act
    return act.replace(**{"clutch.count": 2, "mechanics.mode": "free", "mechanics.backlash_rad": 0.0})


def _check_value(where: str, spec_field: dataclasses.Field, value: Any):
    meta = spec_field.metadata
    want = spec_field.type
    if want in ("float", float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(where, value, "a number")
        value = float(value)
        if not math.isfinite(value):
            raise InputError(where, value, "a finite number")
    elif want in ("int", int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(where, value, "an integer")
    elif want in ("str", str):
        if not isinstance(value, str):
            raise InputError(where, value, "a string")
    choices = meta.get("choices")
    if choices is not None and value not in choices:
        raise InputError(where, value, "one of " + ", ".join(map(repr, choices)))
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and (value < lo or (meta.get("lo_open") and value == lo)):
        raise InputError(where, value, _range_text(meta))
    if hi is not None and value > hi:
        raise InputError(where, value, _range_text(meta))
    return value


def _range_text(meta) -> str:
    lo, hi = meta.get("lo"), meta.get("hi")
    left = ("> " if meta.get("lo_open") else ">= ") + f"{lo:g}" if lo is not None else ""
    right = f"<= {hi:g}" if hi is not None else ""
    return " and ".join(p for p in (left, right) if p)


def _build_section(name: str, cls: type, table: Any):
    if not isinstance(table, dict):
        raise InputError(name, table, "a TOML table")
    known = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in table.items():
        if key not in known:
            raise InputError(f"{name}.{key}", value, "known keys: " + ", ".join(known))
        kwargs[key] = _check_value(f"{name}.{key}", known[key], value)
    return cls(**kwargs)


def from_dict(data: dict, source: str = "<dict>") -> Actuator:
    """Validate a parsed config table and return the `Actuator`."""
    if is_design_spec(data):
        raise InputError("config", source, "an actuator config; this is a design spec (run it with `mract design`)")
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise InputError("name", name, "a non-empty string")
    kwargs: dict[str, Any] = {"name": name, "description": str(data.get("description", ""))}
    extra = {}
    for key, value in data.items():
        if key in ("name", "description"):
            continue
        if key in SECTIONS:
            kwargs[key] = _build_section(key, SECTIONS[key], value)
        elif key in EXTRA_TABLES and isinstance(value, dict):
            extra[key] = value
        else:
            raise InputError(key, value, "a table of an actuator config: " + ", ".join((*SECTIONS, *EXTRA_TABLES)))
    act = Actuator(**kwargs, extra=extra)
    _check_relations(act)
    return act


def _check_relations(act: Actuator) -> None:
    c = act.clutch
    if c.r_outer_m <= c.r_inner_m:
        raise InputError("clutch.r_outer_m", c.r_outer_m, f"> clutch.r_inner_m = {c.r_inner_m:g}")
    ratio = act.sim.plant_rate_Hz / act.control.rate_Hz
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise InputError("control.rate_Hz", act.control.rate_Hz,
                         f"a divisor of sim.plant_rate_Hz = {act.sim.plant_rate_Hz:g} that is <= it")
    if act.motor.speed_rpm > act.motor.speed_limit_rpm:
        raise InputError("motor.speed_rpm", act.motor.speed_rpm, f"<= motor.speed_limit_rpm = {act.motor.speed_limit_rpm:g}")


def to_dict(act: Actuator) -> dict:
    """The config as plain tables (inverse of `from_dict`)."""
    out: dict[str, Any] = {"name": act.name, "description": act.description}
    for name in SECTIONS:
        out[name] = dataclasses.asdict(getattr(act, name))
    out.update(act.extra)
    return out


def resolve_config_path(name_or_path: str | Path, field: str = "config") -> Path:
    """A path to a TOML file, or the name of a file in configs/ (e.g. "mra-150", "mra-150-spec")."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    candidate = CONFIG_DIR / f"{name_or_path}.toml"
    if candidate.exists():
        return candidate
    names = sorted(q.stem for q in CONFIG_DIR.glob("*.toml"))
    raise InputError(field, str(name_or_path), "a .toml file or one of " + ", ".join(names))


def is_design_spec(data: dict) -> bool:
    """True when parsed TOML is a design spec ([variables] and [optimizer]) rather than an actuator."""
    return isinstance(data.get("variables"), dict) and isinstance(data.get("optimizer"), dict)


def read_toml(path: Path, field: str) -> dict:
    """Parse a TOML file; a missing file, a directory or bad TOML is an InputError on `field`."""
    require_file(path, field, "an existing TOML file")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputError(field, str(path), f"valid TOML ({exc})") from None
    except (OSError, UnicodeDecodeError) as exc:  # unreadable, or not text
        raise InputError(field, str(path), f"a readable UTF-8 TOML file ({type(exc).__name__})") from None


def load(name_or_path: str | Path) -> Actuator:
    """Load and validate an actuator config from a file path or a reference name."""
    path = resolve_config_path(name_or_path)
    return from_dict(read_toml(path, "config"), source=str(path))


def dumps(act: Actuator) -> str:
    """Write a config back to TOML (flat tables only, which is all mract configs use)."""
    lines = [f'name = "{act.name}"', f'description = "{act.description}"', ""]
    for section, table in to_dict(act).items():
        if not isinstance(table, dict):
            continue
        lines.append(f"[{section}]")
        for key, value in table.items():
            lines.append(f"{key} = {_toml_value(value)}")
        lines.append("")
    return "\n".join(lines)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return str(v)
