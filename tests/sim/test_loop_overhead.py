"""The numpy work around the kernel in `simulate` (sim/loop.py), made cheaper without changing a bit.

draw_noise draws one standard-normal block and scales it column by column; it must stay the stream of
the three former draws (Hall 0, Hall 1, torque, each rng.normal(0, 1, n) * scale), or every seeded
run would change. The input checks use min/max instead of boolean temporaries; they must still catch
every non-finite sample and a motor speed past the limit in either direction.
"""

import math

import numpy as np
import pytest

from mract import config
from mract.errors import InputError
from mract.sim import layout as L
from mract.sim.loop import _per_tick, draw_noise, simulate


def former_noise(act, n, seed, order=(L.N_HALL0, L.N_HALL1, L.N_TORQUE)):
    """The noise as draw_noise formed it before (three draws in `order`), the reference."""
    rng = np.random.default_rng(seed)
    scale = {L.N_HALL0: act.sensors.hall_noise_V, L.N_HALL1: act.sensors.hall_noise_V,
             L.N_TORQUE: act.sensors.torque_noise_Nm}
    noise = np.zeros((n, L.N_NOISE))
    for col in order:
        noise[:, col] = rng.normal(0.0, 1.0, n) * scale[col]
    return noise


def noisy_joint():
    data = config.to_dict(config.load("antagonistic-joint"))
    data["sensors"] = {**data["sensors"], "hall_noise_V": 0.002, "torque_noise_Nm": 0.03}
    return config.from_dict(data)


@pytest.mark.parametrize("n", [1, 7, 1000, 5001])
@pytest.mark.parametrize("seed", [0, 12345])
def test_noise_is_the_former_stream_bit_for_bit(n, seed):
    act = noisy_joint()
    new = draw_noise(act, n, seed)
    assert new.flags.c_contiguous and new.shape == (n, L.N_NOISE)
    assert new.tobytes() == former_noise(act, n, seed).tobytes()


def test_noise_comparison_sees_a_changed_stream():
    """Negative control: the columns drawn in another order (torque first) are not the same noise."""
    act = noisy_joint()
    mutant = former_noise(act, 1000, 3, order=(L.N_TORQUE, L.N_HALL0, L.N_HALL1))
    assert mutant.tobytes() != draw_noise(act, 1000, 3).tobytes()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("where", [0, 17, 99])
def test_every_non_finite_sample_is_refused(bad, where):
    t = np.arange(100) * 1e-3
    values = np.ones(100)
    values[where] = bad
    with pytest.raises(InputError, match="non-finite"):
        _per_tick(lambda _t: values, t, 1, "t_ext")
    wide = np.ones((100, 2))
    wide[where, 1] = bad
    with pytest.raises(InputError, match="non-finite"):
        _per_tick(lambda _t: wide, t, 2, "currents")
    assert _per_tick(lambda _t: np.ones(100), t, 1, "t_ext").shape == (100,)  # finite: accepted


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_motor_speed_past_the_limit_either_way_is_refused(sign):
    act = config.load("antagonistic-joint")
    over = sign * act.motor.speed_limit_rpm * 1.01
    with pytest.raises(InputError, match="motor_rpm") as err:
        simulate(act, 0.01, motor_rpm=lambda t: np.where(t > 0.005, over, 0.0))
    assert f"{abs(over):g}"[:6] in str(err.value)
    simulate(act, 0.01, motor_rpm=sign * act.motor.speed_limit_rpm)  # at the limit: accepted


def test_tick_and_plant_times_are_the_former_products():
    act = config.load("antagonistic-joint")
    seen = {}

    def t_ext(t):
        seen["t"] = t
        return np.zeros_like(t)

    r = simulate(act, 0.05, t_ext=t_ext)
    m = round(act.sim.plant_rate_Hz / act.control.rate_Hz)
    dt = 1.0 / act.sim.plant_rate_Hz
    assert r.t_tick.tobytes() == (np.arange(r.t_tick.size) * dt * m).tobytes()
    assert seen["t"].tobytes() == (np.arange(r.t_tick.size * m) * dt).tobytes()
