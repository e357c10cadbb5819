"""report.html and report.md from `mract reproduce`: self-contained, readable tables, no dumps."""

from __future__ import annotations

import re

from mract.report import html as report_html


def test_html_is_self_contained_and_has_every_part(synthetic_report):
    text = synthetic_report.read_text()
    assert text.count("Plotly.newPlot") == 1 and text.count("plotly.js v") == 1  # plotly.js embedded once
    ours = text.replace(report_html.plotly_js(), "")  # plotly.min.js names URLs it fetches only for maps
    assert not re.search(r"<script[^>]+src=", ours) and not re.search(r"https?://", ours)
    assert '<link rel="stylesheet"' not in ours
    for anchor in ("summary", "exp-bode", "exp-torque-velocity", "exp-real-data-id"):
        assert f'id="{anchor}"' in text
    assert 'class="kind calibration"' in text and 'class="kind validation"' in text
    assert "quick mode" in text and "synthetic failure" in text
    assert '<a href="bode/bode.parquet">' in text and '<a href="torque-velocity/notes.txt">' in text
    # nested metrics are sub-tables, never a JSON dump
    assert '<table class="sub">' in text and '{"' not in text.split("const FIGURES")[0].split("</script>", 1)[1]
    assert "Beyond the papers" in text


def test_figures_come_from_the_parquet_data(synthetic_report):
    figs = report_html.parquet_figures(synthetic_report.parent / "bode" / "bode.parquet")
    assert [f["layout"]["yaxis"]["title"]["text"] for f in figs] == ["gain [dB]", "phase [deg]"]  # one per unit
    traces = [t for f in figs for t in f["data"]]
    assert {t["name"] for t in traces} == {f"{c} (controller={g})" for c in ("gain_db", "phase_deg")
                                           for g in ("model-reference-ff", "mract")}
    assert figs[0]["layout"]["xaxis"]["type"] == "log" and traces[0]["x"] == [0.5, 2.0, 10.0]  # quick kwargs
    tv = report_html.parquet_figures(synthetic_report.parent / "torque-velocity" / "torque_velocity.parquet")
    assert len(tv[0]["data"][0]["x"]) == report_html.MAX_POINTS  # 4001 samples thinned


def test_value_html_nests_tables():
    out = report_html.value_html({"a": {"b": 1.234567, "c": [1.0, 2.0]}, "d": "x<y"})
    assert out.count('<table class="sub">') == 2 and "1.235" in out and "1, 2" in out and "x&lt;y" in out


def test_markdown_is_clean(synthetic_report):
    md = (synthetic_report.parent / "report.md").read_text()
    assert not re.search(r"^#+\s*-?\s*$", md, re.M)  # no empty headings, none that is just "-"
    assert "{" not in md and "}" not in md  # no dictionary dumps
    assert "issue" not in md.lower()
    assert "| `bandwidth_hz / mract / 10` | 35 |" in md or "| `bandwidth_hz / mract / 10` |  | 35 |" in md
    assert "quick mode" in md and "## Beyond the papers" in md


def test_full_mode_is_named(tmp_path, report_builder):
    text = report_builder(tmp_path, full=True).read_text()
    assert "Made in full mode" in text and "full mode</span>" in text and "quick mode</span>" not in text
