"""Design specs: the TOML that poses paper B's optimization for one clutch family.

A spec fixes what paper B does not optimize (outer radius, gap, disk count, wire, materials, heat
transfer; all chosen values, marked as such in the file) and gives the design-variable bounds,
the constraint limits, the optimizer settings and optionally a slipping duty ([duty]). Validation
happens here, once: a bad value raises InputError naming ``section.key``, the value and what is
allowed.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mract.design.geometry import FixedGeometry
from mract.errors import InputError
from mract.physics.bh_curves import MATERIALS
from mract.physics.thermal import ThermalSpec


def _f(lo=None, hi=None, lo_open=False, choices=None, kind=float):
    return field(metadata={"lo": lo, "hi": hi, "lo_open": lo_open, "choices": choices, "kind": kind})


@dataclass(frozen=True)
class Variables:
    """Paper B section 2.4 design-variable ranges."""

    r_i_min_m: float = _f(0.0, 1.0, True)
    r_i_max_m: float = _f(0.0, 1.0, True)
    r_c_min_m: float = _f(0.0, 1.0, True)
    r_c_max_m: float = _f(0.0, 1.0, True)
    turns_min: int = _f(1, 100000, kind=int)
    turns_max: int = _f(1, 100000, kind=int)
    current_min_A: float = _f(0.0, 100.0, True)
    current_max_A: float = _f(0.0, 100.0, True)


@dataclass(frozen=True)
class Constraints:
    fluid_B_max_T: float = _f(0.0, 3.0, True)
    core_B_max_T: float = _f(0.0, 3.0, True)
    fluid_temp_max_C: float = _f(-50.0, 300.0)
    coil_temp_max_C: float = _f(-50.0, 400.0)


@dataclass(frozen=True)
class Materials:
    core: str = _f(choices=tuple(MATERIALS), kind=str)
    disks: str = _f(choices=tuple(MATERIALS), kind=str)
    fluid: str = _f(choices=("mrf132dg",), kind=str)


@dataclass(frozen=True)
class Optimizer:
    mode: str = _f(choices=("single", "multi"), kind=str)
    population: int = _f(4, 10000, kind=int)
    generations: int = _f(1, 10000, kind=int)
    seed: int = _f(0, 2**31 - 1, kind=int)


@dataclass(frozen=True)
class Fea:
    mesh_size_m: float = _f(1e-5, 0.01, True)
    current_points: int = _f(2, 50, kind=int)


@dataclass(frozen=True)
class Duty:
    """Optional [duty] table: the clutch slips at `slip_speed_rpm` while it transmits `torque_fraction`
    of its design torque. Its shear heat T omega enters the thermal circuit's fluid node
    (`mract.physics.thermal`); without a [duty] table the design keeps paper B's no-slip assumption."""

    slip_speed_rpm: float = _f(0.0, 10000.0)
    torque_fraction: float = _f(0.0, 1.0)
    # intermittent slip: the share of the time it slips (optional, default 1: always). The thermal
    # time constants are minutes, so the steady circuit sees the mean heat duty_cycle x T omega
    duty_cycle: float = field(default=1.0, metadata={"lo": 0.0, "hi": 1.0, "lo_open": False, "choices": None,
                                                     "kind": float, "optional": True})

    def slip_power_W(self, design_torque_Nm: float) -> float:
        """P_slip = d T omega with T = torque_fraction x the design torque (paper C eq. 2's T_c x slip) and
        d the duty cycle."""
        return self.duty_cycle * self.torque_fraction * design_torque_Nm * self.slip_speed_rpm * 2.0 * math.pi / 60.0


GEOMETRY_LIMITS = {
    "r_outer_m": (0.0, 1.0), "hole_radius_m": (0.0, 1.0), "gap_m": (1e-6, 0.01), "stator_disks": (1, 100),
    "disk_thickness_m": (1e-5, 0.02), "skeleton_m": (0.0, 0.1), "yoke_area_ratio": (0.1, 10.0),
    "stator_root_m": (0.0, 0.1), "housing_wall_m": (0.0, 0.1),
}
COIL_LIMITS = {
    "wire_diameter_m": (1e-5, 0.01), "wire_outer_diameter_m": (1e-5, 0.011), "resistivity_ohm_m": (1e-9, 1e-6),
    "temp_coeff_per_K": (0.0, 0.01),
}
THERMAL_LIMITS = {
    "ambient_C": (-50.0, 100.0), "convection_W_per_m2K": (0.1, 1e4), "emissivity": (0.0, 1.0),
    "coil_conductivity_W_per_mK": (0.01, 400.0), "insulation_thickness_m": (1e-6, 0.01),
    "insulation_conductivity_W_per_mK": (0.01, 100.0), "aluminium_conductivity_W_per_mK": (1.0, 500.0),
    "iron_conductivity_W_per_mK": (1.0, 500.0), "steel_conductivity_W_per_mK": (1.0, 500.0),
    "fluid_conductivity_W_per_mK": (0.01, 100.0),
}


@dataclass(frozen=True)
class DesignSpec:
    name: str
    description: str
    base_config: str  # actuator config (path or reference name) whose other sections the design keeps
    variables: Variables
    constraints: Constraints
    geometry: FixedGeometry
    thermal: ThermalSpec
    materials: Materials
    optimizer: Optimizer
    fea: Fea
    duty: Duty | None = None  # None: no slip heat (paper B's assumption)
    source: str = ""

    def replace(self, **changes) -> "DesignSpec":
        """A copy with dotted keys changed, e.g. replace(**{"geometry.gap_m": 4e-4}); validated again."""
        from mract.config import set_dotted

        return from_dict(set_dotted(to_dict(self), changes), source=f"{self.name} (modified)")


SECTIONS = ("variables", "constraints", "geometry", "coil", "thermal", "materials", "optimizer", "fea", "duty")


def _check_number(where: str, value: Any, lo, hi, lo_open=False, kind=float):
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(where, value, "an integer")
    else:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
            raise InputError(where, value, "a finite number")
        value = float(value)
    if lo is not None and (value < lo or (lo_open and value == lo)):
        raise InputError(where, value, (f"> {lo:g}" if lo_open else f">= {lo:g}") + (f" and <= {hi:g}" if hi is not None else ""))
    if hi is not None and value > hi:
        raise InputError(where, value, f">= {lo:g} and <= {hi:g}")
    return value


def _table(data: dict, name: str) -> dict:
    table = data.get(name)
    if not isinstance(table, dict):
        raise InputError(name, table, "a TOML table [" + name + "]")
    return table


def _build(cls, name: str, table: dict):
    known = {f.name: f for f in dataclasses.fields(cls)}
    for key in table:
        if key not in known:
            raise InputError(f"{name}.{key}", table[key], "known keys: " + ", ".join(known))
    kwargs = {}
    for key, f in known.items():
        if key not in table:
            if f.metadata.get("optional"):
                continue
            raise InputError(f"{name}.{key}", None, "a value (required)")
        meta, value = f.metadata, table[key]
        if meta["kind"] is str:
            if not isinstance(value, str) or (meta["choices"] and value not in meta["choices"]):
                raise InputError(f"{name}.{key}", value, "one of " + ", ".join(map(repr, meta["choices"])))
            kwargs[key] = value
        else:
            kwargs[key] = _check_number(f"{name}.{key}", value, meta["lo"], meta["hi"], meta["lo_open"], meta["kind"])
    return cls(**kwargs)


def _build_limits(name: str, table: dict, limits: dict, ints=()):
    for key in table:
        if key not in limits:
            raise InputError(f"{name}.{key}", table[key], "known keys: " + ", ".join(limits))
    kwargs = {}
    for key, (lo, hi) in limits.items():
        if key not in table:
            raise InputError(f"{name}.{key}", None, "a value (required)")
        kwargs[key] = _check_number(f"{name}.{key}", table[key], lo, hi, kind=int if key in ints else float)
    return kwargs


def from_dict(data: dict, source: str = "<dict>") -> DesignSpec:
    """Validate a parsed spec and return the `DesignSpec`."""
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise InputError("name", name, "a non-empty string")
    for key, value in data.items():
        if key not in SECTIONS and key not in ("name", "description", "base_config"):
            raise InputError(key, value, "a spec section: " + ", ".join(SECTIONS))
    base = data.get("base_config", "mra-150")
    if not isinstance(base, str):
        raise InputError("base_config", base, "an actuator config path or reference name")
    geo = _build_limits("geometry", _table(data, "geometry"), GEOMETRY_LIMITS, ints=("stator_disks",))
    coil = _build_limits("coil", _table(data, "coil"), COIL_LIMITS)
    fixed = FixedGeometry(**geo, **coil)
    thermal = ThermalSpec(**_build_limits("thermal", _table(data, "thermal"), THERMAL_LIMITS))
    spec = DesignSpec(
        name=name, description=str(data.get("description", "")), base_config=base,
        variables=_build(Variables, "variables", _table(data, "variables")),
        constraints=_build(Constraints, "constraints", _table(data, "constraints")),
        geometry=fixed, thermal=thermal,
        materials=_build(Materials, "materials", _table(data, "materials")),
        optimizer=_build(Optimizer, "optimizer", _table(data, "optimizer")),
        fea=_build(Fea, "fea", _table(data, "fea")),
        duty=_build(Duty, "duty", _table(data, "duty")) if "duty" in data else None,
        source=source,
    )
    _check_relations(spec)
    return spec


def _check_relations(spec: DesignSpec) -> None:
    v, g = spec.variables, spec.geometry
    for lo, hi in (("r_i_min_m", "r_i_max_m"), ("r_c_min_m", "r_c_max_m"), ("turns_min", "turns_max"),
                   ("current_min_A", "current_max_A")):
        if getattr(v, lo) >= getattr(v, hi):
            raise InputError(f"variables.{lo}", getattr(v, lo), f"< variables.{hi} = {getattr(v, hi):g}")
    if v.r_i_max_m >= g.r_outer_m:
        raise InputError("variables.r_i_max_m", v.r_i_max_m, f"< geometry.r_outer_m = {g.r_outer_m:g}")
    if g.wire_outer_diameter_m < g.wire_diameter_m:
        raise InputError("coil.wire_outer_diameter_m", g.wire_outer_diameter_m,
                         f">= coil.wire_diameter_m = {g.wire_diameter_m:g}")
    if spec.constraints.coil_temp_max_C <= spec.thermal.ambient_C:
        raise InputError("constraints.coil_temp_max_C", spec.constraints.coil_temp_max_C,
                         f"> thermal.ambient_C = {spec.thermal.ambient_C:g}")


def to_dict(spec: DesignSpec) -> dict:
    geo = dataclasses.asdict(spec.geometry)
    duty = {} if spec.duty is None else {"duty": dataclasses.asdict(spec.duty)}
    return {
        "name": spec.name, "description": spec.description, "base_config": spec.base_config,
        "variables": dataclasses.asdict(spec.variables), "constraints": dataclasses.asdict(spec.constraints),
        "geometry": {k: geo[k] for k in GEOMETRY_LIMITS}, "coil": {k: geo[k] for k in COIL_LIMITS},
        "thermal": dataclasses.asdict(spec.thermal), "materials": dataclasses.asdict(spec.materials),
        "optimizer": dataclasses.asdict(spec.optimizer), "fea": dataclasses.asdict(spec.fea), **duty,
    }


def resolve_path(name_or_path: str | Path) -> Path:
    from mract.config import resolve_config_path

    return resolve_config_path(name_or_path, field="spec")


def load(name_or_path: str | Path) -> DesignSpec:
    """Load and validate a design spec from a path or a name in configs/ (e.g. "mra-150-spec")."""
    from mract.config import read_toml

    path = resolve_path(name_or_path)
    return from_dict(read_toml(path, "spec"), source=str(path))


def dumps(spec: DesignSpec) -> str:
    """The spec as TOML (flat tables)."""
    from mract.config import _toml_value  # the same scalar formatting as actuator configs

    data = to_dict(spec)
    lines = [f"name = {_toml_value(data.pop('name'))}", f"description = {_toml_value(data.pop('description'))}",
             f"base_config = {_toml_value(data.pop('base_config'))}", ""]
    for section, table in data.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        lines.append("")
    return "\n".join(lines)
