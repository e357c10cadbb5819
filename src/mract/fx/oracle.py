"""Integer reference (the oracle) of mract's fixed-point controller arithmetic, `docs/fixed-point.md`.

Pure Python integers: every operation below is one line of the spec, in the spec's order, and the
C library (`firmware/`) and the Verilog (paper A's chain) must reproduce it bit for bit on the
golden vectors (`vectors/`). Three rules hold everywhere:

* every right shift rounds half away from zero (`rshr`); a negative shift is an exact left shift;
* every stored value saturates to its declared width (`sat`), nothing ever wraps;
* products and sums are exact until the one rounding shift that ends them, and each exact
  intermediate is checked against its declared width (`_fits`): exceeding one is a spec bug, so it
  raises `OverflowError` instead of silently growing (the hypothesis tests rely on this).

Signals (two's complement, `Qm.n` = m integer bits, n fraction bits, plus the sign):

    torque    s18 Q5.12  N m   (+-32 N m, 1 LSB = 0.244 mN m)
    current   s18 Q3.14  A     (+-8 A,   1 LSB = 61 uA)
    PID state s32 Q3.28  A     (integrator, derivative, feedforward)

A coefficient is an s18 mantissa m with f fraction bits (value m 2^-f), f chosen per coefficient
by `quantize` when the float controller is converted (`mract.control.to_fixed`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from mract.errors import InputError

# ---------------------------------------------------------------------------------------------
# the three primitives

TQ_FRAC = 12  # torque Q5.12
I_FRAC = 14  # current Q3.14
ST_FRAC = 28  # PID state Q3.28
U_FRAC = 16  # polynomial argument u in Q1.16, 0 <= u <= 1.0
W_SIG, W_STATE, W_ACC = 18, 32, 40
M18 = (1 << 17) - 1  # largest s18 magnitude
S32_MAX = (1 << 31) - 1

# error codes, identical in C (mract_fx.h)
OK = 0
E_NULL = -1
E_RANGE = -2  # a parameter outside its declared range
E_ORDER = -3  # ARX orders outside 0 <= na <= 4, 1 <= nb <= 4, 0 <= nk <= 2
E_LIMITS = -4  # output limits not ordered
E_FORMAT = -5  # a fraction-bit count outside its range


def sat(x: int, width: int) -> int:
    """Saturate to a signed `width`-bit value (never wrap)."""
    hi = (1 << (width - 1)) - 1
    lo = -(1 << (width - 1))
    return hi if x > hi else lo if x < lo else x


def rshr(x: int, s: int) -> int:
    """x 2^-s rounded half away from zero (s > 0); exact x 2^-s for s <= 0."""
    if s <= 0:
        return x << (-s)
    half = 1 << (s - 1)
    return (x + half) >> s if x >= 0 else -((-x + half) >> s)


def _fits(x: int, width: int) -> int:
    """An exact intermediate must fit its declared signed width (else the spec is wrong)."""
    if not -(1 << (width - 1)) <= x < (1 << (width - 1)):
        raise OverflowError(f"intermediate {x} exceeds s{width}")
    return x


def mul_sat(a: int, b: int, s: int, width: int) -> int:
    """sat_width(rshr(a b, s)): the product exact (checked against s56), one rounding, one saturation."""
    return sat(rshr(_fits(a * b, 56), s), width)


# ---------------------------------------------------------------------------------------------
# float -> integer conversion


def quantize(value: float, name: str, max_frac: int = 30, min_frac: int = 0) -> tuple[int, int]:
    """(m, f) with m = round_half_away(value 2^f) in s18, f the largest fraction count <= max_frac.

    A value too large for an s18 mantissa at min_frac is an InputError (never saturated silently).
    """
    if not math.isfinite(value):
        raise InputError(name, value, "a finite number")
    for f in range(max_frac, min_frac - 1, -1):
        m = round_half_away(value * 2.0 ** f)
        if abs(m) <= M18:
            return m, f
    raise InputError(name, value, f"|value| <= {M18 * 2.0 ** -min_frac:g} (s18 with >= {min_frac} fraction bits)")


def round_half_away(x: float) -> int:
    return int(math.floor(abs(x) + 0.5)) * (1 if x >= 0 else -1)


def to_q(value: float, frac: int, width: int = W_SIG, name: str = "value") -> int:
    """A signal value into Q(frac), saturated to `width` bits (signals saturate, parameters do not)."""
    if not math.isfinite(value):
        raise InputError(name, value, "a finite number")
    return sat(round_half_away(value * 2.0 ** frac), width)


# ---------------------------------------------------------------------------------------------
# paper A's chain: T_s = P(u(code)) -> ARX (eq. 6) -> PID -> current


@dataclass
class PaperAParams:
    """Integer parameter block of paper A's chain (field order = `mract_fx_paper_a_params`)."""

    adc_bits: int  # 1..16
    code0: int  # ADC code at zero field, 0..2^bits-1
    u_gain: int  # 0..2^17-1: u = min(rshr(|code - code0| u_gain, u_shift), 1.0)
    u_shift: int  # 0..40
    poly_odd: int  # 0: T_s = P(u) (Bingham, even); 1: T_s = sign(x) P(u) (paper A's line)
    poly_c: list  # 5 s18 mantissas, c0..c4
    poly_f: list  # 5 fraction counts 0..30, f0..f4 (Horner stage j in Q(f_j))
    arx_na: int
    arx_nb: int
    arx_nk: int
    arx_a: list  # 4 s18 (unused entries 0)
    arx_b: list  # 4 s18
    arx_f: int  # 0..24, common fraction count of a and b
    y_init: int  # s18 Q5.12: ARX output history at init
    u_init: int  # s18 Q5.12: ARX input history at init
    kp: int  # s18 >= 0, A/(N m) with kp_f fraction bits
    kp_f: int  # 0..30
    ki: int  # s18 >= 0, Ki dt in A/(N m) per tick
    ki_f: int
    kd: int  # s18 >= 0, Kd/(Tf + dt) in A/(N m)
    kd_f: int
    ad: int  # 0..2^17-1: Tf/(Tf + dt) in Q0.17
    i_min: int  # s18 Q3.14 output clamp (the current limit)
    i_max: int

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _in(x, lo, hi) -> bool:
    return isinstance(x, int) and lo <= x <= hi


def validate_paper_a(p: PaperAParams) -> tuple[int, str]:
    """(error code, field) -- OK and "" for a valid block; C's init checks the same in this order."""
    if not _in(p.adc_bits, 1, 16):
        return E_RANGE, "adc_bits"
    if not _in(p.code0, 0, (1 << p.adc_bits) - 1):
        return E_RANGE, "code0"
    if not _in(p.u_gain, 0, M18):
        return E_RANGE, "u_gain"
    if not _in(p.u_shift, 0, 40):
        return E_FORMAT, "u_shift"
    if not _in(p.poly_odd, 0, 1):
        return E_RANGE, "poly_odd"
    for j in range(5):
        if not _in(p.poly_c[j], -M18, M18):
            return E_RANGE, f"poly_c[{j}]"
        if not _in(p.poly_f[j], 0, 30):
            return E_FORMAT, f"poly_f[{j}]"
    if not (_in(p.arx_na, 0, 4) and _in(p.arx_nb, 1, 4) and _in(p.arx_nk, 0, 2)):
        return E_ORDER, "arx_order"
    for j in range(4):
        if not _in(p.arx_a[j], -M18, M18):
            return E_RANGE, f"arx_a[{j}]"
        if not _in(p.arx_b[j], -M18, M18):
            return E_RANGE, f"arx_b[{j}]"
    if not _in(p.arx_f, 0, 24):
        return E_FORMAT, "arx_f"
    for name in ("y_init", "u_init"):
        if not _in(getattr(p, name), -M18 - 1, M18):
            return E_RANGE, name
    for name in ("kp", "ki", "kd"):
        if not _in(getattr(p, name), 0, M18):
            return E_RANGE, name
        if not _in(getattr(p, name + "_f"), 0, 30):
            return E_FORMAT, name + "_f"
    if not _in(p.ad, 0, M18):
        return E_RANGE, "ad"
    if not (_in(p.i_min, -M18 - 1, M18) and _in(p.i_max, -M18 - 1, M18)):
        return E_RANGE, "i_limits"
    if not p.i_min < p.i_max:
        return E_LIMITS, "i_limits"
    return OK, ""


class FxError(InputError):
    """A parameter block rejected by validation (code as in C)."""

    def __init__(self, code: int, field_name: str, value):
        self.code = code
        super().__init__(field_name, value, f"a value inside its declared range (error {code}, docs/fixed-point.md)")


@dataclass
class FxPid:
    """The PID stage of spec section 'PID' (shared by paper A's and the mract chain)."""

    kp: int
    kp_f: int
    ki: int
    ki_f: int
    kd: int
    kd_f: int
    ad: int
    i_min: int
    i_max: int
    e_frac: int  # fraction bits of the error signal (12: torque; mract: Hall codes)
    w_sig: int = W_SIG  # width of r, y, e, dy (18 in paper A's chain, 32 in the mract chain)
    integ: int = 0
    d: int = 0
    y_prev: int = 0
    started: int = 0

    def step(self, r: int, y: int, ff: int = 0) -> int:
        """r, y in Q(e_frac) (w_sig bits), ff in Q3.28 s32; returns the current in Q3.14."""
        e = sat(r - y, self.w_sig)
        if not self.started:
            self.y_prev = y
            self.started = 1
        dy = sat(y - self.y_prev, self.w_sig)
        self.y_prev = y
        sh = ST_FRAC - self.e_frac
        self.d = sat(_fits(rshr(self.ad * self.d, 17) - rshr(self.kd * dy, self.kd_f - sh), 56), W_STATE)
        p = mul_sat(self.kp, e, self.kp_f - sh, W_ACC)
        inc = mul_sat(self.ki, e, self.ki_f - sh, W_STATE)
        integ = sat(self.integ + inc, W_STATE)
        u = _fits(ff + p + integ + self.d, W_ACC + 2)
        hi = self.i_max << (ST_FRAC - I_FRAC)
        lo = self.i_min << (ST_FRAC - I_FRAC)
        if u > hi:
            if e < 0:  # the error pulls back out of the limit: the integrator follows
                self.integ = integ
            u = hi
        elif u < lo:
            if e > 0:
                self.integ = integ
            u = lo
        else:
            self.integ = integ
        # the integrator alone never holds more than the output range
        self.integ = sat(min(max(self.integ, lo - ff), hi - ff), W_STATE)
        return rshr(u, ST_FRAC - I_FRAC)


class PaperAFx:
    """Paper A's chain in fixed point: `step(hall_code, t_ref) -> (t_s, t_hat, i_cmd)`.

    hall_code: the Hall ADC code (saturated to 0..2^bits-1); t_ref: torque reference, s18 Q5.12.
    Returns T_s and T^ (Q5.12) and the current command (Q3.14). Raises FxError for a bad block.
    """

    def __init__(self, p: PaperAParams):
        code, name = validate_paper_a(p)
        if code != OK:
            raise FxError(code, name, getattr(p, name.split("[")[0], None))
        self.p = p
        self.reset()

    def reset(self):
        p = self.p
        self.y = [p.y_init] * 4  # y[j] = T^(t-1-j)
        self.u = [p.u_init] * 6  # u[j] = T_s(t-j) after the shift
        self.pid = FxPid(p.kp, p.kp_f, p.ki, p.ki_f, p.kd, p.kd_f, p.ad, p.i_min, p.i_max, TQ_FRAC)

    def static(self, hall_code: int) -> int:
        p = self.p
        code = min(max(hall_code, 0), (1 << p.adc_bits) - 1)
        x = code - p.code0
        u = min(rshr(abs(x) * p.u_gain, p.u_shift), 1 << U_FRAC)
        c, f = p.poly_c, p.poly_f
        h = c[4]
        for j in (3, 2, 1, 0):  # Horner, stage j in Q(f_j)
            h = sat(_fits(c[j] + rshr(_fits(h * u, 56), U_FRAC + f[j + 1] - f[j]), 56), W_SIG)
        ts = sat(rshr(h, f[0] - TQ_FRAC), W_SIG)
        return sat(-ts, W_SIG) if (p.poly_odd and x < 0) else ts  # -(-2^17) saturates

    def arx(self, ts: int) -> int:
        p = self.p
        self.u = [ts] + self.u[:-1]
        acc = 0
        for j in range(p.arx_nb):
            acc += p.arx_b[j] * self.u[p.arx_nk + j]
        for j in range(p.arx_na):
            acc -= p.arx_a[j] * self.y[j]
        t_hat = sat(rshr(_fits(acc, W_ACC), p.arx_f), W_SIG)
        if p.arx_na:
            self.y = [t_hat] + self.y[:-1]
        return t_hat

    def step(self, hall_code: int, t_ref: int) -> tuple[int, int, int]:
        ts = self.static(hall_code)
        t_hat = self.arx(ts)
        i_cmd = self.pid.step(sat(t_ref, W_SIG), t_hat)
        return ts, t_hat, i_cmd

    INPUTS = ("hall_code", "t_ref")
    OUTPUTS = ("t_s", "t_hat", "i_cmd", "integ", "d")

    def row(self, hall_code: int, t_ref: int) -> tuple[int, ...]:
        """One golden-vector row's outputs: step's outputs, then the PID state after it."""
        return (*self.step(hall_code, t_ref), self.pid.integ, self.pid.d)


# ---------------------------------------------------------------------------------------------
# conversion of the float controllers


@dataclass(frozen=True)
class Adc:
    """The firmware's Hall ADC (a datasheet value of the rig, as the amplifier's rated current)."""

    bits: int = 12
    range_V: float = 5.0

    @property
    def lsb_V(self) -> float:
        return self.range_V / ((1 << self.bits) - 1)

    def code(self, volts: float) -> int:
        return min(max(round_half_away(volts / self.lsb_V), 0), (1 << self.bits) - 1)


BINGHAM_B_MAX_T = 1.1643388566  # the MRF-132DG fit's clip (sysid.models)
BINGHAM_P = (0.1442, 13.708, 158.79, -176.51, 52.962)  # its kPa polynomial, ascending powers


def _static_poly(static, adc: Adc):
    """(odd, x_clip codes, c_0..c_4 in N m per u^j) of a float static estimator over u = |x|/x_clip."""
    from mract.sysid.models import BinghamHallEstimator, StaticHallEstimator

    if isinstance(static, StaticHallEstimator):  # paper A eq. 3-5: T_s = k (V - V0), odd
        x_clip = float((1 << adc.bits) - 1)
        return 1, x_clip, [0.0, static.k_Nm_per_V * adc.lsb_V * x_clip, 0.0, 0.0, 0.0]
    if isinstance(static, BinghamHallEstimator):  # k tau_y(s |V - V0|) + T0, tau_y clipped at B_max
        x_clip = BINGHAM_B_MAX_T / (static.s_T_per_V * adc.lsb_V)
        c = [static.k_Nm_per_kPa * pj * BINGHAM_B_MAX_T ** j for j, pj in enumerate(BINGHAM_P)]
        c[0] += static.t0_Nm
        return 0, x_clip, c
    raise InputError("static estimator", type(static).__name__, "StaticHallEstimator or BinghamHallEstimator")


def _stage_fracs(c: list[float]) -> list[int]:
    """Per Horner stage the fraction count that holds max |h_j(u)| over 0 <= u <= 1 (5 % margin)."""
    us = [k / 512.0 for k in range(513)]
    fr = []
    for j in range(5):
        peak = max(abs(sum(c[i] * u ** (i - j) for i in range(j, 5))) for u in us)
        peak = max(peak * 1.05, abs(c[j]), 1e-9)
        f = min(30, int(math.floor(math.log2(M18 / peak))))
        if f < 0:
            raise InputError("static polynomial", peak, f"Horner stage {j} within +-{M18} at 0 fraction bits")
        fr.append(f)
    return fr



# ---------------------------------------------------------------------------------------------
# paper C's chain: encoder velocity PI -> antagonistic allocation -> per-clutch coil current loop
# (DRV8874 duty), motor speed limit (eq. 15) and kinetic-energy monitor (eq. 11)

VEL_FRAC = 24  # joint velocity state, s32 Q7.24 rad/s
W16 = 16  # volts, torque, motor speed: s32 Q15.16
DUTY_FULL = 1 << 14  # duty Q1.14, +-1.0


@dataclass
class CoilParams:
    """The coil current loop's block (`mract_fx_coil_params`): the fields of the same names in
    paper C's block; a DRV8874 driver for any chain uses it alone."""

    r: int  # s18 >= 0: coil resistance, V per A
    r_f: int
    l_dt: int  # s18 >= 0: L/dt, V per (A per tick)
    l_dt_f: int
    ckp: int  # s18 >= 0: Kp, V per A
    ckp_f: int
    cki: int  # s18 >= 0: Ki dt, V per A per tick
    cki_f: int
    v_sup: int  # Q15.16 V > 0
    inv_vsup: int  # s18 > 0: 1/V_sup
    inv_vsup_f: int

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def coil_params(p) -> CoilParams:
    return CoilParams(**{f.name: getattr(p, f.name) for f in fields(CoilParams)})


def validate_coil(p: CoilParams) -> tuple[int, str]:
    for name, lo in (("r", 0), ("l_dt", 0), ("ckp", 0), ("cki", 0), ("inv_vsup", 1)):
        if not _in(getattr(p, name), lo, M18):
            return E_RANGE, name
        if not _in(getattr(p, name + "_f"), 0, 30):
            return E_FORMAT, name + "_f"
    if not _in(p.v_sup, 1, S32_MAX):
        return E_RANGE, "v_sup"
    return OK, ""


class FxCoil:
    """The coil current loop (spec section 3, steps 10-16): `step(i_ref, i_meas) -> duty` (Q1.14),
    i_ref and i_meas in Q3.14; PI with R/L feedforward, clamped to the supply."""

    INPUTS = ("i_ref", "i_meas")
    OUTPUTS = ("duty", "ci")

    def __init__(self, p: CoilParams):
        code, name = validate_coil(p)
        if code != OK:
            raise FxError(code, name, getattr(p, name, None))
        self.p = p
        self.reset()

    def reset(self):
        self.ci = 0
        self.i_prev = 0

    def step(self, i_ref: int, i_meas: int) -> int:
        p = self.p
        i_ref, i_meas = sat(i_ref, W_STATE), sat(i_meas, W_STATE)
        e = sat(i_ref - i_meas, W_STATE)
        di = sat(i_ref - self.i_prev, W_STATE)
        self.i_prev = i_ref
        v_ff = mul_sat(p.r, i_ref, p.r_f + I_FRAC - W16, W_STATE) + mul_sat(p.l_dt, di, p.l_dt_f + I_FRAC - W16, W_STATE)
        ci = sat(self.ci + mul_sat(p.cki, e, p.cki_f + I_FRAC - W16, W_STATE), W_STATE)
        v = _fits(v_ff + mul_sat(p.ckp, e, p.ckp_f + I_FRAC - W16, W_STATE) + ci, 35)
        if v > p.v_sup:
            if e < 0:
                self.ci = ci
            v = p.v_sup
        elif v < -p.v_sup:
            if e > 0:
                self.ci = ci
            v = -p.v_sup
        else:
            self.ci = ci
        self.ci = min(max(self.ci, -p.v_sup), p.v_sup)
        duty = mul_sat(p.inv_vsup, v, p.inv_vsup_f + W16 - 14, W_STATE)
        return min(max(duty, -DUTY_FULL), DUTY_FULL)

    def row(self, i_ref: int, i_meas: int) -> tuple[int, int]:
        return self.step(i_ref, i_meas), self.ci


@dataclass
class PaperCParams:
    """Integer parameter block of paper C's chain (field order = `mract_fx_paper_c_params`)."""

    enc_k: int  # s18 > 0: rad/s per (encoder count per tick)
    enc_k_f: int
    a_vel: int  # 0..2^17-1: dt/(tau_vel + dt) in Q0.17
    kp: int  # s18 >= 0: N m per rad/s
    kp_f: int
    ki: int  # s18 >= 0: Ki dt, N m per rad/s per tick
    ki_f: int
    kff: int  # s18 >= 0: damping feedforward, N m per rad/s
    kff_f: int
    int_lim: int  # s32 Q15.16 N m, >= 0: integrator limit
    inv_kt: int  # s18 > 0: 1/k_T, A per N m
    inv_kt_f: int
    bias: int  # Q3.14 A, 0 <= bias < i_max
    deadband: int  # Q15.16 N m, >= 0
    i_max: int  # Q3.14 A: the current limit, 0 < i_max <= 8 A
    r: int  # s18 >= 0: coil resistance, V per A
    r_f: int
    l_dt: int  # s18 >= 0: L/dt, V per (A per tick)
    l_dt_f: int
    ckp: int  # s18 >= 0: current-loop Kp, V per A
    ckp_f: int
    cki: int  # s18 >= 0: current-loop Ki dt, V per A per tick
    cki_f: int
    v_sup: int  # Q15.16 V > 0: H-bridge supply (voltage clamp)
    inv_vsup: int  # s18 > 0: 1/V_sup, per volt
    inv_vsup_f: int
    motor_max: int  # Q15.16 rad/s >= 0: paper C eq. 15 limit (min with the motor's rating)
    j_half: int  # s18 >= 0: J/2, kg m^2
    j_half_f: int
    lambda_max: int  # Q7.24 J > 0: the energy bound of eq. 11

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}



def validate_paper_c(p: PaperCParams) -> tuple[int, str]:
    """(error code, field); OK and "" for a valid block (C's init checks the same, in this order)."""
    coefs = (("enc_k", 1), ("kp", 0), ("ki", 0), ("kff", 0), ("inv_kt", 1), ("r", 0), ("l_dt", 0), ("ckp", 0),
             ("cki", 0), ("inv_vsup", 1), ("j_half", 0))
    for name, lo in coefs:
        if not _in(getattr(p, name), lo, M18):
            return E_RANGE, name
        if not _in(getattr(p, name + "_f"), 0, 30):
            return E_FORMAT, name + "_f"
    if not _in(p.a_vel, 0, M18):
        return E_RANGE, "a_vel"
    for name in ("int_lim", "deadband", "motor_max"):
        if not _in(getattr(p, name), 0, S32_MAX):
            return E_RANGE, name
    if not _in(p.i_max, 1, M18):
        return E_RANGE, "i_max"
    if not _in(p.bias, 0, M18):
        return E_RANGE, "bias"
    if not p.bias < p.i_max:
        return E_LIMITS, "bias"
    if not _in(p.v_sup, 1, S32_MAX):
        return E_RANGE, "v_sup"
    if not _in(p.lambda_max, 1, S32_MAX):
        return E_RANGE, "lambda_max"
    return OK, ""


class PaperCFx:
    """Paper C's chain: `row(q_count, v_ref, i0_meas, i1_meas, motor_req)` -> outputs (OUTPUTS).

    q_count: encoder counts (int32, multi-turn); v_ref, motor_req: Q15.16 rad/s; currents Q3.14.
    """

    INPUTS = ("q_count", "v_ref", "i0_meas", "i1_meas", "motor_req")
    OUTPUTS = ("vel", "torque", "i0_ref", "i1_ref", "duty0", "duty1", "motor_cmd", "e_k", "over", "integ", "ci0", "ci1")

    def __init__(self, p: PaperCParams):
        code, name = validate_paper_c(p)
        if code != OK:
            raise FxError(code, name, getattr(p, name, None))
        self.p = p
        self.reset()

    def reset(self):
        self.q_prev = 0
        self.vel = 0
        self.integ = 0
        self.coils = [FxCoil(coil_params(self.p)), FxCoil(coil_params(self.p))]
        self.started = 0

    def row(self, q_count: int, v_ref: int, i0_meas: int, i1_meas: int, motor_req: int) -> tuple[int, ...]:
        p = self.p
        q = sat(q_count, W_STATE)
        if not self.started:
            self.q_prev = q
            self.started = 1
        dq = sat(q - self.q_prev, W_SIG)  # counts this tick
        self.q_prev = q
        raw = mul_sat(p.enc_k, dq, p.enc_k_f - VEL_FRAC, W_STATE)  # rad/s Q24
        self.vel = sat(self.vel + rshr(p.a_vel * _fits(raw - self.vel, 33), 17), W_STATE)
        v_ref = sat(v_ref, W_STATE)
        e = sat((v_ref << (VEL_FRAC - W16)) - self.vel, W_STATE)  # Q24 rad/s
        integ = sat(self.integ + mul_sat(p.ki, e, p.ki_f + VEL_FRAC - W16, W_STATE), W_STATE)
        self.integ = min(max(integ, -p.int_lim), p.int_lim)
        torque = sat(_fits(mul_sat(p.kp, e, p.kp_f + VEL_FRAC - W16, W_STATE) + self.integ
                           + mul_sat(p.kff, v_ref, p.kff_f, W_STATE), 34), W_STATE)  # Q16 N m
        # antagonistic allocation (paper C eq. 3): the driving clutch carries bias + (|T| - db)/k_T
        mag = sat(abs(torque), W_STATE)
        extra = 0 if mag <= p.deadband else mul_sat(p.inv_kt, mag - p.deadband, p.inv_kt_f + W16 - I_FRAC, W_STATE)
        drive = min(sat(p.bias + extra, W_STATE), p.i_max)
        i0_ref, i1_ref = (drive, p.bias) if torque >= 0 else (p.bias, drive)
        duty0 = self.coils[0].step(i0_ref, i0_meas)
        duty1 = self.coils[1].step(i1_ref, i1_meas)
        motor = min(max(sat(motor_req, W_STATE), -p.motor_max), p.motor_max)  # eq. 15
        v12 = rshr(self.vel, VEL_FRAC - 12)  # eq. 11: E_k = J/2 q'^2, in Q24 J
        e_k = mul_sat(p.j_half, v12 * v12, p.j_half_f, W_STATE)
        return (self.vel, torque, i0_ref, i1_ref, duty0, duty1, motor, e_k, int(e_k > p.lambda_max),
                self.integ, self.coils[0].ci, self.coils[1].ci)


def paper_c_from_gains(g) -> PaperCParams:
    """The integer block of a float paper-C chain (`control.paper_c_chain.PaperCGains`)."""
    q = lambda v, name: quantize(v, name)
    enc_k, enc_f = q(2.0 * math.pi / 2.0 ** g.enc_bits / g.dt, "enc_k")
    kp, kp_f = q(g.kp, "kp")
    ki, ki_f = q(g.ki * g.dt, "ki_dt")
    kff, kff_f = q(g.kff, "kff")
    inv_kt, inv_kt_f = q(1.0 / g.torque_per_a, "inv_kt")
    r, r_f = q(g.r_ohm, "r")
    l_dt, l_dt_f = q(g.l_h / g.dt, "l_dt")
    ckp, ckp_f = q(g.ckp, "current kp")
    cki, cki_f = q(g.cki * g.dt, "current ki_dt")
    inv_vsup, inv_vsup_f = q(1.0 / g.v_supply, "inv_vsup")
    j_half, j_half_f = q(0.5 * g.inertia, "j_half")
    s32 = lambda v, frac, name: _s32(v, frac, name)
    return PaperCParams(
        enc_k=enc_k, enc_k_f=enc_f, a_vel=min(round_half_away(g.dt / (g.tau_vel_s + g.dt) * (1 << 17)), M18),
        kp=kp, kp_f=kp_f, ki=ki, ki_f=ki_f, kff=kff, kff_f=kff_f, int_lim=s32(g.int_lim_Nm, W16, "int_lim"),
        inv_kt=inv_kt, inv_kt_f=inv_kt_f, bias=to_q(g.bias_a, I_FRAC), deadband=s32(g.deadband_nm, W16, "deadband"),
        i_max=to_q(g.i_max_a, I_FRAC), r=r, r_f=r_f, l_dt=l_dt, l_dt_f=l_dt_f, ckp=ckp, ckp_f=ckp_f,
        cki=cki, cki_f=cki_f, v_sup=s32(g.v_supply, W16, "v_sup"), inv_vsup=inv_vsup, inv_vsup_f=inv_vsup_f,
        motor_max=s32(g.motor_max_rad_s, W16, "motor_max"), j_half=j_half, j_half_f=j_half_f,
        lambda_max=s32(g.lambda_max_j, VEL_FRAC, "lambda_max"))


def _s32(value: float, frac: int, name: str) -> int:
    m = round_half_away(value * 2.0 ** frac)
    if not -(1 << 31) <= m <= S32_MAX:
        raise InputError(name, value, f"within s32 Q{31 - frac}.{frac}")
    return m


# ---------------------------------------------------------------------------------------------
# the mract chain: torque reference -> Hall target (inverse map) -> lead -> hysteresis-branch
# inverse -> creep inverse -> feedforward current + PI on the filtered Hall reading

H_FRAC = 12  # Hall signals in ADC codes, s32 Q19.12
MAP_MAX = 64  # breakpoints per map


@dataclass
class FxMap:
    """An increasing piecewise-linear map used through its inverse: x(y) = x_k + s_k (y - y_k)."""

    n: int  # 2..MAP_MAX breakpoints
    y: list  # s32, strictly increasing (the map's values: what the inverse reads)
    x: list  # s32 (what the inverse returns)
    s: list  # s18 slopes (x_{k+1} - x_k)/(y_{k+1} - y_k) per segment, n - 1 of them
    s_f: list  # their fraction counts 0..40

    def inverse(self, w: int) -> int:
        """The segment is the last k <= n - 2 with y_k <= w (k = 0 below y_0): ends extrapolate."""
        k = 0
        for j in range(1, self.n - 1):
            if self.y[j] <= w:
                k = j
        return sat(self.x[k] + rshr(_fits(self.s[k] * sat(w - self.y[k], W_STATE), 56), self.s_f[k]), W_STATE)


def _map_ok(m) -> bool:
    if not (isinstance(m.n, int) and 2 <= m.n <= MAP_MAX and len(m.y) == len(m.x) == MAP_MAX
            and len(m.s) == len(m.s_f) == MAP_MAX - 1):
        return False
    if not all(_in(v, -(1 << 31), S32_MAX) for v in m.y + m.x):
        return False
    if not all(m.y[k] < m.y[k + 1] for k in range(m.n - 1)):
        return False
    return all(_in(m.s[k], -M18, M18) and _in(m.s_f[k], 0, 40) for k in range(m.n - 1))


@dataclass
class MractParams:
    """Integer parameter block of the mract chain (field order = `mract_fx_mract_params`)."""

    adc_bits: int  # 1..16
    t_lo: int  # Q15.16 N m: the identified floor the reference is clamped to
    t_hi: int  # Q15.16 N m: the ceiling, t_lo < t_hi
    t_of_h: FxMap  # torque(Hall): y torque Q15.16, x Hall Q19.12 codes
    h_up: FxMap  # Hall(current), ascending branch: y Hall Q19.12, x current Q3.14
    h_down: FxMap  # descending branch
    hyst: int  # 0/1: switch branches by the sign of dV_ref/dt
    dv_th: int  # >= 0, Hall Q19.12 codes per tick (dv's unit): the branch-switch threshold
    ad: int  # 0..2^17-1: tau_d/(tau_d + dt) in Q0.17 (lead's derivative filter)
    gd: int  # s18 >= 0: 1 - a, dv in codes per tick (the conversion: 2^17 - ad, gd_f = 17)
    gd_f: int
    tau_e: int  # s18 >= 0: the eddy lag in ticks, tau_e/dt
    tau_e_f: int
    creep: int  # 0/1: the creep inverse is on
    f_c: int  # 0..2^17-1: the slow fraction f in Q0.17
    inv_1mf: int  # s18 > 0: 1/(1 - f)
    inv_1mf_f: int
    k_c: int  # s18 >= 0: 1 - exp(-dt/tau_c) (slow part's step)
    k_c_f: int  # 0..40
    k_h: int  # s18 >= 0: 1 - exp(-dt/tau_hall) (expected reading's sensor lag)
    k_h_f: int
    k_f: int  # s18 >= 0: 1 - exp(-dt/tau_f) (Hall low-pass of the loop)
    k_f_f: int
    kp: int  # s18 >= 0: A per code, kp_f 16..30
    kp_f: int
    ki: int  # s18 >= 0: Ki dt, ki_f 16..30
    ki_f: int
    i_max: int  # Q3.14 > 0: the current limit (both signs)

    def to_dict(self) -> dict:
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, FxMap):
                for g in fields(FxMap):
                    out[f"{f.name}_{g.name}"] = getattr(v, g.name)
            else:
                out[f.name] = v
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "MractParams":
        kw = {}
        for f in fields(cls):
            if f.name in ("t_of_h", "h_up", "h_down"):
                kw[f.name] = FxMap(**{g.name: d[f"{f.name}_{g.name}"] for g in fields(FxMap)})
            else:
                kw[f.name] = d[f.name]
        return cls(**kw)


def validate_mract(p: MractParams) -> tuple[int, str]:
    if not _in(p.adc_bits, 1, 16):
        return E_RANGE, "adc_bits"
    if not (_in(p.t_lo, -(1 << 31), S32_MAX) and _in(p.t_hi, -(1 << 31), S32_MAX)):
        return E_RANGE, "t_lo"
    if not p.t_lo < p.t_hi:
        return E_LIMITS, "t_hi"
    for name in ("t_of_h", "h_up", "h_down"):
        m = getattr(p, name)
        if not _map_ok(m):
            return E_RANGE, name
    for name in ("hyst", "creep"):
        if not _in(getattr(p, name), 0, 1):
            return E_RANGE, name
    if not _in(p.dv_th, 0, S32_MAX):
        return E_RANGE, "dv_th"
    for name in ("ad", "f_c"):
        if not _in(getattr(p, name), 0, M18):
            return E_RANGE, name
    for name, lo, flo, fhi in (("gd", 0, 0, 30), ("tau_e", 0, 0, 30), ("inv_1mf", 1, 0, 30), ("k_c", 0, 0, 40),
                               ("k_h", 0, 0, 40), ("k_f", 0, 0, 40), ("kp", 0, 16, 30), ("ki", 0, 16, 30)):
        if not _in(getattr(p, name), lo, M18):
            return E_RANGE, name
        if not _in(getattr(p, name + "_f"), flo, fhi):
            return E_FORMAT, name + "_f"
    if not _in(p.i_max, 1, M18):
        return E_RANGE, "i_max"
    return OK, ""


class MractFx:
    """The mract chain: `row(hall_code, t_ref)` -> OUTPUTS; t_ref Q15.16 N m, hall_code the ADC code."""

    INPUTS = ("hall_code", "t_ref")
    OUTPUTS = ("v_ref", "v_s", "i_ff", "i_cmd", "integ", "x_s")

    def __init__(self, p: MractParams):
        code, name = validate_mract(p)
        if code != OK:
            raise FxError(code, name, getattr(p, name, None))
        self.p = p
        self.reset()

    def reset(self):
        p = self.p
        self.pid = FxPid(p.kp, p.kp_f, p.ki, p.ki_f, 0, 16, 0, -p.i_max, p.i_max, H_FRAC, W_STATE)
        self.started = 0
        self.v_prev = self.dv = self.x_s = 0
        self.rising = 1
        self.v_exp = self.v_exp_f = self.v_meas_f = 0

    def row(self, hall_code: int, t_ref: int) -> tuple[int, ...]:
        p = self.p
        code = min(max(hall_code, 0), (1 << p.adc_bits) - 1)
        v_hall = code << H_FRAC
        r = min(max(sat(t_ref, W_STATE), p.t_lo), p.t_hi)  # 1: clamp to floor and ceiling
        v_ref = p.t_of_h.inverse(r)  # 2: the Hall reading that gives r
        if not self.started:
            self.started = 1
            self.v_prev = v_ref
            self.v_exp = self.v_exp_f = v_ref
            self.v_meas_f = v_hall
        # 3: lead: dv = a dv + (1 - a) (v_ref - v_prev); v_s = v_ref + (tau_e/dt) dv  (dv in codes per tick Q12,
        # so it never outgrows the reference's step: issue 18; it was codes/s and clipped at 2^19 codes/s)
        self.dv = sat(rshr(p.ad * self.dv, 17) + mul_sat(p.gd, sat(v_ref - self.v_prev, W_STATE), p.gd_f, W_STATE),
                      W_STATE)
        self.v_prev = v_ref
        v_s = sat(v_ref + mul_sat(p.tau_e, self.dv, p.tau_e_f, W_STATE), W_STATE)
        # 4: hysteresis branch by the sign of dv
        if p.hyst:
            if self.dv > p.dv_th:
                self.rising = 1
            elif self.dv < -p.dv_th:
                self.rising = 0
        branch = p.h_up if (self.rising or not p.hyst) else p.h_down
        i_ff = branch.inverse(v_s)  # Q3.14
        # 5: creep inverse: (i_ff - f x_s)/(1 - f), x_s in Q3.28
        if p.creep:
            fx_s = rshr(p.f_c * rshr(self.x_s, ST_FRAC - I_FRAC), 17)
            i_ff = mul_sat(p.inv_1mf, sat(i_ff - fx_s, W_STATE), p.inv_1mf_f, W_STATE)
        i_ff = min(max(i_ff, -p.i_max), p.i_max)
        # 6: the expected reading (identified Hall lag) and the same low-pass on both
        self.v_exp = sat(self.v_exp + mul_sat(p.k_h, sat(v_ref - self.v_exp, W_STATE), p.k_h_f, W_STATE), W_STATE)
        self.v_exp_f = sat(self.v_exp_f + mul_sat(p.k_f, sat(self.v_exp - self.v_exp_f, W_STATE), p.k_f_f, W_STATE),
                           W_STATE)
        self.v_meas_f = sat(self.v_meas_f + mul_sat(p.k_f, sat(v_hall - self.v_meas_f, W_STATE), p.k_f_f, W_STATE),
                            W_STATE)
        # 7: PI on the filtered reading, feedforward i_ff, output +-i_max (spec's PID stage)
        i = self.pid.step(self.v_exp_f, self.v_meas_f, ff=i_ff << (ST_FRAC - I_FRAC))
        # 8: the slow part follows the applied current
        if p.creep:
            self.x_s = sat(self.x_s + mul_sat(p.k_c, sat((i << (ST_FRAC - I_FRAC)) - self.x_s, W_STATE), p.k_c_f,
                                              W_STATE), W_STATE)
        return v_ref, v_s, i_ff, i, self.pid.integ, self.x_s


def fx_map(xs, ys, x_frac: int, y_frac: int, name: str) -> FxMap:
    """An FxMap through the float breakpoints (x_k, y_k), x in Q(x_frac), y in Q(y_frac) units.

    Breakpoints whose rounded y does not increase are dropped (the float map's monotone fix makes
    flat stretches strictly increasing by 1e-9, below the integer resolution); slopes come from the
    integer breakpoints, so the integer map passes through them exactly.
    """
    X, Y = [], []
    for xv, yv in zip(xs, ys):
        xi, yi = _s32(xv, x_frac, name + ".x"), _s32(yv, y_frac, name + ".y")
        if not Y or yi > Y[-1]:
            X.append(xi)
            Y.append(yi)
    if len(X) < 2:
        raise InputError(name, len(X), "a map with >= 2 distinct breakpoints")
    if len(X) > MAP_MAX:  # keep every k-th point and both ends
        keep = sorted({round(j * (len(X) - 1) / (MAP_MAX - 1)) for j in range(MAP_MAX)})
        X, Y = [X[k] for k in keep], [Y[k] for k in keep]
    sl = [quantize((X[k + 1] - X[k]) / (Y[k + 1] - Y[k]), f"{name} slope", max_frac=40) for k in range(len(X) - 1)]
    pad = MAP_MAX - len(X)
    return FxMap(len(X), Y + [Y[-1]] * pad, X + [X[-1]] * pad, [m for m, _ in sl] + [0] * (pad + 0),
                 [f for _, f in sl] + [0] * pad)
