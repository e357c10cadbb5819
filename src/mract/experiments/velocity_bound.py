"""`velocity-bound`: paper C Proposition 1 (eq. 6) and the stuck/break-loose law, on many seeded runs.

Every run drives the antagonistic joint open loop with piecewise-constant clutch currents (so
T_m+(t), T_m-(t) come through the full coil/field/fluid chain), a piecewise-constant disturbance
delta(t) and an initial speed. The bound of eq. 6 is evaluated step by step from the T_m the plant
actually produced (`mract.sim.batch.monitor_step`). Four classes, in turn:

* 0 invariant: |delta| well below T_m+ + T_m-, start inside |q'| <= q_in: the set must stay invariant;
* 1 wild: disturbances up to 80 N m and fast initial speeds: the bound itself is tested;
* 2 near limit: constant currents and a steady push |delta| within 0.1-2 % of T_m+ + T_m- (static
  map), half the runs inside the limit and half outside, from a start inside: where the bound is
  tight, so a clutch that brakes 10 % too weakly outruns it;
* 3 breakaway: the joint starts stuck at +-q_in and delta ramps through the stuck clutch's
  transmissible torque: it must stay stuck while the demand fits and break loose the step it does not.

The runs go through the batch kernel (`sim/batch.py`) in batches of up to CHUNK_RUNS runs, each
batch one unit of work (a Dask task when the work is large; `design.distributed.map_batches`); a
few are re-run through the one-run path and must give the same numbers bit for bit.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mract import config
from mract.design.distributed import BatchPlan, executor_for, map_batches
from mract.experiments.registry import register
from mract.report import figures
from mract.report.console import progress
from mract.report.metrics import write_metrics
from mract.sim import batch as B
from mract.sim.loop import simulate
from mract.sim.plant import static_torque

RUNS = 10_000
DURATION_S = 2.0
CURRENT_SEGMENTS = 8
DISTURBANCE_SEGMENTS = 48
SETTLE_S = 0.2  # coils energize before a disturbance that must stay below T_m is applied
NEAR_LIMIT = 0.02
CHUNK_RUNS = 250
RUN_COST_S = 1.4e-3  # measured single-core cost of one 2 s run in the batch kernel (benchmarks/monte_carlo.py: ~720 runs/s)
CLASSES = ("invariant", "wild", "near-limit", "breakaway")
# measured (tracemalloc, 20,000 runs): 1.56 kB a run for its seeded inputs and its job tuple; with its
# statistics row, their stacked copy and the finish's table about 2.5 kB
RUN_BYTES = 2500.0
DEG = 180.0 / math.pi


def draw_runs(act, runs: int, seed: int):
    """Seeded inputs of all runs: (current schedule, disturbance schedule, qd0, class index)."""
    rng = np.random.default_rng(seed)
    n_ticks = B.n_ticks_for(act, DURATION_S)
    m = round(act.sim.plant_rate_Hz / act.control.rate_Hz)
    n_steps = n_ticks * m
    qin = B.input_speed(act)
    cls = np.arange(runs) % len(CLASSES)
    i_edges = np.zeros((runs, CURRENT_SEGMENTS), dtype=np.int64)
    i_levels = np.zeros((runs, CURRENT_SEGMENTS, 2))
    d_edges = np.zeros((runs, DISTURBANCE_SEGMENTS), dtype=np.int64)
    d_levels = np.zeros((runs, DISTURBANCE_SEGMENTS))
    qd0 = np.zeros(runs)
    settle = int(round(SETTLE_S / DURATION_S * n_steps))
    ramp_edges = np.linspace(settle, n_steps, DISTURBANCE_SEGMENTS, endpoint=False).astype(np.int64)
    ramp_edges[0] = 0
    floor = 2.0 * float(static_torque(act, 0.0))
    for r in range(runs):
        c = cls[r]
        if c in (0, 1):
            i_edges[r, 1:] = np.sort(rng.choice(np.arange(1, n_ticks), CURRENT_SEGMENTS - 1, replace=False))
            i_levels[r] = rng.uniform(0.0, 0.3, (CURRENT_SEGMENTS, 2))
        else:  # constant currents: the limit is a known number once the field has settled
            i_edges[r] = np.arange(CURRENT_SEGMENTS) + n_ticks + 1
            i_edges[r, 0] = 0
            i_levels[r, :] = rng.uniform(0.02, 0.3, 2)
        capacity = float(static_torque(act, i_levels[r]).sum(axis=-1).min())
        shape = rng.uniform(-1.0, 1.0, DISTURBANCE_SEGMENTS)
        if c == 0:
            d_edges[r] = ramp_edges
            d_levels[r] = rng.uniform(0.2, 0.9) * max(floor, capacity) * shape
            qd0[r] = rng.uniform(-qin, qin)
        elif c == 1:
            d_edges[r, 1:] = np.sort(rng.choice(np.arange(1, n_steps), DISTURBANCE_SEGMENTS - 1, replace=False))
            d_levels[r] = rng.uniform(5.0, 80.0) * shape
            qd0[r] = rng.uniform(-1.5, 1.5)
        elif c == 2:  # a steady push alternately just inside and just outside the limit
            d_edges[r] = ramp_edges
            side = 1.0 if (r // len(CLASSES)) % 2 else -1.0
            d_levels[r] = rng.choice((-1.0, 1.0)) * (1.0 + side * rng.uniform(0.001, NEAR_LIMIT)) * capacity
            qd0[r] = rng.uniform(-qin, qin)
        else:
            d_edges[r] = ramp_edges
            sign = rng.choice((-1.0, 1.0))
            d_levels[r] = sign * np.linspace(0.0, 1.3, DISTURBANCE_SEGMENTS) * capacity
            qd0[r] = rng.choice((-1.0, 1.0)) * qin
        if c != 1:
            d_levels[r, 0] = 0.0  # nothing before the coils have settled
    return B.Schedule(i_edges, i_levels), B.Schedule(d_edges, d_levels), qd0, cls


def run_jobs(act, currents: B.Schedule, t_ext: B.Schedule, qd0) -> list:
    """One job per run: (config, current edges, levels, disturbance edges, levels, qd0)."""
    return [(act, currents.edges[r], currents.levels[r], t_ext.edges[r], t_ext.levels[r], qd0[r])
            for r in range(qd0.size)]


def run_batch(jobs: list) -> list[np.ndarray]:
    """One unit of work (a Dask task): each job's statistics (N_ST), its consecutive runs on one config
    stepped by one batch-kernel call."""
    out = []
    start = 0
    while start < len(jobs):
        act = jobs[start][0]
        end = start + 1
        while end < len(jobs) and jobs[end][0] is act:  # a sweep's batch may span several variants
            end += 1
        part = jobs[start:end]
        stack = [np.stack([j[k] for j in part]) for k in range(1, 6)]
        out += list(B.simulate_batch(act, DURATION_S, B.Schedule(stack[0], stack[1]), B.Schedule(stack[2], stack[3]),
                                     stack[4]))
        start = end
    return out


def run_all(act, currents, t_ext, qd0, scheduler=None, progress=None):
    """Statistics of every run, (runs, N_ST), in run order, and where they ran."""
    jobs = run_jobs(act, currents, t_ext, qd0)
    with executor_for(scheduler, work_s=RUN_COST_S * len(jobs)) as ex:
        stats = np.vstack(map_batches(ex, run_batch, jobs, CHUNK_RUNS, progress))
        where = ex.name
    return stats, where


def single_run(act, currents, t_ext, qd0, r):
    """Run r through the one-run path (`simulate`), with its monitor statistics."""
    n_ticks = B.n_ticks_for(act, DURATION_S)
    m = round(act.sim.plant_rate_Hz / act.control.rate_Hz)
    res = simulate(act, DURATION_S, currents=currents.expand(r, n_ticks), t_ext=t_ext.expand(r, n_ticks * m),
                   qd0=float(qd0[r]), log_every=1, thermal=False)
    return res, B.monitor_log(act, res, float(qd0[r]))


def estimate(kw: dict):
    """Memory and single-core time of `runs` runs (registry.Estimate), before anything is drawn."""
    from mract.experiments.registry import Estimate

    runs = kw["runs"]
    return Estimate("--runs", runs, RUN_BYTES * runs, RUN_COST_S * runs)


@register("velocity-bound", default_config="antagonistic-joint", paper="C", smoke_kwargs={"runs": 12},
          quick_kwargs={"runs": 400},
          estimate=estimate,
          summary="Prop. 1: |q'| stays under the bound of eq. 6 on 10,000 seeded runs; stuck clutches break "
                  "loose exactly at T_m",
          reference={"max_bound_violation": "0 (proof)", "invariance_violations": "0 (proof)"})
def run(config_ref: str | Path | None, out: Path, runs: int = RUNS, seed: int = 2024,
        scheduler: str | None = None) -> dict:
    with progress("velocity-bound batches") as bar:
        return batch_plan(config_ref, out, runs, seed).run(scheduler, bar)


def batch_plan(config_ref: str | Path | None, out: Path, runs: int = RUNS, seed: int = 2024) -> BatchPlan:
    """The experiment as a `BatchPlan`: one job per run, CHUNK_RUNS runs a batch (`run_batch`);
    `run` and `mract sweep` execute it."""
    from mract.errors import check_memory

    check_memory("--runs", runs, RUN_BYTES * runs)  # `mract sweep` comes here without the registry's check
    loaded = config.load(config_ref or "antagonistic-joint")
    act = config.as_antagonistic_pair(loaded)
    if "thermal" in act.extra:
        # said, not ignored: the batch kernel refuses a [thermal] table, and 2 s runs heat nothing that
        # matters (thermal time constants of minutes), so the runs go without it; metrics say so
        import dataclasses

        act = dataclasses.replace(act, extra={k: v for k, v in act.extra.items() if k != "thermal"})
    B.check_batch_plant(act)
    currents, t_ext, qd0, cls = draw_runs(act, runs, seed)
    return BatchPlan(run_jobs(act, currents, t_ext, qd0), run_batch, CHUNK_RUNS, RUN_COST_S * runs,
                     lambda results, where: _finish(Path(out), act, loaded, seed, currents, t_ext, qd0, cls,
                                                    np.vstack(results), where))


def _finish(out: Path, act, loaded, seed, currents, t_ext, qd0, cls, stats, where) -> dict:
    runs = qd0.size
    qin = B.input_speed(act)
    tol = B.TOLERANCE_RAD_S
    viol = stats[:, B.ST_VIOLATION]
    speed = stats[:, B.ST_SPEED]
    outside = speed > qin + tol
    in_class = (stats[:, B.ST_EXCESS] <= 0.0) & (np.abs(qd0) <= qin)
    tight = stats[:, B.ST_TIGHTNESS][outside]
    break_err = stats[:, B.ST_BREAK_ERRORS] > 0

    # the one-run path must give the same numbers; its logs also make the figure
    wild = [r for r in range(runs) if cls[r] == 1 and speed[r] > 2 * qin][:3]
    stuck = [r for r in range(runs) if cls[r] == 3][:1]
    examples, identical = [], True
    for r in wild + stuck:
        res, single = single_run(act, currents, t_ext, qd0, r)
        identical &= bool(np.array_equal(single, stats[r]))
        examples.append((r, CLASSES[cls[r]], res.log["t_s"], np.abs(res.log["qd_rad_s"])))

    metrics = {
        "thermal_tracked": False,  # the batch kernel has no thermal network; see batch_plan
        "thermal_table_dropped": "thermal" in loaded.extra,
        "runs": runs,
        "runs_per_class": {name: int(np.sum(cls == i)) for i, name in enumerate(CLASSES)},
        "pair_derived_from_config": act is not loaded,
        "seed": seed,
        "duration_s": DURATION_S,
        "executor": where,
        "tolerance_rad_s": tol,
        "max_bound_violation": float(viol.max()),
        "bound_violations": int(np.sum(viol > tol)),
        "invariance_runs": int(in_class.sum()),
        "invariance_violations": int(np.sum(in_class & outside)),
        "near_limit_runs": int(np.sum(cls == 2)),
        "near_limit_invariance_runs": int(np.sum(in_class & (cls == 2))),
        "breakaway_errors": int(break_err.sum()),
        "breakaway_stuck_steps_checked": int(stats[:, B.ST_STUCK_STEPS].sum()),
        "breakaways_checked": int(stats[:, B.ST_BREAKAWAYS].sum()),
        "bound_tightness_p90": float(np.percentile(tight, 90)) if tight.size else None,
        "bound_tightness_max": float(tight.max()) if tight.size else None,
        "runs_leaving_active_region": int(outside.sum()),
        "peak_velocity_deg_s": float(speed.max()) * DEG,
        "input_velocity_deg_s": qin * DEG,
        "identical_to_single_runs": identical,
    }
    metrics["passed"] = bool(metrics["bound_violations"] == 0 and metrics["invariance_violations"] == 0
                             and metrics["breakaway_errors"] == 0 and identical)
    import pandas as pd

    table = pd.DataFrame(stats, columns=list(B.STAT_NAMES))
    table.insert(0, "class", [CLASSES[c] for c in cls])
    table.insert(0, "run", np.arange(runs))
    table["qd0_rad_s"] = qd0
    table["invariance_class"] = in_class
    table["left_active_region"] = outside
    table.to_parquet(out / "velocity_bound_runs.parquet", index=False)
    _plot(examples, -viol, qin, out / "velocity_bound.png")
    return write_metrics(out, metrics)


def _plot(examples, margins, qin, path):
    fig, axes = figures.subplots(1, 2, size=(10.0, 3.8))
    ax = axes[0, 0]
    for r, name, t, speed in examples:
        ax.plot(t, speed * DEG, lw=1.0, label=f"run {r} ({name})")
    ax.axhline(qin * DEG, color="k", lw=0.6)
    ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("|q'| [deg/s] (line: q_in)")
    ax.legend()
    ax = axes[0, 1]
    ax.hist(np.maximum(margins, 1e-12) * DEG, bins=np.logspace(-12, 3, 46))
    ax.set_xscale("log")
    ax.set_xlabel("min over time of bound - |q'| [deg/s] (eq. 6)")
    ax.set_ylabel("runs")
    figures.save(fig, path)
