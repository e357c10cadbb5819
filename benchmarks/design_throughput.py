"""Throughput of the clutch design tool: lumped fitness on one core, FEA fitness on a Dask cluster.

1. `evals_per_s`: the lumped fitness (geometry -> nonlinear magnetic circuit -> thermal circuit ->
   constraints) of `mract.design.problem.batch_fitness`, in this process, on designs drawn uniformly
   from paper B's variable ranges (numba compilation excluded by a warm-up). Target >= 1,000 per second.
2. `dask_speedup_2_workers`: a batch of FEA fitness evaluations (`mract.design.fea.fea_fitness`, one
   nonlinear axisymmetric solve each) in-process vs on a Dask LocalCluster of 2 single-threaded
   worker processes; the cluster's start-up and the workers' first imports are excluded (one warm-up
   task per worker), the transfer of specs and results is included. Serial and Dask runs are
   interleaved and repeated; the best of each is compared, and the host's own two-process CPU
   efficiency is printed beside it (a shared host caps the speedup). Target >= 1.6.

Prints a human summary, then JSON last. Usage: python benchmarks/design_throughput.py [--lumped 3000] [--fea 8]
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import time

import numpy as np

from mract.design import fea, geometry, problem, spec as spec_mod
from mract.design.distributed import local_cluster


def _designs(spec, n: int, seed: int) -> np.ndarray:
    v = spec.variables
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(v.r_i_min_m, v.r_i_max_m, n), rng.uniform(v.r_c_min_m, v.r_c_max_m, n),
                            rng.integers(v.turns_min, v.turns_max + 1, n), rng.uniform(v.current_min_A, v.current_max_A, n)])


def _fea_designs(spec, n: int, seed: int) -> np.ndarray:
    """Buildable designs near the optimum (the region an FEA-refined search would work in)."""
    rng = np.random.default_rng(seed)
    r_c = rng.uniform(0.017, 0.023, n)
    turns = rng.integers(200, 360, n)
    r_i = np.array([c + geometry.build(spec.geometry, 0.04, c, int(t)).l_a for c, t in zip(r_c, turns)])
    return np.column_stack([r_i, r_c, turns, rng.uniform(1.0, 3.0, n)])


def lumped(spec, n: int) -> dict:
    problem.batch_fitness(spec, _designs(spec, 20, 0))  # warm-up: numba compile / cache load
    rows = _designs(spec, n, 1)
    t0 = time.perf_counter()
    problem.batch_fitness(spec, rows)
    dt = time.perf_counter() - t0
    return {"evaluations": n, "seconds": dt, "evals_per_s": n / dt}


def _cpu_loop(n: int = 3_000_000) -> float:
    t0 = time.perf_counter()
    s = 0
    for i in range(n):
        s += i * i
    return time.perf_counter() - t0


def fea_batch(spec, n: int, repeats: int) -> dict:
    """Serial and 2-worker timings, interleaved `repeats` times; the best of each is compared (the host
    may be shared: the minimum is the run least disturbed by other load)."""
    rows = _fea_designs(spec, n, 2)
    fn = functools.partial(fea.fea_fitness, spec)
    fn(rows[0])  # warm-up in this process (imports, first assembly)
    serial_t, dist_t, cpu_scaling = [], [], []
    with local_cluster(2) as ex:
        ex.map(fn, rows[:2])  # warm-up: one task per worker (imports in the worker processes)
        for _ in range(repeats):
            t0 = time.perf_counter()
            serial = [fn(r) for r in rows]
            serial_t.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            dist = ex.map(fn, rows)
            dist_t.append(time.perf_counter() - t0)
            # how well this host runs two CPU-bound processes at once right now (1.0 = perfectly)
            one = _cpu_loop()
            two = max(ex.map(lambda _: _cpu_loop(), [0, 1]))
            cpu_scaling.append(one / two)
    same = all(a == b for a, b in zip(serial, dist))
    return {"designs": n, "repeats": repeats, "serial_s": serial_t, "dask_2_workers_s": dist_t,
            "speedup": min(serial_t) / min(dist_t), "speedup_median": float(np.median(serial_t) / np.median(dist_t)),
            "per_design_s": min(serial_t) / n, "identical_results": same,
            "host_two_process_efficiency": max(cpu_scaling)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--lumped", type=int, default=3000, help="lumped fitness evaluations")
    ap.add_argument("--fea", type=int, default=12, help="FEA fitness evaluations in the batch")
    ap.add_argument("--mesh-mm", type=float, default=1.0, help="FEA element size in mm")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved serial / Dask timing repeats")
    args = ap.parse_args()
    spec = spec_mod.load("mra-150-spec")
    spec = spec.replace(**{"fea.mesh_size_m": args.mesh_mm * 1e-3})
    lu = lumped(spec, args.lumped)
    fb = fea_batch(spec, args.fea, args.repeats)
    print(f"lumped fitness: {lu['evals_per_s']:.0f} evaluations/s on one core ({lu['evaluations']} in {lu['seconds']:.2f} s)")
    print(f"FEA fitness: {fb['per_design_s']:.2f} s per design; {fb['designs']} designs serial {min(fb['serial_s']):.1f} s, "
          f"2 Dask workers {min(fb['dask_2_workers_s']):.1f} s -> speedup {fb['speedup']:.2f} "
          f"(median {fb['speedup_median']:.2f}; identical results: {fb['identical_results']}; this host ran two "
          f"CPU-bound processes at {100 * fb['host_two_process_efficiency']:.0f} % efficiency)")
    print(json.dumps({"evals_per_s": lu["evals_per_s"], "dask_speedup_2_workers": fb["speedup"],
                      "cpu_count": os.cpu_count(), "lumped": lu, "fea_batch": fb}))


if __name__ == "__main__":
    main()
