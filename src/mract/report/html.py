"""report.html: the reproduction report as one self-contained, offline HTML page.

plotly.js is embedded once (from the plotly package's plotly.min.js), so the page needs no network.
The page has a summary (the papers' numbers beside mract's, each row marked calibration or
validation, from `report.tables`), then one section per experiment: its interactive figures, drawn
from the Parquet files in its folder, its metrics as tables (a nested metric is a sub-table), and
links to its data files. This module only renders: the caller (`mract reproduce`) hands it plain
data, `Section`s and the metrics.
"""

from __future__ import annotations

import html
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mract.report import tables

MAX_POINTS = 1000  # per trace: longer series are thinned to this many evenly spaced samples
MAX_TRACES = 6  # per figure; more columns spread over more figures
MAX_FIGURES_PER_FILE = 2
MAX_GROUPS = 12  # a text column with at most this many values splits the traces into groups
X_NAMES = ("t_s", "time_s", "time", "t", "freq_hz", "frequency_hz", "f_hz", "freq_Hz", "amplitude_Nm")


@dataclass
class Section:
    """One experiment as the report shows it; `folder` is relative to the report's directory."""

    name: str
    paper: str
    summary: str
    seconds: float
    mode: str  # "quick" or "full"
    metrics: dict
    folder: str
    reference: dict = field(default_factory=dict)  # metric key -> the paper's figure as text


def fmt(v) -> str:
    """A scalar as text: floats to 4 significant digits, everything else as it is."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "NaN"
        return f"{v:.4g}"
    if v is None:
        return "-"
    return str(v)


def _e(text) -> str:
    return html.escape(str(text), quote=True)


def _prose(text: str) -> str:
    """Escaped text with `code` spans."""
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", _e(text))


def _anchor(name: str) -> str:
    return "exp-" + "".join(c if c.isalnum() else "-" for c in name)


def value_html(v) -> str:
    """A metric value as HTML: dicts become sub-tables, lists of numbers a short list, never JSON."""
    if isinstance(v, dict):
        if not v:
            return "<em>none</em>"
        rows = "".join(f"<tr><th>{_e(k)}</th><td>{value_html(x)}</td></tr>" for k, x in v.items())
        return f'<table class="sub">{rows}</table>'
    if isinstance(v, (list, tuple)):
        if not v:
            return "<em>none</em>"
        if all(isinstance(x, dict) for x in v):
            return "".join(value_html(x) for x in v)
        shown = [value_html(x) for x in v[:12]]
        more = f" &hellip; ({len(v)} values)" if len(v) > 12 else ""
        return ", ".join(shown) + more
    return _e(fmt(v))


def metrics_table(metrics: dict, skip=()) -> str:
    rows = "".join(f"<tr><th><code>{_e(k)}</code></th><td>{value_html(metrics[k])}</td></tr>"
                   for k in sorted(metrics) if k not in skip)
    return f'<table class="metrics"><tr><th>metric</th><th>value</th></tr>{rows}</table>' if rows else ""


def _thin(n: int) -> np.ndarray:
    if n <= MAX_POINTS:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, MAX_POINTS).round().astype(int))


def _numbers(arr) -> list:
    out = []
    for v in np.asarray(arr, dtype=float):
        out.append(float(f"{v:.6g}") if math.isfinite(v) else None)
    return out


# one figure per quantity, in this order of interest: a column's unit is the end of its name (SI, docs)
FAMILIES = (("torque [N m]", ("_Nm",)), ("speed [rad/s]", ("_rad_s",)), ("speed [deg/s]", ("_deg_s",)),
            ("gain [dB]", ("_db", "_dB")), ("phase [deg]", ("phase_deg",)), ("current [A]", ("_A",)),
            ("field [T]", ("_T",)), ("voltage [V]", ("_V",)), ("force [N]", ("_N",)), ("energy [J]", ("_J",)),
            ("angle [rad]", ("_rad",)), ("temperature [C]", ("_C",)), ("power [W]", ("_W",)))


def _families(columns: list[str]) -> list[tuple[str, list[str]]]:
    """Columns grouped by unit, in FAMILIES order; columns of no known unit last, as "value"."""
    out: dict[str, list[str]] = {}
    for c in columns:
        label = next((lab for lab, ends in FAMILIES if c.endswith(ends)), "value")
        out.setdefault(label, []).append(c)
    order = [lab for lab, _ in FAMILIES] + ["value"]
    return sorted(out.items(), key=lambda kv: order.index(kv[0]))


def parquet_figures(path: Path, title_prefix: str = "") -> list[dict]:
    """Plotly figure specs (data + layout) for one Parquet file: numeric columns against its time,
    frequency or first monotonic column, split by a short text column (e.g. the controller) if any."""
    import pandas as pd

    frame = pd.read_parquet(path)
    if frame.empty:
        return []
    numeric = [c for c in frame.columns if pd.api.types.is_numeric_dtype(frame[c]) and not pd.api.types.is_bool_dtype(frame[c])]
    text = [c for c in frame.columns if c not in numeric and frame[c].nunique() <= MAX_GROUPS]
    x = next((c for c in X_NAMES if c in numeric), None)
    if x is None:
        x = next((c for c in numeric if frame[c].is_monotonic_increasing and frame[c].nunique() > 1), None)
    ys = [c for c in numeric if c != x and frame[c].nunique() > 1]
    if not ys:
        return []
    keys = text[:1]
    if x is not None:  # a sweep repeated over a few levels (e.g. amplitudes): one line per level
        parts = [frame] if not keys else [frame[frame[keys[0]] == g] for g in frame[keys[0]].unique()]
        if not all(p[x].is_monotonic_increasing for p in parts):
            level = next((c for c in ys if frame[c].nunique() <= 6
                          and all(q[x].is_monotonic_increasing for _, q in frame.groupby(keys + [c], sort=False))), None)
            if level is not None:
                keys.append(level)
                ys.remove(level)
    groups = [(None, frame)] if not keys else [
        (", ".join(f"{k}={v}" for k, v in zip(keys, g if isinstance(g, tuple) else (g,))), part)
        for g, part in frame.groupby(keys if len(keys) > 1 else keys[0], sort=False)]
    figs = []
    families = _families(ys)
    shown = families[:MAX_FIGURES_PER_FILE]
    left = sum(len(c) for _, c in families) - sum(min(len(c), MAX_TRACES) for _, c in shown)
    for j, (label, cols) in enumerate(shown):
        cols = cols[:MAX_TRACES]
        data = []
        for g, part in groups:
            idx = _thin(len(part))
            xs = _numbers(part[x].to_numpy()[idx]) if x is not None else idx.tolist()
            sorted_x = x is None or bool(part[x].is_monotonic_increasing)
            for c in cols:
                name = c if g is None else f"{c} ({g})"
                data.append({"type": "scatter", "mode": "lines" if sorted_x else "markers", "name": name,
                             "x": xs, "y": _numbers(part[c].to_numpy()[idx]),
                             "marker": {"size": 4}, "line": {"width": 1.2}})
        note = f" - {left} more columns in the file" if left and j == len(shown) - 1 else ""
        layout = {"title": {"text": f"{title_prefix}{path.name}: {label}{note}", "font": {"size": 14}},
                  "xaxis": {"title": {"text": x or "row"}}, "yaxis": {"title": {"text": label}},
                  "height": 360, "margin": {"l": 60, "r": 20, "t": 40, "b": 50},
                  "legend": {"font": {"size": 10}}, "hovermode": "closest"}
        if x is not None and x.lower().startswith("freq"):
            layout["xaxis"]["type"] = "log"
        figs.append({"data": data, "layout": layout, "source": path.name, "columns": cols})
    return figs


def plotly_js() -> str:
    """plotly.min.js as shipped inside the plotly Python package (no network)."""
    import plotly

    path = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    return path.read_text(encoding="utf-8")


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0;color:#1d2327;background:#fafafa}
header{background:#1f3b57;color:#fff;padding:18px 28px}header h1{margin:0 0 6px 0;font-size:24px}
header p{margin:2px 0;opacity:.9}header a{color:#cfe3ff}header code{color:#fff}main{padding:10px 28px 40px 28px;max-width:1200px}
nav{background:#fff;border-bottom:1px solid #ddd;padding:8px 28px;font-size:13px;line-height:1.9}
nav a{margin-right:12px;color:#1f3b57;white-space:nowrap;display:inline-block}section{background:#fff;border:1px solid #e2e2e2;border-radius:6px;
padding:6px 18px 14px 18px;margin:16px 0}h2{border-bottom:1px solid #eee;padding-bottom:4px}
table{border-collapse:collapse;margin:8px 0;font-size:13px}th,td{border:1px solid #ddd;padding:3px 8px;
text-align:left;vertical-align:top}th{background:#f3f5f7}table.sub{margin:0;font-size:12px}table.sub th{background:#fafbfc;
font-weight:normal}.kind{border-radius:3px;padding:0 6px;font-size:12px}.calibration{background:#fde9c8}
.validation{background:#d6f0d9}.mode{background:#e4ecf7;border-radius:3px;padding:0 6px}.plot{min-height:380px}
.files a{margin-right:10px;font-family:monospace;font-size:12px}.failed{color:#a00}code{font-size:12px}
"""



def _kind_badges(kind) -> str:
    """calibration / validation as badges; a row whose two columns differ has one per column."""
    if isinstance(kind, str):
        return f'<span class="kind {kind}">{kind}</span>'
    paper, ours = kind
    return (f'<span class="kind {paper}">{paper}</span> (paper\'s method) / '
            f'<span class="kind {ours}">{ours}</span> (mract)')


def _summary_html(metrics: dict) -> str:
    parts = ['<section id="summary"><h2>Summary: the papers\' numbers beside mract\'s</h2>',
             f"<p>{_e(tables.KIND_NOTE)}</p>"]
    for paper, rows in tables.paper_rows(metrics, fmt).items():
        parts.append(f'<h3>{_e(tables.PAPER_TITLES.get(paper, "Paper " + paper))}</h3>')
        parts.append(f'<table class="papers" data-paper="{_e(paper)}"><tr><th>quantity</th><th>paper</th>'
                     "<th>mract, paper's method</th><th>mract, mract's method</th><th>kind</th></tr>")
        for quantity, paper_value, ours_paper, ours_mract, kind in rows:
            parts.append(f'<tr class="paper-row"><td>{_e(quantity)}</td><td>{_e(paper_value)}</td><td>{_e(ours_paper)}</td>'
                         f'<td>{_e(ours_mract)}</td><td>{_kind_badges(kind)}</td></tr>')
        parts.append("</table>")
    parts.append("</section>")
    return "".join(parts)


def _section_html(out: Path, s: Section, figures: dict) -> str:
    folder = out / s.folder
    parts = [f'<section id="{_anchor(s.name)}" class="experiment"><h2><code>{_e(s.name)}</code></h2>',
             f"<p>{_prose(s.summary)}</p><p>{_e(tables.PAPER_TITLES.get(s.paper, s.paper))}; "
             f'<span class="mode">{_e(s.mode)} mode</span>, {s.seconds:.1f} s.</p>']
    if "error" in s.metrics:
        parts.append(f'<p class="failed"><strong>Failed:</strong> {_e(s.metrics["error"])}</p></section>')
        return "".join(parts)
    if s.reference:
        parts.append("<table><tr><th>metric</th><th>paper</th><th>mract</th></tr>")
        for key, paper_value in s.reference.items():
            parts.append(f"<tr><td><code>{_e(key)}</code></td><td>{_e(paper_value)}</td>"
                         f"<td>{value_html(s.metrics.get(key, 'n/a'))}</td></tr>")
        parts.append("</table>")
    for path in sorted(folder.glob("*.parquet")) if folder.is_dir() else []:
        for fig in parquet_figures(path):
            fid = f"fig-{len(figures)}"
            figures[fid] = {"data": fig["data"], "layout": fig["layout"]}
            parts.append(f'<div class="plot" id="{fid}" data-source="{_e(s.folder)}/{_e(path.name)}"></div>')
    table = metrics_table(s.metrics, skip=tuple(s.reference))
    if table:
        parts.append(f"<details open><summary>all metrics</summary>{table}</details>")
    files = sorted(p for p in folder.iterdir() if p.is_file()) if folder.is_dir() else []
    if files:
        parts.append('<p class="files">data: ' + "".join(f'<a href="{_e(s.folder)}/{_e(p.name)}">{_e(p.name)}</a>'
                                                       for p in files) + "</p>")
    parts.append("</section>")
    return "".join(parts)


def render(out: Path, sections: list[Section], metrics: dict, mode_note: str) -> str:
    """The whole page as text; `out` is the directory report.html goes into (links are relative to it)."""
    figures: dict[str, dict] = {}
    body = [_summary_html(metrics)]
    by_paper: dict[str, list[Section]] = {}
    for s in sections:
        by_paper.setdefault(s.paper, []).append(s)
    for paper in sorted(by_paper, key=lambda p: (p not in tables.PAPER_TITLES or p in ("-", "mract"), p)):
        body.append(f'<h2 class="paper">{_e(tables.PAPER_TITLES.get(paper, paper))}</h2>')
        body += [_section_html(out, s, figures) for s in by_paper[paper]]
    nav = '<a href="#summary">summary</a>' + "".join(f'<a href="#{_anchor(s.name)}">{_e(s.name)}</a>' for s in sections)
    links = '<a href="metrics.json">metrics.json</a>'
    if (out / "report.md").exists():
        links += ' <a href="report.md">report.md</a>'
    script = ("const FIGURES = " + json.dumps(figures, separators=(",", ":"), allow_nan=False) + ";\n"
              "for (const [id, f] of Object.entries(FIGURES)) {\n"
              "  Plotly.newPlot(id, f.data, f.layout, {responsive: true, displaylogo: false});\n}\n")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            '<meta name="viewport" content="width=device-width, initial-scale=1">'
            '<link rel="icon" href="data:,"><title>mract reproduction report</title>'
            f"<style>{_CSS}</style><script>{plotly_js()}</script></head><body>"
            "<header><h1>mract reproduction report</h1>"
            "<p>Every number was computed by <code>mract reproduce</code> on the virtual bench; each experiment's "
            "folder holds its data (Parquet), metrics.json and figures.</p>"
            f"<p>{_prose(mode_note)}</p><p>{links}</p></header>"
            f"<nav>{nav}</nav><main>{''.join(body)}</main>"
            f"<script>{script}</script></body></html>\n")


def write(out: Path, sections: list[Section], metrics: dict, mode_note: str) -> Path:
    path = out / "report.html"
    path.write_text(render(out, sections, metrics, mode_note), encoding="utf-8")
    return path
