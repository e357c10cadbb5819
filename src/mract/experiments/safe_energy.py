"""`safe-energy`: paper C Fig. 14, the kinetic-energy limit set by the motor speed alone.

lambda_max = 10 mJ gives the motor limit of eq. 15 (~50 rpm, so +-6 deg/s at the clutch inputs).
The joint reciprocates at +-3.5 deg/s under a PI velocity loop with antagonistic allocation; an
external torque (the KUKA arm of paper C) pushes it three times, to about -24, -24 and +39 deg/s
near 45, 65 and 95 s. Beyond +-6 deg/s the clutch whose input is passed switches to braking on its
own; the metrics measure how fast (plant steps) and for how long the energy stays above the limit.

`controllers=("c-fixed",)` (CLI `--controller c-fixed`) also runs paper C's chain in fixed point
(`control.c_fixed.PaperCController`: velocity estimate, PI, antagonistic allocation, coil loops and
the eq. 15 motor limit, the host build of the C library) on the same scenario, asking the motor for
its full rated speed so that the chain's own energy limit sets it. Its figures go under `c_fixed`
and beside the float ones: `c_fixed_over_float_rmse` (velocity tracking RMS), the peak velocities
and `velocity_rmse_vs_float_deg_s` (RMS difference of the two velocity trajectories). `device`
(CLI `--device qemu:ELF` or `tcp://HOST:PORT`) runs that chain on the device instead, firmware in
the loop (`mract.device.fil.DevicePaperC`); at milliseconds per lock-step exchange the run is then
shortened to DEVICE_DURATION_S (the first push) unless `duration_s` says otherwise. The tracking RMS
is taken after 5 s (after half the run in runs shorter than 10 s).
"""

from __future__ import annotations

import math
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from mract import config
from mract.control.controllers import antagonistic_velocity
from mract.control.safety import I_MAX_A, LAMBDA_MAX_J, EnergyLimit
from mract.experiments.registry import register
from mract.physics.mechanics import kinetic_energy
from mract.report import figures
from mract.report.metrics import write_metrics
from mract.sim.loop import simulate

DURATION_S = 120.0
DEVICE_DURATION_S = 47.0  # chosen: through the first push (44 .. 45.6 s) and its braking
RECIPROCATE_DEG_S = 3.5
HALF_PERIOD_S = 10.0  # chosen: +-17.5 deg strokes, like the reciprocation of paper C Fig. 10
# (start s, duration s, peak N m): half-sine pushes; peaks chosen (by bisection, offline) so the
# joint reaches the paper's -24, -24 and +39 deg/s against 0.2 A of braking
DISTURBANCES = ((44.0, 1.6, -17.77), (64.0, 1.6, -17.77), (94.0, 1.6, 18.80))
DEG = 180.0 / math.pi
LOG_EVERY_SAVED = 10  # the data file keeps 1 kHz, the logging rate of paper C


def velocity_reference(t):
    phase = np.floor(t / HALF_PERIOD_S) % 2
    return np.where(phase == 0, 1.0, -1.0) * math.radians(RECIPROCATE_DEG_S)


def disturbance(t):
    out = np.zeros_like(t)
    for start, width, peak in DISTURBANCES:
        inside = (t >= start) & (t < start + width)
        out[inside] = peak * np.sin(math.pi * (t[inside] - start) / width)
    return out


def reversal_delays(t, qd, qin, torque_pos, torque_neg):
    """Delays from |q'| passing q_in to the passed clutch's torque changing sign (one per crossing).

    qin is the logged input speed at each step, so a joint stuck exactly at q_in is not "past" it.
    """
    delays = []
    dt = t[1] - t[0]
    for sign, torque in ((1.0, torque_pos), (-1.0, torque_neg)):
        outside = sign * qd > qin
        starts = np.nonzero(outside[1:] & ~outside[:-1])[0] + 1
        for s in starts:
            before = np.sign(torque[s - 1])
            flip = np.nonzero(np.sign(torque[s:]) != before)[0]
            if flip.size:
                delays.append(float(flip[0]) * dt)
    return np.asarray(delays)


def estimate(kw: dict):
    """Its runs log every plant step (10 kHz): the float controller, and c-fixed when asked for."""
    from mract.experiments.registry import duration_estimate

    d = kw["duration_s"] if kw["duration_s"] is not None else (DEVICE_DURATION_S if kw["device"] else DURATION_S)
    return duration_estimate("--duration", d, 1 + len(tuple(kw["controllers"] or ())), d, 10_000.0)


@register("safe-energy", default_config="antagonistic-joint", paper="C", estimate=estimate,
          summary="Fig. 14: 10 mJ energy limit via the motor speed; braking under three external pushes",
          reference={"motor_limit_rpm": "50", "peak_velocities_deg_s": "[-24, -24, 39]"})
def run(config_ref: str | Path | None, out: Path, controllers=None, duration_s: float | None = None,
        device: str | None = None) -> dict:
    from mract.errors import InputError

    if duration_s is None:
        duration_s = DEVICE_DURATION_S if device else DURATION_S
    names = tuple(controllers or (("c-fixed",) if device else ()))
    for c in names:
        if c != "c-fixed":
            raise InputError("--controller", c, "c-fixed (safe-energy always runs its float velocity controller)")
    loaded = config.load(config_ref or "antagonistic-joint")
    act = config.as_antagonistic_pair(loaded)
    limit = EnergyLimit(LAMBDA_MAX_J)
    motor_rpm = limit.motor_rpm(act)
    qin = limit.input_speed(act)
    ctrl = antagonistic_velocity(rate_hz=act.control.rate_Hz, motor_rpm=motor_rpm, reference=velocity_reference,
                                 i_max_a=I_MAX_A)
    res = simulate(act, duration_s, controller=ctrl, t_ext=disturbance, log_every=1)
    metrics = {"lambda_max_J": LAMBDA_MAX_J, "pair_derived_from_config": act is not loaded, "motor_limit_rpm": motor_rpm,
               "input_velocity_deg_s": qin * DEG, "duration_s": duration_s, **_figures(act, res)}
    if "c-fixed" in names:
        from mract.control.c_fixed import PaperCController
        from mract.control.paper_c_chain import gains_from_velocity
        from mract.sim.loop import RPM

        gains = gains_from_velocity(ctrl, act=act, lambda_max_j=LAMBDA_MAX_J)
        with ExitStack() as stack:
            if device:
                from mract.device.bench import open_device
                from mract.device.fil import DevicePaperC

                pc = DevicePaperC(gains, velocity_reference, act.motor.speed_limit_rpm * RPM,
                                  device=stack.enter_context(open_device(device)))
            else:
                pc = PaperCController(gains, velocity_reference, act.motor.speed_limit_rpm * RPM, backend="c")
            fix = simulate(act, duration_s, controller=pc, t_ext=disturbance, log_every=1)
        metrics.update(_versus_float(metrics, _figures(act, fix), res, fix))
        metrics["c_fixed"]["motor_limit_rpm"] = max(abs(out[6]) for _, out in pc.log) * 2.0 ** -16 / RPM
        metrics["c_fixed"]["energy_reaction_ticks"] = int(sum(bool(out[8]) for _, out in pc.log))
        if device:
            metrics["device"] = device
            metrics["instructions_per_step"] = max(rec[5] for rec in pc.records)
            # what the plant ran at, tick by tick, against the set-point the firmware reported applying
            # (ACTUATORS); the host asked for the motor's full rated speed, which the firmware limits
            applied = np.array([a[0] for a in pc.applied], dtype=float) * 2.0 ** -16 / RPM
            plant = np.asarray(fix.motor_rpm[:applied.size], dtype=float)
            metrics["motor_rpm_plant_equals_firmware"] = bool(
                applied.size == len(pc.records) and np.array_equal(plant, applied))
            metrics["motor_rpm_requested"] = act.motor.speed_limit_rpm
            metrics["motor_rpm_plant_max"] = float(np.max(np.abs(plant)))
            metrics["energy_reaction_ticks_device"] = int(sum(a[3] for a in pc.applied))
    log = res.log
    t, qd = log["t_s"], log["qd_rad_s"]
    energy = kinetic_energy(act.mechanics.inertia_kg_m2, qd)
    pushing = log["t_ext_Nm"] != 0.0
    saved = res
    saved.log = {k: v[::LOG_EVERY_SAVED] for k, v in log.items()}
    saved.log_every = LOG_EVERY_SAVED
    saved.save(out / "safe_energy.parquet")
    _plot(t, qd, log, energy, pushing, qin, out / "safe_energy.png")
    return write_metrics(out, metrics)


def _versus_float(flt: dict, fix: dict, res_flt, res_fix) -> dict:
    """The fixed-point run's figures (`c_fixed`) and their comparison with the float run's."""
    dq = res_fix.log["qd_rad_s"] - res_flt.log["qd_rad_s"]
    return {"c_fixed": fix,
            "c_fixed_over_float_rmse": fix["tracking_rms_deg_s"] / flt["tracking_rms_deg_s"],
            "c_fixed_over_float_peak_velocities": [a / b for a, b in zip(fix["peak_velocities_deg_s"],
                                                                         flt["peak_velocities_deg_s"])],
            "velocity_rmse_vs_float_deg_s": float(np.sqrt(np.mean(dq ** 2)) * DEG)}


def _figures(act, res) -> dict:
    """Velocity, energy and braking figures of one run (the module docstring's metrics)."""
    log = res.log
    t, qd = log["t_s"], log["qd_rad_s"]
    energy = kinetic_energy(act.mechanics.inertia_kg_m2, qd)
    over = energy > LAMBDA_MAX_J * (1 + 1e-9)
    pushing = log["t_ext_Nm"] != 0.0
    delays = reversal_delays(t, qd, log["qin_rad_s"], log["c0_t_c_Nm"], log["c1_t_c_Nm"])
    peaks = []
    for start, width, peak in DISTURBANCES:
        window = (t >= start) & (t < start + width + 2.0)
        if not window.any():  # a shortened run ends before this push
            continue
        peaks.append(float((np.max(qd[window]) if peak > 0 else np.min(qd[window])) * DEG))
    steady = (~pushing) & (t > min(5.0, 0.5 * t[-1]))
    return {
        "peak_velocities_deg_s": peaks,
        "reversal_delay_ms": float(np.max(delays) * 1e3) if delays.size else float("nan"),
        "reversal_delays_ms": [d * 1e3 for d in delays],
        "plant_step_ms": res.dt * 1e3,
        "energy_over_limit_s": float(np.sum(over) * res.dt),
        "energy_over_limit_outside_disturbance_s": float(np.sum(over & ~pushing) * res.dt),
        "energy_above_limit_s": float(np.sum(over & ~pushing) * res.dt),  # issues 18 and 20: E > lambda_max outside the pushes
        "max_energy_mJ": float(energy.max() * 1e3),
        "max_energy_outside_disturbance_mJ": float(energy[~pushing].max() * 1e3),
        "max_speed_outside_disturbance_deg_s": float(np.max(np.abs(qd[~pushing])) * DEG),
        "tracking_rms_deg_s": float(np.sqrt(np.mean((qd[steady] - velocity_reference(t[steady])) ** 2)) * DEG),
        "max_current_A": float(np.max(np.abs([log["c0_i_A"], log["c1_i_A"]]))),
    }


def _plot(t, qd, log, energy, pushing, qin, path):
    k = 10
    fig, axes = figures.subplots(4, 1, size=(9.0, 8.0), sharex=True)
    axes[0, 0].plot(t[::k], np.degrees(log["q_rad"][::k]), lw=0.8)
    axes[0, 0].set_ylabel("angle [deg]")
    axes[1, 0].plot(t[::k], qd[::k] * DEG, lw=0.8)
    for y in (qin * DEG, -qin * DEG):
        axes[1, 0].axhline(y, color="r", lw=0.6, ls="--")
    axes[1, 0].set_ylabel("velocity [deg/s]")
    axes[2, 0].plot(t[::k], log["t_total_Nm"][::k], lw=0.8, label="antagonistic T_a")
    axes[2, 0].plot(t[::k], log["t_ext_Nm"][::k], lw=0.8, label="external push")
    axes[2, 0].set_ylabel("torque [N m]")
    axes[2, 0].legend(loc="upper left")
    axes[3, 0].plot(t[::k], energy[::k] * 1e3, lw=0.8)
    axes[3, 0].axhline(LAMBDA_MAX_J * 1e3, color="r", lw=0.6, ls="--")
    axes[3, 0].set_yscale("log")
    axes[3, 0].set_ylabel("kinetic energy [mJ]")
    axes[3, 0].set_xlabel("time [s]")
    braking = np.abs(qd) > log["qin_rad_s"]
    for ax in axes[:, 0]:
        ax.fill_between(t[::k], 0, 1, where=braking[::k], color="red", alpha=0.15, transform=ax.get_xaxis_transform())
    figures.save(fig, path)
