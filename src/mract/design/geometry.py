"""Geometry of a multi-disk MR clutch with a built-in coil (paper B Fig. 2b and Fig. 3).

Radially, from the axis: wiring hole (r_ho) | pure-iron rotor core (to r_c) | coil (build b) |
aluminium disk skeleton | working annulus of interleaved disks r_i..r_o | stator-disk roots and
aluminium stator to the housing mantle. Axially: two pure-iron rotor yokes of thickness t_y close the
coil window and the disk pack of height h_c, so h = h_c + 2 t_y (paper B's constraint h = h_c + 2h_y).

Paper B's disk count relation: N = 2 N_s = 2 (N_r + 1) fluid gaps for N_s stator disks and
N_r = N_s - 1 rotor disks (the two yoke faces act as the outermost rotor faces).

All lengths in metres. `build` derives everything else; `relations` returns the geometric
inequalities as g <= 0 (the optimizer's constraints); `validate` turns the first violated one into an
InputError naming it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mract.errors import InputError

RHO_IRON = 7870.0  # kg/m^3, pure iron
RHO_STEEL = 7650.0  # kg/m^3, 3 % Si electrical steel
RHO_COPPER = 8960.0
RHO_ALUMINIUM = 2700.0
RHO_FLUID = 3090.0  # MRF-132DG datasheet density (3.09 g/cm^3)
MIN_CORE_WALL_M = 1e-3  # chosen: the core must keep 1 mm of iron around the wiring hole


@dataclass(frozen=True)
class FixedGeometry:
    """The geometry a spec fixes (chosen values for what paper B leaves out)."""

    r_outer_m: float
    hole_radius_m: float
    gap_m: float
    stator_disks: int
    disk_thickness_m: float
    skeleton_m: float  # radial room for the aluminium disk skeleton between coil and r_i
    yoke_area_ratio: float  # yoke section at r_c (2 pi r_c t_y) over the core section pi (r_c^2 - r_ho^2)
    stator_root_m: float  # radial room beyond r_o for the stator-disk roots and spacers
    housing_wall_m: float
    wire_diameter_m: float  # bare copper
    wire_outer_diameter_m: float  # with enamel
    resistivity_ohm_m: float  # copper at 20 C
    temp_coeff_per_K: float


@dataclass(frozen=True)
class Geometry:
    fixed: FixedGeometry
    r_i: float
    r_c: float
    turns: int
    # derived
    gaps: int
    rotor_disks: int
    h_c: float  # disk pack = coil window height
    turns_per_layer: int
    layers: int
    build: float  # radial build of the winding
    r_w: float  # outer radius of the winding
    l_a: float  # coil build + skeleton: the room r_c + l_a = r_i asks for
    t_y: float  # yoke thickness
    h: float  # total axial length of the rotor, h_c + 2 t_y
    r_s: float  # stator-disk root radius
    r_h: float  # housing mantle radius
    wire_length_m: float
    resistance_20C_ohm: float
    mass_kg: float
    rotor_inertia_kg_m2: float
    mass_copper_kg: float
    mass_iron_kg: float  # core and yokes
    mass_disks_kg: float
    mass_fluid_kg: float
    mass_aluminium_kg: float  # skeleton and housing

    @property
    def r_o(self) -> float:
        return self.fixed.r_outer_m

    @property
    def r_ho(self) -> float:
        return self.fixed.hole_radius_m

    @property
    def core_area_m2(self) -> float:
        return math.pi * (self.r_c**2 - self.r_ho**2)

    @property
    def fluid_area_m2(self) -> float:
        return math.pi * (self.r_o**2 - self.r_i**2)

    def resistance_ohm(self, temp_c: float) -> float:
        """Coil resistance at temp_c: R20 (1 + alpha (T - 20 C)), copper alpha = 0.00393 /K."""
        return self.resistance_20C_ohm * (1.0 + self.fixed.temp_coeff_per_K * (temp_c - 20.0))


def _annulus_mass(rho: float, r_in: float, r_out: float, height: float) -> float:
    return rho * math.pi * max(r_out**2 - r_in**2, 0.0) * height


def _annulus_inertia(mass: float, r_in: float, r_out: float) -> float:
    return 0.5 * mass * (r_in**2 + r_out**2)


def build(fixed: FixedGeometry, r_i: float, r_c: float, turns: int) -> Geometry:
    """Derive the full geometry from the fixed part and paper B's design variables (r_i, r_c, n)."""
    f = fixed
    n_s = f.stator_disks
    gaps = 2 * n_s  # paper B: N = 2 N_s = 2 (N_r + 1)
    rotor_disks = n_s - 1
    disks = n_s + rotor_disks
    h_c = gaps * f.gap_m + disks * f.disk_thickness_m
    tpl = max(int(math.floor(h_c / f.wire_outer_diameter_m + 1e-9)), 0)
    layers = int(math.ceil(turns / tpl)) if tpl > 0 else 0
    build_m = layers * f.wire_outer_diameter_m
    r_w = r_c + build_m
    t_y = f.yoke_area_ratio * max(r_c**2 - f.hole_radius_m**2, 0.0) / (2.0 * r_c)
    # wire length: full layers of tpl turns, the last one partial, each turn at its layer's radius
    length = 0.0
    left = turns
    for k in range(layers):
        in_layer = min(tpl, left)
        length += in_layer * 2.0 * math.pi * (r_c + (k + 0.5) * f.wire_outer_diameter_m)
        left -= in_layer
    r20 = f.resistivity_ohm_m * length / (math.pi * f.wire_diameter_m**2 / 4.0)
    r_s = f.r_outer_m + f.stator_root_m
    r_h = r_s + f.housing_wall_m
    h = h_c + 2.0 * t_y

    # masses (rotor: core, yokes, coil, skeleton, rotor disks; stator: stator disks, housing; fluid)
    m_core = _annulus_mass(RHO_IRON, f.hole_radius_m, r_c, h_c)
    m_yokes = 2 * _annulus_mass(RHO_IRON, f.hole_radius_m, f.r_outer_m, t_y)
    m_coil = RHO_COPPER * length * math.pi * f.wire_diameter_m**2 / 4.0
    m_skel = _annulus_mass(RHO_ALUMINIUM, r_w, r_i, h_c)
    m_rdisks = rotor_disks * _annulus_mass(RHO_STEEL, r_i, f.r_outer_m, f.disk_thickness_m)
    m_sdisks = n_s * _annulus_mass(RHO_STEEL, r_i, r_s, f.disk_thickness_m)
    m_housing = _annulus_mass(RHO_ALUMINIUM, r_s, r_h, h) + 2 * _annulus_mass(RHO_ALUMINIUM, f.r_outer_m, r_h,
                                                                              f.housing_wall_m)
    m_fluid = _annulus_mass(RHO_FLUID, r_i, r_s, gaps * f.gap_m)
    mass = m_core + m_yokes + m_coil + m_skel + m_rdisks + m_sdisks + m_housing + m_fluid
    inertia = (_annulus_inertia(m_core, f.hole_radius_m, r_c) + _annulus_inertia(m_yokes, f.hole_radius_m, f.r_outer_m)
               + _annulus_inertia(m_coil, r_c, r_w) + _annulus_inertia(m_skel, r_w, r_i)
               + _annulus_inertia(m_rdisks, r_i, f.r_outer_m))
    return Geometry(fixed=f, r_i=r_i, r_c=r_c, turns=int(turns), gaps=gaps, rotor_disks=rotor_disks, h_c=h_c,
                    turns_per_layer=tpl, layers=layers, build=build_m, r_w=r_w, l_a=build_m + f.skeleton_m,
                    t_y=t_y, h=h, r_s=r_s, r_h=r_h, wire_length_m=length, resistance_20C_ohm=r20,
                    mass_kg=mass, rotor_inertia_kg_m2=inertia, mass_copper_kg=m_coil, mass_iron_kg=m_core + m_yokes,
                    mass_disks_kg=m_rdisks + m_sdisks, mass_fluid_kg=m_fluid, mass_aluminium_kg=m_skel + m_housing)


def relations(g: Geometry) -> dict[str, float]:
    """Paper B's geometric constraints as values that must be <= 0 (metres).

    `r_ho < r_c` keeps MIN_CORE_WALL_M of iron; `r_c + l_a = r_i` is posed as r_c + l_a <= r_i (the coil
    and skeleton must fit; torque falls as r_i grows, so the optimum makes it an equality);
    h = h_c + 2 h_y holds by construction in `build`. `r_i < r_o` keeps a working annulus.
    """
    return {
        "r_ho < r_c": g.r_ho + MIN_CORE_WALL_M - g.r_c,
        "r_c + l_a = r_i": g.r_c + g.l_a - g.r_i,
        "r_i < r_o": g.r_i + 1e-3 - g.r_o,
        "wire fits the window height": g.fixed.wire_outer_diameter_m - g.h_c,
    }


def validate(g: Geometry) -> Geometry:
    """Raise InputError naming the first violated geometric relation; return g when all hold."""
    for name, value in relations(g).items():
        if value > 1e-12:
            raise InputError(f"geometry ({name})", _describe(g, name), "a geometry where " + name)
    return g


def _describe(g: Geometry, name: str) -> str:
    mm = 1e3
    if name == "r_ho < r_c":
        return f"r_ho = {g.r_ho * mm:.2f} mm, r_c = {g.r_c * mm:.2f} mm (core wall must be >= 1 mm)"
    if name == "r_c + l_a = r_i":
        return (f"r_c + l_a = {g.r_c * mm:.2f} + {g.l_a * mm:.2f} mm > r_i = {g.r_i * mm:.2f} mm "
                f"({g.turns} turns in {g.layers} layers)")
    if name == "r_i < r_o":
        return f"r_i = {g.r_i * mm:.2f} mm, r_o = {g.r_o * mm:.2f} mm"
    return f"wire {g.fixed.wire_outer_diameter_m * mm:.2f} mm, window height {g.h_c * mm:.2f} mm"
