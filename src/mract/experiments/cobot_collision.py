"""`cobot-collision`: the arm on a trajectory hits ISO/TS 15066 body regions (Annex A transient contact).

The task: from a forward-reaching pose the base joint sweeps the tool sideways at 2 rad/s (a fast
pick-and-place move); a body region (free effective mass m_H on a spring k, Annex A) stands on
the sweep. Three arms follow the same joint-space trajectory with the same tracker targets:

* `mr-limited`: the MR arm with its motor at `safe_motor_rpm` for that region (the speed
  `mract safe-speed` prints), so every joint is held to beta_k q'_mot and the arm's kinetic
  energy to the whole-arm eq. 15 bound;
* `mr-full-speed`: the same MR arm with the motor at its full speed;
* `geared`: stiff geared joint actuators (a speed-servoed motor per joint through a rigid gearbox, its
  torque limited to `geared_torque_limit_Nm`), no clutches: what a user would otherwise build.

Per region and variant: the peak contact force (every plant step), the energy transferred to the body
region in the standard's sense (Annex A.3: the deformation energy at the peak force, F^2 / (2 k)),
and whether force and pressure stay within the region's permissible transient values (2 x the
quasi-static values of Table A.2).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mract.arm.control import GearedTracker, JointTracker
from mract.arm.figures import animate, speeds_vs_bounds
from mract.arm.loop import Contact, simulate_arm
from mract.arm.model import ArmModel, load_arm
from mract.arm.safety import safe_motor_rpm, workspace_poses
from mract.experiments.registry import register, write_metrics
from mract.report import figures

POSE = np.array([-0.3, 0.8, 0.6, 0.3, 0.0])  # chosen: tool reaching forward ~0.8 m; base joint starts at -0.3 rad
SWEEP_RAD_S = 2.0  # chosen: commanded base-joint speed of the task
RAMP_S = 0.1
AFTER_CONTACT_S = 0.4
VARIANTS = ("mr-limited", "mr-full-speed", "geared")


def sweep_reference(speed: float):
    """Base joint from POSE[0] at `speed` (after a linear speed ramp of RAMP_S); the others hold POSE."""

    def reference(t):
        ramp = min(t, RAMP_S)
        pos = 0.5 * speed * ramp * ramp / RAMP_S + speed * max(0.0, t - RAMP_S)
        q = POSE.copy()
        qd = np.zeros_like(POSE)
        q[0] += pos
        qd[0] = speed * min(1.0, t / RAMP_S)
        return q, qd

    return reference


def region_contact(model: ArmModel, region) -> Contact:
    """The region's surface: the vertical plane through the base axis at yaw 0, facing the sweep."""
    return Contact(region.stiffness_N_per_m, region.effective_mass_kg, np.array([0.0, 1.0, 0.0]), 0.0)


def run_variant(model: ArmModel, region, variant: str, motor_rpm: float):
    contact = region_contact(model, region)
    reference = sweep_reference(SWEEP_RAD_S)
    joint_speed = min(SWEEP_RAD_S, model.beta[0] * motor_rpm * 2 * math.pi / 60) if variant != "geared" else SWEEP_RAD_S
    duration = RAMP_S + abs(POSE[0]) / joint_speed + AFTER_CONTACT_S
    if variant == "geared":
        ctrl = GearedTracker(model.n, reference)
        return simulate_arm(model, duration, ctrl, q0=POSE, contact=contact, geared=True, log_every=5)
    ctrl = JointTracker(model.cfg, reference, motor_rpm)
    return simulate_arm(model, duration, ctrl, q0=POSE, contact=contact, motor_rpm0=motor_rpm, log_every=5)


@register("cobot-collision", default_config="cobot-5dof", paper="C", config_kind="arm",
          quick_kwargs={"regions": ["hand"]},
          smoke_kwargs={"regions": ["hand"]},
          summary="ISO/TS 15066 transient collisions of the 5-DOF arm: MR at the safe speed, MR at full speed, geared",
          reference={})
def run(config_ref: str | Path | None, out: Path, regions: list[str] | None = None) -> dict:
    model = ArmModel(load_arm(config_ref or "cobot-5dof"))
    cfg = model.cfg
    names = list(cfg.regions) if regions is None else regions
    poses = workspace_poses(model)
    area = cfg.contact_area_cm2
    peak = {v: {} for v in VARIANTS}
    energy = {v: {} for v in VARIANTS}
    within = {v: {} for v in VARIANTS}
    pressure = {v: {} for v in VARIANTS}
    safe = {}
    shown = {}
    for name in names:
        region = cfg.regions[name]
        safe[name] = safe_motor_rpm(model, name, poses)
        for variant in VARIANTS:
            rpm = safe[name] if variant == "mr-limited" else cfg.motor.speed_limit_rpm
            res = run_variant(model, region, variant, rpm)
            f = res.stats["contact_force_max_N"]
            peak[variant][name] = f
            energy[variant][name] = res.stats["contact_energy_max_J"]
            pressure[variant][name] = f / area
            within[variant][name] = bool(f <= region.force_limit_N and f / area <= region.pressure_limit_N_per_cm2)
            res.save(out / f"cobot_collision_{variant}_{name}.parquet", every=2)
            if name == names[0]:
                shown[variant] = res
    metrics = {
        "peak_force_N": peak,
        "transferred_energy_J": energy,
        "within_limit": within,
        "peak_pressure_N_per_cm2": pressure,
        "safe_motor_rpm": safe,
        "force_limit_N": {n: cfg.regions[n].force_limit_N for n in names},
        "energy_limit_J": {n: cfg.regions[n].energy_limit_J for n in names},
        "pressure_limit_N_per_cm2": {n: cfg.regions[n].pressure_limit_N_per_cm2 for n in names},
        "full_motor_rpm": cfg.motor.speed_limit_rpm,
        "mr_limited_within_everywhere": all(within["mr-limited"].values()),
    }
    _plot(metrics, names, out / "cobot_collision_forces.png")
    for variant, res in shown.items():
        speeds_vs_bounds(res, out / f"cobot_collision_speeds_{variant}.png", joints=[0, 1],
                         title=f"{variant}: {names[0]}, dotted: +-input speed")
    animate(shown["mr-full-speed"], out / "cobot_collision_arm.gif", frames=30, contact_point=[0.0, 0.0, 0.0])
    return write_metrics(out, metrics)


def _plot(metrics, names, path):
    fig, axes = figures.subplots(1, 1, size=(7.0, 3.8))
    ax = axes[0, 0]
    x = np.arange(len(names))
    for i, variant in enumerate(VARIANTS):
        ax.bar(x + (i - 1) * 0.25, [metrics["peak_force_N"][variant][n] for n in names], 0.25, label=variant)
    ax.plot(x, [metrics["force_limit_N"][n] for n in names], "k_", ms=30, mew=2, label="ISO/TS 15066 transient limit")
    ax.set_xticks(x, names)
    ax.set_yscale("log")
    ax.set_ylabel("peak contact force [N]")
    ax.legend()
    figures.save(fig, path)
