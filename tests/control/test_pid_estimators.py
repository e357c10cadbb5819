"""PID, estimators, thermal limit and allocation: closed forms and behaviour on small data."""

import math

import numpy as np
import pytest

from mract.control.estimators import ArxEstimator, CurrentModelEstimator
from mract.control.pid import PID
from mract.control.thermal_limit import ThermalCurrentLimit
from mract.control.torque import AntagonisticAllocator, SafetyLayer, sine_response
from mract.errors import InputError
from mract.sysid.arx import ArxModel
from mract.sysid.bench import SweepData, fit_creep_tail
from mract.sysid.models import BinghamHallEstimator, MonotoneMap, StaticHallEstimator


def test_pid_proportional_integral_and_limits():
    pid = PID(2.0, 10.0, 0.0, 0.01, u_min=-1.0, u_max=1.0)
    assert pid.step(0.1, 0.0) == pytest.approx(2.0 * 0.1 + 10.0 * 0.01 * 0.1)
    for _ in range(1000):
        u = pid.step(5.0, 0.0)
    assert u == 1.0
    # anti-windup: the integrator never holds more than the limit, so it recovers at once
    assert pid.integral <= 1.0 + 1e-12
    u = pid.step(-5.0, 0.0)
    assert u < 1.0


def test_pid_derivative_filter_on_measurement():
    pid = PID(0.0, 0.0, 1.0, 0.001, tf=0.01)
    pid.step(0.0, 0.0)
    u1 = pid.step(0.0, 1.0)  # measurement jumps by 1: D = -Kd/(Tf+dt)
    assert u1 == pytest.approx(-1.0 / 0.011)
    u2 = pid.step(0.0, 1.0)
    assert u2 == pytest.approx(u1 * 0.01 / 0.011)
    assert pid.step(5.0, 1.0) == pytest.approx(u2 * 0.01 / 0.011)  # reference step: no kick


def test_pid_rejects_bad_input():
    with pytest.raises(InputError):
        PID(-1.0, 0.0, 0.0, 0.001)
    with pytest.raises(InputError):
        PID(1.0, 0.0, 0.0, 0.0)
    with pytest.raises(InputError):
        PID(1.0, 0.0, 0.0, 0.001, u_min=1.0, u_max=0.0)


def test_monotone_map_inverse_and_extrapolation():
    x = np.linspace(0, 2, 11)
    m = MonotoneMap(x, x ** 2 + x)
    for v in (0.05, 0.7, 1.93):
        assert m.inverse(m(v)) == pytest.approx(v)
    assert m(3.0) > m(2.0)  # linear beyond the end
    assert np.allclose(m.evaluate([0.3, 2.5]), [m(0.3), m(2.5)])
    with pytest.raises(InputError):
        MonotoneMap([1.0], [1.0])


def test_static_hall_least_squares_and_bingham_fit():
    v0 = 0.5
    v = v0 + np.linspace(0.0, 1.6, 40)
    est = StaticHallEstimator.fit(v, 3.0 * (v - v0), v0)
    assert est.k_Nm_per_V == pytest.approx(3.0)
    # a torque that follows the fluid curve exactly is recovered by the Bingham fit
    b = 0.5 * (v - v0)
    tau = (((52.962 * b - 176.51) * b + 158.79) * b + 13.708) * b + 0.1442
    bing = BinghamHallEstimator.fit(v, 0.2 * tau + 0.05, v0)
    assert bing.s_T_per_V == pytest.approx(0.5, rel=1e-3)
    assert bing(v[20]) == pytest.approx(0.2 * tau[20] + 0.05, rel=1e-4)


def test_arx_estimator_matches_offline_free_run():
    model = ArxModel((-1.2, 0.4), (0.1, 0.1), nk=1, dt=0.002)
    u = np.sin(np.arange(300) * 0.05) + 1.0
    offline = model.simulate(u)
    est = ArxEstimator(model)
    est.reset(0.0, 0.0)
    online = [est.step(x) for x in u]
    # online y(t) uses u(t-1): sample k of the online run equals the offline sample k
    assert np.allclose(online, offline, atol=1e-12)


def test_current_model_first_order_lag():
    m = CurrentModelEstimator(MonotoneMap([0, 1], [0, 10]), 0.05, 0.001)
    m.reset(0.0)
    for _ in range(50):
        y = m.step(1.0)
    assert y == pytest.approx(10 * (1 - math.exp(-1.0)), rel=1e-9)


def test_current_model_with_creep_closed_form():
    """x = (1 - f)(1 - e^(-t/tau_m)) + f (1 - e^(-t/tau_c)) after a unit current step from rest."""
    f, tm, tc, dt = 0.1, 0.025, 10.0, 0.001
    m = CurrentModelEstimator(MonotoneMap([0, 1], [0, 10]), tm, dt, creep_fraction=f, creep_tau_s=tc)
    m.reset(0.0)
    y = [m.step(1.0) for _ in range(30000)]
    for n in (100, 2000, 30000):
        t = n * dt
        x = (1 - f) * (1 - math.exp(-t / tm)) + f * (1 - math.exp(-t / tc))
        assert y[n - 1] == pytest.approx(10 * x, rel=1e-9)
    # no creep time constant: the plain lag model, whatever the fraction says
    plain = CurrentModelEstimator(MonotoneMap([0, 1], [0, 10]), tm, dt, creep_fraction=0.2, creep_tau_s=0.0)
    plain.reset(0.0)
    assert [plain.step(1.0) for _ in range(3)][-1] == pytest.approx(10 * (1 - math.exp(-3 * dt / tm)))
    with pytest.raises(InputError):
        CurrentModelEstimator(MonotoneMap([0, 1], [0, 10]), tm, dt, creep_fraction=1.0, creep_tau_s=1.0)


def test_fit_creep_tail_recovers_fraction_and_time_constant():
    t = np.linspace(0.5, 120.0, 2400)
    x = 0.7 * (1.0 - 0.08 * np.exp(-t / 12.0)) + np.random.default_rng(0).normal(0, 1e-4, t.size)
    x_inf, amp, tau, rms = fit_creep_tail(t, x, 1.0, 240.0)
    assert x_inf == pytest.approx(0.7, rel=1e-3)
    assert amp / x_inf == pytest.approx(0.08, rel=0.01)
    assert tau == pytest.approx(12.0, rel=0.01)
    assert rms < 2e-4


def test_sweep_equivalent_current():
    """The model's field over a staircase: f = 0 gives the measured current; with creep the rising
    levels lag below the current (x_s has not caught up), and a falling level sits above the rising
    level of the same current (the creep looks like a wider loop on a staircase)."""
    dt, hold = 0.001, 1.0
    levels = np.r_[0.0, 0.5, 1.0, 0.5, 0.0]
    k = np.repeat(np.arange(levels.size), int(hold / dt))
    i = levels[k]
    settled = np.tile(np.arange(int(hold / dt)) * dt >= 0.6 * hold, levels.size)
    sw = SweepData(levels, levels.copy(), np.zeros(5), np.zeros(5), np.array([1, 1, 1, 0, 0], bool), i, k, settled, dt)
    assert np.array_equal(sw.equivalent_current(0.0, 0.0), levels)
    x = sw.equivalent_current(0.1, 5.0)
    assert x[1] < 0.5 and x[2] < 1.0 and x[3] > x[1] and x[4] > 0.0
    # level 1 by hand: x_s(t) = 0.5 (1 - e^(-t/5)) over its settled part, x = 0.9 i + 0.1 x_s
    tt = (np.arange(int(hold / dt)) + 1) * dt
    xs = 0.5 * (1 - np.exp(-tt / 5.0))
    assert x[1] == pytest.approx(float(np.mean((0.9 * 0.5 + 0.1 * xs)[tt > 0.6 * hold])), rel=1e-3)


def test_monotone_map_vectorized_inverse():
    m = MonotoneMap(np.linspace(0, 2, 11), np.linspace(0, 2, 11) ** 2 + np.linspace(0, 2, 11))
    w = np.array([-0.5, 0.1, 1.7, 5.9, 9.0])
    assert np.allclose(m.inverse_evaluate(w), [m.inverse(v) for v in w])


def test_sine_response():
    t = np.linspace(0, 2, 2001)
    a, ph = sine_response(t, 5 + 2 * np.sin(2 * np.pi * 3 * t + 0.3), 3.0)
    assert a == pytest.approx(2.0) and ph == pytest.approx(0.3)


def test_thermal_limit_steady_and_transient():
    th = ThermalCurrentLimit(r_th_K_per_W=2.0, c_th_J_per_K=50.0, r20_ohm=3.0, t_max_C=130.0, t_amb_C=25.0)
    i_ss = th.steady_current()
    assert i_ss ** 2 * th.resistance(130.0) * 2.0 == pytest.approx(105.0)
    assert th.allowed_current() > i_ss  # cold coil: transient headroom
    for _ in range(20000):  # 2000 s at the steady current: settles at T_max from below
        th.step(i_ss, 0.1)
    assert th.temp_C == pytest.approx(130.0, abs=0.5)
    assert th.allowed_current() == pytest.approx(i_ss, rel=0.02)
    assert th.limit(-10.0) == pytest.approx(-th.allowed_current())
    with pytest.raises(InputError):
        ThermalCurrentLimit(r_th_K_per_W=0.0, c_th_J_per_K=1.0, r20_ohm=1.0)


def test_allocation_and_safety_layer():
    alloc = AntagonisticAllocator(75.0, bias_a=0.02, deadband_nm=0.5, i_max_a=0.2)
    assert alloc(0.2) == pytest.approx((0.02, 0.02))
    assert alloc(8.0) == pytest.approx((0.02 + 7.5 / 75.0, 0.02))
    assert alloc(-100.0) == pytest.approx((0.02, 0.2))

    class Const:
        def step(self, t, meas):
            return 50.0, -50.0, 900.0

    th = [ThermalCurrentLimit(2.0, 50.0, 3.0), ThermalCurrentLimit(2.0, 50.0, 3.0)]
    safe = SafetyLayer(Const(), max_motor_rpm=50.0, thermal=th, dt=0.001)
    safe.reset()
    i0, i1, rpm = safe.step(0.0, None)
    assert rpm == 50.0 and 0 < i0 < 50.0 and i1 == pytest.approx(-i0)
