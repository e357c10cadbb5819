"""`mract reproduce`: run every registered experiment, then write report.md and one metrics.json."""

from __future__ import annotations

import json
import time
import traceback
from pathlib import Path

from mract.errors import InputError
from mract.experiments.registry import REGISTRY, finite_json, load_all
from mract.report.console import console
from mract.report.tables import paper_tables

PAPERS = {"A": "Paper A - FPGA torque linearization with Hall-sensor feedback",
          "B": "Paper B - design and control of a 150 N m-class MR actuator",
          "C": "Paper C - antagonistic MR clutch pairs, bounded output"}


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return json.dumps(v, default=float)
    return str(v)


def reproduce_all(out: Path, names: list[str] | None = None) -> dict:
    load_all()
    chosen = sorted(REGISTRY) if names is None else names
    for name in chosen:
        if name not in REGISTRY:
            raise InputError("--only", name, "registered experiments: " + ", ".join(sorted(REGISTRY)))
    out.mkdir(parents=True, exist_ok=True)
    all_metrics: dict[str, dict] = {}
    timings: dict[str, float] = {}
    failed = []
    for i, name in enumerate(chosen, 1):
        exp = REGISTRY[name]
        console.print(f"[{i}/{len(chosen)}] {name}: {exp.summary}")
        start = time.perf_counter()
        try:
            all_metrics[name] = exp.run(None, out / name)
        except Exception as exc:  # keep going: the report shows which experiment broke and why
            failed.append(name)
            all_metrics[name] = {"error": f"{type(exc).__name__}: {exc}"}
            (out / name).mkdir(parents=True, exist_ok=True)
            (out / name / "error.txt").write_text(traceback.format_exc())
        timings[name] = time.perf_counter() - start
        console.print(f"    done in {timings[name]:.1f} s")
    all_metrics = {k: finite_json(v) for k, v in all_metrics.items()}  # strict JSON: no Infinity, no NaN
    (out / "metrics.json").write_text(json.dumps(all_metrics, indent=2, sort_keys=True, default=float,
                                                 allow_nan=False) + "\n")
    (out / "report.md").write_text(render_report(out, chosen, all_metrics, timings))
    console.print(f"wrote {out / 'report.md'} and {out / 'metrics.json'}")
    if failed:
        raise SystemExit(f"experiments failed: {', '.join(failed)} (see {out}/<name>/error.txt)")
    return all_metrics


def render_report(out: Path, names: list[str], metrics: dict, timings: dict) -> str:
    lines = ["# mract reproduction report", "",
             "Every number below was computed by `mract reproduce` on the virtual bench; each experiment's "
             "folder holds its data, `metrics.json` and figures.", ""]
    lines += ["## Summary: the papers' numbers beside ours", "",
              "mract's method: the Hall/field-domain controller of `mract.control.torque` for papers A and B, "
              "and for paper A's model validation the nominal-fluid Bingham estimator.", ""]
    lines += paper_tables(metrics, _fmt)
    by_paper: dict[str, list[str]] = {}
    for name in names:
        by_paper.setdefault(REGISTRY[name].paper, []).append(name)
    for paper in sorted(by_paper):
        lines += [f"## {PAPERS.get(paper, paper)}", ""]
        for name in by_paper[paper]:
            exp, m = REGISTRY[name], metrics[name]
            lines += [f"### `{name}`", "", exp.summary + f" ({timings[name]:.1f} s).", ""]
            if "error" in m:
                lines += [f"**Failed:** {m['error']}", ""]
                continue
            if exp.reference:
                lines += ["| metric | paper | mract |", "| --- | --- | --- |"]
                for key, paper_value in exp.reference.items():
                    lines.append(f"| `{key}` | {paper_value} | {_fmt(m.get(key, 'n/a'))} |")
                lines.append("")
            others = [k for k in sorted(m) if k not in exp.reference]
            if others:
                lines += ["<details><summary>all metrics</summary>", "", "| metric | value |", "| --- | --- |"]
                lines += [f"| `{k}` | {_fmt(m[k])} |" for k in others]
                lines += ["", "</details>", ""]
            for png in sorted((out / name).glob("*.png")):
                lines += [f"![{png.stem}]({name}/{png.name})", ""]
    return "\n".join(lines)
