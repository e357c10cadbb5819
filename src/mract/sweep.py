"""`mract sweep`: parameter and Monte Carlo sweeps of any experiment metric over config values.

It runs registered experiments, so it sits above them (beside `mract.reproduce`).

Each variant is the experiment's config with some ``section.key`` values replaced (through
`Actuator.replace`, or `DesignSpec.replace` when the config is a design spec, so the variant is
validated exactly like a hand-written file), written to a TOML and passed to the experiment. An
experiment with a batch plan (`robustness`, `velocity-bound`) gives its jobs per variant, and the
jobs of all variants are pooled and cut into batches that its batched simulator runs together;
any other experiment runs whole, ``run(config_path, out_subdir)``, a few variants a batch. The
batches are the units of work on an executor (in-process, LocalCluster or a remote Dask cluster;
`mract.design.distributed`) and the results come back in plan order.

Parameter syntax (``--param``): ``coil.resistance_ohm=3,4,5`` (values), ``clutch.gap_m=2e-4:5e-4:4``
(lo:hi:n, evenly spaced), ``coil.resistance_ohm~normal(4,0.2)`` or ``~uniform(3,5)`` (Monte Carlo,
with ``--samples``). Several grid parameters make a full factorial; Monte Carlo parameters are drawn
``samples`` times for each grid point, from one seeded generator.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import re
import sys
import tempfile
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional

import numpy as np
import typer

from mract import config as cfg
from mract.design import spec as spec_mod
from mract.design.cli import SCHEDULER_HELP
from mract.errors import InputError

VARIANTS_PER_BATCH = 8  # chosen: an experiment without a batch plan runs whole; a few a task keep Dask's overhead small
_DIST = re.compile(r"^(normal|uniform)\(\s*([^,]+?)\s*,\s*([^,]+?)\s*\)$")


@dataclass(frozen=True)
class Param:
    key: str
    values: tuple = ()  # grid values
    dist: tuple = ()  # ("normal", mean, sd) or ("uniform", lo, hi)


def _scalar(text: str):
    t = text.strip()
    if re.fullmatch(r"[+-]?\d+", t):
        return int(t)
    try:
        return float(t)
    except ValueError:
        if t.lower() in ("true", "false"):
            return t.lower() == "true"
        return t.strip("'\"")


def parse_param(text: str) -> Param:
    allowed = "section.key=v1,v2,... | section.key=lo:hi:n | section.key~normal(mean,sd) | section.key~uniform(lo,hi)"
    if "~" in text:
        key, _, rhs = text.partition("~")
        m = _DIST.match(rhs.strip())
        if not m or "." not in key:
            raise InputError("--param", text, allowed)
        try:
            a, b = float(m.group(2)), float(m.group(3))
        except ValueError:
            raise InputError("--param", text, allowed) from None
        if (m.group(1) == "normal" and b <= 0) or (m.group(1) == "uniform" and b <= a):
            raise InputError("--param", text, "normal(mean, sd > 0) or uniform(lo, hi > lo)")
        return Param(key.strip(), dist=(m.group(1), a, b))
    key, eq, rhs = text.partition("=")
    if not eq or "." not in key or not rhs.strip():
        raise InputError("--param", text, allowed)
    if rhs.count(":") == 2:
        try:
            lo, hi, n = rhs.split(":")
            lo, hi, n = float(lo), float(hi), int(n)
        except ValueError:
            raise InputError("--param", text, allowed) from None
        if n < 1:
            raise InputError("--param", text, "lo:hi:n with n >= 1")
        return Param(key.strip(), values=tuple(float(v) for v in np.linspace(lo, hi, n)))
    return Param(key.strip(), values=tuple(_scalar(v) for v in rhs.split(",") if v.strip()))


def plan(params: list[Param], samples: int = 0, seed: int = 0) -> list[dict]:
    """The list of variants, each a dict of dotted key -> value."""
    keys = [p.key for p in params]
    if len(set(keys)) != len(keys):
        raise InputError("--param", keys, "each key at most once")
    grid = [p for p in params if p.values]
    mc = [p for p in params if p.dist]
    if mc and samples < 1:
        raise InputError("--samples", samples, ">= 1 with Monte Carlo ('~') parameters")
    points = [dict(zip([p.key for p in grid], combo)) for combo in itertools.product(*[p.values for p in grid])]
    if not mc:
        return points
    rng = np.random.default_rng(seed)
    out = []
    for point in points:
        for _ in range(samples):
            draw = {}
            for p in mc:
                kind, a, b = p.dist
                draw[p.key] = float(rng.normal(a, b) if kind == "normal" else rng.uniform(a, b))
            out.append({**point, **draw})
    return out


def _kind_of(path: Path) -> str:
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise InputError("--config", str(path), f"a readable TOML file ({exc})") from None
    return "spec" if cfg.is_design_spec(data) else "actuator"


def resolve_base(config: str | None, default: str) -> tuple[Path, str]:
    """The base config's path and kind ("actuator" or "spec")."""
    name = config or default
    try:
        path = cfg.resolve_config_path(name)
    except InputError:
        path = spec_mod.resolve_path(name)
    if not path.exists():
        raise InputError("--config", str(name), "an existing TOML file or reference name")
    return path, _kind_of(path)


def variant_text(path: Path, kind: str, changes: dict) -> str:
    """The variant as TOML; `replace` validates every changed value like a hand-written config."""
    if kind == "spec":
        return spec_mod.dumps(spec_mod.load(path).replace(**changes))
    return cfg.dumps(cfg.load(path).replace(**changes))


def run_variant(task: tuple) -> dict:
    """Worker side: write the variant to a temporary TOML, run the experiment on it, return its metrics."""
    run_fn, text, out_dir = task
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "variant.toml").write_text(text)  # kept beside the results
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "variant.toml"
        path.write_text(text)
        return run_fn(path, out_dir)


def run_variants(tasks: list) -> list[dict]:
    """One unit of work: a batch of variants of an experiment without a batch plan, one after another."""
    return [run_variant(t) for t in tasks]


def _batch_plan_of(exp):
    """The experiment module's `batch_plan(config, out)` (a `distributed.BatchPlan`), or None."""
    return getattr(sys.modules[exp.run.__module__], "batch_plan", None)


def _run_plans(make_plan, texts: list[str], out: Path, executor, progress) -> list[dict]:
    """Every variant's plan, their jobs pooled and cut into batches (one unit of work each, a batch
    may span variants), each variant finished on its own results."""
    from mract.design.distributed import map_batches

    plans = []
    for k, text in enumerate(texts):
        out_dir = out / f"variant-{k:03d}"
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "variant.toml").write_text(text)
        plans.append(make_plan(out_dir / "variant.toml", out_dir))
    jobs = [j for p in plans for j in p.jobs]
    results = map_batches(executor, plans[0].fn, jobs, plans[0].max_batch, progress)
    metrics, start = [], 0
    for p in plans:
        metrics.append(p.finish(results[start:start + len(p.jobs)], executor.name))
        start += len(p.jobs)
    return metrics


def run_sweep(experiment: str, config: str | None, variants: list[dict], metrics: list[str], out: Path,
              executor, progress: bool = True) -> list[dict]:
    """Run `experiment` on every variant and collect `metrics`; writes sweep.csv / .json / .png into out.

    An experiment with a batch plan (`robustness`, `velocity-bound`: a module-level `batch_plan`)
    has the jobs of all its variants pooled into batches; any other runs VARIANTS_PER_BATCH variants
    a unit of work at most (`run_variants`)."""
    from rich.progress import Progress

    from mract.design.distributed import map_batches
    from mract.experiments.registry import get

    exp = get(experiment)
    path, kind = resolve_base(config, exp.default_config)
    texts = [variant_text(path, kind, v) for v in variants]  # all validated before anything runs
    out.mkdir(parents=True, exist_ok=True)
    make_plan = _batch_plan_of(exp)
    with Progress(transient=True, disable=not progress) as bar:
        task = bar.add_task(f"sweep {experiment} on {executor.name}", total=None)

        def show(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        if make_plan is not None and texts:
            results = _run_plans(make_plan, texts, out, executor, show)
        else:
            tasks = [(exp.run, t, str(out / f"variant-{k:03d}")) for k, t in enumerate(texts)]
            results = map_batches(executor, run_variants, tasks, VARIANTS_PER_BATCH, show)
    rows = []
    for k, (v, res) in enumerate(zip(variants, results)):
        missing = [m for m in metrics if m not in res]
        if missing:
            raise InputError("--metric", missing[0], f"a metric of {experiment}: " + ", ".join(sorted(res)))
        rows.append({"variant": k, **v, **{m: res[m] for m in metrics}})
    _write(out, experiment, rows, list(variants[0]) if variants else [], metrics)
    return rows


def _write(out: Path, experiment: str, rows: list[dict], keys: list[str], metrics: list[str]) -> None:
    with open(out / "sweep.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["variant", *keys, *metrics])
        w.writeheader()
        w.writerows(rows)
    summary = {}
    for m in metrics:
        vals = np.array([r[m] for r in rows if isinstance(r[m], (int, float)) and not isinstance(r[m], bool)], float)
        if vals.size:
            summary[m] = {"mean": float(vals.mean()), "std": float(vals.std(ddof=1)) if vals.size > 1 else 0.0,
                          "min": float(vals.min()), "max": float(vals.max())}
    (out / "sweep.json").write_text(json.dumps({"experiment": experiment, "rows": rows, "summary": summary},
                                               indent=1, default=float) + "\n")
    _plot(out, rows, keys, metrics)


def _plot(out: Path, rows: list[dict], keys: list[str], metrics: list[str]) -> None:
    from mract.report import figures

    numeric = [m for m in metrics if all(isinstance(r[m], (int, float)) and not isinstance(r[m], bool) for r in rows)]
    if not numeric or not rows:
        return
    fig, ax = figures.subplots(1, len(numeric), size=(4.5 * len(numeric), 3.5))
    x_key = keys[0] if keys else None
    for j, m in enumerate(numeric):
        a = ax[0, j]
        y = np.array([r[m] for r in rows], float)
        xs = [r[x_key] for r in rows] if x_key else []
        if x_key and all(isinstance(v, (int, float)) for v in xs) and len(set(xs)) > 1:
            a.plot(xs, y, "o", ms=4)
            a.set_xlabel(x_key)
        else:
            a.hist(y, bins=max(5, int(math.sqrt(len(y)))))
            a.set_xlabel(m)
        a.set_ylabel(m)
    figures.save(fig, out / "sweep.png")


# ---------------------------------------------------------------------------------------------
# the command

VARIANT_S = 5.0  # chosen: typical run time of one experiment variant, for picking the default executor


def sweep_command(
    experiment: str = typer.Argument(..., help="registered experiment name"),
    config: Optional[str] = typer.Option(None, "--config", help="actuator config or design spec the variants start from "
                                         "(default: the experiment's)"),
    param: List[str] = typer.Option(..., "--param", help="section.key=v1,v2,... | section.key=lo:hi:n | "
                                    "section.key~normal(mean,sd) | section.key~uniform(lo,hi); repeat for a grid"),
    metric: List[str] = typer.Option(..., "--metric", help="metric key(s) of the experiment to collect"),
    out: Path = typer.Option(Path("out/sweep"), "--out", help="output directory"),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
    samples: int = typer.Option(0, "--samples", help="Monte Carlo samples (needed with '~' parameters)"),
    seed: int = typer.Option(0, "--seed", help="Monte Carlo seed"),
):
    """Run an experiment over config variants; writes sweep.csv, sweep.json and sweep.png into OUT."""
    from mract.design.distributed import executor_for

    params = [parse_param(p) for p in param]
    variants = plan(params, samples=samples, seed=seed)
    # each variant is a whole experiment run: count a few seconds apiece
    with executor_for(scheduler, work_s=len(variants) * VARIANT_S) as ex:
        table = run_sweep(experiment, config, variants, list(metric), out, ex)
    typer.echo(json.dumps({"out": str(out), "variants": len(table)}))


def register(app) -> None:
    app.command("sweep")(sweep_command)
