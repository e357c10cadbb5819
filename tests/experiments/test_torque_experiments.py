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
    assert {"model-validation", "hall-tracking", "step-100s", "bode", "sine-tracking", "robustness"} <= names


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


def test_step_short_surge_then_creep(tmp_path):
    """Paper B Fig. 7c on a 15 s step: the current surges, then creeps down over seconds (mra-150 is
    calibrated with a slow field part), while the torque error stays inside +-0.5 N m."""
    m = _run("step-100s", tmp_path, duration_s=15.0)
    ff = m["current"]["model-reference-ff"]
    assert m["current_peak_over_final"]["model-reference-ff"] > 1.15  # the surge
    assert ff["t_peak_s"] < 0.2  # right at the step
    # the creep: from 2 s to the end the current comes down by > 25 mA (~5 % of its final 0.59 A)
    assert m["current_creep_A"]["model-reference-ff"] > 0.025
    assert m["current_creep_A"]["model-reference-ff"] > 0.04 * ff["i_final_A"]
    assert ff["i_at_2s_A"] < ff["i_peak_A"]  # it creeps down from below the surge's peak
    # mract's Hall loop sees the creep in B and lowers its current as well
    assert m["current_creep_A"]["mract"] > 0.02
    assert m["max_abs_error_after_settling_Nm"]["model-reference-ff"] <= 0.5
    assert m["rmse_Nm"]["mract"] < m["rmse_Nm"]["model-reference-ff"]
    assert m["identified_creep_fraction"] > 0.05
    for c in ("model-reference-ff", "mract"):  # zero demand before the step: the floor, not more
        assert m["zero_demand_torque_true_Nm"][c] <= m["torque_floor_Nm"][c] + 0.05
        assert 0.0 <= m["voltage_saturated_fraction"][c] <= 1.0
    _limits_ok(m)


def test_bode_short(tmp_path):
    """Paper B's window at 2 N m; at 10 N m mract's coil spends longer on the voltage rail."""
    freqs = (0.5, 2.0, 3.0, 4.0, 6.0, 20.0, 40.0, 80.0)
    m = _run("bode", tmp_path, freqs=freqs, controllers=("model-reference-ff", "mract"), amplitudes=(2.0, 10.0))
    assert set(m["bandwidth_hz"]["mract"]) == {"2", "10"}
    assert 2.6 <= m["bandwidth_hz"]["model-reference-ff"]["2"] <= 3.8
    assert m["bandwidth_hz"]["mract"]["2"] >= 30.0
    vs = m["voltage_saturated_fraction"]["mract"]
    assert set(vs["10"]) == {f"{f:g}" for f in freqs}
    assert set(m["current_saturated_fraction"]["mract"]["2"]) == set(vs["10"])
    assert vs["10"]["40"] > vs["2"]["40"]
    # issue 21: the bandwidth beside its saturation, the linear model and the coil's voltage limit
    ff, mr = "model-reference-ff", "mract"
    assert m["model_bandwidth_hz"][ff]["2"] == pytest.approx(m["bandwidth_hz"][ff]["2"], rel=0.2)
    assert m["bandwidth_over_limit"][ff]["2"] < 0.2 and m["rail_fraction_at_bandwidth"][ff]["2"] == 0.0
    assert m["bandwidth_over_limit"][mr]["2"] > 0.8 and m["rail_fraction_at_bandwidth"][mr]["2"] > 0.3
    assert m["bandwidth_unsaturated_hz"][mr]["2"] < m["bandwidth_hz"][mr]["2"]
    assert m["bandwidth_limit_hz"][mr]["10"] < m["bandwidth_limit_hz"][mr]["2"]  # more amplitude, less headroom
    assert m["phase_bandwidth_hz"][ff]["2"] > m["bandwidth_hz"][ff]["2"]
    assert set(m["thd"][mr]["2"]) == set(vs["2"]) and all(0 <= v < 1 for v in m["thd"][mr]["2"].values())
    json.loads((tmp_path / "bode" / "metrics.json").read_text(),
               parse_constant=lambda c: pytest.fail(f"{c} in metrics.json"))
    _limits_ok(m)


def test_sine_tracking_short(tmp_path):
    m = _run("sine-tracking", tmp_path, controllers=("model-reference-ff", "mract"))
    assert set(m["rmse_Nm"]) == {"0.5", "2.5", "5", "10"}
    ff = {f: m["rmse_Nm"][f]["model-reference-ff"] for f in m["rmse_Nm"]}
    assert 0.3 <= ff["0.5"] <= 0.6 and 1.3 <= ff["2.5"] <= 2.3
    assert m["rmse_Nm"]["2.5"]["mract"] <= 0.3 and m["rmse_Nm"]["10"]["mract"] <= 1.0
    _limits_ok(m)
