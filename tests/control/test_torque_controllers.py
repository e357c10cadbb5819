"""Torque controllers on the virtual benches: short runs, assertions on real behaviour."""

import numpy as np
import pytest

from mract import config
from mract.control.estimators import identify_bench
from mract.control.torque import CONTROLLERS, make_controller, run_tracking
from mract.errors import InputError
from mract.sim.plant import static_torque
from mract.sysid.signals import parse_reference


@pytest.fixture(scope="module")
def mra():
    act = config.load("mra-150")
    return act, identify_bench(act, arx_current=(0.4, 0.3))


def test_registry_names():
    assert set(CONTROLLERS) == {"sensor-pid", "hall-pid", "model-reference-ff", "mract"}


def test_identified_static_map_close_to_plant(mra):
    act, m = mra
    # identified from the torque sensor only; the plant's static map is used here just to check it
    for i in (0.3, 0.6, 1.2):
        assert m.torque_of_current(i) == pytest.approx(float(static_torque(act, i)), rel=0.03, abs=0.3)
    assert m.hall_lag_s == pytest.approx(act.field.eddy_time_constant_s, rel=0.1)
    assert m.coil_tau_s == pytest.approx(act.coil.inductance_H / act.coil.resistance_ohm, rel=0.02)


def test_model_reference_ff_is_open_loop(mra):
    """Paper B Fig. 5: the current depends on the model only, never on the sensors."""
    act, m = mra
    ref = parse_reference("step:amp=20,t0=0.1")
    c = make_controller("model-reference-ff", m, ref, act.motor.speed_rpm)
    c.reset()
    meas_a = np.zeros(7)
    meas_b = np.full(7, 5.0)
    c2 = make_controller("model-reference-ff", m, ref, act.motor.speed_rpm)
    c2.reset()
    for k in range(500):
        assert c.step(k * 1e-3, meas_a) == c2.step(k * 1e-3, meas_b)


def test_every_controller_tracks_and_respects_limits(mra):
    act, m = mra
    ref = parse_reference("sine:amp=2,offset=20,freq=1")
    for name in CONTROLLERS:
        res, met = run_tracking(act, m, name, ref, 2.0, skip_s=1.0)
        assert met["rmse_Nm"] < 1.0, name
        assert met["max_current_A"] <= act.coil.current_limit_A + 1e-9
        assert met["max_coil_voltage_V"] <= act.coil.supply_voltage_V + 1e-9


def test_mract_beats_paper_b_at_5hz(mra):
    act, m = mra
    ref = parse_reference("sine:amp=4,offset=20,freq=5")
    ff = run_tracking(act, m, "model-reference-ff", ref, 1.6, skip_s=1.0)[1]["rmse_Nm"]
    ours = run_tracking(act, m, "mract", ref, 1.6, skip_s=1.0)[1]["rmse_Nm"]
    assert ours < 0.2 * ff


def test_bad_controller_name(mra):
    act, m = mra
    with pytest.raises(InputError):
        make_controller("nope", m, parse_reference("step"), 0.0)
    models_no_hall = identify_bench(act.replace(**{"sensors.hall_gain_V_per_T": 0.0}), hall=False)
    with pytest.raises(InputError):
        make_controller("mract", models_no_hall, parse_reference("step"), 0.0)
