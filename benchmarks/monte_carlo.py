"""Batched Monte Carlo throughput: velocity-bound runs per second, one core and a 2-worker Dask cluster.

Scenario: the runs `mract experiment velocity-bound` makes (antagonistic joint, 2 s each, 10 kHz
plant, four classes of seeded inputs, the Prop. 1 and breakaway monitor updated every plant step),
stepped by the batch kernel (`mract.sim.batch`) in batches of up to `velocity_bound.CHUNK_RUNS` runs.
JIT compilation is excluded by a warm-up batch; the input draw is timed apart. On Dask the batches
are the unit of work (one task each, `design.distributed.map_batches`) on a LocalCluster of 2
single-threaded worker processes.

identical_to_single_runs: a sample of runs (every class) re-run through the one-run path
(`mract.sim.loop.simulate`, then the same monitor over its log) gives the batch's statistics bit for
bit, and the Dask results equal the in-process ones bit for bit.

Robustness (`--robustness-plants` N, one core): N perturbed plants identified and tuned on
themselves plus the same N driven by the nominal controller, as `robustness` draws them, evaluated
as one batch (`robustness.evaluate_batch`: the closed-loop runs of all plants stepped together) and
one run at a time (`evaluate_unbatched`); `robustness_plants_per_s` counts plant evaluations per
second, `robustness_identical_to_unbatched` compares every metric of the two.

Prints a summary, then JSON last. Usage: python benchmarks/monte_carlo.py [--runs 10000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from mract import config
from mract.design.distributed import InProcess, map_batches
from mract.experiments import robustness as R
from mract.experiments import velocity_bound as V


def timed(fn, repeat):
    walls, cpus, out = [], [], None
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return out, walls, cpus


def pin_one_core():
    """Pin to one CPU (Linux); returns the previous mask, or None where the OS does not allow it."""
    try:
        before = os.sched_getaffinity(0)
        os.sched_setaffinity(0, {sorted(before)[0]})
        return before
    except (AttributeError, OSError):
        return None


def unpin(before) -> None:
    if before is not None:
        os.sched_setaffinity(0, before)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000)
    ap.add_argument("--repeat", type=int, default=3, help="timed repetitions (best and median reported)")
    ap.add_argument("--check-runs", type=int, default=40, help="runs re-run through the one-run path")
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--robustness-plants", type=int, default=8, help="perturbed plants (0: skip robustness)")
    args = ap.parse_args()
    act = config.as_antagonistic_pair(config.load("antagonistic-joint"))

    t0 = time.perf_counter()
    currents, t_ext, qd0, cls = V.draw_runs(act, args.runs, seed=2024)
    draw_s = time.perf_counter() - t0
    jobs = V.run_jobs(act, currents, t_ext, qd0)
    V.run_batch(jobs[:4])  # JIT

    # one core: the process is pinned to one CPU for the in-process timing (where the OS allows), and
    # unpinned again before the Dask workers, which would inherit the mask
    pinned = pin_one_core()
    (stats, _), walls, cpus = timed(lambda: V.run_all(act, currents, t_ext, qd0, "in-process"), args.repeat)
    unpin(pinned)
    best, median = min(walls), float(np.median(walls))
    out = {
        "scenario": f"velocity-bound: {args.runs} runs x {V.DURATION_S:g} s, antagonistic joint, 10 kHz plant, "
                    "monitor every step",
        "runs": args.runs,
        "cpu_count": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
        "draw_inputs_s": draw_s,
        "in_process_wall_s_all": walls,
        "in_process_cpu_s_all": cpus,
        "runs_per_s": args.runs / median,
        "runs_per_s_best": args.runs / best,
        "runs_per_s_cpu_time": args.runs / float(np.median(cpus)),
        "one_core": pinned is not None,
        "ns_per_plant_step": median / (args.runs * V.DURATION_S * act.sim.plant_rate_Hz) * 1e9,
        "realtime_factor_aggregate": args.runs * V.DURATION_S / median,
    }

    # bit-identity: batch vs the one-run path on a spread of runs, and Dask vs in-process
    sample = np.linspace(0, args.runs - 1, min(args.check_runs, args.runs)).astype(int)
    identical = all(np.array_equal(V.single_run(act, currents, t_ext, qd0, int(r))[1], stats[r]) for r in sample)
    out["single_runs_checked"] = int(sample.size)

    if not args.no_dask:
        from mract.design.distributed import local_cluster

        with local_cluster(2) as ex:
            map_batches(ex, V.run_batch, jobs[:4], 2)  # workers import mract and load the cached kernel
            dask_stats, dwalls, _ = timed(lambda: np.vstack(map_batches(ex, V.run_batch, jobs, V.CHUNK_RUNS)),
                                          args.repeat)
        identical = identical and bool(np.array_equal(dask_stats, stats))
        out["dask_wall_s_all"] = dwalls
        out["runs_per_s_dask_2_workers"] = args.runs / float(np.median(dwalls))
        out["runs_per_s_dask_2_workers_best"] = args.runs / min(dwalls)
    out["identical_to_single_runs"] = bool(identical)
    if args.robustness_plants > 0:
        out.update(robustness(args.robustness_plants))
    print(f"{args.runs} runs of {V.DURATION_S:g} s: runs_per_s = {out['runs_per_s']:.0f} on one core (median of "
          f"{args.repeat}; best {out['runs_per_s_best']:.0f}; CPU time {out['runs_per_s_cpu_time']:.0f}; target >= 2,000; "
          f"pinned: {pinned is not None}; load average {out['load_average_1min']:.1f})"
          + (f", {out['runs_per_s_dask_2_workers']:.0f} runs/s on 2 Dask workers" if not args.no_dask else "")
          + f"; identical to single runs: {identical}")
    if "robustness_plants_per_s" in out:
        print(f"robustness: {out['robustness_plants_per_s']:.2f} plants/s batched, "
              f"{out['robustness_plants_per_s_unbatched']:.2f} one run at a time; identical: "
              f"{out['robustness_identical_to_unbatched']}")
    print(json.dumps(out))


def robustness(plants: int) -> dict:
    """Plant evaluations per second of `robustness`, batched and one run at a time (one core)."""
    from mract.control.tuning import tune_mract
    from mract.sysid.bench import identify_bench

    base = config.load("mra-150")
    nominal = identify_bench(base, arx=False)
    gains = tune_mract(nominal)
    variants = [R.perturbed_config(base, f) for f in R.perturbation_plan(plants, seed=7)]
    jobs = [(a, None, None) for a in variants] + [(a, nominal, gains) for a in variants]
    R.evaluate_batch(jobs[-1:])  # JIT
    batched, bw, bc = timed(lambda: map_batches(InProcess(), R.evaluate_batch, jobs, R.MAX_BATCH), 1)
    single, sw, _ = timed(lambda: R.evaluate_unbatched(jobs), 1)
    return {"robustness_jobs": f"{plants} plants identified and tuned on themselves + the same {plants} "
                               "under the nominal controller",
            "robustness_plants_per_s": len(jobs) / bw[0], "robustness_plants_per_s_cpu_time": len(jobs) / bc[0],
            "robustness_plants_per_s_unbatched": len(jobs) / sw[0],
            "robustness_speedup_batched": sw[0] / bw[0],
            "robustness_identical_to_unbatched": batched == single}


if __name__ == "__main__":
    main()
