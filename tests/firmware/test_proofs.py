"""z3 bit-vector proofs of the chains' output bounds (mract.fx.proofs, docs/fixed-point.md
"Proved properties"): every property is proved; a mutated clamp makes them fail with a
counterexample; and the encodings compute what the Python oracle computes on concrete values
(otherwise a proof would be about some other arithmetic)."""

import random

import pytest
import z3

from mract.fx import oracle as fx
from mract.fx import proofs as P


def test_every_property_is_proved():
    res = P.prove_all()
    assert set(res) == set(P.PROPERTIES) and len(res) == 6
    assert all(r["proved"] for r in res.values()), {k: r["counterexample"] for k, r in res.items()}


def _no_upper_bound(x, lo, hi):  # the clamp's upper limit dropped
    return z3.If(x < lo, lo, x)


def test_a_mutated_clamp_fails_the_proofs():
    # (the coil loop's counterexample takes z3 about a minute: left out of `make test`)
    res = P.prove_all(_no_upper_bound, names=["paper_c_motor_cmd_bounded",
                                              "paper_a_i_cmd_within_limits"])
    assert not any(r["proved"] for r in res.values())
    assert all(r["counterexample"] for r in res.values())


def test_over_fails_at_the_top_lambda():
    """The one exception z3 finds when lambda_max may be 2^31 - 1 (which the validator accepts;
    `P.prove(P.encode_over(lambda_top=P.S32_MAX)[0])`, about a minute): the saturated E_k can never
    exceed it, though the energy can. Its counterexample, checked on the oracle."""
    p = fx.PaperCFx.__init__  # noqa: F841 (the chain computes e_k exactly as below)
    vel, j_half, j_half_f, lam = -(1 << 31) + 1, 32256, 0, P.S32_MAX
    v12 = fx.rshr(vel, 12)
    energy = fx.rshr(j_half * v12 * v12, j_half_f)
    e_k = fx.mul_sat(j_half, v12 * v12, j_half_f, 32)
    assert energy > lam and not e_k > lam


def _eval(expr, values: dict) -> int:
    return z3.simplify(z3.substitute(expr, *[(var, P.C(int(val))) for var, val in values.items()])).as_signed_long()


def test_encodings_agree_with_the_oracle():
    rng = random.Random(5)
    _, v, out = P.encode_pid("paper-a")
    for _ in range(40):
        i_min = rng.randrange(-fx.M18 - 1, fx.M18)
        vals = dict(kp=rng.randrange(0, fx.M18), kp_f=rng.randrange(0, 31), ki=rng.randrange(0, fx.M18),
                    ki_f=rng.randrange(0, 31), kd=rng.randrange(0, fx.M18), kd_f=rng.randrange(0, 31),
                    ad=rng.randrange(0, fx.M18), i_min=i_min, i_max=rng.randrange(i_min + 1, fx.M18 + 1),
                    r=rng.randrange(-(1 << 17), 1 << 17), y=rng.randrange(-(1 << 17), 1 << 17), ff=0,
                    integ0=rng.randrange(-(1 << 31), 1 << 31), d0=rng.randrange(-(1 << 31), 1 << 31),
                    y_prev=rng.randrange(-(1 << 17), 1 << 17), started=1)
        pid = fx.FxPid(vals["kp"], vals["kp_f"], vals["ki"], vals["ki_f"], vals["kd"], vals["kd_f"], vals["ad"],
                       vals["i_min"], vals["i_max"], fx.TQ_FRAC)
        pid.integ, pid.d, pid.y_prev, pid.started = vals["integ0"], vals["d0"], vals["y_prev"], 1
        try:
            want = pid.step(vals["r"], vals["y"])
        except OverflowError:  # a product beyond the spec's s56 (kd dy with a huge d state): not a valid state
            continue
        assert _eval(out, {v[k]: x for k, x in vals.items()}) == want, vals
    _, v, duty = P.encode_coil()
    for _ in range(40):
        vals = {n: rng.randrange(0, fx.M18) for n in ("r", "l_dt", "ckp", "cki")}
        vals.update({n + "_f": rng.randrange(0, 31) for n in ("r", "l_dt", "ckp", "cki", "inv_vsup")})
        vals.update(inv_vsup=rng.randrange(1, fx.M18), v_sup=rng.randrange(1, 1 << 31),
                    i_ref=rng.randrange(-(1 << 20), 1 << 20), i_meas=rng.randrange(-(1 << 20), 1 << 20),
                    ci0=rng.randrange(-(1 << 31), 1 << 31), i_prev=rng.randrange(-(1 << 20), 1 << 20))
        coil = fx.FxCoil(fx.CoilParams(**{k: vals[k] for k in ("r", "r_f", "l_dt", "l_dt_f", "ckp", "ckp_f", "cki",
                                                               "cki_f", "v_sup", "inv_vsup", "inv_vsup_f")}))
        coil.ci, coil.i_prev = vals["ci0"], vals["i_prev"]
        assert _eval(duty, {v[k]: x for k, x in vals.items()}) == coil.step(vals["i_ref"], vals["i_meas"]), vals
    _, v, (e_k, over) = P.encode_over()
    for _ in range(40):
        vals = dict(vel=rng.randrange(-(1 << 31), 1 << 31), j_half=rng.randrange(0, fx.M18),
                    j_half_f=rng.randrange(0, 31), lambda_max=rng.randrange(1, 1 << 31))
        v12 = fx.rshr(vals["vel"], 12)
        want = fx.mul_sat(vals["j_half"], v12 * v12, vals["j_half_f"], 32)
        got = {v[k]: x for k, x in vals.items()}
        assert _eval(e_k, got) == want and _eval(over, got) == int(want > vals["lambda_max"]), vals


@pytest.mark.parametrize("req,top", [(1 << 31 - 1, 5), (-(1 << 31), 0), (7, 100)])
def test_motor_encoding_agrees(req, top):
    _, v, m = P.encode_motor()
    assert _eval(m, {v["motor_req"]: req, v["motor_max"]: top}) == min(max(req, -top), top)


def test_lead_bound_needs_a_first_order_filter_and_matches_the_oracle():
    """mract_lead_dv_bounded (issue 18 item 7): without a + g <= 1 (the old codes-per-second gain,
    (1 - a)/dt) z3 finds a dv that grows past its inputs; its rounding constraints accept exactly the
    oracle's values (the lead as fx.MractFx computes it, gd_f = 17)."""
    ok, model = P.prove(P.encode_lead(first_order=False)[0])
    assert not ok and model
    rng = random.Random(7)
    prop, v, pre = P.encode_lead()
    for _ in range(30):
        ad = rng.randrange(0, fx.M18 + 1)
        gd = rng.randrange(0, (1 << 17) - ad + 1) if ad else fx.M18
        dv, dr = rng.randrange(-(1 << 31), 1 << 31), rng.randrange(-(1 << 31), 1 << 31)
        q1, q2 = fx.rshr(ad * dv, 17), fx.rshr(gd * dr, 17)
        want = q1 + fx.mul_sat(gd, dr, 17, 32)
        s = z3.Solver()
        vals = dict(ad=ad, gd=gd, dv=dv, dv_ref=dr, q1=q1, q2=q2)
        s.add(*[v[k] == val for k, val in vals.items()], P._rshr_int(v["q1"], v["ad"] * v["dv"], 17),
              P._rshr_int(v["q2"], v["gd"] * v["dv_ref"], 17))
        assert s.check() == z3.sat and s.model().eval(pre).as_long() == want
        s2 = z3.Solver()  # and no other rounding is accepted
        s2.add(*[v[k] == val for k, val in vals.items() if k != "q1"], v["q1"] != q1,
               P._rshr_int(v["q1"], v["ad"] * v["dv"], 17))
        assert s2.check() == z3.unsat
        assert abs(want) <= max(abs(dv), abs(dr)) + 1

