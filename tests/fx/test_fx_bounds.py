"""Open-loop bounds of the recursive stages (fx_bounds' running bounds): the integer chain and its
float twin on the same input sequences (random, saturating, wind-up and release); on every tick
every output differs by no more than the analysis' bound, the bound is attained to a stated share
(not vacuous), and a wrong rounding mode breaks it."""

import math

import numpy as np
import pytest

from mract.control.paper_c_chain import PaperCFloat, gains_from_velocity
from mract.fx import oracle as fx
from mract.fx.bounds import CoilBound, PaperCBound

N = 2000
PC_SCALE = dict(vel=2 ** -24, torque=2 ** -16, i0_ref=2 ** -14, i1_ref=2 ** -14, duty0=2 ** -14, duty1=2 ** -14,
                motor_cmd=2 ** -16, e_k=2 ** -24, integ=2 ** -16, ci0=2 ** -16, ci1=2 ** -16)


@pytest.fixture(scope="module")
def gains(joint):
    from mract import config
    from mract.control.controllers import antagonistic_velocity

    act = config.as_antagonistic_pair(joint)
    ctrl = antagonistic_velocity(rate_hz=act.control.rate_Hz, motor_rpm=50.0, reference=lambda t: 0 * t, i_max_a=0.2)
    return gains_from_velocity(ctrl, act=act, lambda_max_j=0.01)


def coil_run(g, i_ref, i_meas):
    """Per output, (max |fx - float|, max bound, max of |fx - float| / bound) over the run."""
    cp = fx.coil_params(fx.paper_c_from_gains(g))
    c, twin, b = fx.FxCoil(cp), PaperCFloat(g), CoilBound(cp, g)
    worst = {"duty": [0.0, 0.0, 0.0], "ci": [0.0, 0.0, 0.0]}
    for ir, im in zip(i_ref, i_meas):
        bd = b.step(twin.ci[0], twin.i_prev[0], ir / 16384, im / 16384)
        d = twin._coil(0, ir / 16384, im / 16384)
        assert abs(bd["duty_f"] - d) < 1e-12 and abs(bd["ci_f"] - twin.ci[0]) < 1e-12  # the twin's own trajectory
        duty = c.step(ir, im)
        for name, err in (("duty", abs(duty / 16384 - d)), ("ci", abs(c.ci / 65536 - twin.ci[0]))):
            assert err <= bd[name], (name, err, bd[name])
            w = worst[name]
            w[0], w[1], w[2] = max(w[0], err), max(w[1], bd[name]), max(w[2], err / bd[name] if bd[name] else 0.0)
    return worst


def sequences(kind, rng):
    q = lambda a: [fx.to_q(v, fx.I_FRAC, 32) for v in a]
    if kind == "random":
        return q(np.repeat(rng.uniform(-0.3, 0.3, N // 50), 50)), q(rng.uniform(-0.3, 0.3, N))
    if kind == "saturating":  # +-3 A steps: the supply clamp both ways
        return q(np.where(np.arange(N) // 100 % 2 == 0, 3.0, -3.0)), q(np.zeros(N))
    # wind-up: the coil does not follow (open circuit) for 1.5 s, then it does
    ref = np.full(N, 0.15)
    return q(ref), q(np.where(np.arange(N) < 1500, 0.0, 0.15))


@pytest.mark.parametrize("kind", ["random", "saturating", "windup"])
def test_coil_loop_within_its_bound(gains, kind):
    w = coil_run(gains, *sequences(kind, np.random.default_rng(1)))
    assert w["duty"][1] <= 0.25 and w["ci"][1] <= 2 * gains.v_supply  # below the trivial bounds (+-1, 2 V_sup)


def test_coil_integrator_bound_is_attained_and_catches_truncation(gains, monkeypatch):
    """A constant error of a few LSBs (no clamp): every step's rounding has the same sign, so the
    integrator's error grows linearly, as its bound does; the observed error reaches >= 80 % of the
    bound. With truncating shifts (rounding toward -inf, up to one LSB per step instead of half)
    the same runs exceed it."""
    def worst():
        r = 0.0
        for de in range(1, 13):
            w = coil_run(gains, [1638 + de] * 1500, [1638] * 1500)
            r = max(r, w["ci"][2])
        return r

    assert 0.8 <= worst() <= 1.0
    monkeypatch.setattr(fx, "rshr", lambda x, s: x << -s if s <= 0 else x >> s)
    with pytest.raises(AssertionError):
        worst()


def paper_c_run(g, q, v_ref, i0, i1):
    p = fx.paper_c_from_gains(g)
    c, twin, b = fx.PaperCFx(p), PaperCFloat(g), PaperCBound(p, g)
    res = 2.0 * math.pi / 2.0 ** g.enc_bits
    ratio = dict.fromkeys(PC_SCALE, 0.0)
    peak = dict.fromkeys(PC_SCALE, 0.0)
    for k in range(len(q)):
        ins = (int(q[k]), fx.to_q(v_ref[k], fx.W16, 32), fx.to_q(i0[k], fx.I_FRAC, 32), fx.to_q(i1[k], fx.I_FRAC, 32),
               fx.to_q(3.0, fx.W16, 32))
        out = dict(zip(fx.PaperCFx.OUTPUTS, c.row(*ins)))
        bd = b.step(twin, ins[0] * res, ins[1] * 2.0 ** -16, ins[2] * 2.0 ** -14, ins[3] * 2.0 ** -14,
                    ins[4] * 2.0 ** -16)
        for name, s in PC_SCALE.items():
            err = abs(out[name] * s - bd[name + "_f"])
            assert err <= bd[name], (k, name, err, bd[name])
            if bd[name] > 0:
                ratio[name] = max(ratio[name], err / bd[name])
            peak[name] = max(peak[name], bd[name])
    return ratio, peak


def test_paper_c_chain_within_its_bound_random(gains):
    rng = np.random.default_rng(2)
    ratio, peak = paper_c_run(gains, np.cumsum(rng.integers(-40, 41, N)), np.repeat(rng.uniform(-0.1, 0.1, N // 100), 100),
                              rng.uniform(0, 0.2, N), rng.uniform(0, 0.2, N))
    assert ratio["vel"] >= 0.5 and ratio["e_k"] >= 0.5  # attained to a fair share (measured 0.98, 0.92)
    assert peak["vel"] < 1e-4 and peak["i0_ref"] < 1e-3  # rad/s, A: far below the signals' scales


def test_paper_c_chain_within_its_bound_windup(gains):
    """The joint held still under a +-0.5 rad/s reference: the integrator winds up to its limit,
    where both sides sit on the same clamp (the bound resets), and releases when the sign flips."""
    ratio, peak = paper_c_run(gains, np.zeros(N), np.where(np.arange(N) < 1500, 0.5, -0.5), np.zeros(N), np.zeros(N))
    assert ratio["integ"] >= 0.5 and peak["integ"] < 0.01  # N m


def test_paper_c_bound_catches_truncation(gains, monkeypatch):
    """Truncating shifts (round toward -inf) break paper C's chain's bound at once (E_k's rounding)."""
    monkeypatch.setattr(fx, "rshr", lambda x, s: x << -s if s <= 0 else x >> s)
    rng = np.random.default_rng(2)
    with pytest.raises(AssertionError):
        paper_c_run(gains, np.cumsum(rng.integers(-40, 41, 200)), np.full(200, 0.05), np.zeros(200), np.zeros(200))
