"""`metrics.json`: the one way every command and experiment writes its figures for a reader or a script.

The file is strict JSON: a non-finite number (inf, nan) becomes null, and its path is listed under
`nonfinite` (`finite_json`), so a strict reader takes it and nothing is lost silently."""

from __future__ import annotations

import json
import math
from pathlib import Path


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
    """Write out/metrics.json (sorted keys, indented; strict JSON: `finite_json`); returns what was written."""
    out.mkdir(parents=True, exist_ok=True)
    metrics = finite_json(metrics)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True, default=float,
                                                 allow_nan=False) + "\n")
    return metrics
