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

Governor (`mract.arm.governor`): the same path under the online safe-speed governor (motor speed and
per-clutch current caps scheduled so that a contact of the clutch pack, elbow, wrist or tool with any
body region stays within its ISO/TS 15066 limits, the path slowed where the speed is not enough):
`tracking_rmse_deg` (against the time-scaled path), `governor_speed_ratio` (path time covered per second,
1 = the unlimited run's pace), and `region_limit_violations` over `governor_contacts` contacts at random
instants, links and regions; contacts drawn the same way during an ungoverned run at three times the
path's pace (motor at full speed) are the negative control (`unlimited_region_limit_violations` > 0).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mract.arm.control import JointTracker
from mract.arm.figures import animate, speeds_vs_bounds
from mract.arm.governor import CONTACT_POINTS, GovernedTracker
from mract.arm.loop import Contact, simulate_arm
from mract.arm.model import RPM, ArmModel, load_arm
from mract.experiments.registry import register
from mract.report.metrics import write_metrics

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


def _run(model, duration_s=DURATION_S, gravity_compensation=True, tau_ext=None, model_error=0.0):
    ctrl = JointTracker(model.cfg, reference, MOTOR_RPM, gravity_compensation=gravity_compensation,
                        model_error=model_error)
    return simulate_arm(model, duration_s, ctrl, q0=POSE, tau_ext=tau_ext, motor_rpm0=MOTOR_RPM, log_every=10)


def _errors(res):
    t = res.log["t_s"]
    q_ref = np.array([reference(x)[0] for x in t])
    settled = t > 0.5
    err = (res.joint("q_rad") - q_ref)[settled]
    return np.sqrt(np.mean(err**2, axis=0)) * DEG, np.max(np.abs(err), axis=0) * DEG


GOVERNOR_CONTACTS = 100  # contacts at random instants and links during governed tracking
CONTACT_AFTER_S = 0.3


def point_positions(model: ArmModel, q_rows: np.ndarray, frame: str) -> np.ndarray:
    pin = model.pin
    fid = model.model.getFrameId(frame)
    out = np.empty((len(q_rows), 3))
    for r, q in enumerate(q_rows):
        pin.framesForwardKinematics(model.model, model.data, q)
        out[r] = model.data.oMf[fid].translation
    return out


def contacts_during(model: ArmModel, tracker: GovernedTracker, nominal, count: int, seed: int, duration_s: float):
    """`count` contacts: a random instant of the nominal run, a random contact point of the governor's and a
    random body region; the region's surface is placed at the point at that instant, facing its motion
    (never touched before), and the run is repeated with it (deterministic: identical up to the contact).
    Returns one row per contact and the force traces."""
    import dataclasses

    rng = np.random.default_rng(seed)
    t = nominal.log["t_s"]
    q_rows, qd_rows = nominal.joint("q_rad"), nominal.joint("qd_rad_s")
    names = list(model.cfg.regions)
    models = {p: ArmModel(dataclasses.replace(model.cfg, tool_frame=p)) for p in CONTACT_POINTS}
    paths = {p: point_positions(model, q_rows, p) for p in CONTACT_POINTS}
    rows, traces = [], []
    t_hi = max(0.6, min(duration_s, t[-1]) - CONTACT_AFTER_S - 0.05)
    while len(rows) < count:
        tc = rng.uniform(0.5, t_hi)
        r = int(np.searchsorted(t, tc))
        point = CONTACT_POINTS[int(rng.integers(len(CONTACT_POINTS)))]
        region_name = names[int(rng.integers(len(names)))]
        pm = models[point]
        jac = pm.pin.computeFrameJacobian(pm.model, pm.data, q_rows[r], pm.tool, pm.pin.LOCAL_WORLD_ALIGNED)[:3]
        v = jac @ qd_rows[r]
        if np.linalg.norm(v) < 1e-3:
            continue
        normal = v / np.linalg.norm(v)
        offset = float(normal @ paths[point][r])
        if r > 2 and np.max(paths[point][: r - 2] @ normal) > offset - 1e-4:
            continue  # the surface would have been met earlier: draw again
        region = model.cfg.regions[region_name]
        contact = Contact(region.stiffness_N_per_m, region.effective_mass_kg, normal, offset)
        res = simulate_arm(pm, t[r] + CONTACT_AFTER_S, tracker.fresh(), q0=POSE, motor_rpm0=0.0, contact=contact,
                           log_every=1)
        f = res.stats["contact_force_max_N"]
        f_t = min(region.force_limit_N, region.pressure_limit_N_per_cm2 * model.cfg.contact_area_cm2)
        rows.append({"t_contact_s": float(t[r]), "point": point, "region": region_name, "peak_force_N": f,
                     "force_limit_N": f_t, "force_over_limit": f / f_t, "violation": bool(f > f_t)})
        if len(traces) < 12:
            keep = res.log["t_s"] >= t[r] - 0.01
            traces.append((point, region_name, res.log["t_s"][keep] - t[r], res.log["contact_force_N"][keep], f_t))
    return rows, traces


def _contact_figure(traces, path, title):
    from mract.report import figures

    fig, axes = figures.subplots(1, 1, size=(7.0, 3.8))
    ax = axes[0, 0]
    for point, region, tt, f, f_t in traces:
        line, = ax.plot(tt * 1e3, f, lw=0.8, label=f"{point} / {region}")
        ax.axhline(f_t, color=line.get_color(), ls=":", lw=0.6)
    ax.set_xlabel("time from the region's placement [ms]")
    ax.set_ylabel("contact force [N]")
    ax.set_title(title, fontsize=8)
    ax.legend(fontsize=6, ncol=2)
    figures.save(fig, path)


NEGATIVE_PACE = 3.0  # the negative control: the path three times faster, the motor at its full speed


def _governed(model, duration_s, governed, model_error, pace=1.0, motor_rpm=MOTOR_RPM):
    tracker = GovernedTracker(model, reference, duration_s, motor_rpm, model_error=model_error, governed=governed,
                              pace=pace)
    used = tracker.fresh()
    res = simulate_arm(model, duration_s, used, q0=POSE, motor_rpm0=0.0, log_every=10)
    return tracker, res, used.log


def _path_errors(res, log):
    t = res.log["t_s"]
    L = np.array(log)
    tick = np.minimum((t * res.model.cfg.control.rate_Hz).astype(int), len(L) - 1)
    q_ref = np.array([reference(s)[0] for s in L[tick, 1]])
    err = (res.joint("q_rad") - q_ref)[t > 0.5]
    return np.sqrt(np.mean(err**2, axis=0)) * DEG, float(L[-1, 1] / max(L[-1, 0], 1e-9)), L


@register("cobot-tracking", default_config="cobot-5dof", paper="C", config_kind="arm",
          quick_kwargs={"duration_s": 1.6, "brake_start_s": 0.9, "governor_contacts": 10},
          smoke_kwargs={"duration_s": 1.6, "brake_start_s": 0.9, "governor_contacts": 6},
          summary="5-DOF joint-space tracking with gravity compensation; a brake on joint 3 slows the shared motor",
          reference={})
def run(config_ref: str | Path | None, out: Path, duration_s: float = DURATION_S,
        brake_start_s: float = BRAKE_START_S, model_error: float = 0.0, governor_contacts: int = GOVERNOR_CONTACTS,
        seed: int = 0) -> dict:
    """model_error: the tracker's own model has every link's mass and inertia scaled by (1 + model_error)
    against the plant's (`mract experiment cobot-tracking --model-error 0.2`)."""
    model = ArmModel(load_arm(config_ref or "cobot-5dof"))
    ArmModel.check_mass_error(model_error)
    base = _run(model, duration_s, model_error=model_error)
    no_grav = _run(model, duration_s, gravity_compensation=False, model_error=model_error)
    braked = _run(model, duration_s, tau_ext=brake(brake_start_s), model_error=model_error)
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
        "model_error": model_error,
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
        "lcp_cap_hits": sum(r.stats["lcp_cap_hits"] for r in (base, no_grav, braked)),
    }
    # the online safe-speed governor (mract.arm.governor): the path at the speed every pose allows
    gov, gov_res, gov_log = _governed(model, duration_s, True, model_error)
    rmse, ratio, glog = _path_errors(gov_res, gov_log)
    rows, traces = contacts_during(model, gov, gov_res, governor_contacts, seed, duration_s)
    # negative control: contacts drawn the same way during an ungoverned run of the path at three times its
    # pace with the motor at full speed and the coil's current limit: the contact check must catch it
    free, free_res, _ = _governed(model, duration_s, False, model_error, NEGATIVE_PACE, model.cfg.motor.speed_limit_rpm)
    rows_free, traces_free = contacts_during(model, free, free_res, governor_contacts, seed, duration_s)
    import pandas as pd

    pd.DataFrame(rows).assign(run="governed").pipe(
        lambda d: pd.concat([d, pd.DataFrame(rows_free).assign(run="unlimited")])).to_parquet(
        out / "cobot_tracking_contacts.parquet", index=False)
    metrics |= {
        "tracking_rmse_deg": dict(zip(names, rmse.tolist())),
        "governor_speed_ratio": ratio,
        "governor_motor_rpm_mean": float(np.mean(glog[:, 3]) / RPM),
        "governor_contacts": len(rows),
        "region_limit_violations": int(sum(r["violation"] for r in rows)),
        "governor_contact_force_over_limit_max": max(r["force_over_limit"] for r in rows),
        "unlimited_region_limit_violations": int(sum(r["violation"] for r in rows_free)),
        "unlimited_contact_force_over_limit_max": max(r["force_over_limit"] for r in rows_free),
        "governor_lcp_cap_hits": gov_res.stats["lcp_cap_hits"],
    }
    _contact_figure(traces, out / "cobot_tracking_contact_force.png",
                    "governed tracking: contacts at random instants and links (dotted: each region's transient limit)")
    _contact_figure(traces_free, out / "cobot_tracking_contact_force_unlimited.png",
                    f"without the governor, the path at {NEGATIVE_PACE:g} x its pace, motor at full speed")
    gov_res.save(out / "cobot_tracking_governed.parquet")
    base.save(out / "cobot_tracking.parquet")
    braked.save(out / "cobot_tracking_braked.parquet")
    speeds_vs_bounds(base, out / "cobot_tracking_speeds.png", title="tracking, motor at 600 rpm; dotted: +-input speed")
    speeds_vs_bounds(braked, out / "cobot_tracking_braked_speeds.png",
                     title=f"joint 3 pushed hard at {brake_start_s:g} s for {BRAKE_S:g} s: the motor and every input speed dip")
    animate(base, out / "cobot_tracking_arm.gif", frames=40)
    return write_metrics(out, metrics)
