"""Torque controllers on the virtual benches: short runs, assertions on real behaviour."""

import numpy as np
import pytest

from mract import config
from mract.control.torque import CONTROLLERS, make_controller, run_tracking
from mract.errors import InputError
from mract.sim.layout import M_TORQUE
from mract.sim.plant import static_torque
from mract.sim.signals import parse_reference
from mract.sysid.bench import identify_bench


@pytest.fixture(scope="module")
def mra():
    act = config.load("mra-150")
    return act, identify_bench(act, arx_current=(0.4, 0.3))


def test_registry_names():
    assert set(CONTROLLERS) == {"sensor-pid", "hall-pid", "model-reference-ff", "mract", "c-fixed"}


def test_identified_static_map_close_to_plant(mra):
    act, m = mra
    # identified from the torque sensor only; the plant's static map is used here just to check it
    for i in (0.3, 0.6, 1.2):
        assert m.torque_of_current(i) == pytest.approx(float(static_torque(act, i)), rel=0.03, abs=0.3)
    assert m.eddy_lag_s == pytest.approx(act.field.eddy_time_constant_s, rel=0.1)
    assert m.coil_tau_s == pytest.approx(act.coil.inductance_H / act.coil.resistance_ohm, rel=0.02)


def test_identified_creep_close_to_plant(mra):
    """The long current step finds the slow field part; a bench without one identifies none."""
    act, m = mra
    assert act.field.creep_fraction > 0  # mra-150 is calibrated with creep
    assert m.creep_fraction == pytest.approx(act.field.creep_fraction, rel=0.1)
    assert m.creep_tau_s == pytest.approx(act.field.creep_time_constant_s, rel=0.1)
    plain = identify_bench(act.replace(**{"field.creep_fraction": 0.0}), hall=False)
    assert plain.creep_fraction == 0.0 and plain.creep_tau_s == 0.0


def test_model_reference_ff_compensates_creep(mra):
    """Paper B Fig. 7: with the identified slow part in the model the current creeps down and the torque
    holds; the same controller without it holds the current and the torque creeps up with the field."""
    act, m = mra
    ref = parse_reference("step:amp=40,t0=0.5")
    out = {}
    for creep_model in (True, False):
        res, _ = run_tracking(act, m, "model-reference-ff", ref, 20.0, creep_model=creep_model)
        t, i = res.t_tick, res.i_cmd[:, 0]
        e = res.meas[:, M_TORQUE] - ref(t)
        win = lambda a, b, x: float(np.mean(x[(t >= a) & (t < b)]))
        out[creep_model] = (win(1.9, 2.1, i) - win(19.0, 20.0, i), win(1.9, 2.1, e), win(19.0, 20.0, e))
    creep_i, e2, e20 = out[True]
    assert creep_i > 0.03  # A: the current creeps down by ~7 % of its 0.59 A
    assert abs(e20 - e2) < 0.1  # N m: the torque does not drift
    creep_i, e2, e20 = out[False]
    assert abs(creep_i) < 1e-6  # without the slow part the current is flat once the fast lag has settled
    assert e20 - e2 > 2.0  # and the torque creeps up by several N m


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
