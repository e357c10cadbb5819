"""Executors: where fitness batches and sweep variants run.

One interface, `map(fn, items) -> list` in the order of `items`, three places to run it:

* `InProcess` - a plain loop, for small runs and tests;
* a Dask `LocalCluster` on this machine (one single-threaded worker process per core, so numpy/numba
  code does not fight over cores) - the default for large runs;
* an existing Dask cluster at ``tcp://HOST:PORT`` (`--scheduler`).

The same code path serves all three (ARCHITECTURE.md, "Scale without rewriting"); results come back
in submission order, so a seeded optimization gives identical numbers on any of them.

Monte Carlo families (`robustness`, `velocity-bound`, and `mract sweep` over them) describe their work
as a `BatchPlan`: a list of jobs, a function that evaluates a whole batch of jobs at once (so the
simulator can step the batch together) and a `finish` that turns the results into metrics.
`map_batches` cuts the jobs into contiguous batches, sized from the worker count and the job count
(`batch_parts`), and makes each batch one unit of work on the executor.
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass
from typing import Callable, Iterator, Protocol, Sequence

from mract.errors import InputError

LOCAL_THRESHOLD_S = 30.0  # chosen: below ~30 s of estimated work a cluster's start-up and task overhead do not pay
LUMPED_EVAL_S = 3e-4  # measured cost of one lumped fitness evaluation (benchmarks/design_throughput.py)
TASKS_PER_WORKER = 2  # chosen: batches per worker, so a slow batch at the end leaves the others little idle time


class Executor(Protocol):
    name: str
    workers: int

    def map(self, fn: Callable, items: Sequence, on_done: Callable[[], None] | None = None) -> list: ...


class InProcess:
    name = "in-process"
    workers = 1

    def map(self, fn: Callable, items: Sequence, on_done: Callable[[], None] | None = None) -> list:
        out = []
        for x in items:
            out.append(fn(x))
            if on_done is not None:
                on_done()
        return out


class DaskExecutor:
    """Runs `map` on a dask.distributed Client; tasks are impure (each one runs, no caching by key)."""

    def __init__(self, client, name: str):
        self.client = client
        self.name = name
        self.workers = max(len(client.scheduler_info().get("workers", {})), 1)

    def map(self, fn: Callable, items: Sequence, on_done: Callable[[], None] | None = None) -> list:
        futures = self.client.map(fn, list(items), pure=False)
        if on_done is not None:
            from dask.distributed import as_completed

            for _ in as_completed(futures):
                on_done()
        return self.client.gather(futures)  # in submission order, whatever order they finished in


def _worker_env() -> None:
    # one thread per worker process: BLAS/numba threads would oversubscribe the cores
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def _spawn_environ() -> dict:
    """Dask's nanny environment minus MALLOC_TRIM_THRESHOLD_.

    Setting that variable switches off glibc's dynamic mmap threshold, so every large numpy
    temporary is mmapped, page-faulted and unmapped again: the FEA assembly ran 2x slower in such
    workers than in a plain process. The one-thread BLAS/OpenMP settings stay.
    """
    import dask

    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    return env


@contextlib.contextmanager
def local_cluster(workers: int | None = None) -> Iterator[DaskExecutor]:
    """A Dask LocalCluster of single-threaded worker processes, closed on exit."""
    import dask
    from dask.distributed import Client, LocalCluster

    _worker_env()
    n = workers or os.cpu_count() or 1
    with dask.config.set({"distributed.nanny.pre-spawn-environ": _spawn_environ()}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=40)
    client = Client(cluster)
    try:
        yield DaskExecutor(client, f"dask LocalCluster ({n} workers)")
    finally:
        client.close()
        cluster.close()


@contextlib.contextmanager
def remote(address: str, timeout_s: float = 20.0) -> Iterator[DaskExecutor]:
    """Connect to a running Dask scheduler at tcp://HOST:PORT."""
    from dask.distributed import Client

    try:
        client = Client(address, timeout=timeout_s)
    except (OSError, TimeoutError) as exc:
        raise InputError("--scheduler", address, f"a reachable Dask scheduler ({exc})") from None
    try:
        yield DaskExecutor(client, f"dask cluster at {address}")
    finally:
        client.close()


@contextlib.contextmanager
def executor_for(scheduler: str | None = None, work_s: float = 0.0, workers: int | None = None) -> Iterator[Executor]:
    """Pick the executor: "tcp://..." -> that cluster; "local" -> LocalCluster; "in-process" -> a loop;
    None -> a LocalCluster when the estimated work is large (>= LOCAL_THRESHOLD_S), else in-process."""
    if scheduler is None:
        scheduler = "local" if work_s >= LOCAL_THRESHOLD_S else "in-process"
    if scheduler in ("in-process", "inprocess", "none"):
        yield InProcess()
    elif scheduler == "local":
        with local_cluster(workers) as ex:
            yield ex
    elif scheduler.startswith(("tcp://", "tls://", "inproc://")):
        with remote(scheduler) as ex:
            yield ex
    else:
        raise InputError("--scheduler", scheduler, "tcp://HOST:PORT, 'local' or 'in-process'")


def chunks(rows: Sequence, parts: int) -> list:
    """Split rows into at most `parts` contiguous, nearly equal chunks (order kept)."""
    n = len(rows)
    parts = max(1, min(parts, n))
    bounds = [round(k * n / parts) for k in range(parts + 1)]
    return [rows[bounds[k]:bounds[k + 1]] for k in range(parts) if bounds[k + 1] > bounds[k]]


def batch_parts(n_jobs: int, workers: int, max_batch: int) -> int:
    """How many batches n_jobs make: no batch above max_batch jobs, and on several workers at least
    TASKS_PER_WORKER batches each, rounded up to a multiple of the worker count (equal rounds)."""
    if n_jobs < 1:
        return 0
    parts = -(-n_jobs // max(1, max_batch))
    if workers > 1:
        parts = max(parts, workers * TASKS_PER_WORKER)
        parts = -(-parts // workers) * workers
    return min(parts, n_jobs)


def map_batches(executor: Executor, fn: Callable[[list], list], jobs: Sequence, max_batch: int,
                progress: Callable[[int, int], None] | None = None) -> list:
    """fn(batch) -> one result per job of the batch, one batch per task; results flat, in job order.
    progress(batches done, batches) after each batch."""
    batches = chunks(list(jobs), batch_parts(len(jobs), executor.workers, max_batch))
    done = [0]

    def tick() -> None:
        done[0] += 1
        progress(done[0], len(batches))

    out = []
    for batch, res in zip(batches, executor.map(fn, batches, on_done=tick if progress else None)):
        if len(res) != len(batch):
            raise RuntimeError(f"batch function {fn.__name__} returned {len(res)} results for {len(batch)} jobs")
        out += res
    return out


@dataclass
class BatchPlan:
    """An experiment's work as batchable jobs: fn(batch of jobs) -> results (module-level, so Dask can
    ship it), at most max_batch jobs a batch, work_s the estimated single-core time of all jobs, and
    finish(results in job order, executor name) -> metrics (runs where the plan was made)."""

    jobs: list
    fn: Callable[[list], list]
    max_batch: int
    work_s: float
    finish: Callable[[list, str], dict]

    def run(self, scheduler: str | None = None, progress: Callable[[int, int], None] | None = None) -> dict:
        with executor_for(scheduler, work_s=self.work_s) as ex:
            results = map_batches(ex, self.fn, self.jobs, self.max_batch, progress)
            name = ex.name
        return self.finish(results, name)
