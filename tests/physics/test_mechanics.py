import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mract.physics import mechanics
from mract.sim.loop import RPM, simulate
from mract.sim.plant import viscous_coefficient, yield_coefficient


def test_always_slipping_joint_matches_analytic_exponential(joint):
    """One clutch always slipping forward: J v' = T_m + k_b (q_in - v) - k_d v + T_ext is linear."""
    act = joint.replace(**{"clutch.count": 1, "motor.speed_rpm": 1000.0})
    t_ext = -3.0
    res = simulate(act, 2.0, currents=(0.0, 0.0), t_ext=lambda t: np.full_like(t, t_ext), qd0=0.5, log_every=1)
    kb = viscous_coefficient(act)
    t_m = yield_coefficient(act) * 144.2 + act.clutch.drag_torque_Nm  # off-state stress of the fit, no current
    qin = act.motor.beta * 1000.0 * RPM
    j, kd = act.mechanics.inertia_kg_m2, act.mechanics.damping_Nm_s_per_rad
    d = kd + kb
    v_inf = (t_m + kb * qin + t_ext) / d
    t = res.log["t_s"]
    v_exact = v_inf + (0.5 - v_inf) * np.exp(-d * t / j)
    q_exact = v_inf * t + (0.5 - v_inf) * j / d * (1 - np.exp(-d * t / j))
    assert np.all(res.log["c0_mode"] == 1.0)
    np.testing.assert_allclose(res.log["qd_rad_s"], v_exact, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res.log["q_rad"], q_exact, rtol=0, atol=1e-9)


def test_torque_reverses_exactly_at_input_speed(joint):
    """A push through q' = q_in: the clutch goes active -> stuck/braking at the crossing itself."""
    act = joint.replace(**{"clutch.count": 1})
    res = simulate(act, 1.0, currents=(0.1, 0.0), t_ext=lambda t: 40.0 * (t > 0.1), log_every=1)
    qin = act.motor.beta * act.motor.speed_rpm * RPM
    qd, tc = res.log["qd_rad_s"], res.log["c0_t_c_Nm"]
    above = np.nonzero(qd > qin + 1e-12)[0]
    assert above.size, "the push must take the joint past the input speed"
    first = above[0]
    assert tc[first] < 0 < tc[first - 2]  # braking the step it is past q_in, active before
    assert np.all(tc[qd < qin - 1e-12] > 0) and np.all(tc[qd > qin + 1e-12] < 0)


def test_imposed_ramp_switches_sign_at_input_speed(joint):
    act = joint.replace(**{"clutch.count": 1, "mechanics.mode": "prescribed"})
    qin = act.motor.beta * act.motor.speed_rpm * RPM
    motion = lambda t: (0.5 * t**2 * 0.5, 0.5 * t)  # speed ramps 0 -> 0.5 rad/s
    res = simulate(act, 1.0, currents=(0.2, 0.0), motion=motion, log_every=1)
    qd, tc = res.log["qd_rad_s"], res.log["c0_t_c_Nm"]
    assert np.all(tc[qd < qin] > 0) and np.all(tc[qd > qin] < 0)


def _random_pair_run(act, seed, duration=1.5):
    rng = np.random.default_rng(seed)
    n_seg = 6
    edges = np.sort(rng.uniform(0, duration, n_seg - 1))
    i_levels = rng.uniform(0.0, 0.4, (n_seg, 2))
    d_levels = rng.uniform(-40, 40, n_seg)
    seg = lambda t: np.searchsorted(edges, t)
    currents = lambda t: i_levels[seg(t)]
    t_ext = lambda t: d_levels[seg(t)]
    qd0 = rng.uniform(-1.0, 1.0)
    return simulate(act, duration, currents=currents, t_ext=t_ext, qd0=qd0, log_every=1), qd0


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000))
def test_pair_is_passive_in_each_slip_frame(joint, seed):
    res, _ = _random_pair_run(joint, seed)
    qd, qin = res.log["qd_rad_s"], res.log["qin_rad_s"]
    for k, sign in ((0, 1.0), (1, -1.0)):
        power = res.log[f"c{k}_t_c_Nm"] * (sign * qin - qd)
        assert power.min() >= -1e-9


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000))
def test_prop1_velocity_bound_holds(joint, seed):
    res, qd0 = _random_pair_run(joint, seed)
    kb = viscous_coefficient(joint)
    log = res.log
    excess = np.abs(log["t_ext_Nm"]) - log["c0_t_m_Nm"] - log["c1_t_m_Nm"]
    t = np.concatenate([[0.0], log["t_s"]])
    bound = mechanics.velocity_bound(qd0, t, float(log["qin_rad_s"][0]), kb, joint.mechanics.damping_Nm_s_per_rad,
                                     joint.mechanics.inertia_kg_m2, np.concatenate([[excess[0]], excess]))[1:]
    assert np.max(np.abs(log["qd_rad_s"]) - bound) <= 1e-9


def test_motor_limit_of_paper_c():
    # 10 mJ, J = 1.824 kg m^2, beta = 0.02 -> ~50 rpm (paper C section 5.2)
    w = mechanics.motor_speed_limit(0.010, 1.824, 0.02)
    assert w / RPM == pytest.approx(50.0, abs=0.5)


def test_step_size_convergence_with_gravity(joint):
    """g(q) is held over a plant step, so the error is first order in dt: halving dt halves it."""
    base = joint.replace(**{"mechanics.gravity_torque_Nm": 8.0, "clutch.count": 1, "motor.speed_rpm": 2000.0})
    finals = {}
    for rate in (10_000.0, 20_000.0, 40_000.0, 320_000.0):
        act = base.replace(**{"sim.plant_rate_Hz": rate})
        res = simulate(act, 1.0, currents=(0.05, 0.0), q0=1.0)
        finals[rate] = res.log["q_rad"][-1]
    e1, e2, e3 = (abs(finals[r] - finals[320_000.0]) for r in (10_000.0, 20_000.0, 40_000.0))
    assert e1 > e2 > e3
    assert 1.6 < e1 / e2 < 2.4 and 1.6 < e2 / e3 < 2.4
