"""`mract reproduce`: run every registered experiment, then write report.md and one metrics.json."""

from __future__ import annotations

import json
import tempfile
import time
import traceback
from pathlib import Path

from mract.errors import InputError
from mract.experiments.registry import REGISTRY, load_all
from mract.report import html
from mract.report.console import console
from mract.report.metrics import finite_json
from mract.report.tables import PAPER_TITLES as PAPERS
from mract.report.tables import paper_tables

QUICK_NOTE = ("Made in quick mode (`mract reproduce`, as `make demo` runs it): each experiment runs a shorter "
              "version of its own code path that keeps its headline figure; `mract reproduce --full` runs the "
              "complete set.")
FULL_NOTE = "Made in full mode (`mract reproduce --full`): every experiment ran its complete set."


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        shown = ", ".join(_fmt(x) for x in v[:12])
        return shown + (f", ... ({len(v)} values)" if len(v) > 12 else "")
    if isinstance(v, dict):  # a report row shows one value; `_rows` splits nested metrics into rows
        return ", ".join(f"{k}: {_fmt(x)}" for k, x in v.items())
    return str(v)


def _rows(key: str, v) -> list[tuple[str, str]]:
    """A metric as (path, value) rows: nested dicts become one row per leaf, `key / sub / ...`."""
    if isinstance(v, dict) and v:
        return [row for k, x in v.items() for row in _rows(f"{key} / {k}", x)]
    if isinstance(v, (list, tuple)) and v and all(isinstance(x, dict) for x in v):
        return [row for i, x in enumerate(v) for row in _rows(f"{key} / {i}", x)]
    return [(key, _fmt(v))]


# the slowest experiments on a fresh clone, slowest first: started first when experiments run side by
# side, so the longest does not start last. Quick-mode CPU seconds measured from a fresh clone (cold
# numba caches, 18 Dec 2026, shared 2-core machine at load ~10, so about twice the idle figures):
# firmware 67, fpga-tracking 36, cobot-collision 33, velocity-bound 21 (all but 1 s of it compiling the
# batch kernels), design-mra 20, robustness 20; each of the rest 9 or less. Whoever first needs a kernel
# compiles it (cobot-collision the arm's, velocity-bound the batch loop's), so these also start early.
SLOWEST_FIRST = ("firmware", "fpga-tracking", "cobot-collision", "design-mra", "velocity-bound", "robustness")


def _cpu_s() -> float:
    """User + system CPU seconds of this process and of its finished child processes (compilers,
    simulators, QEMU)."""
    import resource

    return sum(u.ru_utime + u.ru_stime for u in (resource.getrusage(resource.RUSAGE_SELF),
                                                  resource.getrusage(resource.RUSAGE_CHILDREN)))


def _compile_once(lock_dir: str) -> None:
    """Pool initializer: each numba function that caches to disk (`cache=True`) compiles in one
    process at a time. On a fresh clone every worker would otherwise compile the same kernels side by
    side (two workers: 160 s cold against 135 s one at a time); with the lock the second worker to
    need a kernel waits for the first, then loads what it wrote from the cache (numba re-reads the
    cache index on every lookup), and kernels of different functions still compile in parallel.
    One lock file per function: a kernel's compile takes its callees' locks while holding its own,
    and call graphs have no cycles, so two workers cannot wait on each other."""
    import fcntl

    from numba.core.caching import NullCache
    from numba.core.dispatcher import Dispatcher

    compile_ = Dispatcher.compile
    held: set[str] = set()
    Path(lock_dir).mkdir(parents=True, exist_ok=True)

    def compile_locked(self, sig):
        if isinstance(self._cache, NullCache):  # not cached to disk: nothing another process could reuse
            return compile_(self, sig)
        key = f"{self.py_func.__module__}.{self.py_func.__qualname__}".replace("<", "_").replace(">", "_")
        if key in held:  # this process already holds it (a recursive compile)
            return compile_(self, sig)
        with open(Path(lock_dir) / key, "w") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)
            held.add(key)
            try:
                return compile_(self, sig)
            finally:
                held.discard(key)
                fcntl.flock(fh, fcntl.LOCK_UN)

    Dispatcher.compile = compile_locked


def _run_one(name: str, out: Path, kwargs: dict) -> tuple[dict, str | None, float, float]:
    """One experiment: (metrics, traceback or None, wall seconds, CPU seconds). A failure is kept,
    not raised: the report shows which experiment broke and why."""
    load_all()
    start, cpu = time.perf_counter(), _cpu_s()
    try:
        metrics, trace = REGISTRY[name].run(None, out / name, **kwargs), None
    except Exception as exc:
        metrics, trace = {"error": f"{type(exc).__name__}: {exc}"}, traceback.format_exc()
    return metrics, trace, time.perf_counter() - start, _cpu_s() - cpu


MAX_DEFAULT_JOBS = 4  # each worker holds its own numpy/numba/matplotlib and an experiment's arrays (<= 1 GiB)


def default_jobs() -> int:
    """One worker per core this process may use, at most MAX_DEFAULT_JOBS."""
    import os

    return max(1, min(MAX_DEFAULT_JOBS, len(os.sched_getaffinity(0))))


def reproduce_all(out: Path, names: list[str] | None = None, full: bool = False, jobs: int | None = 1) -> dict:
    """Run the experiments (all, or `names`), `jobs` at a time in their own processes (1: one after the
    other in this process; None: `default_jobs()`), then write metrics.json, report.md and report.html
    into out."""
    wall0, cpu0 = time.perf_counter(), _cpu_s()
    load_all()
    if jobs is None:
        jobs = min(default_jobs(), len(REGISTRY if names is None else names))
    chosen = sorted(REGISTRY) if names is None else names
    for name in chosen:
        if name not in REGISTRY:
            raise InputError("--only", name, "registered experiments: " + ", ".join(sorted(REGISTRY)))
    if not jobs >= 1:
        raise InputError("--jobs", jobs, "an integer >= 1")
    out.mkdir(parents=True, exist_ok=True)
    all_metrics: dict[str, dict] = {}
    timings: dict[str, float] = {}
    failed = []
    kwargs = {name: {} if full else REGISTRY[name].quick_kwargs for name in chosen}

    def finished(k: int, name: str, result) -> None:
        all_metrics[name], trace, timings[name], cpu = result
        if trace is not None:
            failed.append(name)
            (out / name).mkdir(parents=True, exist_ok=True)
            (out / name / "error.txt").write_text(trace)
        console.print(f"[{k}/{len(chosen)}] {name}: {REGISTRY[name].summary}")
        console.print(f"    {'failed' if trace else 'done'} in {timings[name]:.1f} s ({cpu:.1f} s CPU)")

    if jobs == 1:
        for k, name in enumerate(chosen, 1):
            finished(k, name, _run_one(name, out, kwargs[name]))
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        order = sorted(chosen, key=lambda n: SLOWEST_FIRST.index(n) if n in SLOWEST_FIRST else len(SLOWEST_FIRST))
        console.print(f"running {len(chosen)} experiments, {jobs} at a time")
        with tempfile.TemporaryDirectory(prefix="mract-numba-locks-") as locks, \
                ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn"),
                                    initializer=_compile_once, initargs=(locks,)) as pool:
            futures = {pool.submit(_run_one, name, out, kwargs[name]): name for name in order}
            for k, fut in enumerate(as_completed(futures), 1):
                finished(k, futures[fut], fut.result())
    all_metrics = {k: finite_json(v) for k, v in all_metrics.items()}  # strict JSON: no Infinity, no NaN
    (out / "metrics.json").write_text(json.dumps(all_metrics, indent=2, sort_keys=True, default=float,
                                                 allow_nan=False) + "\n")
    modes = {name: "full" if full or not REGISTRY[name].quick_kwargs else "quick" for name in chosen}
    (out / "report.md").write_text(render_report(out, chosen, all_metrics, timings, modes, full))
    sections = [html.Section(name, REGISTRY[name].paper, REGISTRY[name].summary, timings[name], modes[name],
                             all_metrics[name], name, dict(REGISTRY[name].reference)) for name in chosen]
    html.write(out, sections, all_metrics, FULL_NOTE if full else QUICK_NOTE)
    console.print(f"wrote {out / 'report.html'}, {out / 'report.md'} and {out / 'metrics.json'}")
    # the demo's figure (issue 22: <= 90 s on 2 cores); CPU counts the workers, compilers and simulators
    console.print(f"{len(chosen)} experiments, {jobs} at a time: {time.perf_counter() - wall0:.1f} s wall, "
                  f"{_cpu_s() - cpu0:.1f} s CPU (user + sys, all processes)")
    if failed:
        raise SystemExit(f"experiments failed: {', '.join(failed)} (see {out}/<name>/error.txt)")
    return all_metrics


def render_report(out: Path, names: list[str], metrics: dict, timings: dict, modes: dict | None = None,
                  full: bool = False) -> str:
    modes = modes or {}
    lines = ["# mract reproduction report", "",
             "Every number below was computed by `mract reproduce` on the virtual bench; each experiment's "
             "folder holds its data, `metrics.json` and figures. The same report with interactive figures is "
             "`report.html`.", "", FULL_NOTE if full else QUICK_NOTE, ""]
    lines += ["## Summary: the papers' numbers beside ours", "",
              "mract's method: the Hall/field-domain controller of `mract.control.torque` for papers A and B, "
              "and for paper A's model validation the nominal-fluid Bingham estimator.", ""]
    lines += paper_tables(metrics, _fmt)
    by_paper: dict[str, list[str]] = {}
    for name in names:
        by_paper.setdefault(REGISTRY[name].paper, []).append(name)
    for paper in sorted(by_paper, key=lambda p: (p in ("-", "mract"), p)):  # the papers first
        lines += [f"## {PAPERS.get(paper, paper)}", ""]
        for name in by_paper[paper]:
            exp, m = REGISTRY[name], metrics[name]
            mode = f"{modes[name]} mode, " if name in modes else ""
            lines += [f"### `{name}`", "", exp.summary + f" ({mode}{timings[name]:.1f} s).", ""]
            if "error" in m:
                lines += [f"**Failed:** {m['error']}", ""]
                continue
            if exp.reference:
                lines += ["| metric | paper | mract |", "| --- | --- | --- |"]
                for key, paper_value in exp.reference.items():
                    for j, (path, value) in enumerate(_rows(key, m.get(key, "n/a"))):
                        lines.append(f"| `{path}` | {paper_value if j == 0 else ''} | {value} |")
                lines.append("")
            others = [k for k in sorted(m) if k not in exp.reference]
            if others:
                lines += ["<details><summary>all metrics</summary>", "", "| metric | value |", "| --- | --- |"]
                lines += [f"| `{path}` | {value} |" for k in others for path, value in _rows(k, m[k])]
                lines += ["", "</details>", ""]
            for png in sorted((out / name).glob("*.png")):
                lines += [f"![{png.stem}]({name}/{png.name})", ""]
    return "\n".join(lines)
