"""The experiment registry: every experiment `mract reproduce` runs.

An experiment is a function ``run(config, out) -> metrics`` that loads its config (a path or a
reference name; `None` means its default), writes its data file(s), PNG figures and
``metrics.json`` into `out`, and returns the metrics dict. `paper` and `reference` feed the
report's table of our numbers beside the papers'.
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


REGISTRY: dict[str, Experiment] = {}


CONFIG_KINDS = ("actuator", "arm", "design-spec", "none")


def register(name: str, *, default_config: str, paper: str, summary: str, reference: dict | None = None,
             config_kind: str = "actuator", smoke_kwargs: dict | None = None, quick_kwargs: dict | None = None):
    """Decorator that adds an experiment function to the registry under `name`."""
    assert config_kind in CONFIG_KINDS, config_kind

    def wrap(fn):
        def run(config, out, **kw):
            # absolute, because some experiments hand it to a simulator running in another directory
            # (cocotb's build folder, QEMU)
            out = Path(out).resolve()
            out.mkdir(parents=True, exist_ok=True)
            return fn(config, out, **kw)

        run.__doc__ = fn.__doc__
        run.__wrapped__ = fn
        REGISTRY[name] = Experiment(name, run, default_config, paper, summary, reference or {}, config_kind,
                                    smoke_kwargs or {}, quick_kwargs or {})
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
