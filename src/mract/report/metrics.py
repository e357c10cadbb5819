"""`metrics.json`: the one way every command and experiment writes its figures for a reader or a script."""

from __future__ import annotations

import json
from pathlib import Path


def write_metrics(out: Path, metrics: dict) -> dict:
    """Write `metrics` (sorted keys, indented; numpy scalars as floats) to out/metrics.json; returns it."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True, default=float) + "\n")
    return metrics
