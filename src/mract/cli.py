"""The `mract` command line. Bad input -> one line on stderr naming field, value, allowed; exit 2."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Optional

import typer

from mract.errors import InputError, SolverError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="mract: MR clutch actuators from physics to verified controllers.")


def _floats(option: str, text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(option, text, "comma-separated numbers, e.g. 0.5,2,5,10") from None
    if not values or any(not (v > 0) for v in values):
        raise InputError(option, text, "positive numbers")
    return values


def _count(option: str, text: str) -> int:
    """A count >= 1, written as an integer or in exponent notation with an integral value (1e9)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 1 and value == int(value)):
        raise InputError(option, text, "a whole number >= 1, e.g. 200 or 1e6")
    return int(value)


@app.command()
def experiment(name: str = typer.Argument(..., help="registered experiment name"),
               config: Optional[str] = typer.Option(None, "--config", help="actuator TOML or reference name"),
               out: Path = typer.Option(Path("out"), "--out", help="output directory"),
               controller: Optional[list[str]] = typer.Option(None, "--controller",
                                                              help="controller(s) to run (repeat), if the experiment takes any"),
               controller_config: Optional[Path] = typer.Option(
                   None, "--controller-config", help="controller.toml written by `mract tune` (default: each "
                   "experiment tunes on the bench it identifies)"),
               device: Optional[str] = typer.Option(None, "--device",
                                                    help="run c-fixed on this device (tcp://HOST:PORT, serial, qemu:ELF)"),
               amplitudes: Optional[str] = typer.Option(None, "--amplitudes",
                                                        help="sine amplitudes in N m, comma-separated (bode)"),
               runs: Optional[str] = typer.Option(None, "--runs",
                                                  help="number of seeded random runs, e.g. 10000 or 1e4 "
                                                  "(velocity-bound, cobot-velocity-bound)"),
               plants: Optional[str] = typer.Option(None, "--plants",
                                                    help="number of perturbed plants, e.g. 200 or 2e2 (robustness)"),
               scheduler: Optional[str] = typer.Option(None, "--scheduler",
                                                       help="in-process, local (a Dask LocalCluster) or tcp://HOST:PORT "
                                                       "(robustness)"),
               model_error: Optional[float] = typer.Option(None, "--model-error",
                                                           help="relative link-mass error of the controller's own "
                                                           "model against the plant (cobot-tracking; 0.2 = 20 % heavier)"),
               duration: Optional[float] = typer.Option(None, "--duration",
                                                        help="seconds per run, for the experiments that take it (e.g. "
                                                        "safe-energy --device: 120 for the full run, 47 by default)")):
    """Run one registered experiment; writes metrics.json, data and figures into OUT."""
    import inspect

    from mract.experiments.registry import get
    from mract.report.console import print_metrics

    exp = get(name)
    takes = inspect.signature(exp.run.__wrapped__).parameters
    kw = {}

    def put(option: str, key: str, shown, value) -> None:
        if key not in takes:
            raise InputError(option, shown, f"an experiment that takes {option} (not {name})")
        kw[key] = value

    if controller:
        from mract.control.torque import CONTROLLERS

        for c in controller:
            if c not in CONTROLLERS:
                raise InputError("--controller", c, "one of " + ", ".join(CONTROLLERS))
        put("--controller", "controllers", controller, tuple(controller))
    if controller_config is not None:
        from mract.control.cli import load_controller_config

        put("--controller-config", "controller_config", str(controller_config),
            load_controller_config(controller_config) if "controller_config" in takes else None)
    if device:
        put("--device", "device", device, device)
    if amplitudes is not None:
        put("--amplitudes", "amplitudes", amplitudes, _floats("--amplitudes", amplitudes))
    if runs is not None:
        put("--runs", "runs", runs, _count("--runs", runs))
    if plants is not None:
        put("--plants", "plants", plants, _count("--plants", plants))
    if scheduler is not None:
        put("--scheduler", "scheduler", scheduler, scheduler)
    if model_error is not None:
        put("--model-error", "model_error", model_error, model_error)
    if duration is not None:
        if not (duration > 0 and math.isfinite(duration)):
            raise InputError("--duration", duration, "a positive number of seconds")
        put("--duration", "duration_s", duration, duration)
    metrics = exp.run(config, out, **kw)
    print_metrics(name, metrics)


@app.command()
def reproduce(out: Path = typer.Option(Path("reports"), "--out", help="output directory"),
              only: Optional[str] = typer.Option(None, "--only", help="comma-separated experiment names"),
              full: bool = typer.Option(False, "--full", help="run every experiment's complete set (default: the "
                                        "quick mode, a shorter run of each that keeps its headline figure)"),
              jobs: Optional[int] = typer.Option(None, "--jobs", help="experiments run side by side, each in its own "
                                                 "process (default: one per core, at most 4; 1: one after the "
                                                 "other in this process)")):
    """Run every registered experiment and write report.html, report.md and metrics.json keyed by experiment."""
    from mract.reproduce import reproduce_all

    names = [s.strip() for s in only.split(",")] if only else None
    reproduce_all(out, names, full=full, jobs=jobs)


def _register_subcommands() -> None:
    """Commands that live beside their subsystem: every `mract.<subpackage>.cli` module with a
    `register(app)` function (simulate, design, sweep, identify, ...), found by name so that a new
    subsystem adds its commands without editing this file."""
    import importlib
    import pkgutil

    import mract

    for pkg in sorted(m.name for m in pkgutil.iter_modules(mract.__path__) if m.ispkg):
        module = f"mract.{pkg}.cli"
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            continue
        mod.register(app)
    from mract import sweep  # a top-level module: it runs experiments, so it sits above them

    sweep.register(app)


_register_subcommands()


def main() -> None:
    try:
        app(standalone_mode=True)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except SolverError as exc:  # not bad input, but no traceback either: the solver says what failed
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
