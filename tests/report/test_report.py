from pathlib import Path

from mract.experiments.registry import load_all
from mract.reproduce import render_report


def test_report_has_a_table_per_paper_and_marks_missing_numbers(tmp_path: Path):
    load_all()
    metrics = {"bode": {"bandwidth_hz": {"model-reference-ff": {"2": 3.3}, "mract": {"2": 42.0, "10": 35.0}}},
               "safe-energy": {"error": "RuntimeError: boom"}}
    text = render_report(tmp_path, ["bode", "safe-energy"], metrics, {"bode": 1.0, "safe-energy": 2.0})
    for paper in ("**Paper A**", "**Paper B**", "**Paper C**"):
        assert paper in text
    assert "| -3 dB bandwidth at 2 N m [Hz] | 3.2 | 3.3 | 42 | *calibration* |" in text
    assert "| -3 dB bandwidth at 10 N m [Hz] | - | n/a | 35 | *validation* |" in text
    assert "| motor limit for 10 mJ [rpm] | 50 | n/a | - | *calibration* |" in text
    assert "| model validation RMSE, multi-sine [N m] | 0.1635 | n/a | n/a | *validation* |" in text
    assert "**Failed:** RuntimeError: boom" in text
