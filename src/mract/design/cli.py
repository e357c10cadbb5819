"""`mract design` and `mract fea-check`: the design tool's commands (`mract sweep` is `mract.sweep`'s)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape  # help text is rich markup: a literal [table] must be escaped

from mract.errors import InputError

SCHEDULER_HELP = ("where evaluations run: tcp://HOST:PORT (an existing Dask cluster), 'local' (a Dask "
                  "LocalCluster here) or 'in-process'; default: in-process for small runs, LocalCluster for large")


def design_command(
    spec: str = typer.Argument(..., help="design spec TOML or a name in configs/ (e.g. mra-150-spec)"),
    out: Path = typer.Option(Path("out/design"), "--out", help="output directory"),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
    seed: Optional[int] = typer.Option(None, "--seed", help="GA seed (default: the spec's optimizer.seed)"),
    pareto: bool = typer.Option(True, "--pareto/--no-pareto", help="also run the torque/mass/L-R GA for the Pareto plot"),
    fea_check: bool = typer.Option(True, "--fea/--no-fea", help="compare the circuit with the FEA at the optimum"),
):
    """Optimize a clutch (paper B's GA); writes actuator.toml, metrics.json, figures and report.md into OUT."""
    from mract.design import report
    from mract.design import spec as spec_mod
    from mract.design.distributed import LUMPED_EVAL_S, executor_for
    from mract.report.console import print_metrics

    s = spec_mod.load(spec)
    if seed is not None:
        if seed < 0:
            raise InputError("--seed", seed, "an integer >= 0")
        s = s.replace(**{"optimizer.seed": seed})
    evaluations = s.optimizer.population * s.optimizer.generations * (2 if pareto else 1)
    with executor_for(scheduler, work_s=evaluations * LUMPED_EVAL_S) as ex:
        metrics = report.run_design(s, out, ex, pareto=pareto, check_fea=fea_check)
    print_metrics(f"design {s.name}", metrics)
    typer.echo(json.dumps({"out": str(out), "config": str(out / "actuator.toml")}))



def fea_check_command(
    spec: str = typer.Argument(..., help="design spec TOML or a name in configs/"),
    design: Optional[Path] = typer.Option(None, "--design", help=escape(
        "actuator.toml written by `mract design` (its [design] table); default: the spec's optimum")),
    r_i_mm: Optional[float] = typer.Option(None, "--r-i-mm", help="inner radius r_i in mm (with --r-c-mm and --turns)"),
    r_c_mm: Optional[float] = typer.Option(None, "--r-c-mm", help="core radius r_c in mm"),
    turns: Optional[int] = typer.Option(None, "--turns", help="coil turns n"),
    current: Optional[float] = typer.Option(None, "--current", help="design current in A"),
    out: Path = typer.Option(Path("out/fea-check"), "--out", help="output directory"),
):
    """Compare the magnetic circuit's gap field with an axisymmetric nonlinear FEA over the current range.

    The design: --r-i-mm/--r-c-mm/--turns, else --design FILE, else the spec's optimum (its seeded GA).
    """
    from mract import config as cfg
    from mract.design import geometry as geo
    from mract.design import problem, report
    from mract.design import spec as spec_mod
    from mract.design.optimize import optimize
    from mract.report.console import print_metrics
    from mract.report.metrics import write_metrics

    s = spec_mod.load(spec)
    given = {"--r-i-mm": r_i_mm, "--r-c-mm": r_c_mm, "--turns": turns}
    source = "command line"
    if design is not None:
        table = cfg.load(design).extra.get("design")
        if not isinstance(table, dict):
            raise InputError("--design", str(design), "an actuator config with a [design] table (from `mract design`)")
        r_i_mm = r_i_mm if r_i_mm is not None else 1e3 * table["r_i_m"]
        r_c_mm = r_c_mm if r_c_mm is not None else 1e3 * table["r_c_m"]
        turns = turns if turns is not None else int(table["turns"])
        current = current if current is not None else float(table["current_A"])
        source = str(design)
    elif all(v is None for v in given.values()):
        best = optimize(s).best
        r_i_mm, r_c_mm, turns = 1e3 * best.r_i_m, 1e3 * best.r_c_m, best.turns
        current = current if current is not None else best.current_A
        source = f"GA optimum of {s.name} (seed {s.optimizer.seed})"
    for name, value in (("--r-i-mm", r_i_mm), ("--r-c-mm", r_c_mm), ("--turns", turns)):
        if value is None:
            raise InputError(name, None, "a value with the other geometry options (or none of them: the spec's optimum)")
    current = current if current is not None else s.variables.current_max_A
    if current <= 0:
        raise InputError("--current", current, "> 0 A")
    g = geo.validate(geo.build(s.geometry, r_i_mm / 1e3, r_c_mm / 1e3, int(turns)))
    ev = problem.evaluate(s, g.r_i, g.r_c, g.turns, current)
    cmp, model = report.fea_comparison(s, ev)
    out.mkdir(parents=True, exist_ok=True)
    report.plot_fea(cmp, model, out / "fea_check.png")
    metrics = {"design": source, "r_i_mm": 1e3 * g.r_i, "r_c_mm": 1e3 * g.r_c, "turns": g.turns, "current_A": current,
               **report.fea_metrics(cmp), "mesh_nodes": cmp["mesh_nodes"]}
    write_metrics(out, metrics)
    (out / "fea_check.json").write_text(json.dumps({k: v for k, v in cmp.items() if k != "psi_design"}, indent=1) + "\n")
    print_metrics("fea-check", metrics)


def register(app: typer.Typer) -> None:
    app.command("design")(design_command)
    app.command("fea-check")(fea_check_command)
