"""Paper C's chain in fixed point: validation, full-range safety, vector coverage, and the float
twin (control.paper_c_chain) against the compiled velocity controller it mirrors."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mract.fx import oracle as fx
from mract.fx.vectors import read

VECTORS = Path(__file__).resolve().parents[2] / "vectors"
NAMES = [f.name for f in dataclasses.fields(fx.PaperCParams)]
COEFS = [n for n in NAMES if n + "_f" in NAMES]


def base():
    return fx.PaperCParams(**read(VECTORS / "paper-c.txt").cases[0].params)


@pytest.mark.parametrize("change, code", [
    ({"enc_k": 0}, fx.E_RANGE), ({"kp": fx.M18 + 1}, fx.E_RANGE), ({"ki_f": 31}, fx.E_FORMAT),
    ({"a_vel": -1}, fx.E_RANGE), ({"int_lim": -1}, fx.E_RANGE), ({"i_max": 0}, fx.E_RANGE),
    ({"bias": 3277}, fx.E_LIMITS), ({"v_sup": 0}, fx.E_RANGE), ({"lambda_max": 0}, fx.E_RANGE),
    ({"inv_vsup": 0}, fx.E_RANGE), ({"motor_max": -5}, fx.E_RANGE)])
def test_bad_blocks_are_rejected_with_their_code(change, code):
    p = dataclasses.replace(base(), **change)
    assert fx.validate_paper_c(p)[0] == code
    with pytest.raises(fx.FxError):
        fx.PaperCFx(p)


@st.composite
def blocks(draw):
    v = {}
    for n in COEFS:
        v[n] = draw(st.integers(1, fx.M18))
        v[n + "_f"] = draw(st.integers(0, 30))
    i_max = draw(st.integers(2, fx.M18))
    big = (1 << 31) - 1
    v.update(a_vel=draw(st.integers(0, fx.M18)), int_lim=draw(st.integers(0, big)), bias=draw(st.integers(0, i_max - 1)),
             deadband=draw(st.integers(0, big)), i_max=i_max, v_sup=draw(st.integers(1, big)),
             motor_max=draw(st.integers(0, big)), lambda_max=draw(st.integers(1, big)))
    return fx.PaperCParams(**{n: v[n] for n in NAMES})


s32 = st.integers(-(1 << 31), (1 << 31) - 1)


@settings(max_examples=120, deadline=None)
@given(blocks(), st.lists(st.tuples(s32, s32, s32, s32, s32), min_size=1, max_size=30))
def test_full_range_never_overflows(p, inputs):
    c = fx.PaperCFx(p)
    for ins in inputs:
        vel, torque, i0, i1, d0, d1, motor, e_k, over, integ, ci0, ci1 = c.row(*ins)
        assert all(-(1 << 31) <= x < (1 << 31) for x in (vel, torque, e_k, integ, ci0, ci1))
        assert {i0, i1} <= set(range(p.bias, p.i_max + 1)) and min(i0, i1) == p.bias
        assert -16384 <= d0 <= 16384 and -16384 <= d1 <= 16384
        assert abs(motor) <= p.motor_max and abs(ci0) <= p.v_sup and abs(integ) <= p.int_lim
        assert over == int(e_k > p.lambda_max)


def test_vectors_cover_limits_braking_and_energy():
    vf = read(VECTORS / "paper-c.txt")
    by = {c.name: c for c in vf.cases}
    push = [o for _, o in by["closed-loop-push"].rows]
    assert any(o[8] for o in push) and not all(o[8] for o in push)  # E_k crosses lambda_max and back
    sat = [o for _, o in by["saturate-both-ways"].rows]
    i_max = by["saturate-both-ways"].params["i_max"]
    assert max(o[2] for o in sat) == i_max and max(o[3] for o in sat) == i_max
    assert {16384, -16384} <= {o[4] for o in sat} | {o[5] for o in sat}
    assert {c.init for c in vf.cases if c.init} == {fx.E_RANGE, fx.E_FORMAT, fx.E_LIMITS}


def test_float_twin_is_the_compiled_velocity_controller():
    """PaperCFloat's outer loop (velocity PI + allocation) gives the kernel controller's currents."""
    from mract import config
    from mract.control.controllers import antagonistic_velocity
    from mract.control.paper_c_chain import PaperCFloat, gains_from_velocity
    from mract.sim.layout import M_I0, M_I1, M_Q
    from mract.sim.loop import simulate

    act = config.as_antagonistic_pair(config.load("antagonistic-joint"))
    vref = lambda t: np.where(np.asarray(t) < 0.2, 0.06, -0.06)
    ctrl = antagonistic_velocity(rate_hz=act.control.rate_Hz, motor_rpm=50.0, reference=vref, i_max_a=0.2)
    res = simulate(act, 0.4, controller=ctrl)
    twin = PaperCFloat(gains_from_velocity(ctrl, act=act, lambda_max_j=0.01))
    for k, t in enumerate(res.t_tick):
        m = res.meas[k]
        out = twin.row(m[M_Q], float(vref(t)), m[M_I0], m[M_I1], 50.0 * 2 * math.pi / 60)
        assert out[2] == pytest.approx(res.i_cmd[k, 0], abs=1e-9) and out[3] == pytest.approx(res.i_cmd[k, 1], abs=1e-9)


def test_velocity_and_allocation_within_the_bounds_in_closed_loop():
    """Paper C's chain closing the loop (with a push past the clutch input speed): on every tick
    the float twin's velocity estimate, fed the same encoder counts, and its allocation, fed the
    integer chain's torque, stay within fx_bounds.paper_c_bounds."""
    from mract import config
    from mract.control.c_fixed import PaperCController
    from mract.control.controllers import antagonistic_velocity
    from mract.control.paper_c_chain import PaperCFloat, gains_from_velocity
    from mract.fx.bounds import paper_c_bounds
    from mract.sim.allocation import allocate_antagonistic
    from mract.sim.loop import RPM, simulate

    act = config.as_antagonistic_pair(config.load("antagonistic-joint"))
    v = math.radians(3.5)
    vref = lambda t: np.where(np.floor(np.asarray(t) / 0.25) % 2 == 0, v, -v)
    push = lambda t: np.where((t > 0.3) & (t < 0.6), -17.0 * np.sin(math.pi * (t - 0.3) / 0.3), 0.0)
    ctrl = antagonistic_velocity(rate_hz=act.control.rate_Hz, motor_rpm=50.0, reference=vref, i_max_a=0.2)
    g = gains_from_velocity(ctrl, act=act, lambda_max_j=0.01)
    pc = PaperCController(g, vref, act.motor.speed_limit_rpm * RPM)
    simulate(act, 1.0, controller=pc, t_ext=push)
    dq = max(abs(b[0] - a[0]) for (a, _), (b, _) in zip(pc.log, pc.log[1:]))
    bounds = paper_c_bounds(g, pc.params, dq)
    twin = PaperCFloat(g)
    res = 2 * math.pi / 2 ** g.enc_bits
    worst_v = worst_i = 0.0
    for ins, out in pc.log:
        vel = twin.row(ins[0] * res, ins[1] / 65536, 0.0, 0.0, 0.0)[0]
        worst_v = max(worst_v, abs(vel - out[0] * 2.0 ** -24))
        i0, i1 = allocate_antagonistic(out[1] / 65536, g.torque_per_a, g.bias_a, g.deadband_nm, g.i_max_a)
        worst_i = max(worst_i, abs(i0 - out[2] / 16384), abs(i1 - out[3] / 16384))
    assert 0 < worst_v <= bounds["velocity_bound_rad_s"]
    assert worst_i <= bounds["current_bound_A"]


def test_safe_energy_strokes_within_5_percent_of_the_float_controller():
    """safe-energy's joint (eq. 15 motor limit, 0.2 A clutches) reciprocating at +-3.5 deg/s with a
    push past the clutch input speed: the C chain in the loop tracks the velocity within 5 % of the
    compiled float controller's RMSE and peaks at the same speed."""
    from mract import config
    from mract.control.c_fixed import PaperCController
    from mract.control.controllers import antagonistic_velocity
    from mract.control.paper_c_chain import gains_from_velocity
    from mract.control.safety import EnergyLimit
    from mract.sim.layout import M_QD_TRUE
    from mract.sim.loop import RPM, simulate

    act = config.as_antagonistic_pair(config.load("antagonistic-joint"))
    v = math.radians(3.5)
    vref = lambda t: np.where(np.floor(np.asarray(t) / 1.0) % 2 == 0, v, -v)
    push = lambda t: np.where((t > 1.2) & (t < 1.8), -17.77 * np.sin(math.pi * (t - 1.2) / 0.6), 0.0)
    rpm = EnergyLimit(0.010).motor_rpm(act)
    ctrl = antagonistic_velocity(rate_hz=act.control.rate_Hz, motor_rpm=rpm, reference=vref, i_max_a=0.2)
    flt = simulate(act, 3.0, controller=ctrl, t_ext=push)
    pc = PaperCController(gains_from_velocity(ctrl, act=act, lambda_max_j=0.010), vref, rpm * RPM, backend="c")
    fix = simulate(act, 3.0, controller=pc, t_ext=push)
    rmse = lambda res: float(np.sqrt(np.mean((res.meas[:, M_QD_TRUE] - vref(res.t_tick)) ** 2)))
    assert abs(rmse(fix) / rmse(flt) - 1.0) <= 0.05, (rmse(fix), rmse(flt))
    peak = lambda res: float(np.max(np.abs(res.meas[:, M_QD_TRUE])))
    assert peak(fix) == pytest.approx(peak(flt), rel=0.02)
