"""Sensor models: the Hall sensor's bandwidth, quantization, and the config checks of its keys."""

import math

import numpy as np
import pytest

from mract import config
from mract.errors import InputError
from mract.physics import sensors
from mract.sim import layout as L
from mract.sim.loop import simulate


def test_low_pass_step_is_the_exact_first_order_response():
    f, dt = 40.0, 1e-4
    y = 0.0
    for _ in range(250):  # 25 ms = one time constant and a half
        y = sensors.hall_field_filter(y, 1.0, f, dt)
    assert y == pytest.approx(1.0 - math.exp(-250 * dt * 2 * math.pi * f), rel=1e-12)
    assert sensors.hall_field_filter(0.3, 1.0, 0.0, dt) == 1.0  # 0 Hz: ideal sensor


def _hall_field(res, act):
    """Field the Hall channel reports, as a controller decodes it."""
    s = act.sensors
    return sensors.hall_to_field(res.meas[:, L.M_HALL0], s.hall_gain_V_per_T, s.hall_offset_V)


@pytest.mark.parametrize("bandwidth", [0.0, 25.0])
def test_hall_reading_is_the_field_through_its_bandwidth(dasa, bandwidth):
    act = dasa.replace(**{"sensors.hall_noise_V": 0.0, "sensors.hall_bandwidth_Hz": bandwidth})
    res = simulate(act, 0.3, currents=lambda t: np.column_stack([1.5 * (t >= 0.05), 0 * t]), log_every=1)
    b = res.log["c0_B_T"]
    decay = math.exp(-res.dt * 2 * math.pi * bandwidth) if bandwidth > 0 else 0.0
    b_h = np.zeros_like(b)  # the filter, stepped after each plant step's field update
    prev = 0.0
    for i, x in enumerate(b):
        prev = x + (prev - x) * decay
        b_h[i] = prev
    m = round(res.dt_ctrl / res.dt)
    seen = np.concatenate([[0.0], b_h[m - 1::m][:-1]])  # tick n reads the state after n * m steps
    lsb = act.sensors.hall_adc_range_V / (2**act.sensors.hall_adc_bits - 1) / act.sensors.hall_gain_V_per_T
    assert np.max(np.abs(_hall_field(res, act) - seen)) <= 0.5 * lsb + 1e-12
    if bandwidth > 0:  # and it visibly lags the field: 6.4 ms time constant
        assert np.max(np.abs(seen - np.concatenate([[0.0], b[m - 1::m][:-1]]))) > 50 * lsb


def test_absent_sensor_keys_take_the_datasheet_style_defaults(dasa):
    """dasa-hall states no Hall bandwidth and no current monitor: it gets the defaults (issue 21), which
    the plant runs (the ideal sensor, 0 Hz, reads differently: the negative control)."""
    assert dasa.sensors.hall_bandwidth_Hz == 2000.0
    assert {k: getattr(dasa.sensors, k) for k in sensors.CURRENT_MONITOR_DATASHEET} == sensors.CURRENT_MONITOR_DATASHEET
    a = simulate(dasa, 0.1, currents=(1.0, 0.0))
    b = simulate(dasa.replace(**{"sensors.hall_bandwidth_Hz": 2000.0}), 0.1, currents=(1.0, 0.0))
    ideal = simulate(dasa.replace(**{"sensors.hall_bandwidth_Hz": 0.0}), 0.1, currents=(1.0, 0.0))
    assert np.array_equal(a.meas, b.meas) and not np.array_equal(a.meas[:, L.M_HALL0], ideal.meas[:, L.M_HALL0])


@pytest.mark.parametrize("value,allowed", [(-5.0, ">= 0"), ("fast", "a number"), (2e6, "<= 1e+06"),
                                           (math.inf, "a finite number")])
def test_bad_hall_bandwidth_is_an_input_error(value, allowed):
    data = config.to_dict(config.load("dasa-hall"))
    data["sensors"]["hall_bandwidth_Hz"] = value
    with pytest.raises(InputError) as err:
        config.from_dict(data)
    assert err.value.field == "sensors.hall_bandwidth_Hz"
    assert allowed in err.value.allowed
