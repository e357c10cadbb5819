from pathlib import Path

from mract.experiments.registry import load_all
from mract.report.reproduce import render_report


def test_report_has_a_table_per_paper_and_marks_missing_numbers(tmp_path: Path):
    load_all()
    metrics = {"bode": {"bandwidth_hz": {"model-reference-ff": 3.3, "mract": 42.0}},
               "safe-energy": {"error": "RuntimeError: boom"}}
    text = render_report(tmp_path, ["bode", "safe-energy"], metrics, {"bode": 1.0, "safe-energy": 2.0})
    for paper in ("**Paper A**", "**Paper B**", "**Paper C**"):
        assert paper in text
    assert "| -3 dB bandwidth [Hz] | 3.2 | 3.3 | 42 |" in text
    assert "| motor limit for 10 mJ [rpm] | 50 | n/a | - |" in text
    assert "**Failed:** RuntimeError: boom" in text
