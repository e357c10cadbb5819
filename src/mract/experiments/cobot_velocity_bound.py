"""`cobot-velocity-bound`: the n-DOF Prop. 1 and the whole-arm energy bound on seeded random runs.

Each run: a random pose within the joint limits, random joint speeds (every other run starting
outside the active regions), the motor at a random speed under its PI drive, random piecewise-constant
clutch currents for all ten clutches (random T_m(t) through the coil/field/fluid chain), gravity, and
random external joint torques whose amplitude is drawn near and over the pair's transmissible torque
(0.3 to 3 x T_m+ + T_m- at the drawn currents); every third run also meets a body region (ISO/TS 15066
contact spring and mass) placed just ahead of the tool. The bounds of `mract.arm.bounds` are then
evaluated from the logged T_m, input speeds and disturbances delta_k (which include the coupling
torques of the other joints).

Three checks per run: (1) the run-time monitor (`mract.arm.monitor.windowed_monitor`: Prop. 1 over a
sliding window at 1 kHz on the logged angles, speeds, motor speed and T_m, with the monitor's own model and
finite-difference accelerations, plus the pair-torque consistency checks) gives `bound_violations`;
(2) the bound known before the run (`apriori_bounds`, the config plus the run's stated torque budget,
initial speeds, motor speed and current range) gives `apriori_bound_violations`; (3) the former
running-max bound with the simulator's own coupling accelerations is kept as `running_max_*`.
Negative controls (`negative_controls`): one clutch 10 % weaker in the plant only, a clutch that never
releases, a belt ratio 10 % off; each must be flagged in every run, the nominal runs never.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from mract.arm.bounds import energy_bound, joint_bounds
from mract.arm.control import OpenLoop
from mract.arm.figures import animate, speeds_vs_bounds
from mract.arm.loop import ArmResult, Contact, simulate_arm
from mract.arm.model import RPM, ArmModel, load_arm
from mract.arm.monitor import WINDOW_S, apriori_bounds, windowed_monitor, workspace_maxima
from mract.experiments.registry import register
from mract.report import figures
from mract.report.console import progress
from mract.report.metrics import write_metrics

RUNS = 1000
DURATION_S = 1.0
SEGMENTS = 6
TOLERANCE_RAD_S = 1e-9  # exact event handling: only rounding remains
DEG = 180.0 / math.pi


def random_run(model: ArmModel, rng, outside: bool, collide: bool):
    n = model.n
    lo, hi = model.model.lowerPositionLimit, model.model.upperPositionLimit
    q0 = rng.uniform(0.6 * lo, 0.6 * hi)
    rpm = rng.uniform(20.0, 300.0)
    qin = model.beta * rpm * RPM
    qd0 = rng.uniform(-1.0, 1.0, n) * qin * (rng.uniform(1.5, 6.0) if outside else 1.0)
    edges = np.sort(rng.uniform(0.0, DURATION_S, SEGMENTS - 1))
    levels = rng.uniform(0.0, 0.3, (SEGMENTS, 2 * n))
    pair_tm = np.array([[model.clutch_torque(k, lv[2 * k]) + model.clutch_torque(k, lv[2 * k + 1]) for k in range(n)]
                        for lv in levels])
    amp = rng.uniform(0.3, 3.0, n) * pair_tm.min(axis=0)
    d_levels = rng.uniform(-1.0, 1.0, (SEGMENTS, n))
    freq = rng.uniform(0.5, 8.0, n)
    phase = rng.uniform(0.0, 2 * math.pi, n)

    def currents(t):
        return levels[np.searchsorted(edges, t)]

    def disturbance(t):
        return amp * (0.5 * d_levels[np.searchsorted(edges, t)] + 0.5 * np.sin(2 * math.pi * freq * t + phase))

    disturbance.amp = amp  # |tau_ext,k| <= amp_k: the run's stated external-torque budget

    contact = None
    if collide:
        regions = list(model.cfg.regions.values())
        region = regions[rng.integers(len(regions))]
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        p, _ = model.tool_jacobian(q0)
        contact = Contact(region.stiffness_N_per_m, region.effective_mass_kg, normal,
                          float(normal @ p) + rng.uniform(0.0, 0.01))
    return q0, qd0, rpm, currents, disturbance, contact


def check_run(res, qd0):
    """(max bound excess, max energy excess J, tightness = max |q'_k| / b_k, energy tightness, bounds)."""
    bounds = joint_bounds(res, qd0)
    speed = np.abs(res.joint("qd_rad_s"))
    e_bound = energy_bound(res, bounds)
    energy = res.log["kinetic_energy_J"]
    tight = float(np.max(speed / np.maximum(bounds, 1e-300)))
    e_tight = float(np.max(energy / np.maximum(e_bound, 1e-300)))
    return float(np.max(speed - bounds)), float(np.max(energy - e_bound * (1 + 1e-9))), tight, e_tight, bounds


CURRENT_CAP_A = 0.3  # the runs' currents are drawn in [0, 0.3] A: the a-priori bound's current range
FAULT_RUNS_PER_CASE = 20


def decimated(res, every: int):
    """The run as a 1 kHz monitor sees it: every `every`-th log row (the state at each tick's end)."""
    log = {k: v[every - 1::every] for k, v in res.log.items()}
    return ArmResult(res.model, res.dt * every, log, res.tick_t, res.q_enc, res.stats)


RUN_S = 0.75  # measured: 20 runs of 1 s of the 5-DOF arm took 0.76 s each on one core (load ~10, 18 Dec 2026)
RUN_BYTES = 2e3  # its table row and counters; the two example runs' logs are a fixed few MB


def estimate(kw: dict):
    from mract.experiments.registry import Estimate

    runs = kw["runs"]
    return Estimate("--runs", runs, RUN_BYTES * runs + 5e7, RUN_S * runs)


@register("cobot-velocity-bound", default_config="cobot-5dof", paper="C", config_kind="arm",
          quick_kwargs={"runs": 40, "fault_runs_per_case": 3},
          smoke_kwargs={"runs": 6, "fault_runs_per_case": 3}, estimate=estimate,
          summary="n-DOF Prop. 1 and the whole-arm energy bound on 1,000 seeded random runs of the 5-DOF arm",
          reference={"bound_violations": "0 (proof)", "energy_bound_violations": "0 (proof)",
                     "complementarity_residual_max": "<= 1e-9"})
def run(config_ref: str | Path | None, out: Path, runs: int = RUNS, seed: int = 2025,
        fault_runs_per_case: int = FAULT_RUNS_PER_CASE) -> dict:
    model = ArmModel(load_arm(config_ref or "cobot-5dof"))
    rng = np.random.default_rng(seed)
    maxima = workspace_maxima(model)
    every = model.steps_per_tick
    apriori_rows = []
    rows, examples = [], []
    residual, exhausted, solves, cap_hits = 0.0, 0, 0, 0
    with progress("cobot-velocity-bound runs") as bar:
        for i in range(runs):
            outside, collide = i % 2 == 1, i % 3 == 2
            q0, qd0, rpm, currents, disturbance, contact = random_run(model, rng, outside, collide)
            res = simulate_arm(model, DURATION_S, OpenLoop(model.n, currents, rpm), q0=q0, qd0=qd0,
                               tau_ext=disturbance, motor_rpm0=rpm, contact=contact, want_lambda=True)
            excess, e_excess, tight, e_tight, bounds = check_run(res, qd0)
            # the run-time monitor at 1 kHz on the logged signals only (windowed, own model, FD accelerations)
            seen = decimated(res, every)
            tm = np.column_stack([seen.log[f"j{k + 1}{side}_t_m_Nm"] for k in range(model.n) for side in ("pos", "neg")])
            f_log = res.log["contact_force_N"]
            peak = f_log[: len(f_log) // every * every].reshape(-1, every).max(axis=1)
            mon = windowed_monitor(model, seen, monitor_inputs(model, seen, disturbance, contact, peak), tm, qd0,
                                   contact_force=peak)
            # the bound known before the run: the config, this run's torque budget, speeds and currents
            budget = np.array([abs(disturbance.amp[k]) for k in range(model.n)])
            prior = apriori_bounds(model, budget, np.abs(qd0), rpm, maxima, CURRENT_CAP_A, 0.0)
            speed_max = np.max(np.abs(res.joint("qd_rad_s")), axis=0)
            apriori_rows.append((bool(np.any(speed_max > prior)), float(np.max(speed_max / prior))))
            residual = max(residual, res.stats["complementarity_residual_max"])
            exhausted += res.stats["event_budget_exhausted_steps"]
            solves += res.stats["lcp_solves"]
            cap_hits += res.stats["lcp_cap_hits"]
            rows.append((i, outside, collide, rpm, excess, e_excess, tight, e_tight,
                         float(np.max(res.log["contact_force_N"])), res.stats["lcp_solves"],
                         mon["speed_excess_rad_s"], mon["torque_excess_Nm"], mon["tightness"]))
            if len(examples) < 2 and outside and collide:
                examples.append((res, bounds))
            if i % 20 == 0 or i == runs - 1:
                bar(i + 1, runs)
    import pandas as pd

    table = pd.DataFrame(rows, columns=["run", "started_outside", "collision", "motor_rpm", "max_bound_excess_rad_s",
                                        "max_energy_excess_J", "tightness", "energy_tightness", "peak_contact_force_N", "lcp_solves",
                                        "monitor_speed_excess_rad_s", "monitor_torque_excess_Nm", "monitor_tightness"])
    table["apriori_violation"] = [a for a, _ in apriori_rows]
    table["apriori_tightness"] = [b for _, b in apriori_rows]
    table.to_parquet(out / "cobot_velocity_bound_runs.parquet", index=False)
    metrics = {
        "runs": runs,
        "seed": seed,
        "duration_s": DURATION_S,
        "tolerance_rad_s": TOLERANCE_RAD_S,
        # the run-time monitor: windowed Prop. 1 on logged signals, its own model, finite-difference accelerations
        "bound_violations": int(np.sum(table["monitor_speed_excess_rad_s"] > 0.0)),
        "monitor_torque_flags": int(np.sum(table["monitor_torque_excess_Nm"] > 0.0)),
        "monitor_window_s": WINDOW_S,
        "bound_tightness_p90": float(np.percentile(table["monitor_tightness"], 90)),
        "bound_tightness_median": float(np.median(table["monitor_tightness"])),
        # the former bound (running maximum, the simulator's own coupling accelerations), kept for reference
        "running_max_bound_violations": int(np.sum(table["max_bound_excess_rad_s"] > TOLERANCE_RAD_S)),
        "max_bound_excess_rad_s": float(table["max_bound_excess_rad_s"].max()),
        "running_max_bound_tightness_p90": float(np.percentile(table["tightness"], 90)),
        # the bound known before the run (config, torque budget, speeds, currents)
        "apriori_bound_violations": int(table["apriori_violation"].sum()),
        "apriori_bound_tightness_max": float(table["apriori_tightness"].max()),
        "apriori_bound_tightness_median": float(np.median(table["apriori_tightness"])),
        "energy_bound_violations": int(np.sum(table["max_energy_excess_J"] > 0.0)),
        "complementarity_residual_max": residual,
        "lcp_solves": int(solves),
        "lcp_cap_hits": int(cap_hits),
        "event_budget_exhausted_steps": int(exhausted),
        "energy_bound_tightness_p90": float(np.percentile(table["energy_tightness"], 90)),
        "collision_runs": int(table["collision"].sum()),
        "collision_runs_with_contact": int(np.sum(table["peak_contact_force_N"] > 0)),
    }
    flagged = negative_controls(model, fault_runs_per_case, seed + 1)
    metrics |= {
        "fault_runs_per_case": fault_runs_per_case,
        "monitor_flagged_fraction": flagged,
        "weak_plant_detected": flagged["weak-plant"] == 1.0,
        "stuck_clutch_detected": flagged["stuck-clutch"] == 1.0,
        "beta_error_detected": flagged["beta-error"] == 1.0,
        "monitor_false_alarm_fraction": max(flagged["nominal"], flagged["nominal-overload"]),
    }
    if examples:
        res, bounds = examples[0]
        speeds_vs_bounds(res, out / "cobot_velocity_bound_speeds.png", bounds,
                         title="a run started outside the active regions, with a collision")
        animate(res, out / "cobot_velocity_bound_arm.gif", frames=30)
    fig, axes = figures.subplots(1, 1, size=(6.0, 3.5))
    axes[0, 0].hist(table["tightness"], bins=40)
    axes[0, 0].set_xlabel("max over t, k of |q'_k| / b_k")
    axes[0, 0].set_ylabel("runs")
    figures.save(fig, out / "cobot_velocity_bound_tightness.png")
    return write_metrics(out, metrics)


# --- negative controls of the run-time monitor -----------------------------------------------------------
FAULT_CASES = ("nominal", "nominal-overload", "weak-plant", "stuck-clutch", "beta-error")
FAULT_DURATION_S = 0.6


def fault_run(model: ArmModel, plant_beta_model: ArmModel, rng, case: str):
    """One run of a negative control (gravity off, every clutch's T_m held at the monitor's nominal values
    from random currents, CCW above CW, every joint starting at its input speed with its CCW clutch stuck). One joint k
    is pushed forward with a ramped torque: 0.99 x its pair's transmissible torque (within it: the joint
    must hold its input speed), or 1.5 x ("nominal-overload" and "stuck-clutch": beyond it, the joint is
    allowed to speed up). Faults, in the plant only: "weak-plant" joint k's CCW clutch at 0.9 T_m;
    "stuck-clutch" it never releases (T_m = 1e4 N m); "beta-error" joint k's belt ratio 10 % above the
    monitor's. Returns (result, the monitor's inputs)."""
    n = model.n
    lo, hi = model.model.lowerPositionLimit, model.model.upperPositionLimit
    q0 = rng.uniform(0.5 * lo, 0.5 * hi)
    k = int(rng.integers(n))
    rpm = rng.uniform(100.0, 300.0)
    currents = np.empty(2 * n)
    currents[0::2] = rng.uniform(0.2, 0.3, n)  # CCW above CW: the stuck CCW clutch holds the start
    currents[1::2] = rng.uniform(0.1, 0.2, n)
    tm = np.array([model.clutch_torque(c // 2, currents[c]) for c in range(2 * n)])
    plant_tm = tm.copy()
    if case == "weak-plant":
        plant_tm[2 * k] *= 0.9
    elif case == "stuck-clutch":
        plant_tm[2 * k] = 1e4
    factor = 1.5 if case in ("nominal-overload", "stuck-clutch") else 0.99
    push = factor * (tm[2 * k] + tm[2 * k + 1])

    def disturbance(t):
        out = np.zeros(n)
        out[k] = push * min(1.0, t / 0.05)
        return out

    plant = plant_beta_model if case == "beta-error" else model
    w = rpm * RPM
    res = simulate_arm(plant, FAULT_DURATION_S, OpenLoop(n, np.zeros(2 * n), rpm), q0=q0, qd0=plant.beta * w,
                       tau_ext=disturbance, motor_rpm0=rpm, clutch_tm_Nm=plant_tm, log_every=10)
    return res, disturbance, tm, plant.beta * w, k


def monitor_inputs(model: ArmModel, res, disturbance, contact=None, peak_force=None):
    """The external joint torques the monitor is told at each 1 kHz log row (held per tick, as applied),
    contact forces as -J^T n F from its own model's Jacobian, F the tick's peak (`peak_force`: a peak-hold
    force sensor; default the logged force)."""
    t = res.log["t_s"]
    tick = np.floor((t - 1e-12) / (1.0 / model.cfg.control.rate_Hz)) / model.cfg.control.rate_Hz
    tau = np.array([disturbance(x) for x in tick])
    if contact is not None:
        normal = contact.normal / np.linalg.norm(contact.normal)
        force = res.log["contact_force_N"] if peak_force is None else peak_force
        q = res.joint("q_rad")
        for r in np.nonzero(force > 0)[0]:
            _, jac = model.tool_jacobian(q[r])
            tau[r] -= jac.T @ normal * force[r]
    return tau


def negative_controls(model: ArmModel, runs_per_case: int, seed: int) -> dict:
    """Each case's fraction of runs the windowed monitor flags (faults: must be 1; nominal: must be 0)."""
    cfg0 = dataclasses.replace(model.cfg, gravity_m_s2=0.0)
    nominal = ArmModel(cfg0)
    k_beta = 1  # joint 2's belt ratio is 10 % off in the plant
    joints = tuple(dataclasses.replace(j, belt_ratio=j.belt_ratio * 1.1) if i == k_beta else j
                   for i, j in enumerate(cfg0.joints))
    skewed = ArmModel(dataclasses.replace(cfg0, joints=joints))
    rng = np.random.default_rng(seed)
    out = {}
    for case in FAULT_CASES:
        flagged = []
        for _ in range(runs_per_case):
            res, dist, tm, qd0, _ = fault_run(nominal, skewed, rng, case)
            mon = windowed_monitor(nominal, res, monitor_inputs(nominal, res, dist), tm, qd0)
            flagged.append(mon["flagged"])
        out[case] = float(np.mean(flagged))
    return out
