from pathlib import Path

from mract.experiments.registry import load_all
from mract.reproduce import render_report


def test_report_has_a_table_per_paper_and_marks_missing_numbers(tmp_path: Path):
    load_all()
    metrics = {"bode": {"bandwidth_hz": {"model-reference-ff": {"2": 3.3}, "mract": {"2": 42.0, "10": 35.0}},
                        "rail_fraction_at_bandwidth": {"mract": {"2": 0.5}},
                        "bandwidth_over_limit": {"mract": {"2": 1.7}}},
               "safe-energy": {"error": "RuntimeError: boom"}}
    text = render_report(tmp_path, ["bode", "safe-energy"], metrics, {"bode": 1.0, "safe-energy": 2.0})
    for paper in ("**Paper A**", "**Paper B**", "**Paper C**"):
        assert paper in text
    # the bandwidth rows carry the rail time and the ratio to the voltage limit; only the paper's method
    # was calibrated on 2 N m
    assert "| 3.2 / - / - | 3.3 / n/a / n/a | 42 / 0.5 / 1.7 | *calibration* (paper's method) / *validation* (mract) |" \
        in text
    assert "| - / - / - | n/a / n/a / n/a | 35 / n/a / n/a | *validation* |" in text
    assert "| motor limit for 10 mJ [rpm] | 50 | n/a | - | *calibration* |" in text
    assert "| model validation RMSE, multi-sine [N m] | 0.1635 | n/a | n/a | *validation* |" in text
    assert "**Failed:** RuntimeError: boom" in text
