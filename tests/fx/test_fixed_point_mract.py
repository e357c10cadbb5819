"""The mract chain in fixed point: validation, full-range safety on the identified block, and the
closed loop on paper B's bench against the float mract controller (oracle and C library)."""

import dataclasses
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mract.fx import oracle as fx
from mract.fx.vectors import read

VECTORS = Path(__file__).resolve().parents[2] / "vectors"


_BASE = fx.MractParams.from_dict(read(VECTORS / "mract.txt").cases[0].params)


@pytest.fixture(scope="module")
def base():
    return _BASE


@pytest.mark.parametrize("change, code", [
    ({"adc_bits": 17}, fx.E_RANGE), ({"t_hi": -(1 << 31)}, fx.E_LIMITS), ({"hyst": 2}, fx.E_RANGE),
    ({"kp_f": 15}, fx.E_FORMAT), ({"ki": -1}, fx.E_RANGE), ({"k_f_f": 41}, fx.E_FORMAT), ({"i_max": 0}, fx.E_RANGE),
    ({"f_c": 1 << 17}, fx.E_RANGE)])
def test_bad_blocks_are_rejected_with_their_code(base, change, code):
    p = dataclasses.replace(base, **change)
    assert fx.validate_mract(p)[0] == code
    with pytest.raises(fx.FxError):
        fx.MractFx(p)


def test_a_map_that_does_not_increase_is_rejected(base):
    m = dataclasses.replace(base.t_of_h, y=list(base.t_of_h.y))
    m.y[3] = m.y[2]
    assert fx.validate_mract(dataclasses.replace(base, t_of_h=m))[0] == fx.E_RANGE


s32 = st.integers(-(1 << 31), (1 << 31) - 1)
coef = st.integers(0, fx.M18)


@settings(max_examples=60, deadline=None)
@given(st.fixed_dictionaries({
    "kp": coef, "kp_f": st.integers(16, 30), "ki": coef, "ki_f": st.integers(16, 30), "gd": coef,
    "gd_f": st.integers(0, 30), "tau_e": coef, "tau_e_f": st.integers(0, 30), "k_h": coef, "k_h_f": st.integers(0, 40),
    "k_f": coef, "k_f_f": st.integers(0, 40), "k_c": coef, "k_c_f": st.integers(0, 40), "f_c": coef,
    "inv_1mf": st.integers(1, fx.M18), "inv_1mf_f": st.integers(0, 30), "creep": st.integers(0, 1),
    "hyst": st.integers(0, 1), "ad": coef, "dv_th": st.integers(0, (1 << 31) - 1), "i_max": st.integers(1, fx.M18)}),
    st.lists(st.tuples(s32, s32), min_size=1, max_size=30))
def test_full_range_never_overflows(change, inputs):
    """Any gains and filter coefficients over their declared ranges on the identified maps, any int32
    inputs: every exact intermediate fits its declared width (else OverflowError), outputs in range."""
    p = dataclasses.replace(_BASE, **change)
    c = fx.MractFx(p)
    for code, r in inputs:
        v_ref, v_s, i_ff, i, integ, x_s = c.row(code, r)
        assert abs(i) <= p.i_max and abs(i_ff) <= p.i_max
        assert all(-(1 << 31) <= v < (1 << 31) for v in (v_ref, v_s, integ, x_s))


@pytest.fixture(scope="module")
def mra():
    from mract import config
    from mract.sysid.bench import identify_bench

    act = config.load("mra-150")
    return act, identify_bench(act, arx_current=(0.4, 0.3))


@pytest.mark.parametrize("text", ["sine:amp=4,offset=20,freq=5", "square:amp=5,offset=20,freq=0.5"])
def test_closed_loop_rmse_within_5_percent_of_float_mract(mra, text):
    from mract.control.torque import run_tracking
    from mract.sim.signals import parse_reference

    act, models = mra
    ref = parse_reference(text)
    flt = run_tracking(act, models, "mract", ref, 2.0, skip_s=1.0)[1]["rmse_Nm"]
    fix = run_tracking(act, models, "c-fixed", ref, 2.0, skip_s=1.0, chain="mract", adc_bits=16)[1]["rmse_Nm"]
    assert abs(fix / flt - 1.0) <= 0.05, (text, fix, flt)


def test_c_library_and_oracle_close_the_same_loop(mra):
    from mract.control.c_fixed import CFixedController
    from mract.sim.loop import simulate
    from mract.sim.signals import parse_reference

    act, models = mra
    ref = parse_reference("sine:amp=4,offset=20,freq=5")
    logs = []
    for backend in ("c", "python"):
        ctrl = CFixedController(models, ref, act.motor.speed_rpm, chain="mract", backend=backend, adc_bits=16)
        simulate(act, 0.4, controller=ctrl)
        logs.append(ctrl.log)
    assert len(logs[0]) == 400 and logs[0] == logs[1]


def test_step_100s_reference_within_5_percent_of_float_mract(mra):
    """step-100s's 40 N m step (the first seconds) with the mract chain in fixed point."""
    from mract.control.torque import run_tracking
    from mract.sim.signals import parse_reference

    act, models = mra
    ref = parse_reference("step:amp=40,t0=0.5")
    flt = run_tracking(act, models, "mract", ref, 3.0, skip_s=0.5)[1]["rmse_Nm"]
    fix = run_tracking(act, models, "c-fixed", ref, 3.0, skip_s=0.5, chain="mract", adc_bits=16)[1]["rmse_Nm"]
    assert abs(fix / flt - 1.0) <= 0.05, (fix, flt)


def test_reference_map_within_its_bound(mra):
    """v_ref = T_hall^-1(T_ref) in integers against the float map over the whole clamped reference
    range (every 1/64 N m): within fx_bounds.map_inverse_bound, far below one ADC code."""
    import numpy as np

    from mract.control.c_fixed import CFixedController
    from mract.fx.bounds import map_inverse_bound
    from mract.sim.signals import parse_reference

    act, models = mra
    c = CFixedController(models, parse_reference("sine:amp=4,offset=20,freq=5"), act.motor.speed_rpm, chain="mract",
                         backend="python", adc_bits=16)
    p, lsb, mp = c.params, c.adc.lsb_V, models.torque_of_hall
    bound = map_inverse_bound(p.t_of_h, [x / lsb for x in mp.x], mp.y, fx.H_FRAC, fx.W16, p.t_lo, p.t_hi)
    worst = 0.0
    for r in np.arange(p.t_lo, p.t_hi, 1 << 10):
        fixed = p.t_of_h.inverse(int(r))
        flt = mp.inverse(r * 2.0 ** -fx.W16) / lsb * 2.0 ** fx.H_FRAC
        worst = max(worst, abs(fixed - flt))
    assert worst <= bound < 2.0 ** fx.H_FRAC  # in Q12 code units: below one code


MRACT_SCALE = {"v_ref": 2 ** -12, "v_s": 2 ** -12, "i_ff": 2 ** -14, "i_cmd": 2 ** -14, "integ": 2 ** -28, "x_s": 2 ** -28}


def _open_loop(models, refs, codes):
    """The integer chain and the float mract controller on the same Hall codes and Q15.16
    references; every tick within fx_bounds.MractBound. Returns per output (max error, max
    bound, max error/bound)."""
    import numpy as np

    from mract.control.c_fixed import CFixedMract
    from mract.control.torque import MractController
    from mract.fx.bounds import MractBound

    n, dt = len(refs), models.dt
    ref = lambda t: refs[np.minimum(np.round(np.asarray(t) / dt).astype(int), n - 1)]
    cf = CFixedMract(models, ref, 0.0, backend="python", adc_bits=16)
    b = MractBound(cf.params, MractController(models, ref, 0.0, gains=cf.gains), cf.adc.lsb_V)
    chain = fx.MractFx(cf.params)
    worst = {k: [0.0, 0.0, 0.0] for k in MRACT_SCALE}
    for k in range(n):
        out = dict(zip(fx.MractFx.OUTPUTS, chain.row(int(codes[k]), fx.to_q(refs[k], fx.W16, 32))))
        bd = b.step(k * dt, int(codes[k]))
        for name, s in MRACT_SCALE.items():
            err = abs(out[name] * s - bd[name + "_f"])
            assert err <= bd[name], (k, name, err, bd[name])
            w = worst[name]
            w[0], w[1], w[2] = max(w[0], err), max(w[1], bd[name]), max(w[2], err / bd[name] if bd[name] else 0.0)
    return worst


def _hall_range(models, lsb=5.0 / 65535):
    import numpy as np

    x = np.asarray(models.torque_of_hall.x) / lsb
    return float(x.min()), float(x.max())


def test_open_loop_within_the_bound_smooth_references(mra):
    """Two sines over the identified range and a random walk of Hall codes: the lead, the branch
    inverse, the creep inverse, both low-passes and the PI stay within their running bounds; the
    reference map's bound is attained to >= 20 % (measured 39 %). The integrator's bound is attained
    only on a rare event: of random-walk seeds 0-7, seed 3 gave 56 % with the ideal sensors and the
    others 0.1 %; with the datasheet-style sensors (issue 21) seed 3 gives 3.8 %, so it is not asserted."""
    import numpy as np

    act, models = mra
    rng = np.random.default_rng(3)
    t = np.arange(1500) * models.dt
    refs = np.round((90 + 40 * np.sin(2 * np.pi * 1.3 * t) + 20 * np.sin(2 * np.pi * 7 * t + 1)) * 65536) / 65536
    lo, hi = _hall_range(models)
    codes = np.clip(np.cumsum(rng.integers(-20, 21, t.size)) + (lo + hi) / 2, lo, hi).round()
    w = _open_loop(models, refs, codes)
    assert w["v_ref"][2] >= 0.2 and w["integ"][2] > 0.0
    assert w["v_s"][1] < 4.0 and w["i_ff"][1] < 0.02  # codes, A


def test_open_loop_within_the_bound_steps_and_windup(mra):
    """Reference steps of up to 100 N m (the lead's dv, in codes per tick, holds them: before issue 18
    it saturated at 2^19 codes/s) with the Hall reading held at the bottom of its range (the PI
    winds up to +i_max), then released to the top."""
    import numpy as np

    act, models = mra
    n = 1500
    refs = np.where(np.arange(n) // 250 % 2 == 0, 20.0, 120.0)
    lo, hi = _hall_range(models)
    codes = np.where(np.arange(n) < 1000, lo, hi).round()
    w = _open_loop(models, refs, codes)
    assert w["v_ref"][1] < 0.05
    # the lead no longer saturates (it did: v_s off by ~3.8e5 codes, i_ff by ~3 A on these steps; now
    # 2.9 codes, tau_e/dt's rounding on a lead of ~4e5 codes, and 2e-4 A, measured)
    assert w["v_s"][0] < 10.0 and w["i_ff"][0] < 0.05



def _codes_per_second_lead(ctrl, p):
    """The lead as it was before issue 18: dv in Q19.12 codes/s (gain (1 - a)/dt, tau_e in s, the
    threshold in codes/s), so it saturates at 2^19 codes/s (the negative control)."""
    dt, lsb = ctrl.dt, ctrl.adc.lsb_V
    a = ctrl.tau_d / (ctrl.tau_d + dt)
    gd, gd_f = fx.quantize((1.0 - a) / dt, "lead gain")
    tau_e, tau_e_f = fx.quantize(ctrl.tau_e, "tau_e")
    return dataclasses.replace(p, gd=gd, gd_f=gd_f, tau_e=tau_e, tau_e_f=tau_e_f, dv_th=fx._s32(1e-6 / lsb, fx.H_FRAC, "dv_th"))


def test_dv_steps_within_0_05_A_of_float(mra):
    """Issue 18 item 7, the `firmware` experiment's dv_step_max_diff_A: on mra-150's closed loop the
    20 -> 60, 20 -> 120 and 120 -> 20 N m steps keep i_ff and i_cmd within 0.05 A of the float
    controller on every tick (measured 1.1e-4, 1.1e-4, 1.9e-4 A); the old codes-per-second lead, same
    runs, is off by 1.81, 1.28 and 3.13 A."""
    from mract.control.c_fixed import DV_STEPS, dv_step_max_diff

    act, models = mra
    new = dv_step_max_diff(act, models, backend="python")
    assert set(new) == set(DV_STEPS) and all(v <= 0.05 for v in new.values()), new
    old = dv_step_max_diff(act, models, backend="python", block=_codes_per_second_lead)
    assert all(v > 0.5 for v in old.values()), old
