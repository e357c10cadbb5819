"""`cobot-locked`: paper C's joint-2 tests on the whole arm with joints 1, 3, 4, 5 locked.

Paper C tests joint 2 of the 5-DOF robot with its upper joints out of the way. Here the full arm
model runs with the other four joints locked in the test pose, the shared motor a body with its PI
drive, and gravity removed as the paper removes it from its measurements (and as the 1-DOF
`antagonistic-joint` config treats the joint as balanced):

* torque-velocity (Fig. 11-13): clutch 2+ at 0.2 A (15 N m), motor at 50 rpm (inputs +-6 deg/s),
  joint 2 moved externally, q = 20 deg sin(2 t) (+-40 deg/s), as in `torque-velocity`;
* safe-energy (Fig. 14): the motor limit of the whole-arm eq. 15 for 10 mJ (joint 2 the only
  free joint: lambda_max = M_22 = 1.824 kg m^2 -> 50 rpm), commanded below it by the bound on the
  drive's speed-loop overshoot (`safety.speed_loop_overshoot_rad_s`: joint 2's clutches at up to
  0.2 A swing the motor's load), the joint tracking +-3.5 deg/s strokes under the arm tracker with
  pushes of the `safe-energy` experiment. `energy_above_limit_s`: time above 10 mJ outside the pushes.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from mract.arm.control import JointTracker, OpenLoop
from mract.arm.figures import animate, speeds_vs_bounds
from mract.arm.loop import simulate_arm
from mract.arm.model import RPM, ArmModel, load_arm
from mract.arm.safety import energy_limited_motor_rpm, speed_loop_overshoot_rad_s
from mract.experiments import safe_energy, torque_velocity
from mract.experiments.registry import register
from mract.report import figures
from mract.report.metrics import write_metrics

DEG = 180.0 / math.pi
JOINT = 1  # joint 2
LOCKED = ["locked", "free", "locked", "locked", "locked"]
TV_DURATION_S = 2.0 * (2.0 * math.pi / torque_velocity.OMEGA) + torque_velocity.SETTLE_S


def locked_model(config_ref) -> ArmModel:
    cfg = load_arm(config_ref or "cobot-5dof")
    return ArmModel(dataclasses.replace(cfg, gravity_m_s2=0.0))


def run_torque_velocity(model: ArmModel):
    n = model.n
    modes = list(LOCKED)
    modes[JOINT] = "prescribed"
    q_pose = np.asarray(model.cfg.test_pose_rad)

    def motion(t):
        q = np.tile(q_pose, (len(t), 1))
        qd = np.zeros_like(q)
        q[:, JOINT], qd[:, JOINT] = torque_velocity._motion(t)
        return q, qd

    currents = np.zeros(2 * n)
    currents[2 * JOINT] = torque_velocity.CURRENT_A
    rpm = model.cfg.motor.speed_rpm
    res = simulate_arm(model, TV_DURATION_S, OpenLoop(n, currents, rpm), modes=modes, motion=motion, motor_rpm0=rpm)
    keep = res.log["t_s"] >= torque_velocity.SETTLE_S
    qd = res.log[f"j{JOINT + 1}_qd_rad_s"][keep] * DEG
    torque = res.log[f"j{JOINT + 1}pos_t_c_Nm"][keep]
    qin = float(np.median(res.log[f"j{JOINT + 1}_qin_rad_s"][keep])) * DEG
    switches = torque_velocity.switch_velocities(qd, torque)
    near_below = (qd > qin - 4.0) & (qd < qin - 0.5)
    near_above = (qd > qin + 0.5) & (qd < qin + 4.0)
    motor = res.log["motor_rad_s"][keep] * 60 / (2 * math.pi)
    metrics = {
        "input_velocity_deg_s": qin,
        "switch_velocity_deg_s": float(np.mean(switches)) if switches.size else float("nan"),
        "switch_count": int(switches.size),
        "torque_active_Nm": float(np.median(torque[near_below])),
        "torque_braking_Nm": float(np.median(torque[near_above])),
        "peak_joint_velocity_deg_s": float(np.max(np.abs(qd))),
        "motor_rpm_min": float(motor.min()),
        "motor_rpm_max": float(motor.max()),
    }
    return res, (qd, torque, qin), metrics


def run_safe_energy(model: ArmModel, duration_s: float = safe_energy.DURATION_S, pushes=safe_energy.DISTURBANCES):
    n = model.n
    rpm_eq15 = energy_limited_motor_rpm(model, safe_energy.LAMBDA_MAX_J, np.asarray([model.cfg.test_pose_rad]),
                                        free=[JOINT])
    # eq. 15 with margin: the drive's PI loop lets the motor overshoot its command when the clutch load
    # drops, so the command sits below the eq. 15 limit by the loop's overshoot bound
    overshoot = speed_loop_overshoot_rad_s(model, [JOINT], safe_energy.I_MAX_A, rpm_eq15 * RPM)
    rpm = rpm_eq15 - overshoot / RPM
    q_pose = np.asarray(model.cfg.test_pose_rad, dtype=float)
    w = math.radians(safe_energy.RECIPROCATE_DEG_S)
    half = safe_energy.HALF_PERIOD_S

    def reference(t):
        # triangle wave: +-3.5 deg/s strokes of `half` seconds (integral of safe_energy.velocity_reference)
        phase = (t % (2 * half))
        pos = w * phase if phase < half else w * (2 * half - phase)
        q = q_pose.copy()
        qd = np.zeros(n)
        q[JOINT] += pos - 0.5 * w * half
        qd[JOINT] = w if phase < half else -w
        return q, qd

    def push(t):
        out = np.zeros(n)
        for start, width, peak in pushes:
            if start <= t < start + width:
                out[JOINT] = peak * math.sin(math.pi * (t - start) / width)
        return out

    # the arm tracker as `safe-energy`'s PI velocity loop: its gains, filter, clutch constant and bias
    ctrl = JointTracker(model.cfg, reference, rpm, i_max_a=safe_energy.I_MAX_A, kp=np.zeros(n), kd=np.full(n, 60.0),
                        ki=300.0, integral_limit_Nm=15.0, velocity_filter_s=0.01, torque_per_a=75.0, bias_a=0.01)
    q0 = reference(0.0)[0]
    res = simulate_arm(model, duration_s, ctrl, q0=q0, modes=LOCKED, tau_ext=push, motor_rpm0=rpm, log_every=10)
    t = res.log["t_s"]
    qd = res.log[f"j{JOINT + 1}_qd_rad_s"]
    energy = res.log["kinetic_energy_J"]
    tick = np.minimum((t / (1.0 / model.cfg.control.rate_Hz)).astype(int), len(res.tick_t) - 1)
    pushing = np.array([np.any(push(x) != 0.0) for x in res.tick_t])[tick]
    peaks = []
    for start, width, peak in pushes:
        window = (t >= start) & (t < start + width + 2.0)
        if np.any(window):
            peaks.append(float((np.max(qd[window]) if peak > 0 else np.min(qd[window])) * DEG))
    lam = safe_energy.LAMBDA_MAX_J
    over = (energy > lam * (1 + 1e-9)) & ~pushing
    motor = res.log["motor_rad_s"] / RPM
    metrics = {
        "lambda_max_J": lam,
        "motor_limit_rpm": rpm_eq15,
        "motor_command_rpm": rpm,
        "speed_loop_overshoot_bound_rpm": overshoot / RPM,
        "motor_rpm_max": float(motor.max()),
        "motor_rpm_max_outside_disturbance": float(motor[~pushing].max()),
        "energy_above_limit_s": float(np.sum(over) * res.dt),
        "input_velocity_deg_s": model.beta[JOINT] * rpm * 2 * math.pi / 60 * DEG,
        "peak_velocities_deg_s": peaks,
        "max_energy_mJ": float(energy.max() * 1e3),
        "max_energy_outside_disturbance_mJ": float(energy[~pushing].max() * 1e3),
        "energy_over_limit_outside_disturbance_s": float(np.sum((energy > lam * (1 + 1e-9)) & ~pushing) * res.dt),
        "max_speed_outside_disturbance_deg_s": float(np.max(np.abs(qd[~pushing])) * DEG),
    }
    return res, metrics


@register("cobot-locked", default_config="cobot-5dof", paper="C", config_kind="arm",
          quick_kwargs={"duration_s": 6.0, "pushes": ((2.0, 1.6, -17.77),)},
          smoke_kwargs={"duration_s": 6.0, "pushes": ((2.0, 1.6, -17.77),)},
          summary="The 5-DOF arm with joints 1, 3-5 locked: joint 2 reproduces torque-velocity and safe-energy",
          reference={"torque_velocity.switch_velocity_deg_s": "6", "torque_velocity.torque_active_Nm": "15",
                     "torque_velocity.torque_braking_Nm": "-15", "safe_energy.motor_limit_rpm": "50",
                     "safe_energy.peak_velocities_deg_s": "[-24, -24, 39]"})
def run(config_ref: str | Path | None, out: Path, duration_s: float = safe_energy.DURATION_S,
        pushes=safe_energy.DISTURBANCES) -> dict:
    model = locked_model(config_ref)
    tv_res, (qd, torque, qin), tv = run_torque_velocity(model)
    se_res, se = run_safe_energy(model, duration_s, pushes)
    tv_res.save(out / "cobot_locked_torque_velocity.parquet", every=10)
    se_res.save(out / "cobot_locked_safe_energy.parquet")
    fig, axes = figures.subplots(1, 1, size=(6.0, 4.0))
    axes[0, 0].plot(qd, torque, lw=0.8)
    for x in (qin, -qin):
        axes[0, 0].axvline(x, color="k", ls="--", lw=0.6)
    axes[0, 0].set_xlabel("joint 2 velocity [deg/s]")
    axes[0, 0].set_ylabel("clutch 2+ torque [N m]")
    axes[0, 0].set_title("arm, joints 1,3-5 locked: clutch 2+ at 0.2 A (paper C Fig. 11)")
    figures.save(fig, out / "cobot_locked_torque_velocity.png")
    speeds_vs_bounds(se_res, out / "cobot_locked_speeds.png", joints=[JOINT],
                     title="joint 2 under pushes; dotted: +-input speed (energy-limited motor)")
    animate(se_res, out / "cobot_locked_arm.gif", frames=30)
    metrics = {f"torque_velocity.{k}": v for k, v in tv.items()} | {f"safe_energy.{k}": v for k, v in se.items()}
    return write_metrics(out, metrics)

