"""Identification from sensor logs only, the tuning rule's margins, `mract tune` and the torque floor."""

import json
import math
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from mract import config
from mract.control import tuning
from mract.control.cli import controller_options, load_controller_config, to_toml, tune_document
from mract.control.torque import run_tracking
from mract.errors import InputError
from mract.sim.loop import simulate
from mract.sysid.bench import (
    SensorLog,
    VirtualBench,
    fit_coil,
    fit_current_lag,
    fit_two_lags,
    identify_bench,
    identify_coil,
    identify_lags,
    static_sweep,
)


@pytest.fixture(scope="module")
def mra_models():
    act = config.load("mra-150")
    return act, identify_bench(act, arx=False)


def test_estimators_reject_anything_but_a_recorded_log():
    """The plant's internal log (noise-free, 10 kHz, with the true coil voltage) never reaches a fit."""
    act = config.load("mra-150")
    res = simulate(act, 0.2, currents=(1.0, 0.0), log_every=1)
    for bad in (res, res.log, {"t_s": res.t_tick, "meas": res.meas}):
        with pytest.raises(InputError, match="SensorLog"):
            fit_coil(bad, 24.0)
        with pytest.raises(InputError, match="SensorLog"):
            fit_two_lags(bad, 1, 0.1)
        with pytest.raises(InputError, match="SensorLog"):
            fit_current_lag(bad, 0.1)
    # a bench returns sensor channels only: no plant log, no true state
    log = VirtualBench(act).run(0.1, 0.5)
    assert isinstance(log, SensorLog) and not hasattr(log, "log")


def test_coil_from_the_current_monitor_on_the_rail():
    """R and L/R from the current monitor at the control rate (the plant's values only check them)."""
    for name in ("mra-150", "dasa-hall"):
        act = config.load(name)
        coil = identify_coil(act, seed=3)
        assert coil.resistance_ohm == pytest.approx(act.coil.resistance_ohm, rel=0.03)
        assert coil.tau_s == pytest.approx(act.coil.inductance_H / act.coil.resistance_ohm, rel=0.03)


def test_eddy_and_hall_sensor_lags_separated():
    """With a 20 Hz Hall sensor the fit finds both lags and does not mistake one for the other."""
    act = config.load("mra-150").replace(**{"sensors.hall_bandwidth_Hz": 20.0})
    bench = VirtualBench(act)
    sweep = static_sweep(bench, levels=11, hold_s=0.4, seed=2)
    lags = identify_lags(bench, 0.4, 0.9, sweep, has_hall=True, seed=4)
    assert lags["eddy_lag_s"] == pytest.approx(act.field.eddy_time_constant_s, rel=0.1)
    assert lags["hall_sensor_lag_s"] == pytest.approx(1.0 / (2 * math.pi * 20.0), rel=0.2)


def test_margins_of_known_loops():
    w = np.logspace(-1, 3, 4000)
    pm, gm, wc = tuning.margins(w, 10.0 / (1j * w))  # an integrator: PM 90 deg, no phase crossover
    assert pm == pytest.approx(90.0, abs=0.1) and gm == math.inf and wc == pytest.approx(10.0, rel=1e-3)
    # k / (s + 1)^3: phase -180 deg at w = sqrt(3), where |L| = k / 8, so GM = 20 log10(8 / k)
    pm, gm, _ = tuning.margins(w, 2.0 / (1j * w + 1.0) ** 3)
    assert gm == pytest.approx(20 * math.log10(4.0), abs=0.05) and 0 < pm < 90


def _python_control_margins(lm, g):
    """(PM deg, GM dB, crossover Hz) of C(z) F(z) G_zoh(z) by python-control (`control.margin`)."""
    import control as ct

    s = ct.tf("s")
    e = (1 - lm.creep_fraction) / (lm.eddy_lag_s * s + 1)
    if lm.creep_fraction > 0:
        e = e + lm.creep_fraction / (lm.creep_tau_s * s + 1)
    plant = ct.c2d(ct.minreal(lm.gain_V_per_A * e / ((lm.current_lag_s * s + 1) * (lm.hall_lag_s * s + 1)),
                              verbose=False), lm.dt, "zoh")
    z = ct.TransferFunction([1, 0], [1], lm.dt)
    a = math.exp(-lm.dt / g.hall_filter_s)
    loop = (g.kp_A_per_V + g.kp_A_per_V / g.ti_s * lm.dt * z / (z - 1)) * (1 - a) * z / (z - a) * plant
    gm, pm, _, wc = ct.margin(loop)
    return pm, 20 * math.log10(gm), wc / (2 * math.pi)


def test_python_control_sees_a_bad_loop(mra_models):
    """Negative control of the cross-check: twice the gain costs margin in both computations alike."""
    import dataclasses

    act, m = mra_models
    g = tuning.tune_mract(m)
    lm = tuning.loop_model(m, 0.125 * m.torque_ceiling_Nm)
    hot = dataclasses.replace(g, kp_A_per_V=2 * g.kp_A_per_V)
    pm, gm, _ = _python_control_margins(lm, hot)
    pm_t, gm_t, _ = tuning.evaluate(lm, hot.kp_A_per_V, hot.ti_s, hot.hall_filter_s)
    assert pm < g.phase_margin_deg - 5 and pm == pytest.approx(pm_t, abs=0.5) and gm_t <= gm <= gm_t + 2.0


def test_tuned_margins_and_voltage_budget(mra_models):
    act, m = mra_models
    g = tuning.tune_mract(m)
    assert g.phase_margin_deg >= 45.0 and g.gain_margin_db >= 6.0
    # independent re-evaluation of the loop the gains give: python-control, the plant discretised
    # exactly (zero-order hold), the controller as its own discrete transfer function
    pm, gm, wc = _python_control_margins(tuning.loop_model(m, 0.125 * m.torque_ceiling_Nm), g)
    assert pm == pytest.approx(g.phase_margin_deg, abs=0.5)
    assert wc == pytest.approx(g.crossover_hz, rel=0.01)
    # the tuner's ZOH factor G(jw) (1 - e^-jwT)/(jwT) leaves out the aliasing that the exact hold keeps;
    # near Nyquist, where the phase crosses -180 deg, that makes its gain margin 1.5 dB the lower (safe) one
    assert g.gain_margin_db <= gm <= g.gain_margin_db + 2.0
    assert g.noise_voltage_V <= tuning.NOISE_VOLTAGE_SHARE * g.voltage_headroom_V
    # a coil with 3.6x the inductance gets a lower crossover, not an amplifier on its rail
    big = identify_bench(act.replace(**{"coil.inductance_H": 0.27}), arx=False)
    assert tuning.tune_mract(big).crossover_hz < 0.8 * g.crossover_hz


def test_tune_writes_controller_toml_and_experiments_read_it(tmp_path, mra_models):
    act, _ = mra_models
    doc = tune_document(act, "mra-150")
    path = tmp_path / "controller.toml"
    path.write_text(to_toml(doc))
    parsed = tomllib.loads(path.read_text())
    assert parsed["phase_margin_deg"] >= 45.0 and parsed["gain_margin_db"] >= 6.0
    assert parsed["identified"]["coil_resistance_ohm"] == pytest.approx(3.0, rel=0.03)
    opts = controller_options("mract", load_controller_config(path))
    assert opts["gains"].kp_A_per_V == pytest.approx(doc["mract"]["kp_A_per_V"])
    bad = tmp_path / "bad.toml"
    bad.write_text(path.read_text().replace(f"kp_A_per_V = {doc['mract']['kp_A_per_V']!r}", "kp_A_per_V = -1.0"))
    with pytest.raises(InputError, match="controller.mract.kp_A_per_V"):
        load_controller_config(bad)
    with pytest.raises(InputError, match="--controller-config"):
        load_controller_config(tmp_path / "missing.toml")
    bad.write_text("phase_margin_deg = 50.0\n")
    with pytest.raises(InputError, match="gain_margin_db"):
        load_controller_config(bad)


def test_tune_cli_bad_input_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "mract.cli", "tune", "mra-150", "--torque", "1000", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "--torque" in r.stderr and "Traceback" not in r.stderr
    assert len([ln for ln in r.stderr.splitlines() if ln.strip()]) == 1


def test_zero_demand_gives_the_floor(mra_models):
    """A demand below the zero-field torque is clamped to the identified floor; the clutch gives no more."""
    act, m = mra_models
    zero = lambda t: np.zeros_like(np.asarray(t, float))  # noqa: E731
    assert 0.5 < m.torque_floor_Nm < 2.0
    for name in ("mract", "model-reference-ff", "sensor-pid"):
        res, met = run_tracking(act, m, name, zero, 0.6, skip_s=0.1)
        true = float(np.mean(res.log["t_total_Nm"][res.log["t_s"] >= 0.1]))
        assert true <= m.torque_floor_Nm + 0.05, name
        assert met["reference_clamped_fraction"] == 1.0
        assert float(np.min(res.i_cmd[:, 0])) >= -act.coil.current_limit_A - 1e-12


def test_tune_from_a_recorded_log_round_trip(tmp_path):
    """The rig path: the virtual bench's identification log written, read back and tuned on gives the
    same controller.toml; a log recorded for another program or edited is refused in one line."""
    import pandas as pd
    from typer.testing import CliRunner

    from mract.cli import app
    from mract.sysid.bench import RIG_CHANNELS

    assert "qd_true_rad_s" not in RIG_CHANNELS  # a SensorLog holds only what a rig records
    runner = CliRunner()
    log = tmp_path / "rig.csv"
    res = runner.invoke(app, ["tune", "mra-150", "--out", str(tmp_path / "a"), "--record", str(log)])
    assert res.exit_code == 0, res.output
    frame = pd.read_csv(log)
    assert "qd_true_rad_s" not in frame.columns and frame["segment"].max() >= 5
    # with the config's datasheet-style sensors: standard errors from the fits' Jacobians, and the flag
    # on what the log cannot pin down (a 2 kHz Hall sensor's 80 us lag, sampled at 1 kHz: on its bound)
    doc = tomllib.loads((tmp_path / "a" / "controller.toml").read_text())
    rel = doc["relative_standard_errors"]
    assert {"coil_resistance_ohm", "coil_tau_s", "current_lag_s", "eddy_lag_s", "creep_tau_s"} <= set(rel)
    assert 0 < rel["coil_resistance_ohm"] < 0.05 and 0 < rel["eddy_lag_s"] < 0.05
    assert "hall_sensor_lag_s" in doc["not_identifiable"] and "eddy_lag_s" not in doc["not_identifiable"]
    shown = json.loads([ln for ln in res.stdout.splitlines() if ln.startswith("{")][-1])
    assert shown["not_identifiable"] == doc["not_identifiable"]
    res = runner.invoke(app, ["tune", "mra-150", "--out", str(tmp_path / "b"), "--log", str(log)])
    assert res.exit_code == 0, res.output
    a = (tmp_path / "a" / "controller.toml").read_text().splitlines()
    b = (tmp_path / "b" / "controller.toml").read_text().splitlines()
    assert [x for x in a if not x.startswith("tuned_on")] == [x for x in b if not x.startswith("tuned_on")]
    frame.loc[frame.segment == 1, "i0_cmd_A"] += 0.01  # not the program's staircase any more
    frame.to_csv(tmp_path / "edited.csv", index=False)
    res = runner.invoke(app, ["tune", "mra-150", "--out", str(tmp_path / "c"), "--log", str(tmp_path / "edited.csv")])
    assert res.exit_code != 0 and "segment 1" in str(res.exception)
    frame.drop(columns=["hall0_V"]).to_parquet(tmp_path / "short.parquet")
    res = runner.invoke(app, ["tune", "mra-150", "--out", str(tmp_path / "d"), "--log", str(tmp_path / "short.parquet")])
    assert "hall0_V" in str(res.exception)
