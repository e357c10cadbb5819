"""A real Dask cluster on 127.0.0.1: one `dask scheduler` and two `dask worker` processes.

A seeded optimization and a sweep run there must give exactly the in-process numbers. The processes
are started from the virtual environment's bin/, on free ports, bounded in time and always torn down.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import sweep_helpers

from mract import sweep
from mract.design import optimize
from mract.design.distributed import InProcess, remote

HERE = Path(__file__).resolve().parent
pytestmark = pytest.mark.timeout(300)  # start-up is bounded separately; this bounds the whole module
START_TIMEOUT_S = 90


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask_cmd() -> list[str]:
    exe = Path(sys.executable).parent / "dask"
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "dask"]


def _stop(procs) -> None:
    """SIGTERM each started process group (a worker's nanny and its worker process), then SIGKILL."""
    def signal_group(p, sig):
        try:
            os.killpg(p.pid, sig)
        except ProcessLookupError:  # already gone
            pass

    for p in procs:
        if p.poll() is None:
            signal_group(p, signal.SIGTERM)
    deadline = time.time() + 10
    for p in procs:
        try:
            p.wait(timeout=max(deadline - time.time(), 0.1))
        except subprocess.TimeoutExpired:
            signal_group(p, signal.SIGKILL)
            p.wait(timeout=5)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    log_dir = tmp_path_factory.mktemp("dask-logs")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1",
           # the workers import the test-only experiment module from here
           "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}
    procs = []
    client = None
    try:
        procs.append(subprocess.Popen(
            _dask_cmd() + ["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard",
                           "--idle-timeout", "600"],
            env=env, stdout=open(log_dir / "scheduler.log", "w"), stderr=subprocess.STDOUT, start_new_session=True))
        for k in range(2):
            procs.append(subprocess.Popen(
                _dask_cmd() + ["worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--nworkers", "1",
                               "--no-dashboard", "--name", f"w{k}", "--death-timeout", "60", "--memory-limit", "0"],
                env=env, stdout=open(log_dir / f"worker{k}.log", "w"), stderr=subprocess.STDOUT,
                start_new_session=True))
        from dask.distributed import Client

        deadline = time.time() + START_TIMEOUT_S
        while client is None:
            try:
                client = Client(address, timeout=5)
            except OSError:
                if time.time() > deadline or procs[0].poll() is not None:
                    raise RuntimeError("dask scheduler did not start: " + (log_dir / "scheduler.log").read_text())
                time.sleep(0.5)
        client.wait_for_workers(2, timeout=max(deadline - time.time(), 5))
        yield address
    finally:
        if client is not None:
            try:  # a clean, fast shutdown of scheduler and workers; _stop makes sure of it
                client.shutdown()
            except Exception:
                pass
        _stop(procs)


def test_seeded_optimization_on_the_cluster_equals_in_process(cluster, small_spec):
    local = optimize.optimize(small_spec, InProcess())
    with remote(cluster) as ex:
        assert ex.workers == 2
        dist = optimize.optimize(small_spec, ex)
    assert dist.executor.startswith("dask cluster")
    assert dist.history == local.history
    for a, b in ((dist.best, local.best), (dist.raw, local.raw)):
        assert (a.r_i_m, a.r_c_m, a.turns, a.current_A, a.torque_Nm) == (b.r_i_m, b.r_c_m, b.turns, b.current_A,
                                                                        b.torque_Nm)


def test_sweep_on_the_cluster_equals_in_process(cluster, tmp_path):
    plan = sweep.plan([sweep.parse_param("coil.resistance_ohm=2.5,3,3.5"),
                       sweep.parse_param("clutch.r_outer_m~uniform(0.05,0.07)")], samples=2, seed=4)
    keys = ["power_at_limit_W", "yield_coefficient_m3"]
    local = sweep.run_sweep(sweep_helpers.NAME, "mra-150", plan, keys, tmp_path / "local", InProcess(), progress=False)
    with remote(cluster) as ex:
        dist = sweep.run_sweep(sweep_helpers.NAME, "mra-150", plan, keys, tmp_path / "dask", ex, progress=False)
    assert dist == local
    assert len(dist) == 6
    assert np.all(np.diff([r["power_at_limit_W"] for r in dist][::2]) > 0)
