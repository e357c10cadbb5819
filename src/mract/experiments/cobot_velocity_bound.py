"""`cobot-velocity-bound`: the n-DOF Prop. 1 and the whole-arm energy bound on seeded random runs.

Each run: a random pose within the joint limits, random joint speeds (every other run starting
outside the active regions), the motor at a random speed under its PI drive, random piecewise-constant
clutch currents for all ten clutches (random T_m(t) through the coil/field/fluid chain), gravity, and
random external joint torques whose amplitude is drawn near and over the pair's transmissible torque
(0.3 to 3 x T_m+ + T_m- at the drawn currents); every third run also meets a body region (ISO/TS 15066
contact spring and mass) placed just ahead of the tool. The bounds of `mract.arm.bounds` are then
evaluated from the logged T_m, input speeds and disturbances delta_k (which include the coupling
torques of the other joints).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mract.arm.bounds import energy_bound, joint_bounds
from mract.arm.control import OpenLoop
from mract.arm.figures import animate, speeds_vs_bounds
from mract.arm.loop import Contact, simulate_arm
from mract.arm.model import RPM, ArmModel, load_arm
from mract.experiments.registry import register, write_metrics
from mract.report import figures
from mract.report.console import progress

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


RUN_S = 0.75  # measured: 20 runs of 1 s of the 5-DOF arm took 0.76 s each on one core (load ~10, 18 Dec 2026)
RUN_BYTES = 2e3  # its table row and counters; the two example runs' logs are a fixed few MB


def estimate(kw: dict):
    from mract.experiments.registry import Estimate

    runs = kw["runs"]
    return Estimate("--runs", runs, RUN_BYTES * runs + 5e7, RUN_S * runs)


@register("cobot-velocity-bound", default_config="cobot-5dof", paper="C", config_kind="arm",
          smoke_kwargs={"runs": 6}, estimate=estimate,
          summary="n-DOF Prop. 1 and the whole-arm energy bound on 1,000 seeded random runs of the 5-DOF arm",
          reference={"bound_violations": "0 (proof)", "energy_bound_violations": "0 (proof)",
                     "complementarity_residual_max": "<= 1e-9"})
def run(config_ref: str | Path | None, out: Path, runs: int = RUNS, seed: int = 2025) -> dict:
    model = ArmModel(load_arm(config_ref or "cobot-5dof"))
    rng = np.random.default_rng(seed)
    rows, examples = [], []
    residual, exhausted, solves = 0.0, 0, 0
    with progress("cobot-velocity-bound runs") as bar:
        for i in range(runs):
            outside, collide = i % 2 == 1, i % 3 == 2
            q0, qd0, rpm, currents, disturbance, contact = random_run(model, rng, outside, collide)
            res = simulate_arm(model, DURATION_S, OpenLoop(model.n, currents, rpm), q0=q0, qd0=qd0,
                               tau_ext=disturbance, motor_rpm0=rpm, contact=contact, want_lambda=True)
            excess, e_excess, tight, e_tight, bounds = check_run(res, qd0)
            residual = max(residual, res.stats["complementarity_residual_max"])
            exhausted += res.stats["event_budget_exhausted_steps"]
            solves += res.stats["lcp_solves"]
            rows.append((i, outside, collide, rpm, excess, e_excess, tight, e_tight,
                         float(np.max(res.log["contact_force_N"])), res.stats["lcp_solves"]))
            if len(examples) < 2 and outside and collide:
                examples.append((res, bounds))
            if i % 20 == 0 or i == runs - 1:
                bar(i + 1, runs)
    import pandas as pd

    table = pd.DataFrame(rows, columns=["run", "started_outside", "collision", "motor_rpm", "max_bound_excess_rad_s",
                                        "max_energy_excess_J", "tightness", "energy_tightness", "peak_contact_force_N", "lcp_solves"])
    table.to_parquet(out / "cobot_velocity_bound_runs.parquet", index=False)
    metrics = {
        "runs": runs,
        "seed": seed,
        "duration_s": DURATION_S,
        "tolerance_rad_s": TOLERANCE_RAD_S,
        "bound_violations": int(np.sum(table["max_bound_excess_rad_s"] > TOLERANCE_RAD_S)),
        "max_bound_excess_rad_s": float(table["max_bound_excess_rad_s"].max()),
        "energy_bound_violations": int(np.sum(table["max_energy_excess_J"] > 0.0)),
        "complementarity_residual_max": residual,
        "lcp_solves": int(solves),
        "event_budget_exhausted_steps": int(exhausted),
        "bound_tightness_p90": float(np.percentile(table["tightness"], 90)),
        "bound_tightness_median": float(np.median(table["tightness"])),
        "energy_bound_tightness_p90": float(np.percentile(table["energy_tightness"], 90)),
        "collision_runs": int(table["collision"].sum()),
        "collision_runs_with_contact": int(np.sum(table["peak_contact_force_N"] > 0)),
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
