"""`mract reproduce --jobs N`: a numba kernel cached to disk compiles in one worker at a time, and a
worker that waited loads the other's result from the cache instead of compiling it again
(`reproduce._compile_once`). Negative control: the same worker without the lock compiles its own."""

from __future__ import annotations

import fcntl
import subprocess
import sys
import time
from pathlib import Path

import pytest

KERNEL = """
from numba import njit


@njit(cache=True)
def kernel(x):
    s = 0.0
    for i in range(x):
        s += i * 0.5
    return s
"""

# a worker as reproduce starts one: the pool initializer (or none), then it says it is ready and
# calls the kernel; prints its cache hits and misses
WORKER = """
import sys
sys.path.insert(0, sys.argv[1])
if sys.argv[3] == "lock":
    from mract.reproduce import _compile_once
    _compile_once(sys.argv[2])
import nbkernel
open(sys.argv[4], "w").close()
nbkernel.kernel(10)
s = nbkernel.kernel.stats
print(sum(s.cache_hits.values()), sum(s.cache_misses.values()))
"""


def _worker(tmp_path: Path, mode: str) -> tuple[int, int]:
    """Start a worker while this process holds the kernel's lock; once it is about to call the kernel,
    compile and cache the kernel here, then let go of the lock. (hits, misses) the worker saw."""
    locks, ready = tmp_path / "locks", tmp_path / f"ready-{mode}"
    locks.mkdir(exist_ok=True)
    lock = open(locks / "nbkernel.kernel", "w")
    fcntl.flock(lock, fcntl.LOCK_EX)
    proc = subprocess.Popen([sys.executable, "-c", WORKER, str(tmp_path), str(locks), mode, str(ready)],
                            stdout=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60.0
        while not ready.exists():
            assert proc.poll() is None and time.monotonic() < deadline, "worker died before the call"
            time.sleep(0.05)
        time.sleep(0.5)  # without the lock the worker is compiling by now
        # this process compiles and saves the kernel, as the first worker to need it does
        code = f"import sys; sys.path.insert(0, {str(tmp_path)!r}); import nbkernel; nbkernel.kernel(10)"
        subprocess.run([sys.executable, "-c", code], check=True)
    finally:
        fcntl.flock(lock, fcntl.LOCK_UN)
        lock.close()
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 0
    hits, misses = (int(x) for x in out.split())
    return hits, misses


@pytest.fixture
def kernel_dir(tmp_path: Path) -> Path:
    (tmp_path / "nbkernel.py").write_text(KERNEL)
    return tmp_path


def test_a_worker_waits_for_the_kernel_and_loads_it_from_the_cache(kernel_dir: Path):
    assert _worker(kernel_dir, "lock") == (1, 0)


def test_negative_control_without_the_lock_the_worker_compiles_its_own(kernel_dir: Path):
    assert _worker(kernel_dir, "nolock") == (0, 1)
