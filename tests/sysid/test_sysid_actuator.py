"""`mract identify actuator`: round trip from noisy virtual-bench logs with hidden parameters.

The hidden plant is mra-150 with changed coil, field, creep, hysteresis, yield scale, drag and
viscosity. The fit sees only the bench log's recorded channels and the rig's nameplate facts of the
unchanged base config, and must recover each hidden parameter within 5 % and the hysteresis loop's
shape within 10 %; the config it writes then runs as it is.
"""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from mract import config
from mract.cli import app
from mract.errors import InputError
from mract.experiments import registry
from mract.sim.plant import viscous_coefficient, yield_coefficient
from mract.sysid.actuator_fit import RigSpec, fit_actuator, hysteresis_opening, write_bench_log

runner = CliRunner()
HIDDEN = {"coil.resistance_ohm": 3.4, "coil.inductance_H": 0.082, "field.eddy_time_constant_s": 0.04,
          "field.creep_fraction": 0.08, "field.creep_time_constant_s": 1.5, "field.hysteresis_alpha": 0.95,
          "field.bw_beta": 6.0, "field.bw_gamma": 1.5, "field.gain_T_per_A": 0.45, "clutch.drag_torque_Nm": 0.6,
          "fluid.viscosity_Pa_s": 0.11, "clutch.r_outer_m": 0.061}


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    base = config.load("mra-150")
    hidden = base.replace(**HIDDEN)
    d = tmp_path_factory.mktemp("actuator")
    log = write_bench_log(hidden, d / "bench.csv", seed=7)
    out = d / "actuator.toml"
    res = runner.invoke(app, ["identify", "actuator", str(log), "--base", "mra-150", "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    return hidden, json.loads(res.output), out


def test_round_trip_recovers_hidden_parameters(identified):
    hidden, report, _ = identified
    p = report["params"]
    truth = {"resistance_ohm": 3.4, "inductance_H": 0.082, "eddy_time_constant_s": 0.04, "creep_fraction": 0.08,
             "creep_time_constant_s": 1.5, "hysteresis_alpha": 0.95, "gain_T_per_A": 0.45,
             "saturation_T": hidden.field.saturation_T, "drag_torque_Nm": 0.6,
             "yield_coefficient_m3": yield_coefficient(hidden), "viscous_Nm_s_per_rad": viscous_coefficient(hidden)}
    for k, v in truth.items():
        assert p[k] == pytest.approx(v, rel=0.05), k
    hyst = {"gain_T_per_A": 0.45, "saturation_T": hidden.field.saturation_T, "hysteresis_alpha": 0.95,
            "bw_beta": 6.0, "bw_gamma": 1.5, "bw_n": 1.0}
    _, d_true = hysteresis_opening(hyst, 2.43)
    _, d_fit = hysteresis_opening(p, 2.43)
    assert np.linalg.norm(d_fit - d_true) / np.linalg.norm(d_true) < 0.10
    assert set(report["nrmse_validation"]) == {"current", "field", "torque"}
    assert max(report["nrmse_validation"].values()) < 0.02 and "fit_percent_validation" in report
    # standard errors from the Jacobian beside every field and torque parameter (issue 21)
    se, rel = report["standard_errors"], report["relative_standard_errors"]
    assert {"resistance_ohm", "inductance_H", "gain_T_per_A", "eddy_time_constant_s", "bw_n", "yield_coefficient_m3",
            "drag_torque_Nm"} <= set(se)
    # the monitor's noise on the rail samples: R's error is within 3 of its standard errors
    assert abs(p["resistance_ohm"] - 3.4) < 3 * se["resistance_ohm"] and 0 < rel["resistance_ohm"] < 0.05
    for k in ("gain_T_per_A", "eddy_time_constant_s", "yield_coefficient_m3"):
        assert 0 < rel[k] < 0.05 and k not in report["not_identifiable"], k
    # the fluid response time, a rig fact taken as stated, is also fitted: here it is the stated one
    check = report["fluid_response_time_check"]
    assert check["fitted_s"] == pytest.approx(check["stated_s"], rel=0.15)
    assert not any("fluid response time" in w for w in report["warnings"])


def test_a_wrong_fluid_response_time_is_found():
    """The plant's fluid lags 4 ms where the rig's config says 2 ms (issue 21: k_b then moves ~50 %
    without a word): the check fits ~4 ms and warns."""
    from mract.sysid.actuator_fit import virtual_bench_log

    base = config.load("mra-150")
    slow = base.replace(**HIDDEN, **{"fluid.response_time_s": 0.004})
    fit = fit_actuator(virtual_bench_log(slow, seed=7), RigSpec.from_actuator(base)).to_dict()
    assert fit["fluid_response_time_check"]["fitted_s"] == pytest.approx(0.004, rel=0.15)
    assert any("prefer a fluid response time" in w for w in fit["warnings"])


def test_standard_errors_and_the_identifiability_flag():
    """The Jacobian formula against the textbook line fit, and a parameter the data cannot separate."""
    from mract.sysid import uncertainty

    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 1.0, 400)
    y = 2.0 * x + rng.normal(0.0, 0.1, x.size)
    a = float(x @ y / (x @ x))
    cov = uncertainty.covariance(x[:, None], y - a * x)
    assert np.sqrt(cov[0, 0]) == pytest.approx(0.1 / np.sqrt(x @ x), rel=0.1)
    phi = np.column_stack([x, 2.0 * x])  # two columns the data cannot tell apart
    theta, *_ = np.linalg.lstsq(phi, y, rcond=None)
    out = uncertainty.summary(["a", "b"], theta, uncertainty.covariance(phi, y - phi @ theta))
    assert out["not_identifiable"] == ["a", "b"]
    assert uncertainty.summary(["a"], [a], cov, on_bound=["a"])["not_identifiable"] == ["a"]


def test_written_config_runs_unedited(identified, tmp_path):
    hidden, _, out = identified
    act = config.load(str(out))
    assert yield_coefficient(act) == pytest.approx(yield_coefficient(hidden), rel=0.05)
    assert viscous_coefficient(act) == pytest.approx(viscous_coefficient(hidden), rel=0.05)
    res = runner.invoke(app, ["simulate", str(out), "--duration", "0.2", "--current", "1.0",
                              "--out", str(tmp_path / "sim")])
    assert res.exit_code == 0, res.output
    m = registry.get("step-100s").run(str(out), tmp_path / "step", duration_s=3.0)
    assert m and (tmp_path / "step" / "metrics.json").is_file() and list((tmp_path / "step").glob("*.png"))


def test_bad_logs():
    with pytest.raises(InputError) as exc:
        fit_actuator({"t_s": np.arange(600.0)}, RigSpec(24.0, 500.0, 4.0, 0.01))
    assert exc.value.field == "actuator.log" and "i_meas_A" in exc.value.value
    n = 600
    flat = {c: np.zeros(n) for c in ("i_cmd_A", "i_meas_A", "hall_V", "torque_Nm", "q_enc_rad", "motor_rpm")}
    flat["t_s"] = np.arange(n) * 1e-3
    flat["i_cmd_A"][100:] = 0.01  # tiny steps never saturate the amplifier
    flat["i_meas_A"][101:] = 0.01
    with pytest.raises(InputError) as exc:
        fit_actuator(flat, RigSpec(24.0, 500.0, 4.0, 0.01))
    assert "saturat" in exc.value.allowed


def test_a_datasheet_current_monitor_is_seen_and_flagged(monkeypatch):
    """The config's default current monitor has datasheet-style noise, offset and a 12-bit ADC
    (physics.sensors, issue 21): the readings carry them. Fed to the field stage as they are (the
    mutant of `actuator_fit.field_current`), the noise is an input error that pushes the Bouc-Wen
    beta onto its bound, flagged not identifiable; the round trip above, which drives the field stage
    with the coil model's current corrected by the averaged measurement, recovers the parameters."""
    from mract.physics.sensors import CURRENT_MONITOR_DATASHEET as DS
    from mract.sysid import actuator_fit
    from mract.sysid.actuator_fit import virtual_bench_log
    from mract.sysid.bench import VirtualBench

    base = config.load("mra-150")
    assert {k: getattr(base.sensors, k) for k in DS} == DS  # the defaults
    rec = VirtualBench(base).run(0.5, 1.0, seed=3).channel("i0_meas_A")[200:]
    lsb = 2 * DS["current_adc_range_A"] / (2 ** DS["current_adc_bits"] - 1)
    assert np.allclose((rec + DS["current_adc_range_A"]) / lsb, np.round((rec + DS["current_adc_range_A"]) / lsb))
    assert np.std(rec) == pytest.approx(DS["current_noise_A"], rel=0.3)
    assert np.mean(rec) == pytest.approx(1.0 + DS["current_offset_A"], abs=2e-3)
    ideal = base.replace(**{"sensors.current_noise_A": 0.0, "sensors.current_offset_A": 0.0,
                            "sensors.current_adc_bits": 0})
    rec = VirtualBench(ideal).run(0.5, 1.0, seed=3).channel("i0_meas_A")[200:]
    assert np.ptp(rec) < 1e-4 and len(np.unique(rec)) > 50  # the ideal monitor: the settling coil itself

    monkeypatch.setattr(actuator_fit, "field_current", lambda i_meas, i_hat, dt, noise: i_meas)
    fit = fit_actuator(virtual_bench_log(base.replace(**HIDDEN), seed=7), RigSpec.from_actuator(base)).to_dict()
    assert fit["params"]["resistance_ohm"] != pytest.approx(3.4, rel=1e-6)
    assert "bw_beta" in fit["not_identifiable"] and any(w.startswith("not identifiable: bw_beta") for w in fit["warnings"])
    assert max(fit["nrmse_validation"].values()) < 0.02