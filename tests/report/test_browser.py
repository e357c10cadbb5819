"""report.html in a real browser: headless Chromium (Debian's `chromium`) driven by playwright.

Checks: no console errors and no uncaught exceptions, no network request at all (the page is
offline), every figure drawn (a plotly SVG with a non-empty trace), every link resolves (in-page
anchors exist, files exist), and the summary table has each paper's rows. A screenshot goes beside
the report. Negative controls: a copy with one figure's data removed and a dangling link fails.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from mract.report import tables

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
playwright = pytest.importorskip("playwright.sync_api")
if CHROMIUM is None:
    pytest.skip("chromium missing (scripts/install-system-deps.sh installs it)", allow_module_level=True)

_FIGURE_STATE = """() => Array.from(document.querySelectorAll('div.plot')).map(d => ({
  id: d.id,
  svg: d.querySelectorAll('svg.main-svg').length,
  lines: Array.from(d.querySelectorAll('.scatterlayer .trace path.js-line')).filter(p => (p.getAttribute('d') || '').length > 10).length,
  points: d.querySelectorAll('.scatterlayer .trace .points path').length,
}))"""


@pytest.fixture(scope="module")
def browser():
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                              args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
        try:
            yield b
        finally:
            b.close()


def inspect(browser, report: Path, screenshot: Path | None = None) -> list[str]:
    """Every problem the browser finds in `report` (empty: the page is good)."""
    problems: list[str] = []
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    try:
        page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
        page.on("pageerror", lambda e: problems.append(f"page error: {e}"))

        def route(r):
            if r.request.url.startswith("file://") or r.request.url.startswith("data:"):
                r.continue_()
            else:
                problems.append(f"network request: {r.request.url}")
                r.abort()

        page.route("**/*", route)
        page.goto(report.resolve().as_uri(), wait_until="load")
        page.wait_for_function("document.querySelectorAll('div.plot').length === "
                               "document.querySelectorAll('div.plot.js-plotly-plot').length", timeout=60_000)
        figures = page.evaluate(_FIGURE_STATE)
        if not figures:
            problems.append("no figures")
        for f in figures:
            if f["svg"] == 0 or f["lines"] + f["points"] == 0:
                problems.append(f"figure {f['id']} not drawn: {f}")
        ids = set(page.evaluate("() => Array.from(document.querySelectorAll('[id]')).map(e => e.id)"))
        for href in page.evaluate("() => Array.from(document.querySelectorAll('a[href]')).map(a => a.getAttribute('href'))"):
            if href.startswith("#"):
                if href[1:] not in ids:
                    problems.append(f"link {href}: no such anchor")
            elif urlparse(href).scheme:
                problems.append(f"link {href}: leaves the report")
            elif not (report.parent / unquote(href)).is_file():
                problems.append(f"link {href}: no such file")
        counts = page.evaluate("() => Object.fromEntries(Array.from(document.querySelectorAll('table.papers'))"
                               ".map(t => [t.dataset.paper, t.querySelectorAll('tr.paper-row').length]))")
        for paper, rows in tables.ROWS.items():
            if counts.get(paper) != len(rows):
                problems.append(f"summary table of paper {paper}: {counts.get(paper)} rows, expected {len(rows)}")
        if screenshot is not None:
            page.screenshot(path=str(screenshot), full_page=False)
    finally:
        page.close()
    return problems


def test_report_renders_in_chromium(browser, synthetic_report):
    shot = synthetic_report.parent / "report.png"
    problems = inspect(browser, synthetic_report, shot)
    assert problems == []
    assert shot.stat().st_size > 10_000


def test_a_broken_figure_and_a_dangling_link_fail(browser, synthetic_report):
    """Negative control: the same page with the first figure's data emptied and one link to a file
    that does not exist."""
    text = synthetic_report.read_text()
    broken = re.sub(r'("fig-0":\{"data":)\[.*?\](,"layout")', r"\1[]\2", text, count=1)
    assert broken != text
    broken = broken.replace('<a href="metrics.json">', '<a href="missing.parquet">x</a> <a href="metrics.json">', 1)
    report = synthetic_report.parent / "report-broken.html"  # beside the data, so the other links resolve
    report.write_text(broken)
    try:
        problems = inspect(browser, report)
    finally:
        report.unlink()
    assert any(p.startswith("figure fig-0 not drawn") for p in problems), problems
    assert "link missing.parquet: no such file" in problems, problems
    assert not any("fig-1 " in p for p in problems)
