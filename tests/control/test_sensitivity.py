"""The tuned Hall loop's sensitivity to the Hall sensor's bandwidth (issue 21: sensitivity-checked)."""

import math

import pytest

from mract import config
from mract.control.sensitivity import hall_bandwidth_sensitivity


def test_hall_bandwidth_sensitivity_shows_what_the_identification_cannot():
    """A 2 kHz sensor read at 1 kHz is unresolved (identified lag 0, flagged), so retuning does not move;
    the true sensor lag in the loop costs phase margin, more at half the bandwidth than at 1.5 times it."""
    s = hall_bandwidth_sensitivity(config.load("mra-150"))
    assert s["hall_bandwidth_Hz"] == 2000.0 and s["nominal"]["identified_hall_sensor_lag_s"] == 0.0
    lo, hi = s["x0.5"], s["x1.5"]
    assert lo["hall_bandwidth_Hz"] == 1000.0 and hi["hall_bandwidth_Hz"] == 3000.0
    pm = s["nominal"]["phase_margin_deg"]
    # the margin a first-order lag 1/(2 pi f_h) costs at the crossover: atan(f_c / f_h)
    for case in (lo, hi):
        true = case["nominal_gains_true_hall_lag"]
        expect = math.degrees(math.atan(s["nominal"]["crossover_hz"] / case["hall_bandwidth_Hz"]))
        assert pm - true["phase_margin_deg"] == pytest.approx(expect, rel=0.3)
    assert lo["nominal_gains_true_hall_lag"]["phase_margin_deg"] < hi["nominal_gains_true_hall_lag"]["phase_margin_deg"]
    assert abs(lo["retuned"]["crossover_change"]) < 0.01
