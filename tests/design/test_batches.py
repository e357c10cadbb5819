"""Batches as the unit of work: sizes, order, and the same numbers whatever the batching or executor."""

import numpy as np
import pytest

from mract import config, sweep
from mract.design.distributed import InProcess, batch_parts, executor_for, map_batches
from mract.experiments import velocity_bound as V


class Workers(InProcess):
    """An in-process executor that reports several workers, so batches are cut as for a cluster."""

    def __init__(self, workers):
        self.workers = workers
        self.seen = []

    def map(self, fn, items, on_done=None):
        self.seen.append([len(b) for b in items])
        return super().map(fn, items, on_done)


def test_batch_sizes_follow_workers_and_jobs():
    assert batch_parts(1000, 1, 250) == 4  # one worker: as few batches as the cap allows
    assert batch_parts(1000, 2, 250) == 4 and batch_parts(1100, 2, 250) == 6  # equal rounds on 2 workers
    assert batch_parts(10, 4, 250) == 8  # several batches a worker
    assert batch_parts(3, 4, 250) == 3 and batch_parts(0, 2, 5) == 0
    ex = Workers(3)
    done = []
    out = map_batches(ex, lambda b: [x * x for x in b], list(range(20)), 4, lambda k, n: done.append((k, n)))
    assert out == [x * x for x in range(20)]  # flat, in job order
    assert ex.seen == [[3, 4, 3, 3, 4, 3]] and done[-1] == (6, 6)
    with pytest.raises(RuntimeError):
        map_batches(ex, lambda b: b[:-1], list(range(5)), 2)


def test_velocity_bound_batches_on_dask_equal_in_process():
    act = config.as_antagonistic_pair(config.load("antagonistic-joint"))
    currents, t_ext, qd0, _ = V.draw_runs(act, 16, seed=5)
    one, _ = V.run_all(act, currents, t_ext, qd0, "in-process")
    jobs = V.run_jobs(act, currents, t_ext, qd0)
    small = np.vstack(map_batches(Workers(5), V.run_batch, jobs, 3))  # other batch boundaries
    with executor_for("local", workers=2) as ex:
        dask = np.vstack(map_batches(ex, V.run_batch, jobs, V.CHUNK_RUNS))
    assert np.array_equal(one, small) and np.array_equal(one, dask)


def test_sweep_pools_the_jobs_of_batched_variants(tmp_path):
    """A batch spanning two velocity-bound variants gives each the metrics of its own run."""
    path, kind = sweep.resolve_base(None, "antagonistic-joint")
    variants = [{"clutch.braking_torque_fraction": 1.0}, {"clutch.braking_torque_fraction": 0.9}]
    texts = [sweep.variant_text(path, kind, v) for v in variants]
    pooled = sweep._run_plans(lambda p, o: V.batch_plan(p, o, runs=48, seed=3), texts, tmp_path, InProcess(), None)
    for k, text in enumerate(texts):
        (tmp_path / f"alone-{k}").mkdir()
        (tmp_path / f"alone-{k}.toml").write_text(text)
        alone = V.run(tmp_path / f"alone-{k}.toml", tmp_path / f"alone-{k}", runs=48, seed=3, scheduler="in-process")
        assert pooled[k] == alone
    assert pooled[0]["passed"] and not pooled[1]["passed"]  # the weak brake fails even in a shared batch
    assert (tmp_path / "variant-001" / "metrics.json").exists()
