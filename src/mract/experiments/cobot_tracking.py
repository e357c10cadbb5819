"""`cobot-tracking`: joint-space tracking of the 5-DOF MR arm, and the coupling through its one motor.

The arm (all joints free, gravity on) follows a smooth joint-space trajectory under the arm tracker
(PD on the encoders + gravity compensation from its own Pinocchio model, paper C's allocation per
pair), with the motor at a speed whose clutch inputs cover the trajectory's joint speeds. Run twice,
with and without gravity compensation, the tracking errors show what the model brings.

Coupling: the same run with a hard external torque on joint 3 (a jam or a collision) for BRAKE_S.
Joint 3 is driven past its input speed, its clutches brake, and their reaction torque loads the
shared motor: the motor speed drops, so every joint's input speed beta_k q'_mot drops with it, and
the other joints' motions change although nothing touched them. The metrics compare the braked
run with the undisturbed one.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mract.arm.control import JointTracker
from mract.arm.figures import animate, speeds_vs_bounds
from mract.arm.loop import simulate_arm
from mract.arm.model import RPM, ArmModel, load_arm
from mract.experiments.registry import register, write_metrics

DURATION_S = 6.0
POSE = np.array([0.0, 0.4, 0.8, 0.3, 0.0])  # chosen: mid-workspace centre of the motion
AMP = np.array([0.6, 0.3, 0.4, 0.4, 0.5])   # chosen amplitudes, rad
FREQ = np.array([0.25, 0.2, 0.3, 0.35, 0.4])  # chosen frequencies, Hz
MOTOR_RPM = 600.0  # chosen: inputs beta_k q_mot of 1.26 and 1.57 rad/s cover the trajectory (<= 1.26 rad/s)
BRAKE_JOINT = 2  # joint 3
BRAKE_START_S, BRAKE_S, BRAKE_NM = 3.0, 0.3, -40.0  # chosen: a hard push against the elbow
DEG = 180.0 / math.pi


def reference(t):
    w = 2 * math.pi * FREQ
    return POSE + AMP * np.sin(w * t), AMP * w * np.cos(w * t)


def brake(start_s: float):
    def torque(t):
        out = np.zeros(len(POSE))
        if start_s <= t < start_s + BRAKE_S:
            out[BRAKE_JOINT] = BRAKE_NM
        return out

    return torque


def _run(model, duration_s=DURATION_S, gravity_compensation=True, tau_ext=None):
    ctrl = JointTracker(model.cfg, reference, MOTOR_RPM, gravity_compensation=gravity_compensation)
    return simulate_arm(model, duration_s, ctrl, q0=POSE, tau_ext=tau_ext, motor_rpm0=MOTOR_RPM, log_every=10)


def _errors(res):
    t = res.log["t_s"]
    q_ref = np.array([reference(x)[0] for x in t])
    settled = t > 0.5
    err = (res.joint("q_rad") - q_ref)[settled]
    return np.sqrt(np.mean(err**2, axis=0)) * DEG, np.max(np.abs(err), axis=0) * DEG


@register("cobot-tracking", default_config="cobot-5dof", paper="C", config_kind="arm",
          quick_kwargs={"duration_s": 1.6, "brake_start_s": 0.9},
          smoke_kwargs={"duration_s": 1.6, "brake_start_s": 0.9},
          summary="5-DOF joint-space tracking with gravity compensation; a brake on joint 3 slows the shared motor",
          reference={})
def run(config_ref: str | Path | None, out: Path, duration_s: float = DURATION_S,
        brake_start_s: float = BRAKE_START_S) -> dict:
    model = ArmModel(load_arm(config_ref or "cobot-5dof"))
    base = _run(model, duration_s)
    no_grav = _run(model, duration_s, gravity_compensation=False)
    braked = _run(model, duration_s, tau_ext=brake(brake_start_s))
    names = [f"j{k + 1}" for k in range(model.n)]
    rms, peak = _errors(base)
    rms_ng, _ = _errors(no_grav)
    t = base.log["t_s"]
    window = (t >= brake_start_s) & (t < brake_start_s + BRAKE_S + 0.5)
    motor0, motor1 = base.log["motor_rad_s"], braked.log["motor_rad_s"]
    drop = float(np.max(motor0[window] - motor1[window]))
    qd0, qd1 = base.joint("qd_rad_s"), braked.joint("qd_rad_s")
    qin0, qin1 = base.joint("qin_rad_s"), braked.joint("qin_rad_s")
    metrics = {
        "motor_rpm": MOTOR_RPM,
        "tracking_rms_deg": dict(zip(names, rms.tolist())),
        "tracking_max_deg": dict(zip(names, peak.tolist())),
        "tracking_rms_without_gravity_compensation_deg": dict(zip(names, rms_ng.tolist())),
        "brake_joint": names[BRAKE_JOINT],
        "brake_torque_Nm": BRAKE_NM,
        "brake_start_s": brake_start_s,
        "motor_speed_drop_rpm": drop / RPM,
        "motor_speed_min_braked_rpm": float(motor1[window].min() / RPM),
        "input_speed_drop_deg_s": dict(zip(names, (np.max(qin0[window] - qin1[window], axis=0) * DEG).tolist())),
        "joint_speed_change_deg_s": dict(zip(names, (np.max(np.abs(qd1[window] - qd0[window]), axis=0) * DEG).tolist())),
        "complementarity_residual_max": max(r.stats["complementarity_residual_max"] for r in (base, no_grav, braked)),
    }
    base.save(out / "cobot_tracking.parquet")
    braked.save(out / "cobot_tracking_braked.parquet")
    speeds_vs_bounds(base, out / "cobot_tracking_speeds.png", title="tracking, motor at 600 rpm; dotted: +-input speed")
    speeds_vs_bounds(braked, out / "cobot_tracking_braked_speeds.png",
                     title=f"joint 3 pushed hard at {brake_start_s:g} s for {BRAKE_S:g} s: the motor and every input speed dip")
    animate(base, out / "cobot_tracking_arm.gif", frames=40)
    return write_metrics(out, metrics)
