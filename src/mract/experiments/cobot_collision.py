"""`cobot-collision`: the arm on a trajectory hits ISO/TS 15066 body regions (Annex A transient contact).

The task: from a forward-reaching pose the base joint sweeps the tool sideways at 2 rad/s (a fast
pick-and-place move); a body region (free effective mass m_H on a spring k, Annex A) stands on
the sweep. Five arms follow the same joint-space trajectory with the same tracker targets:

* `mr-limited`: the MR arm, its clutch currents capped at MR_CURRENT_CAP_A and its motor at the safe
  speed of `safety.region_check` for that region over the task's poses and contact normal (the bound
  counts the kinetic energy and the clutches' push through the contact, quasi-static clamp included);
* `mr-full-speed`: the same MR arm with the motor at its full speed and the coil's current limit;
* `geared`: stiff geared joint actuators (a speed-servoed motor per joint through a rigid gearbox, its
  torque limited to `geared_torque_limit_Nm`), no clutches, at the task's 2 rad/s;
* `geared-same-speed`: the geared arm at mr-limited's base-joint speed (the fair same-speed comparison);
* `geared-pfl`: a power-and-force-limited geared arm: its joint torques capped at the MR clutches' T_m
  at the same current cap, its speed set by the same contact bound to the same region limits.

Per region and variant: the peak contact force (every plant step), the energy transferred to the body
region in the standard's sense (Annex A.3: the deformation energy at the peak force, F^2 / (2 k)),
and whether force and pressure stay within the region's permissible transient values (2 x the
quasi-static values of Table A.2). `mr_over_geared_margin[region][case]` is (F_case - F_mr-limited) /
F_T: how much less of the region's transient force limit the MR arm uses than each geared case.
The contact bound itself is checked against simulated contacts at VALIDATION_POSES random collaborative
poses per region (`mract.arm.contact_validation`): `transferred_energy_over_bound_max`,
`bound_tightness_median` (median simulated E / E_hat) and, as the negative control, how often the
former kinetic-only bound is exceeded.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from mract.arm import contact_validation, safety
from mract.arm.control import GearedTracker, JointTracker
from mract.arm.figures import animate, speeds_vs_bounds
from mract.arm.loop import Contact, simulate_arm
from mract.arm.model import RPM, ArmModel, load_arm
from mract.experiments.registry import register
from mract.report import figures
from mract.report.metrics import write_metrics

POSE = np.array([-0.3, 0.8, 0.6, 0.3, 0.0])  # chosen: tool reaching forward ~0.8 m; base joint starts at -0.3 rad
SWEEP_RAD_S = 2.0  # chosen: commanded base-joint speed of the task
RAMP_S = 0.1
AFTER_CONTACT_S = 0.4
MR_CURRENT_CAP_A = 0.5  # chosen: the MR arm's clutch current cap in collaborative mode (52.5 N m on j1-j3)
NORMAL = np.array([0.0, 1.0, 0.0])  # the region's surface normal: the plane y = 0, facing the sweep
VARIANTS = ("mr-limited", "mr-full-speed", "geared", "geared-same-speed", "geared-pfl")
GEARED_CASES = ("geared", "geared-same-speed", "geared-pfl")
VALIDATION_POSES = 200  # per region: the bound against simulated contacts (`mract.arm.contact_validation`)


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


def task_poses(count: int = 31) -> np.ndarray:
    """The poses the sweep passes through up to and just past the contact (base joint -0.3 .. +0.05 rad)."""
    poses = np.tile(POSE, (count, 1))
    poses[:, 0] = np.linspace(POSE[0], 0.05, count)
    return poses


def region_contact(model: ArmModel, region) -> Contact:
    """The region's surface: the vertical plane through the base axis at yaw 0, facing the sweep."""
    return Contact(region.stiffness_N_per_m, region.effective_mass_kg, NORMAL.copy(), 0.0)


def geared_pfl(model: ArmModel, region) -> tuple[float, np.ndarray]:
    """The power-and-force-limited geared arm for the region: its joint torques capped at the MR clutch's
    T_m at MR_CURRENT_CAP_A (the same push as the MR arm) and its sweep speed set by the same contact bound
    (`safety.force_bound`): F_hat = P + sqrt(P^2 + 2 k E0) <= F_T with E0 = min(1/2 m_H v_n^2, 1/2 M_11 q'_1^2),
    v_n = |J_n1| q'_1 (only the base joint moves), at every task pose. Returns (base-joint speed rad/s, limits)."""
    limits = np.array([float(model.clutch_torque(k, MR_CURRENT_CAP_A)) for k in range(model.n)])
    f_t, f_qs = safety.region_limits(region, model.cfg.contact_area_cm2)
    k = region.stiffness_N_per_m
    speed = SWEEP_RAD_S
    for q in task_poses():
        terms = safety.pose_terms(model, q)
        p_qs, p_dyn = safety.push_forces(terms, NORMAL[None, :], limits)
        push = max(float(p_qs[0]), float(p_dyn[0]))
        if 2.0 * push >= f_t or p_qs[0] > f_qs:
            return 0.0, limits
        m11 = float(model.mass_matrix(q)[0, 0])
        jn1 = abs(float(NORMAL @ terms["J"][:, 0]))
        c = min(0.5 * region.effective_mass_kg * jn1**2, 0.5 * m11)
        speed = min(speed, math.sqrt(f_t * (f_t - 2.0 * push) / (2.0 * k) / c))
    return speed, limits


def _geared_model(model: ArmModel, limits) -> ArmModel:
    joints = tuple(dataclasses.replace(j, geared_torque_limit_Nm=float(t)) for j, t in zip(model.cfg.joints, limits))
    return ArmModel(dataclasses.replace(model.cfg, joints=joints))


def run_variant(model: ArmModel, region, variant: str, motor_rpm: float, joint_speed: float | None = None,
                geared_model: ArmModel | None = None):
    contact = region_contact(model, region)
    if variant.startswith("geared"):
        speed = SWEEP_RAD_S if joint_speed is None else joint_speed
        duration = RAMP_S + abs(POSE[0]) / speed + AFTER_CONTACT_S
        ctrl = GearedTracker(model.n, sweep_reference(speed))
        return simulate_arm(geared_model or model, duration, ctrl, q0=POSE, contact=contact, geared=True, log_every=5)
    reference = sweep_reference(SWEEP_RAD_S)
    speed = min(SWEEP_RAD_S, model.beta[0] * motor_rpm * RPM)
    duration = RAMP_S + abs(POSE[0]) / speed + AFTER_CONTACT_S
    cap = MR_CURRENT_CAP_A if variant == "mr-limited" else None
    ctrl = JointTracker(model.cfg, reference, motor_rpm, i_max_a=cap)
    return simulate_arm(model, duration, ctrl, q0=POSE, contact=contact, motor_rpm0=motor_rpm, log_every=5)


@register("cobot-collision", default_config="cobot-5dof", paper="C", config_kind="arm",
          quick_kwargs={"regions": ["hand"], "validation_poses": 20},
          smoke_kwargs={"regions": ["hand"], "validation_poses": 20},
          summary="ISO/TS 15066 collisions of the 5-DOF arm: MR at the safe speed and at full speed against geared "
                  "arms at full speed, at MR's speed and power-and-force limited; the contact bound against simulation",
          reference={})
def run(config_ref: str | Path | None, out: Path, regions: list[str] | None = None,
        validation_poses: int = VALIDATION_POSES, seed: int = 0) -> dict:
    import pandas as pd

    model = ArmModel(load_arm(config_ref or "cobot-5dof"))
    cfg = model.cfg
    names = list(cfg.regions) if regions is None else regions
    area = cfg.contact_area_cm2
    peak = {v: {} for v in VARIANTS}
    energy = {v: {} for v in VARIANTS}
    within = {v: {} for v in VARIANTS}
    pressure = {v: {} for v in VARIANTS}
    joint_speed = {v: {} for v in VARIANTS}
    bound = {"force_bound_N": {}, "energy_bound_J": {}}
    safe, shown = {}, {}
    for name in names:
        region = cfg.regions[name]
        check = safety.region_check(model, name, task_poses(), NORMAL[None, :], MR_CURRENT_CAP_A)
        safe[name] = check["motor_speed_rpm"]
        w = safe[name] * RPM
        f_hat = e_hat = 0.0
        for q in task_poses():
            f, e, _ = safety.contact_bound(model, region, safety.pose_terms(model, q), NORMAL, MR_CURRENT_CAP_A, w)
            f_hat, e_hat = max(f_hat, float(f[0])), max(e_hat, float(e[0]))
        bound["force_bound_N"][name], bound["energy_bound_J"][name] = f_hat, e_hat
        pfl_speed, pfl_limits = geared_pfl(model, region)
        speeds = {"mr-limited": min(SWEEP_RAD_S, model.beta[0] * w),
                  "mr-full-speed": min(SWEEP_RAD_S, model.beta[0] * cfg.motor.speed_limit_rpm * RPM),
                  "geared": SWEEP_RAD_S}
        speeds["geared-same-speed"] = speeds["mr-limited"]
        speeds["geared-pfl"] = pfl_speed
        for variant in VARIANTS:
            joint_speed[variant][name] = speeds[variant]
            if speeds[variant] <= 0.0:
                peak[variant][name] = energy[variant][name] = pressure[variant][name] = 0.0
                within[variant][name] = True
                continue
            rpm = safe[name] if variant == "mr-limited" else cfg.motor.speed_limit_rpm
            gm = _geared_model(model, pfl_limits) if variant == "geared-pfl" else None
            res = run_variant(model, region, variant, rpm, joint_speed=speeds[variant], geared_model=gm)
            f = res.stats["contact_force_max_N"]
            peak[variant][name] = f
            energy[variant][name] = res.stats["contact_energy_max_J"]
            pressure[variant][name] = f / area
            within[variant][name] = bool(f <= region.force_limit_N and f / area <= region.pressure_limit_N_per_cm2)
            res.save(out / f"cobot_collision_{variant}_{name}.parquet", every=2)
            if name == names[0]:
                shown[variant] = res
    # MR's margin over each geared case: how much less of the region's transient force limit it uses
    margin = {case: {n: (peak[case][n] - peak["mr-limited"][n]) / cfg.regions[n].force_limit_N for n in names}
              for case in GEARED_CASES}
    rows = contact_validation.sample_contacts(model, names, validation_poses, seed=seed)
    pd.DataFrame(rows).to_parquet(out / "cobot_collision_bound_validation.parquet", index=False)
    validation = contact_validation.summary(rows)
    metrics = {
        "peak_force_N": peak,
        "transferred_energy_J": energy,
        "within_limit": within,
        "peak_pressure_N_per_cm2": pressure,
        "base_joint_speed_rad_s": joint_speed,
        "safe_motor_rpm": safe,
        "mr_current_cap_A": MR_CURRENT_CAP_A,
        "mr_limited_force_bound_N": bound["force_bound_N"],
        "mr_limited_energy_bound_J": bound["energy_bound_J"],
        "mr_over_geared_margin": {n: {case: margin[case][n] for case in GEARED_CASES} for n in names},
        "force_limit_N": {n: cfg.regions[n].force_limit_N for n in names},
        "energy_limit_J": {n: cfg.regions[n].energy_limit_J for n in names},
        "pressure_limit_N_per_cm2": {n: cfg.regions[n].pressure_limit_N_per_cm2 for n in names},
        "full_motor_rpm": cfg.motor.speed_limit_rpm,
        "mr_limited_within_everywhere": all(within["mr-limited"].values()),
        "validation_poses_per_region": validation_poses,
        **validation,
    }
    _plot(metrics, names, out / "cobot_collision_forces.png")
    for variant, res in shown.items():
        dotted = "servo speed command" if variant.startswith("geared") else "+-input speed"
        speeds_vs_bounds(res, out / f"cobot_collision_speeds_{variant}.png", joints=[0, 1],
                         title=f"{variant}: {names[0]}, dotted: {dotted}")
    contact_force_plot(shown, out / "cobot_collision_contact_force.png", names[0], cfg.regions[names[0]].force_limit_N)
    animate(shown["mr-full-speed"], out / "cobot_collision_arm.gif", frames=30, contact_point=[0.0, 0.0, 0.0])
    return write_metrics(out, metrics)


def contact_force_plot(results: dict, path, region_name: str, limit_N: float):
    """Contact force against time from the first touch, one line per variant."""
    fig, axes = figures.subplots(1, 1, size=(7.0, 3.8))
    ax = axes[0, 0]
    for variant, res in results.items():
        f = res.log["contact_force_N"]
        t = res.log["t_s"]
        if not np.any(f > 0):
            continue
        t0 = t[np.argmax(f > 0)]
        keep = (t >= t0 - 0.005) & (t <= t0 + 0.15)
        ax.plot((t[keep] - t0) * 1e3, f[keep], lw=0.9, label=variant)
    ax.axhline(limit_N, color="k", ls="--", lw=0.8, label="ISO/TS 15066 transient limit")
    ax.set_xlabel("time from first contact [ms]")
    ax.set_ylabel(f"contact force, {region_name} [N]")
    ax.legend(fontsize=7)
    figures.save(fig, path)


def _plot(metrics, names, path):
    fig, axes = figures.subplots(1, 1, size=(7.0, 3.8))
    ax = axes[0, 0]
    x = np.arange(len(names))
    for i, variant in enumerate(VARIANTS):
        ax.bar(x + (i - 2) * 0.16, [metrics["peak_force_N"][variant][n] for n in names], 0.16, label=variant)
    ax.plot(x, [metrics["force_limit_N"][n] for n in names], "k_", ms=30, mew=2, label="ISO/TS 15066 transient limit")
    ax.set_xticks(x, names)
    ax.set_yscale("log")
    ax.set_ylabel("peak contact force [N]")
    ax.legend(fontsize=7)
    figures.save(fig, path)
