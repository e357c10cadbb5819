"""`torque-velocity`: paper C Fig. 4-7 and 11-13.

One clutch at 0.2 A (15 N m), input at +6 deg/s; the joint is moved externally, q = 20 deg sin(w t)
with w = 2 rad/s, so it reaches +-40 deg/s (paper C section 5.1, moved by a KUKA arm). The
transmitted torque switches from +T_m (active) to -T_m (braking) once q' passes q_in. Variants: the
ideal clutch (no viscosity), the viscous one (the config as it is), one with backlash in the
transmission (momentary decoupling, paper C Fig. 7), and the antagonistic pair with both clutches on.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mract import config
from mract.experiments.registry import register
from mract.report import figures
from mract.report.metrics import write_metrics
from mract.sim.loop import RPM, simulate

CURRENT_A = 0.2
AMPLITUDE_RAD = math.radians(20.0)
OMEGA = 2.0  # rad/s: 20 deg amplitude -> 40 deg/s peak
SETTLE_S = 0.5  # let the coil, field and fluid reach their steady state before counting samples
BACKLASH_RAD = math.radians(0.3)  # chosen: a few tenths of a degree in a harmonic drive + couplings
DEG = 180.0 / math.pi


def _motion(t):
    return AMPLITUDE_RAD * np.sin(OMEGA * t), AMPLITUDE_RAD * OMEGA * np.cos(OMEGA * t)


def _variants(act):
    one = {"mechanics.mode": "prescribed", "clutch.count": 1}
    return {
        "ideal": act.replace(**one, **{"fluid.viscosity_Pa_s": 0.0}),
        "viscous": act.replace(**one),
        "backlash": act.replace(**one, **{"mechanics.backlash_rad": BACKLASH_RAD}),
        "pair": act.replace(**{"mechanics.mode": "prescribed", "clutch.count": 2}),
    }


def switch_velocities(qd, torque):
    """Joint speeds (interpolated) at which the torque changes sign."""
    s = np.sign(torque)
    idx = np.nonzero((s[:-1] != 0) & (s[1:] != 0) & (s[:-1] != s[1:]))[0]
    out = []
    for i in idx:
        # the sign flips between samples i and i+1: interpolate the speed where it happened
        w = abs(torque[i]) / (abs(torque[i]) + abs(torque[i + 1]))
        out.append(qd[i] + w * (qd[i + 1] - qd[i]))
    return np.asarray(out)


@register("torque-velocity", default_config="antagonistic-joint", paper="C",
          summary="Torque vs joint speed of one MR clutch at 0.2 A, input 6 deg/s, joint driven to +-40 deg/s",
          reference={"switch_velocity_deg_s": "6", "torque_active_Nm": "15", "torque_braking_Nm": "-15"})
def run(config_ref: str | Path | None, out: Path) -> dict:
    act = config.load(config_ref or "antagonistic-joint")
    duration = 2.0 * (2.0 * math.pi / OMEGA) + SETTLE_S
    qin_deg = act.motor.beta * act.motor.speed_rpm * RPM * DEG
    curves = {}
    for name, variant in _variants(act).items():
        currents = (CURRENT_A, CURRENT_A if name == "pair" else 0.0)
        res = simulate(variant, duration, currents=currents, motion=_motion, log_every=1)
        res.save(out / f"torque_velocity_{name}.parquet")
        keep = res.log["t_s"] >= SETTLE_S
        curves[name] = (res.log["qd_rad_s"][keep] * DEG, res.log["t_total_Nm"][keep])

    qd, torque = curves["viscous"]
    switches = switch_velocities(qd, torque)
    near_below = (qd > qin_deg - 4.0) & (qd < qin_deg - 0.5)
    near_above = (qd > qin_deg + 0.5) & (qd < qin_deg + 4.0)
    bq, bt = curves["backlash"]
    engage = np.nonzero((bt[:-1] == 0.0) & (bt[1:] != 0.0))[0] + 1  # disk meets the other wall of the gap
    metrics = {
        "current_A": CURRENT_A,
        "input_velocity_deg_s": qin_deg,
        "peak_joint_velocity_deg_s": float(np.max(np.abs(qd))),
        "switch_velocity_deg_s": float(np.mean(switches)) if switches.size else float("nan"),
        "switch_velocity_spread_deg_s": float(np.ptp(switches)) if switches.size else float("nan"),
        "switch_count": int(switches.size),
        "torque_active_Nm": float(np.median(torque[near_below])),
        "torque_braking_Nm": float(np.median(torque[near_above])),
        "torque_active_ideal_Nm": float(np.median(curves["ideal"][1][curves["ideal"][0] < qin_deg - 0.5])),
        "torque_at_minus40_deg_s_Nm": float(np.interp(-40.0, *_sorted(qd, torque))),
        "backlash_rad": BACKLASH_RAD,
        "backlash_engage_braking_deg_s": _median(bq[engage][bt[engage] < 0]),
        "backlash_engage_active_deg_s": _median(bq[engage][bt[engage] > 0]),
        "backlash_zero_torque_fraction": float(np.mean(bt == 0.0)),
        "pair_torque_inside_active_Nm": float(np.median(np.abs(curves["pair"][1][np.abs(curves["pair"][0]) < qin_deg - 0.5]))),
        "pair_torque_outside_Nm": float(np.median(np.abs(curves["pair"][1][np.abs(curves["pair"][0]) > qin_deg + 0.5]))),
    }
    _plot(curves, qin_deg, out / "torque_velocity.png")
    return write_metrics(out, metrics)


def _median(x) -> float:
    return float(np.median(x)) if np.size(x) else float("nan")


def _sorted(x, y):
    order = np.argsort(x)
    return x[order], y[order]


def _plot(curves, qin_deg, path):
    fig, axes = figures.subplots(2, 2, size=(9.0, 6.0), sharex=True)
    titles = {"ideal": "ideal (no viscosity) - Fig. 4a/5", "viscous": "with MR fluid viscosity - Fig. 6",
              "backlash": "with backlash - Fig. 7", "pair": "antagonistic pair, both at 0.2 A - Fig. 4c"}
    for ax, name in zip(axes.flat, curves):
        qd, torque = curves[name]
        ax.plot(qd, torque, lw=1.0)
        for x in (qin_deg, -qin_deg):
            ax.axvline(x, color="k", lw=0.6, ls="--")
        ax.set_title(titles[name])
        ax.set_ylabel("transmitted torque [N m]")
    for ax in axes[1]:
        ax.set_xlabel("joint velocity [deg/s]")
    figures.save(fig, path)
