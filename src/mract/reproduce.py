"""`mract reproduce`: run every registered experiment, then write report.md and one metrics.json."""

from __future__ import annotations

import json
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


def reproduce_all(out: Path, names: list[str] | None = None, full: bool = False) -> dict:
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
            all_metrics[name] = exp.run(None, out / name, **({} if full else exp.quick_kwargs))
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
    modes = {name: "full" if full or not REGISTRY[name].quick_kwargs else "quick" for name in chosen}
    (out / "report.md").write_text(render_report(out, chosen, all_metrics, timings, modes, full))
    sections = [html.Section(name, REGISTRY[name].paper, REGISTRY[name].summary, timings[name], modes[name],
                             all_metrics[name], name, dict(REGISTRY[name].reference)) for name in chosen]
    html.write(out, sections, all_metrics, FULL_NOTE if full else QUICK_NOTE)
    console.print(f"wrote {out / 'report.html'}, {out / 'report.md'} and {out / 'metrics.json'}")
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
