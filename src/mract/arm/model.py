"""The arm config (TOML + the URDF it names) and its rigid-body model from Pinocchio.

M(q), the bias forces C(q, q') q' + g(q), gravity and Jacobians all come from Pinocchio (CRBA, RNEA,
frame Jacobians) on the URDF; nothing rigid-body is written here. Each joint carries its own
antagonistic clutch pair, built from a clutch actuator config (`mract.config`, made a pair with
`as_antagonistic_pair`) through the 1-DOF plant builder (`mract.sim.plant.build`), so the coil,
field and fluid chain is the one the single-joint simulator uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mract import config as actuator_config
from mract.config import _build_section, _spec, read_toml, resolve_config_path
from mract.errors import InputError
from mract.sim.plant import build as build_plant
from mract.sim.plant import static_torque, viscous_coefficient

RPM = 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class ArmMotor:
    rotor_inertia_kg_m2: float = _spec(5e-4, lo=0.0, lo_open=True)
    damping_Nm_s_per_rad: float = _spec(1e-4, lo=0.0)
    gear_ratio: float = _spec(100.0, lo=1.0)
    torque_limit_Nm: float = _spec(4.0, lo=0.0, lo_open=True)
    speed_kp_Nm_s_per_rad: float = _spec(0.05, lo=0.0)
    speed_ki_Nm_per_rad: float = _spec(0.5, lo=0.0)
    speed_limit_rpm: float = _spec(1000.0, lo=0.0, lo_open=True)
    speed_rpm: float = _spec(50.0, lo=0.0)


@dataclass(frozen=True)
class ArmControl:
    rate_Hz: float = _spec(1000.0, lo=1.0, hi=1e5)
    bandwidth_Hz: float = _spec(3.0, lo=0.0, lo_open=True, hi=100.0)
    damping_ratio: float = _spec(0.9, lo=0.0, lo_open=True, hi=5.0)
    deadband_Nm: float = _spec(0.05, lo=0.0)
    bias_A: float = _spec(0.0, lo=0.0)


@dataclass(frozen=True)
class ArmSim:
    plant_rate_Hz: float = _spec(10000.0, lo=1000.0, hi=1e7)
    seed: int = _spec(0, lo=0)


@dataclass(frozen=True)
class ArmJoint:
    name: str = _spec("j")
    clutch_config: str = _spec("antagonistic-joint")
    belt_ratio: float = _spec(2.0, lo=0.0, lo_open=True)
    damping_Nm_s_per_rad: float = _spec(0.5, lo=0.0)
    backlash_rad: float = _spec(0.0, lo=0.0, hi=0.5)
    output_inertia_kg_m2: float = _spec(0.0, lo=0.0)
    geared_torque_limit_Nm: float = _spec(200.0, lo=0.0, lo_open=True)


@dataclass(frozen=True)
class BodyRegion:
    """ISO/TS 15066 Annex A values of one body region (Tables A.2 and A.3)."""

    effective_mass_kg: float = _spec(1.0, lo=0.0, lo_open=True)
    spring_N_per_mm: float = _spec(10.0, lo=0.0, lo_open=True)
    quasi_static_force_N: float = _spec(100.0, lo=0.0, lo_open=True)
    quasi_static_pressure_N_per_cm2: float = _spec(100.0, lo=0.0, lo_open=True)
    transient_factor: float = _spec(2.0, lo=1.0, hi=2.0)

    @property
    def stiffness_N_per_m(self) -> float:
        return self.spring_N_per_mm * 1e3

    @property
    def force_limit_N(self) -> float:
        return self.transient_factor * self.quasi_static_force_N

    @property
    def pressure_limit_N_per_cm2(self) -> float:
        return self.transient_factor * self.quasi_static_pressure_N_per_cm2

    @property
    def energy_limit_J(self) -> float:
        """ISO/TS 15066 eq. A.5: E = F^2 / (2 k) at the permissible transient force."""
        return self.force_limit_N**2 / (2.0 * self.stiffness_N_per_m)


@dataclass(frozen=True)
class ArmConfig:
    name: str
    description: str
    urdf: Path
    tool_frame: str
    test_pose_rad: tuple
    gravity_m_s2: float
    motor: ArmMotor
    control: ArmControl
    sim: ArmSim
    joints: tuple
    contact_area_cm2: float
    regions: dict = field(default_factory=dict)
    min_tool_radius_m: float = 0.3


def _float_list(value, name: str, n: int) -> tuple:
    if not isinstance(value, list) or len(value) != n or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                                  for x in value):
        raise InputError(name, value, f"a list of {n} numbers")
    return tuple(float(x) for x in value)


INERTIA_RTOL = 1e-9  # relative slack of the triangle inequality (URDF values are printed decimals)


def validate_urdf_inertias(urdf: Path) -> None:
    """Every <inertial> of the URDF must be a rigid body's: mass > 0, the inertia tensor about the centre
    of mass positive definite, and its principal moments obeying the triangle inequality
    I_a <= I_b + I_c (I_a = integral of the squared distance from axis a; a sum of two such integrals
    bounds the third). Pinocchio accepts any symmetric tensor; a physics engine such as MuJoCo refuses
    these, and an impossible body silently changes M(q). Raises a one-line InputError naming the link."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as exc:
        raise InputError("urdf", str(urdf), f"well-formed XML ({exc})") from None
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name", "?")
        mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
        try:
            mass = float(mass_el.get("value")) if mass_el is not None else float("nan")
            keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
            ixx, ixy, ixz, iyy, iyz, izz = (float(inertia_el.get(k, "0")) for k in keys) if inertia_el is not None \
                else (float("nan"),) * 6
        except (TypeError, ValueError):
            raise InputError(f"urdf link {name}", "non-numeric mass or inertia", "numbers") from None
        if not (mass > 0 and math.isfinite(mass)):
            raise InputError(f"urdf link {name}.mass", mass, "> 0 kg")
        tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        if not np.all(np.isfinite(tensor)):
            raise InputError(f"urdf link {name}.inertia", tensor.tolist(), "finite numbers")
        p = np.linalg.eigvalsh(tensor)
        shown = [float(f"{x:.6g}") for x in p]
        if not p[0] > 0:
            raise InputError(f"urdf link {name}.inertia", shown, "principal moments > 0 (positive definite)")
        if p[2] > (p[0] + p[1]) * (1.0 + INERTIA_RTOL):
            raise InputError(f"urdf link {name}.inertia", shown,
                             f"principal moments with I_max <= I_a + I_b (triangle inequality: {shown[2]:g} > "
                             f"{shown[0]:g} + {shown[1]:g})")


def is_arm_config(data: dict) -> bool:
    """True when parsed TOML is an arm config (a URDF and [[joints]]) rather than an actuator config."""
    return "urdf" in data and isinstance(data.get("joints"), list)


def load_arm(name_or_path: str | Path) -> ArmConfig:
    """Load and validate an arm config (a path or a name in configs/, e.g. "cobot-5dof")."""
    path = resolve_config_path(name_or_path)
    data = read_toml(path, "config")
    if not is_arm_config(data):
        raise InputError("config", str(path), "an arm config (a urdf and [[joints]] tables, e.g. cobot-5dof)")
    known = {"name", "description", "urdf", "tool_frame", "test_pose_rad", "gravity_m_s2", "motor", "control",
             "sim", "joints", "contact"}
    for key in data:
        if key not in known:
            raise InputError(key, data[key], "known keys: " + ", ".join(sorted(known)))
    urdf = path.parent / str(data["urdf"])
    if not urdf.exists():
        raise InputError("urdf", str(data["urdf"]), f"a URDF file next to {path.name}")
    validate_urdf_inertias(urdf)
    joints = data["joints"]
    if not isinstance(joints, list) or not joints:
        raise InputError("joints", joints, "a non-empty array of [[joints]] tables")
    parsed = tuple(_build_section(f"joints[{k}]", ArmJoint, j) for k, j in enumerate(joints))
    for k, j in enumerate(parsed):
        resolve_config_path(j.clutch_config, field=f"joints[{k}].clutch_config")
    contact = data.get("contact", {})
    if not isinstance(contact, dict):
        raise InputError("contact", contact, "a TOML table")
    regions_tbl = contact.get("regions", {})
    if not isinstance(regions_tbl, dict):
        raise InputError("contact.regions", regions_tbl, "a table of body-region tables")
    regions = {name: _build_section(f"contact.regions.{name}", BodyRegion, tbl) for name, tbl in regions_tbl.items()}
    area = contact.get("contact_area_cm2", 4.0)
    if isinstance(area, bool) or not isinstance(area, (int, float)) or not area > 0:
        raise InputError("contact.contact_area_cm2", area, "> 0")
    for key in contact:
        if key not in ("regions", "contact_area_cm2", "min_tool_radius_m"):
            raise InputError(f"contact.{key}", contact[key], "known keys: contact_area_cm2, min_tool_radius_m, regions")
    r_min = contact.get("min_tool_radius_m", 0.3)
    if isinstance(r_min, bool) or not isinstance(r_min, (int, float)) or not (0 <= r_min < 10):
        raise InputError("contact.min_tool_radius_m", r_min, "a radius in [0, 10) m")
    gravity = data.get("gravity_m_s2", 9.81)
    if isinstance(gravity, bool) or not isinstance(gravity, (int, float)) or not gravity >= 0:
        raise InputError("gravity_m_s2", gravity, ">= 0")
    cfg = ArmConfig(
        name=str(data.get("name", path.stem)), description=str(data.get("description", "")), urdf=urdf,
        tool_frame=str(data.get("tool_frame", "tool")),
        test_pose_rad=_float_list(data.get("test_pose_rad", [0.0] * len(parsed)), "test_pose_rad", len(parsed)),
        gravity_m_s2=float(gravity),
        motor=_build_section("motor", ArmMotor, data.get("motor", {})),
        control=_build_section("control", ArmControl, data.get("control", {})),
        sim=_build_section("sim", ArmSim, data.get("sim", {})),
        joints=parsed, contact_area_cm2=float(area), regions=regions, min_tool_radius_m=float(r_min))
    ratio = cfg.sim.plant_rate_Hz / cfg.control.rate_Hz
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise InputError("control.rate_Hz", cfg.control.rate_Hz, f"a divisor of sim.plant_rate_Hz = {cfg.sim.plant_rate_Hz:g}")
    if cfg.motor.speed_rpm > cfg.motor.speed_limit_rpm:
        raise InputError("motor.speed_rpm", cfg.motor.speed_rpm, f"<= motor.speed_limit_rpm = {cfg.motor.speed_limit_rpm:g}")
    return cfg


class ArmModel:
    """Pinocchio model of the arm plus the per-joint clutch and transmission data the kernel needs."""

    def __init__(self, cfg: ArmConfig, mass_error: float = 0.0):
        """mass_error: scale every link's mass and inertia by (1 + mass_error) (the controller's model of
        a controller-plant mismatch study; the plant uses 0). Scaling keeps each body physical."""
        import pinocchio as pin

        self.check_mass_error(mass_error)
        self.pin = pin
        self.cfg = cfg
        self.mass_error = float(mass_error)
        self.model = pin.buildModelFromUrdf(str(cfg.urdf))
        if mass_error != 0.0:
            scale = 1.0 + float(mass_error)
            for i in range(1, self.model.njoints):
                body = self.model.inertias[i]
                self.model.inertias[i] = pin.Inertia(body.mass * scale, body.lever.copy(), body.inertia * scale)
        n = self.model.nv
        if n != len(cfg.joints) or self.model.nq != n:
            raise InputError("joints", len(cfg.joints), f"one [[joints]] table per revolute URDF joint ({n})")
        names = [self.model.names[i] for i in range(1, self.model.njoints)]
        for k, j in enumerate(cfg.joints):
            if j.name != names[k]:
                raise InputError(f"joints[{k}].name", j.name, f"the URDF joint in that place: {names[k]}")
        self.model.armature = np.array([j.output_inertia_kg_m2 for j in cfg.joints])
        self.model.gravity.linear = np.array([0.0, 0.0, -cfg.gravity_m_s2])
        if not self.model.existFrame(cfg.tool_frame):
            raise InputError("tool_frame", cfg.tool_frame, "a frame of the URDF")
        self.tool = self.model.getFrameId(cfg.tool_frame)
        self.data = self.model.createData()
        self.n = n
        self.beta = np.array([j.belt_ratio / cfg.motor.gear_ratio for j in cfg.joints])
        self.damping = np.array([j.damping_Nm_s_per_rad for j in cfg.joints])
        rates = {"sim.plant_rate_Hz": cfg.sim.plant_rate_Hz, "control.rate_Hz": cfg.control.rate_Hz}
        self.actuators = [actuator_config.as_antagonistic_pair(actuator_config.load(j.clutch_config)).replace(**rates)
                          for j in cfg.joints]
        self.kb = np.array([viscous_coefficient(a) for a in self.actuators])
        self.dt = 1.0 / cfg.sim.plant_rate_Hz
        self.steps_per_tick = int(round(cfg.sim.plant_rate_Hz / cfg.control.rate_Hz))

    @staticmethod
    def check_mass_error(mass_error) -> None:
        if isinstance(mass_error, bool) or not (isinstance(mass_error, (int, float)) and math.isfinite(mass_error)
                                                and -0.9 <= mass_error <= 10.0):
            raise InputError("--model-error", mass_error, "a relative mass error in [-0.9, 10] (0.1 = 10 % heavier)")

    # --- rigid body (Pinocchio) -------------------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        """M(q) with the clutch output inertias (armature) on the diagonal (CRBA)."""
        M = self.pin.crba(self.model, self.data, np.asarray(q, float))
        return np.triu(M) + np.triu(M, 1).T

    def bias(self, q, qd) -> np.ndarray:
        """C(q, q') q' + g(q) (RNEA with zero acceleration)."""
        return self.pin.nonLinearEffects(self.model, self.data, np.asarray(q, float), np.asarray(qd, float)).copy()

    def tool_jacobian(self, q):
        """Tool point position (world) and its 3 x n linear Jacobian (world-aligned)."""
        pin = self.pin
        q = np.asarray(q, float)
        jac = pin.computeFrameJacobian(self.model, self.data, q, self.tool, pin.LOCAL_WORLD_ALIGNED)[:3].copy()
        pin.updateFramePlacements(self.model, self.data)
        return self.data.oMf[self.tool].translation.copy(), jac

    def joint_positions(self, q) -> np.ndarray:
        """World positions of the joint origins and the tool point, for drawing the arm."""
        pin = self.pin
        pin.forwardKinematics(self.model, self.data, np.asarray(q, float))
        pin.updateFramePlacements(self.model, self.data)
        pts = [np.zeros(3)] + [self.data.oMi[i].translation.copy() for i in range(1, self.model.njoints)]
        pts.append(self.data.oMf[self.tool].translation.copy())
        return np.array(pts)

    def lambda_max(self, q, free=None) -> float:
        M = self.mass_matrix(q)
        if free is not None:
            M = M[np.ix_(free, free)]
        return float(np.linalg.eigvalsh(M)[-1])

    # --- clutches ---------------------------------------------------------------------------
    def clutch_torque(self, k: int, current_a):
        """Steady yield torque T_m(i) of joint k's clutches (the 1-DOF static map), N m."""
        return static_torque(self.actuators[k], current_a)

    def torque_per_amp(self, k: int, at_a: float = 0.2) -> float:
        """Secant torque per ampere of joint k's clutch at `at_a` (allocation gain)."""
        return float((self.clutch_torque(k, at_a) - self.clutch_torque(k, 0.0)) / at_a)

    def current_limit(self, k: int) -> float:
        return self.actuators[k].coil.current_limit_A

    def clutch_arrays(self):
        """cp (2n x N_CP) and initial cs (2n x N_CS) in the 1-DOF kernel's layout; rows 2k (CCW) and 2k+1 (CW)."""
        cps, css = [], []
        for act in self.actuators:
            plant = build_plant(act)
            cps.append(plant.cp)
            css.append(plant.cs)
        return np.vstack(cps), np.vstack(css)
