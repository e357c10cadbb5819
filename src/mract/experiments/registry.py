"""The experiment registry: every experiment `mract reproduce` runs.

An experiment is a function ``run(config, out) -> metrics`` that loads its config (a path or a
reference name; `None` means its default), writes its data file(s), PNG figures and
``metrics.json`` into `out`, and returns the metrics dict. `paper` and `reference` feed the
report's table of our numbers beside the papers'.
"""

from __future__ import annotations

import json
import math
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


REGISTRY: dict[str, Experiment] = {}


CONFIG_KINDS = ("actuator", "arm", "design-spec", "none")


def register(name: str, *, default_config: str, paper: str, summary: str, reference: dict | None = None,
             config_kind: str = "actuator", smoke_kwargs: dict | None = None):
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
                                    smoke_kwargs or {})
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


def finite_json(metrics: dict) -> dict:
    """metrics with every non-finite number (inf, -inf, nan; numpy scalars too) replaced by null, and
    the paths of those numbers listed under `nonfinite` ("a/b/c": "inf"), so a strict JSON reader
    takes the file and nothing is lost silently (issue 21). Experiments flag the meaning themselves
    where they know it (`bandwidth_above_f_max`); this is the net under every writer."""
    found: dict = {}

    def clean(node, path):
        if isinstance(node, dict):
            return {k: clean(v, path + (str(k),)) for k, v in node.items()}
        if isinstance(node, (list, tuple)):
            return [clean(v, path + (str(i),)) for i, v in enumerate(node)]
        if isinstance(node, (bool, str)) or node is None:
            return node
        try:
            x = float(node)
        except (TypeError, ValueError):
            return node
        if math.isfinite(x):
            return node
        found["/".join(path)] = "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
        return None

    cleaned = clean(metrics, ())
    if found:
        cleaned["nonfinite"] = {**cleaned.get("nonfinite", {}), **found}
    return cleaned


def write_metrics(out: Path, metrics: dict) -> dict:
    """Write metrics.json (strict JSON: `finite_json`) and return what was written."""
    out.mkdir(parents=True, exist_ok=True)
    metrics = finite_json(metrics)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True, default=float,
                                                 allow_nan=False) + "\n")
    return metrics
