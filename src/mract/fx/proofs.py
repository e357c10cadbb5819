"""Bit-vector proofs (z3) of the fixed-point chains' output bounds, over the exact integer semantics of
docs/fixed-point.md, for every input, every state and every valid parameter block.

Each property is a z3 formula over 64-bit signed bit-vectors (every intermediate of the spec fits in
s56, so nothing wraps) built by the same steps as the Python oracle (`fx.oracle`): sat,
rshr (round half away from zero, any shift count a parameter allows), mul_sat, the clamps. The
state (integrators, filters, previous readings) is free within its saturation width, so a proof
covers every reachable state and more. The parameter block is free within what the validator
accepts (`validate_*`: each coefficient and fraction count in its range, the limits ordered). A
property is proved when its negation is unsatisfiable; otherwise z3's model is a counterexample.

  paper_c_motor_cmd_bounded   |motor_cmd| <= motor_max (eq. 15), any motor_req
  paper_c_over_iff_energy     over = 1  <=>  E_k > lambda_max: the chain's flag on its saturated E_k
                              against the unsaturated rshr(j_half v12^2, j_half_f), v12 = rshr(vel, 12),
                              from any velocity state, lambda_max in [1, 2^31 - 2]
  coil_duty_within_clamp      the coil loop's duty in [-2^14, 2^14] (Q1.14 +-1), any state and input
  mract_i_cmd_within_limits   the mract chain's PID output in [-i_max, i_max] (its i_min = -i_max)
  paper_a_i_cmd_within_limits paper A's PID output in [i_min, i_max]
  mract_lead_dv_bounded       the mract chain's lead dv (codes per tick): |dv'| <= max(|dv|, |v_ref - v_prev|) + 1
                              before its sat32, for blocks whose lead is a first-order filter (ad + gd <= 2^17,
                              gd_f = 17); over unbounded integers (exact here: nothing reaches 2^49)

`encode_*` return (formula, the free variables) so that tests can check the encoding against the
oracle on concrete values; `clamp` is the one clamp every encoding uses, replaceable by a mutant
(a test shows a mutated clamp makes the proofs fail).
"""

from __future__ import annotations

import time

import z3

N = 64  # bit-vector width: every spec intermediate fits s56
W_SIG, W_STATE, W_ACC = 18, 32, 40
M18 = (1 << 17) - 1
S32_MAX = (1 << 31) - 1
I_FRAC, ST_FRAC, TQ_FRAC, W16, VEL_FRAC, H_FRAC = 14, 28, 12, 16, 24, 12
DUTY_FULL = 1 << 14


def C(v: int):
    return z3.BitVecVal(v, N)


def V(name: str):
    return z3.BitVec(name, N)


def in_range(x, lo: int, hi: int):
    return z3.And(x >= C(lo), x <= C(hi))


def sat(x, width: int):
    hi, lo = (1 << (width - 1)) - 1, -(1 << (width - 1))
    return z3.If(x > C(hi), C(hi), z3.If(x < C(lo), C(lo), x))


def rshr(x, s):
    """x 2^-s rounded half away from zero for s > 0, x 2^-s exact (a left shift) for s <= 0; s a
    bit-vector (a fraction count minus a constant) or an int."""
    s = C(s) if isinstance(s, int) else s
    pos = z3.If(x >= C(0), (x + (C(1) << (s - C(1)))) >> s, -((-x + (C(1) << (s - C(1)))) >> s))
    return z3.If(s <= C(0), x << (C(0) - s), pos)


def mul_sat(a, b, s, width: int):
    return sat(rshr(a * b, s), width)


def clamp(x, lo, hi):
    """min(max(x, lo), hi): the clamp of every encoding (tests replace it by a mutant)."""
    return z3.If(x > hi, hi, z3.If(x < lo, lo, x))


def encode_pid(kind: str, clamp=clamp):
    """The PID stage (spec 'PID'): paper A's (Q5.12 error, s18 signals, kd/ad) or the mract chain's
    (Hall codes Q12, s32 signals, no D, i_min = -i_max). Returns (property, variables, output)."""
    v = {n: V(n) for n in ("kp", "kp_f", "ki", "ki_f", "kd", "kd_f", "ad", "i_min", "i_max", "r", "y", "ff",
                            "integ0", "d0", "y_prev", "started")}
    if kind == "paper-a":
        e_frac, w_sig = TQ_FRAC, W_SIG
        valid = [in_range(v[n], 0, M18) for n in ("kp", "ki", "kd", "ad")]
        valid += [in_range(v[n], 0, 30) for n in ("kp_f", "ki_f", "kd_f")]
        valid += [in_range(v["i_min"], -M18 - 1, M18), in_range(v["i_max"], -M18 - 1, M18), v["i_min"] < v["i_max"]]
        i_min = v["i_min"]
    else:
        e_frac, w_sig = H_FRAC, W_STATE
        valid = [in_range(v["kp"], 0, M18), in_range(v["ki"], 0, M18), in_range(v["kp_f"], 16, 30),
                 in_range(v["ki_f"], 16, 30), v["kd"] == C(0), v["kd_f"] == C(16), v["ad"] == C(0),
                 in_range(v["i_max"], 1, M18)]
        i_min = -v["i_max"]
    # free state and inputs within their widths; ff: the feedforward in Q3.28 (mract: i_ff, clamped
    # to +-i_max, shifted; paper A: 0)
    valid += [in_range(v["r"], -(1 << (w_sig - 1)), (1 << (w_sig - 1)) - 1),
              in_range(v["y"], -(1 << (w_sig - 1)), (1 << (w_sig - 1)) - 1),
              in_range(v["y_prev"], -(1 << (w_sig - 1)), (1 << (w_sig - 1)) - 1),
              in_range(v["integ0"], -(1 << 31), S32_MAX), in_range(v["d0"], -(1 << 31), S32_MAX)]
    if kind == "paper-a":
        valid.append(v["ff"] == C(0))
    else:
        i_ff = V("i_ff")
        v["i_ff"] = i_ff
        valid += [in_range(i_ff, -M18, M18), i_ff >= -v["i_max"], i_ff <= v["i_max"], v["ff"] == i_ff << C(ST_FRAC - I_FRAC)]
    sh = ST_FRAC - e_frac
    e = sat(v["r"] - v["y"], w_sig)
    y_prev = z3.If(v["started"] == C(0), v["y"], v["y_prev"])
    dy = sat(v["y"] - y_prev, w_sig)
    d = sat(rshr(v["ad"] * v["d0"], 17) - rshr(v["kd"] * dy, v["kd_f"] - C(sh)), W_STATE)
    p = mul_sat(v["kp"], e, v["kp_f"] - C(sh), W_ACC)
    inc = mul_sat(v["ki"], e, v["ki_f"] - C(sh), W_STATE)
    integ = sat(v["integ0"] + inc, W_STATE)
    u = v["ff"] + p + integ + d
    hi, lo = v["i_max"] << C(ST_FRAC - I_FRAC), i_min << C(ST_FRAC - I_FRAC)
    out = rshr(clamp(u, lo, hi), ST_FRAC - I_FRAC)
    prop = z3.Implies(z3.And(*valid), z3.And(out >= i_min, out <= v["i_max"]))
    return prop, v, out


def encode_coil(clamp=clamp):
    """The coil current loop (spec steps 10-16): duty in [-DUTY_FULL, DUTY_FULL]."""
    v = {n: V(n) for n in ("r", "r_f", "l_dt", "l_dt_f", "ckp", "ckp_f", "cki", "cki_f", "v_sup", "inv_vsup",
                            "inv_vsup_f", "i_ref", "i_meas", "ci0", "i_prev")}
    valid = [in_range(v[n], 0, M18) for n in ("r", "l_dt", "ckp", "cki")] + [in_range(v["inv_vsup"], 1, M18)]
    valid += [in_range(v[n + "_f"], 0, 30) for n in ("r", "l_dt", "ckp", "cki", "inv_vsup")]
    valid += [in_range(v["v_sup"], 1, S32_MAX)]
    valid += [in_range(v[n], -(1 << 31), S32_MAX) for n in ("i_ref", "i_meas", "ci0", "i_prev")]
    i_ref, i_meas = sat(v["i_ref"], W_STATE), sat(v["i_meas"], W_STATE)
    e = sat(i_ref - i_meas, W_STATE)
    di = sat(i_ref - v["i_prev"], W_STATE)
    k = C(I_FRAC - W16)
    v_ff = mul_sat(v["r"], i_ref, v["r_f"] + k, W_STATE) + mul_sat(v["l_dt"], di, v["l_dt_f"] + k, W_STATE)
    ci = sat(v["ci0"] + mul_sat(v["cki"], e, v["cki_f"] + k, W_STATE), W_STATE)
    volts = clamp(v_ff + mul_sat(v["ckp"], e, v["ckp_f"] + k, W_STATE) + ci, -v["v_sup"], v["v_sup"])
    duty = clamp(mul_sat(v["inv_vsup"], volts, v["inv_vsup_f"] + C(W16 - 14), W_STATE), C(-DUTY_FULL), C(DUTY_FULL))
    prop = z3.Implies(z3.And(*valid), z3.And(duty >= C(-DUTY_FULL), duty <= C(DUTY_FULL)))
    return prop, v, duty


def encode_motor(clamp=clamp):
    """Paper C eq. 15: motor_cmd = clamp(sat32(motor_req), -motor_max, motor_max)."""
    v = {"motor_req": V("motor_req"), "motor_max": V("motor_max")}
    valid = [in_range(v["motor_req"], -(1 << 31), S32_MAX), in_range(v["motor_max"], 0, S32_MAX)]
    m = clamp(sat(v["motor_req"], W_STATE), -v["motor_max"], v["motor_max"])
    prop = z3.Implies(z3.And(*valid), z3.And(m <= v["motor_max"], -m <= v["motor_max"]))
    return prop, v, m


def encode_over(clamp=clamp, lambda_top: int = S32_MAX - 1):
    """Paper C's energy flag against the energy itself: the chain saturates E_k = sat32(rshr(j_half
    v12^2, j_half_f)) (v12 = rshr(vel, 12)) and flags over = [E_k > lambda_max]; the property is
    over = 1 <=> the unsaturated rshr(j_half v12^2, j_half_f) > lambda_max, from any velocity state,
    for lambda_max in [1, lambda_top]. At lambda_max = 2^31 - 1 (which the validator accepts) it fails:
    a saturated E_k can never exceed it (docs/fixed-point.md)."""
    v = {n: V(n) for n in ("vel", "j_half", "j_half_f", "lambda_max")}
    valid = [in_range(v["vel"], -(1 << 31), S32_MAX), in_range(v["j_half"], 0, M18), in_range(v["j_half_f"], 0, 30),
             in_range(v["lambda_max"], 1, lambda_top)]
    v12 = rshr(v["vel"], VEL_FRAC - 12)
    energy = rshr(v["j_half"] * (v12 * v12), v["j_half_f"])
    e_k = clamp(energy, C(-(1 << 31)), C(S32_MAX))
    over = z3.If(e_k > v["lambda_max"], C(1), C(0))
    prop = z3.Implies(z3.And(*valid), (over == C(1)) == (energy > v["lambda_max"]))
    return prop, v, (e_k, over)


def _rshr_int(q, x, s: int):
    """q = x 2^-s rounded half away from zero (s > 0), as linear constraints on integers q, x."""
    k, h = 1 << s, 1 << (s - 1)
    return z3.If(x >= 0, z3.And(k * q <= x + h, x + h < k * q + k), z3.And(k * q >= x - h, x - h > k * q - k))


def encode_lead(first_order: bool = True):
    """The mract chain's lead (spec section 4 step 3) with the gain in Q0.17 (gd_f = 17, what
    `control.to_fixed` builds): the new dv before its sat32, rshr(ad dv, 17) + mul_sat(gd, dv_ref, 17, 32),
    dv_ref = sat32(v_ref - v_prev), from any dv in s32. Property: |that| <= max(|dv|, |dv_ref|) + 1, so dv
    in codes per tick follows the reference's steps (one LSB of rounding above them at most) instead of
    saturating, for every valid block whose lead is a first-order filter, ad + gd <= 2^17 (a + g <= 1).
    Over unbounded integers (z3's nonlinear integer arithmetic; the bit-vector form of this product
    inequality does not finish in minutes): exact, since every intermediate is below 2^49 in magnitude
    and the spec's 64-bit words never wrap. first_order=False drops the hypothesis (the old
    codes-per-second gain (1 - a)/dt = 333 breaks it). Returns (property, variables, (q1, q2))."""
    v = {n: z3.Int(n) for n in ("ad", "gd", "dv", "dv_ref", "q1", "q2")}
    s32 = lambda x: z3.And(x >= -(1 << 31), x <= S32_MAX)
    valid = [v["ad"] >= 0, v["ad"] <= M18, v["gd"] >= 0, v["gd"] <= M18, s32(v["dv"]), s32(v["dv_ref"]),
             _rshr_int(v["q1"], v["ad"] * v["dv"], 17), _rshr_int(v["q2"], v["gd"] * v["dv_ref"], 17)]
    if first_order:
        valid.append(v["ad"] + v["gd"] <= 1 << 17)
    q2 = z3.If(v["q2"] > S32_MAX, S32_MAX, z3.If(v["q2"] < -(1 << 31), -(1 << 31), v["q2"]))  # mul_sat's sat32
    pre = v["q1"] + q2
    absv = lambda x: z3.If(x < 0, -x, x)
    top = z3.If(absv(v["dv"]) > absv(v["dv_ref"]), absv(v["dv"]), absv(v["dv_ref"]))
    prop = z3.Implies(z3.And(*valid), absv(pre) <= top + 1)
    return prop, v, pre


PROPERTIES = {
    "paper_c_motor_cmd_bounded": lambda cl: encode_motor(cl)[0],
    "paper_c_over_iff_energy": lambda cl: encode_over(cl)[0],
    "coil_duty_within_clamp": lambda cl: encode_coil(cl)[0],
    "mract_i_cmd_within_limits": lambda cl: encode_pid("mract", cl)[0],
    "paper_a_i_cmd_within_limits": lambda cl: encode_pid("paper-a", cl)[0],
    "mract_lead_dv_bounded": lambda cl: encode_lead()[0],
}


def prove(prop, timeout_ms: int = 60000) -> tuple[bool, object]:
    """(proved, counterexample model or None)."""
    s = z3.Solver()
    s.set("timeout", timeout_ms)
    s.add(z3.Not(prop))
    r = s.check()
    if r == z3.unsat:
        return True, None
    return False, (s.model() if r == z3.sat else str(r))


def prove_all(clamp_fn=clamp, names=None) -> dict:
    """{name: {"proved": bool, "seconds": s, "counterexample": str | None}} for every property."""
    out = {}
    for name in names or PROPERTIES:
        t0 = time.perf_counter()
        ok, model = prove(PROPERTIES[name](clamp_fn))
        out[name] = {"proved": ok, "seconds": time.perf_counter() - t0,
                     "counterexample": None if ok else str(model)}
    return out


def properties_proved() -> list[str]:
    """The `firmware` experiment's metric: the names of the properties proved."""
    return [k for k, r in prove_all().items() if r["proved"]]
