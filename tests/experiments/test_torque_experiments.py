"""Fast versions of the torque experiments (issue 3): they run, write their files, and behave."""

import json

import pytest

from mract.experiments import registry


def _run(name, tmp_path, **kw):
    exp = registry.get(name)
    out = tmp_path / name
    metrics = exp.run(None, out, **kw)
    assert json.loads((out / "metrics.json").read_text()).keys() == metrics.keys()
    assert list(out.glob("*.png")) and list(out.glob("*.parquet"))
    return metrics


def _limits_ok(m):
    for c, v in m["max_current_A"].items():
        assert v <= m["current_limit_A"][c] + 1e-9
        assert m["max_coil_voltage_V"][c] <= m["coil_voltage_limit_V"][c] + 1e-9


def test_registered():
    names = set(registry.load_all())
    assert {"model-validation", "hall-tracking", "step-100s", "bode", "sine-tracking"} <= names


def test_model_validation_short(tmp_path):
    m = _run("model-validation", tmp_path, duration_s=5.0)
    # paper A's linear k B + ARX: errors of the paper's order; swept-sine (larger swing) worse
    assert 0.05 < m["rmse_multisine_Nm"] < 0.4
    assert m["rmse_sweptsine_Nm"] > m["rmse_multisine_Nm"]
    assert m["rmse_multisine_bingham_Nm"] < m["rmse_multisine_Nm"]
    assert "rmse_multisine_true_Nm" in m


def test_hall_tracking_short(tmp_path):
    refs = {"sine-1hz": "sine:amp=2,offset=5,freq=1", "sine-5hz": "sine:amp=2,offset=5,freq=5"}
    m = _run("hall-tracking", tmp_path, duration_s=2.0, references=refs)
    for k in refs:
        assert set(m["rmse_Nm"][k]) == {"sensor-pid", "hall-pid", "mract"}
        assert m["hall_over_sensor_rmse"][k] <= 1.2
    _limits_ok(m)


def test_step_short_surge(tmp_path):
    m = _run("step-100s", tmp_path, duration_s=6.0)
    assert m["current"]["model-reference-ff"]["surge_ratio"] > 1.05  # surges, then decays
    assert m["max_abs_error_after_settling_Nm"]["model-reference-ff"] <= 0.5
    assert m["rmse_Nm"]["mract"] < m["rmse_Nm"]["model-reference-ff"]
    _limits_ok(m)


def test_bode_short(tmp_path):
    m = _run("bode", tmp_path, freqs=(0.5, 2.0, 3.0, 4.0, 6.0, 20.0, 40.0, 80.0),
             controllers=("model-reference-ff", "mract"))
    assert 2.6 <= m["bandwidth_hz"]["model-reference-ff"] <= 3.8
    assert m["bandwidth_hz"]["mract"] >= 30.0
    _limits_ok(m)


def test_sine_tracking_short(tmp_path):
    m = _run("sine-tracking", tmp_path, controllers=("model-reference-ff", "mract"))
    assert set(m["rmse_Nm"]) == {"0.5", "2.5", "5", "10"}
    ff = {f: m["rmse_Nm"][f]["model-reference-ff"] for f in m["rmse_Nm"]}
    assert 0.3 <= ff["0.5"] <= 0.6 and 1.3 <= ff["2.5"] <= 2.3
    assert m["rmse_Nm"]["2.5"]["mract"] <= 0.3 and m["rmse_Nm"]["10"]["mract"] <= 1.0
    _limits_ok(m)
