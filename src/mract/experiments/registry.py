"""The experiment registry: every experiment `mract reproduce` runs.

An experiment is a function ``run(config, out) -> metrics`` that loads its config (a path or a
reference name; `None` means its default), writes its data file(s), PNG figures and
``metrics.json`` into `out`, and returns the metrics dict. `paper` and `reference` feed the
report's table of our numbers beside the papers'.

Big runs (issue 21): every experiment estimates its memory and single-core time before it starts
(`Experiment.estimate(kwargs) -> Estimate`). Size-driven experiments (runs, plants, durations,
frequencies) declare a cost model from their sizes in their own module; fixed-size experiments get
their measured cost from `MEASURED_COSTS` below. `preflight` refuses a run past the memory (one-line
error, exit 2 on the command line) and prints an estimate line for one past a minute, after which a
progress bar runs: the experiment's own (`report.console.progress`) or, for those without one, a
bar over the estimated time.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from mract.errors import InputError


@dataclass(frozen=True)
class Experiment:
    name: str
    run: Callable[[str | Path | None, Path], dict]
    default_config: str
    paper: str
    summary: str
    # metric key -> (paper's figure as text, our metric key or None); rows of the report table
    reference: dict = field(default_factory=dict)
    # what `--config` names: "actuator" (a clutch actuator TOML, e.g. a `mract design` result), "arm",
    # "design-spec", or "none" for experiments that take no config
    config_kind: str = "actuator"
    # keyword arguments that make a short run of the same code path, for smoke tests
    smoke_kwargs: dict = field(default_factory=dict)
    # keyword arguments of the quick mode `mract reproduce` (and `make demo`) runs by default: a shorter
    # run that keeps the experiment's headline figure; `mract reproduce --full` passes none
    quick_kwargs: dict = field(default_factory=dict)
    # estimate(keyword arguments with their defaults) -> Estimate, checked before the run starts
    estimate: Callable[[dict], "Estimate"] | None = None


@dataclass(frozen=True)
class Estimate:
    """What a run will need, worked out before it starts (issue 21): `field` and `value` name the
    option that sizes it (for the error), n_bytes the memory its arrays and job lists take, work_s
    its single-core time (the experiment's measured per-unit cost times the units)."""

    field: str
    value: object
    n_bytes: float
    work_s: float


ESTIMATE_LINE_S = 60.0  # past a minute: an estimate line before the run, then a progress bar
# single-core seconds per simulated second of one closed-loop run with a Python controller (bode:
# 252 runs in 35 s, 18 Dec 2026, load ~6): an upper bound for compiled controllers
SIM_COST_S = 0.06
LOG_COLUMNS_BYTES = 8.0 * 64  # one log row: ~50 float64 columns plus the tick arrays, rounded up


def duration_estimate(field: str, value, runs: int, duration_s: float, log_rate_hz: float) -> Estimate:
    """The estimate of `runs` closed-loop runs of duration_s, one alive at a time with its log at
    log_rate_hz rows a second (twice: the kernel's array and the result's columns)."""
    return Estimate(field, value, 2.0 * LOG_COLUMNS_BYTES * log_rate_hz * duration_s,
                    SIM_COST_S * runs * duration_s)


def preflight(name: str, est: Estimate | None) -> bool:
    """Refuse a run past the memory (`errors.check_memory`: InputError, one line and exit 2 on the
    command line); print an estimate line for one past a minute. True when the estimate line was
    printed (the run then shows a progress bar)."""
    if est is None:
        return False
    from mract.errors import check_memory

    check_memory(est.field, est.value, est.n_bytes)
    if est.work_s <= ESTIMATE_LINE_S:
        return False
    from mract.report.console import console

    t = est.work_s
    when = f"{t / 3600:.3g} h" if t >= 3600 else f"{t / 60:.3g} min"
    console.print(f"{name}: estimated {when} on one core and {est.n_bytes / 2**20:.3g} MiB "
                  f"({est.field} = {est.value})", markup=False, highlight=False)
    return True


@dataclass(frozen=True)
class MeasuredCost:
    """A fixed-size experiment's measured cost: user + system CPU seconds (compiler and simulator
    child processes included, /usr/bin/time) of its quick and its full run, and its peak resident
    memory, with the machine and conditions of the measurement."""

    quick_s: float
    full_s: float
    peak_bytes: float
    measured_on: str = ""

    def __call__(self, kw: dict, quick: dict | None = None) -> Estimate:
        is_quick = bool(quick) and all(kw.get(k) == v for k, v in quick.items())
        return Estimate("experiment", "fixed size", self.peak_bytes, self.quick_s if is_quick else self.full_s)


_MIB = 2.0**20
_MACHINE = ("the 2-core development VM (18 Dec 2026, load 5-10 from other jobs): user + system CPU seconds and "
            "peak RSS by /usr/bin/time, one process per run")
# fixed-size experiments: their measured cost (MeasuredCost(quick_s, full_s, peak_bytes)); size-driven ones
# declare `estimate`. Runs with cold numba caches include the kernels' compilation; noted where so.
MEASURED_COSTS: dict[str, MeasuredCost] = {
    "cobot-collision": MeasuredCost(8.9, 19.3, 469 * _MIB, _MACHINE),
    # quick measured cold (39.7 s, compiling the arm kernels); the warm full run bounds it
    "cobot-locked": MeasuredCost(11.2, 11.2, 629 * _MIB, _MACHINE),
    "cobot-tracking": MeasuredCost(12.3, 49.7, 497 * _MIB, _MACHINE),
    "design-mra": MeasuredCost(20.6, 27.0, 354 * _MIB, _MACHINE),
    # quick re-measured 18 Dec 2026 at load 3 (50 vector rows per case; 46.5 s at 100 rows in the same run)
    "firmware": MeasuredCost(35.7, 76.7, 454 * _MIB, _MACHINE),
    "fpga": MeasuredCost(3.9, 3.9, 276 * _MIB, _MACHINE),  # no quick mode
    "fpga-tracking": MeasuredCost(35.5, 64.0, 371 * _MIB, _MACHINE),  # its full run is past a minute
    "model-validation": MeasuredCost(4.4, 4.4, 351 * _MIB, _MACHINE),
    "real-data-id": MeasuredCost(10.1, 17.6, 362 * _MIB, _MACHINE),
    "sine-tracking": MeasuredCost(4.9, 5.3, 388 * _MIB, _MACHINE),
    "torque-velocity": MeasuredCost(27.1, 27.1, 578 * _MIB, _MACHINE),  # no quick mode; cold caches
}


def estimate_of(exp: "Experiment", kw: dict) -> Estimate | None:
    """The experiment's estimate for these keyword arguments (its own model, else its measured cost)."""
    if exp.estimate is not None:
        return exp.estimate(kw)
    cost = MEASURED_COSTS.get(exp.name)
    return cost(kw, exp.quick_kwargs) if cost is not None else None


REGISTRY: dict[str, Experiment] = {}


CONFIG_KINDS = ("actuator", "arm", "design-spec", "none")


def register(name: str, *, default_config: str, paper: str, summary: str, reference: dict | None = None,
             config_kind: str = "actuator", smoke_kwargs: dict | None = None, quick_kwargs: dict | None = None,
             estimate=None):
    """Decorator that adds an experiment function to the registry under `name`; estimate(kwargs) ->
    `Estimate` (kwargs with the function's defaults filled in) is checked before every run."""
    assert config_kind in CONFIG_KINDS, config_kind

    def wrap(fn):
        import inspect

        defaults = {k: p.default for k, p in inspect.signature(fn).parameters.items()
                    if p.default is not inspect.Parameter.empty}

        def run(config, out, **kw):
            est = estimate_of(REGISTRY[name], {**defaults, **kw}) if name in REGISTRY else None
            long_run = preflight(name, est)
            # absolute, because some experiments hand it to a simulator running in another directory
            # (cocotb's build folder, QEMU)
            out = Path(out).resolve()
            out.mkdir(parents=True, exist_ok=True)
            if not long_run:
                return fn(config, out, **kw)
            from mract.report.console import timed_progress

            # a bar over the estimated time, until the experiment shows its own (console.progress)
            with timed_progress(name, est.work_s):
                return fn(config, out, **kw)

        run.__doc__ = fn.__doc__
        run.__wrapped__ = fn
        REGISTRY[name] = Experiment(name, run, default_config, paper, summary, reference or {}, config_kind,
                                    smoke_kwargs or {}, quick_kwargs or {}, estimate)
        return fn

    return wrap


def get(name: str) -> Experiment:
    load_all()
    if name not in REGISTRY:
        raise InputError("experiment", name, "one of " + ", ".join(sorted(REGISTRY)))
    return REGISTRY[name]


def load_all() -> dict[str, Experiment]:
    """Import every experiment module so that they register themselves."""
    import mract.experiments  # noqa: F401  (the package imports its modules)

    return REGISTRY
