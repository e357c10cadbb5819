"""The compiled kernel and the readable reference implement the same plant step."""

import math

import numpy as np
import pytest

from mract.sim.loop import RPM, simulate
from mract.sim.reference import ReferencePlant


def run_both(act, duration, currents, rpm, t_ext=None, motion=None, qd0=0.0):
    res = simulate(act, duration, currents=currents, motor_rpm=rpm, t_ext=t_ext, motion=motion, qd0=qd0, log_every=1)
    ref = ReferencePlant(act, qd=qd0, motor_speed=float(res.motor_rpm[0]) * RPM)
    m = round(res.dt_ctrl / res.dt)
    n = len(res.log["t_s"])
    t_plant = np.arange(n) * res.dt
    text = np.zeros(n) if t_ext is None else t_ext(t_plant)
    q_imp, v_imp = motion(t_plant) if motion is not None else (np.zeros(n), np.zeros(n))
    if motion is not None:
        ref.q, ref.qd = q_imp[0], v_imp[0]
    rows = []
    for s in range(n):
        tick = s // m
        total = ref.step(res.i_cmd[tick], res.motor_rpm[tick] * RPM, text[s], q_imp[s], v_imp[s])
        ch = ref.channels[0]
        rows.append((ref.q, ref.qd, total, ch.i, ch.b, ch.tau, ch.t_m, ch.torque, ch.mode))
    rows = np.array(rows)
    log = res.log
    kern = np.column_stack([log["q_rad"], log["qd_rad_s"], log["t_total_Nm"], log["c0_i_A"], log["c0_B_T"],
                            log["c0_tau_y_Pa"], log["c0_t_m_Nm"], log["c0_t_c_Nm"], log["c0_mode"]])
    return kern, rows


def assert_same(kern, rows):
    scale = np.maximum(1.0, np.max(np.abs(rows), axis=0))
    err = np.max(np.abs(kern - rows), axis=0) / scale
    assert np.all(err < 1e-9), err


def test_antagonistic_joint_with_disturbance_and_switching(joint):
    currents = lambda t: np.column_stack([0.2 + 0.1 * np.sin(7 * t), 0.05 + 0.05 * (t > 0.3)])
    rpm = lambda t: 50.0 * np.sign(np.sin(3 * t) + 0.2)
    t_ext = lambda t: 25.0 * np.sin(5 * t) * (t > 0.1)
    assert_same(*run_both(joint, 0.8, currents, rpm, t_ext))


def test_joint_with_gravity_and_stopped_motor(joint):
    act = joint.replace(**{"mechanics.gravity_torque_Nm": 3.0, "motor.speed_rpm": 0.0})
    assert_same(*run_both(act, 0.5, (0.1, 0.1), 0.0, lambda t: 12.0 * (t > 0.2), qd0=0.3))


@pytest.mark.parametrize("hysteresis", ["bouc-wen", "preisach", "none"])
def test_locked_bench_field_chain(mra, hysteresis):
    act = mra.replace(**{"field.hysteresis": hysteresis})
    currents = lambda t: np.column_stack([1.0 + 0.9 * np.sin(2 * math.pi * 5 * t), np.zeros_like(t)])
    assert_same(*run_both(act, 0.4, currents, 300.0))


def test_locked_bench_with_field_creep(mra):
    act = mra.replace(**{"field.creep_fraction": 0.1, "field.creep_time_constant_s": 0.2})
    currents = lambda t: np.column_stack([1.0 + 0.9 * (t > 0.1), np.zeros_like(t)])
    assert_same(*run_both(act, 0.5, currents, 300.0))


def test_imposed_motion_with_backlash(joint):
    act = joint.replace(**{"clutch.count": 1, "mechanics.mode": "prescribed", "mechanics.backlash_rad": 0.004})
    w = 2.0
    amp = math.radians(20.0)
    motion = lambda t: (amp * np.sin(w * t), amp * w * np.cos(w * t))
    assert_same(*run_both(act, 1.5, (0.2, 0.0), 50.0, motion=motion))
