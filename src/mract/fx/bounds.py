"""Quantization-error bounds between the fixed-point chains and the float controllers they were
converted from (docs/fixed-point.md, "Quantization error").

Paper A's chain, for identical ADC codes:

* static map: |T_s,fx - T_s,float| <= E_s = max|P'| du + sum_j 2^-f_j + 2^-13, with
  du = 0.5/x_clip (code0 rounding) + eps_g (u_gain's relative error) + 2^-17 (u's rounding);
  the sum holds each coefficient's rounding (half an LSB of stage j) and each Horner stage's;
* ARX (a stable linear recursion): the difference obeys e = (1/A)(B e_s + dB u - dA y + r), so
  |T^_fx - T^_float| <= E_est = ||1/A||_1 (||b||_1 E_s + sum|db_j| U + sum|da_j| Y + 2^-13 + e_0),
  ||1/A||_1 the l1 norm of 1/A(q)'s impulse response, U and Y bounds on |T_s| and |T^|, e_0 the
  init state's rounding;
* closed loop: the integer loop is the float loop with an estimate disturbance |d| <= E_est and a
  current disturbance of half an LSB of Q3.14, so the tracking RMSEs differ by at most
  M_T E_est + K_i 2^-15 A, M_T the closed loop's peak gain from the estimate to the torque and K_i
  the identified dT/di. M_T is not known without a plant model; M_T = 2 (6 dB) is assumed and
  the tests check the bound on closed-loop runs.

Paper C's velocity estimate and allocation (`paper_c_bounds`) and the mract chain's inverse maps
(`map_inverse_bound`) have static bounds. The recursive stages -- filters, integrators, the PI stages
with conditional integration, the coil current loops -- have running bounds (`CoilBound`,
`PaperCBound`, `MractBound`, `PidBound`): computed tick by tick along the float twin's trajectory for
the same inputs (the section "running bounds" below states the rules and assumptions).
"""

from __future__ import annotations

import math

import numpy as np

from mract.fx import oracle as fx

M_T_ASSUMED = 2.0


def _impulse_l1(a, b=(1.0,), n: int = 4000) -> float:
    """||B(q)/A(q)||_1 over n samples (1/A stable: the tail is below 1e-12 by then, checked)."""
    h = np.zeros(n)
    x = np.zeros(n)
    x[0] = 1.0
    for t in range(n):
        acc = sum(b[j] * x[t - j] for j in range(len(b)) if t - j >= 0)
        acc -= sum(a[j] * h[t - 1 - j] for j in range(len(a)) if t - 1 - j >= 0)
        h[t] = acc
    if not np.all(np.isfinite(h)) or abs(h[-1]) > 1e-9:
        return math.inf  # not stable: no bound
    return float(np.sum(np.abs(h)))


def paper_a_static_exhaustive(p: fx.PaperAParams, static, adc: fx.Adc) -> tuple[float, float]:
    """(max |T_s,fx - T_s,float| over every ADC code, max |T_s| over them), N m."""
    c = fx.PaperAFx(p)
    worst = peak = 0.0
    for code in range(1 << adc.bits):
        ts = c.static(code) * 2.0 ** -fx.TQ_FRAC
        worst = max(worst, abs(ts - static(code * adc.lsb_V)))
        peak = max(peak, abs(ts))
    return worst, peak


def paper_a_bounds(ctrl, p: fx.PaperAParams, adc: fx.Adc) -> dict:
    """E_s (analytic), the exhaustive static error, E_est and the closed-loop RMSE bound, N m."""
    odd, x_clip, c = fx._static_poly(ctrl.est.static, adc)
    us = np.linspace(0.0, 1.0, 2001)
    dp = max(abs(sum(j * c[j] * u ** (j - 1) for j in range(1, 5))) for u in us)
    eps_g = abs(p.u_gain * 2.0 ** -p.u_shift * x_clip / 2.0 ** fx.U_FRAC - 1.0)
    du = 0.5 / x_clip + eps_g + 2.0 ** -17
    e_s = dp * du + sum(2.0 ** -f for f in p.poly_f) + 2.0 ** -13
    worst, u_max = paper_a_static_exhaustive(p, ctrl.est.static, adc)
    a, b = list(ctrl.est.a), list(ctrl.est.b)
    da = [abs(p.arx_a[j] * 2.0 ** -p.arx_f - a[j]) for j in range(len(a))]
    db = [abs(p.arx_b[j] * 2.0 ** -p.arx_f - b[j]) for j in range(len(b))]
    inv_a = _impulse_l1(a)
    y_max = _impulse_l1(a, b) * u_max
    e0 = 2.0 ** -13 * (sum(abs(v) for v in a) + sum(abs(v) for v in b))
    e_est = inv_a * (sum(abs(v) for v in b) * e_s + sum(db) * u_max + sum(da) * y_max + 2.0 ** -13 + e0)
    k_i = ctrl.k_op
    return {"static_bound_Nm": e_s, "static_exhaustive_Nm": worst, "estimate_bound_Nm": e_est,
            "rmse_bound_Nm": M_T_ASSUMED * e_est + k_i * 2.0 ** -15, "arx_l1": inv_a}


# ---------------------------------------------------------------------------------------------
# paper C: the velocity estimate and the allocation


def paper_c_bounds(g, p: fx.PaperCParams, max_counts_per_tick: int) -> dict:
    """Bounds of paper C's chain against its float twin (control.paper_c_chain) for identical inputs.

    Velocity (identical encoder counts, |dq| <= max_counts_per_tick): raw = k_enc dq differs by
    |dk| |dq| + 2^-25 (rounding); the filter v += a (raw - v) is a stable first-order recursion, so
    |v_fx - v_float| <= E_vel = (a E_raw + |da| 2 R + 2^-25) / a, R = k_enc max|dq| the largest |raw|.
    Allocation (identical torque T): |i_fx - i_float| <= E_i = |d(1/k_T)| |T_max| + |d bias| + 2^-15
    + 2^-15 (T's own Q15.16 rounding through 1/k_T is below 2^-17 / k_T, folded in), T_max the torque
    that reaches i_max.
    """
    k_enc = 2.0 * math.pi / 2.0 ** g.enc_bits / g.dt
    dk = abs(p.enc_k * 2.0 ** -p.enc_k_f - k_enc)
    a = g.dt / (g.tau_vel_s + g.dt)
    da = abs(p.a_vel * 2.0 ** -17 - a)
    r_max = k_enc * max_counts_per_tick
    e_raw = dk * max_counts_per_tick + 2.0 ** -25
    e_vel = (a * e_raw + da * 2.0 * r_max + 2.0 ** -25) / a
    inv_kt = 1.0 / g.torque_per_a
    d_inv = abs(p.inv_kt * 2.0 ** -p.inv_kt_f - inv_kt)
    t_max = g.deadband_nm + (g.i_max_a - g.bias_a) * g.torque_per_a
    e_i = d_inv * t_max + abs(p.bias * 2.0 ** -14 - g.bias_a) + 2.0 ** -15 + inv_kt * 2.0 ** -17 + 2.0 ** -15
    return {"velocity_bound_rad_s": e_vel, "current_bound_A": e_i}


# ---------------------------------------------------------------------------------------------
# the mract chain: its inverse maps


def map_inverse_bound(m: fx.FxMap, xs, ys, x_frac: int, y_frac: int, w_lo: int, w_hi: int) -> float:
    """Bound on |x_fx(w) - x_float(w)| (in x's LSBs) for w in [w_lo, w_hi] (y's integer units): the
    float map through (xs, ys) and the integer map `m` built from them, both extrapolating linearly.

    The integer map is the line through its integer breakpoints on each segment, evaluated with a
    quantized slope and one final rounding. The difference between two piecewise-linear functions is
    piecewise linear, so its largest value over [w_lo, w_hi] lies on a knot of either map or an end:
    the bound is that maximum (the breakpoints' rounding and any breakpoints the conversion dropped
    show there), plus max_k |ds_k| span_k (the slope's quantization over the segment's reach), plus
    half an LSB (the final rounding).
    """
    X = [x * 2.0 ** x_frac for x in xs]
    Y = [y * 2.0 ** y_frac for y in ys]

    def line(w):  # the integer map before its slope is quantized
        k = 0
        for j in range(1, m.n - 1):
            if m.y[j] <= w:
                k = j
        return m.x[k] + (m.x[k + 1] - m.x[k]) / (m.y[k + 1] - m.y[k]) * (w - m.y[k])

    def flt(w):
        k = int(np.clip(np.searchsorted(Y, w, side="right") - 1, 0, len(Y) - 2))
        return X[k] + (X[k + 1] - X[k]) / (Y[k + 1] - Y[k]) * (w - Y[k])

    knots = [w for w in list(Y) + list(m.y[: m.n]) if w_lo <= w <= w_hi] + [w_lo, w_hi]
    gap = max(abs(line(w) - flt(w)) for w in knots)
    slope = 0.0
    for k in range(m.n - 1):
        ylo = w_lo if k == 0 else m.y[k]
        yhi = w_hi if k == m.n - 2 else m.y[k + 1]
        span = max(abs(ylo - m.y[k]), abs(yhi - m.y[k]))
        s_true = (m.x[k + 1] - m.x[k]) / (m.y[k + 1] - m.y[k])
        slope = max(slope, abs(m.s[k] * 2.0 ** -m.s_f[k] - s_true) * span)
    return gap + slope + 0.5


# ---------------------------------------------------------------------------------------------
# running bounds: the recursive stages (filters, integrators, the PI stages) tick by tick
#
# Every stage is a recursion x_k = F(x_{k-1}, in_k). The integer stage computes the same F with
# quantized coefficients (c_q = c + dc), rounded products (|r| <= half an LSB of the product's
# format) and exact sums, so its error e_k = x_fx - x_float obeys, tick by tick,
#     |e_k| <= sum over F's terms of  c_q |e_in| + |dc| |in_float| + (half an LSB)
# with |in_float| the float run's own value: the bound runs *along the float trajectory*, which the
# trackers below read from the float twin's state before and after each step. Three facts close it:
# * a first-order filter x += k (t - x) contracts: |e_k| <= |1 - k_q| |e_{k-1}| + ... , so over a
#   long run the bound settles at (rounding + coefficient terms)/k_q, it never grows without end;
# * a clamp min(max(x, lo), hi) is 1-Lipschitz jointly in (x, lo, hi):
#   |clamp(x, lo, hi) - clamp(x', lo', hi')| <= max(|x - x'|, |lo - lo'|, |hi - hi'|); when the float
#   value is beyond its limit by more than the bound, both sides sit on their limits and the bound
#   resets to the limits' own quantization (wind-up does not accumulate error);
# * conditional integration (integrate unless clamped and pushing further) is a switch: when the
#   float run's output is farther from the limit than the output's bound (and the error's sign is
#   certain) both sides switch alike; otherwise they may differ for that tick, by at most one float
#   increment (`_cond_integrator`), which the bound then carries.
# An integrator without a clamp has no contraction: its bound grows linearly, by the rounding and
# the gain's quantization per tick, as an integrator of a bounded input must. Assumptions: identical
# inputs (the same ADC codes, encoder counts and Q-format references); the float twin's own float64
# rounding (1e-16 relative) is negligible beside the LSBs. Saturation at a word's width is a clamp
# too: where a float value can leave its word's range (the mract chain's lead, paper C's torque)
# the bound adds the excess (`_excess`); the other stored values are held inside their words by the
# explicit clamps (currents, volts, duties, integrators) or by the sensors' ranges.


def _half(frac: int) -> float:
    """Half an LSB of Q(frac): the largest error of one round-half-away shift into that format."""
    return 2.0 ** -(frac + 1)


def _excess(y: float, frac: int, width: int = 32) -> float:
    """How far the float value y lies beyond the range of an s`width` Q(frac) word: saturation is
    1-Lipschitz, so |sat(x) - y| <= |x - y| + this (0 while y fits, the usual case)."""
    return max(0.0, abs(y) - ((1 << (width - 1)) - 1) * 2.0 ** -frac)


def _cond_integrator(e_c: float, e_inc: float, inc: float, u: float, e_k: float, lo: float, hi: float,
                     e_lim: float, err: float, e_err: float) -> float:
    """Bound on a conditionally integrated state C after one step (see the section comment).

    e_c: C's bound before the step; inc, e_inc: the float increment and its bound (so C' = C + inc
    has e_c + e_inc); u = K + C' the float output before its clamp, K its non-integrator part with
    bound e_k; lo, hi the float limits, e_lim their quantization; err, e_err the float error (its
    sign decides) and its bound. Where the two sides may decide differently (u within the output's
    bound of a limit) with the error's sign certain, say at the upper limit with err > 0: if the
    integer side integrates and the float one does not, K_fx + C_fx + inc_fx <= hi_fx and
    K + C + inc > hi give C_fx + inc_fx - C < inc + e_k + e_lim, and >= -e_c (inc_fx >= 0); the
    other way round likewise, so the bound is max(e_c + e_inc, |inc| + e_inc + e_k + e_lim): one
    increment, not one per tick. With the sign uncertain (|err| <= e_err, so inc itself is small) it
    is e_c + e_inc + |inc|."""
    e_cp = e_c + e_inc
    m = e_k + e_cp + e_lim  # the output's bound, and the limits'
    if lo + m < u < hi - m:
        return e_cp  # both integrate
    sure = abs(err) > e_err or (err == 0.0 and e_err == 0.0)
    if not sure or hi - lo <= 4.0 * m:  # (a range this narrow: near both limits at once)
        return e_cp + abs(inc)
    if u > hi + m or u < lo - m:  # both clamped: both decide by the same sign
        return e_cp if (err < 0.0 if u > hi else err > 0.0) else e_c
    if (u > 0.5 * (lo + hi)) == (err < 0.0):
        return e_cp  # near a limit with the error pulling back: both integrate either way
    return max(e_cp, abs(inc) + e_inc + e_k + e_lim)


class _Coef:
    """A coefficient: the float value v it was converted from, its integer value q = m 2^-f, d = |q - v|."""

    def __init__(self, m: int, f: int, value: float):
        self.v = float(value)
        self.q = m * 2.0 ** -f
        self.d = abs(self.q - self.v)


def _clamp(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def _pulls_back(u: float, lo: float, hi: float, err: float) -> bool:
    """Conditional integration's rule: integrate unless clamped with the error pushing further."""
    return (err < 0.0) if u > hi else (err > 0.0) if u < lo else True


class CoilBound:
    """Running bound of one coil current loop (`oracle.FxCoil`) against the float twin's
    (`paper_c_chain.PaperCFloat._coil`), spec section 3 steps 10-16; volts Q15.16, duty Q1.14.

    Per step, e_ref the bound on |i_ref,fx - i_ref| (0 for the coil chain alone, the allocation's
    for paper C's chain), i_meas identical:
        E_ff  = r_q e_ref + |dr| |i_ref| + l_q (e_ref + e_ref,prev) + |dl| |di| + 2 h16
        E_inc = cki_q e_ref + |dcki| |e| + h16,   E_v = E_ff + ckp_q e_ref + |dckp| |e| + h16 + E_C + E_inc
        E_C  <- conditional integration's bound (section comment), then the clamp: max(., dV)
        E_duty = inv_q max(E_v, dV) + |dinv| |v_out| + h14
    with h16 = 2^-17 V, h14 = 2^-15 (the roundings), dV = |V_sup,q - V_sup|.
    """

    def __init__(self, p, g):
        self.r = _Coef(p.r, p.r_f, g.r_ohm)
        self.l = _Coef(p.l_dt, p.l_dt_f, g.l_h / g.dt)
        self.kp = _Coef(p.ckp, p.ckp_f, g.ckp)
        self.ki = _Coef(p.cki, p.cki_f, g.cki * g.dt)
        self.inv = _Coef(p.inv_vsup, p.inv_vsup_f, 1.0 / g.v_supply)
        self.v_sup = g.v_supply
        self.d_vsup = abs(p.v_sup * 2.0 ** -fx.W16 - g.v_supply)
        self.e_c = 0.0  # |C_fx - C|
        self.e_prev = 0.0  # |i_prev,fx - i_prev|

    def step(self, ci: float, i_prev: float, i_ref: float, i_meas: float, e_ref: float = 0.0) -> dict:
        """Bounds after one step; ci, i_prev: the float loop's state *before* it, i_ref, i_meas its
        inputs. Returns the bounds {"duty", "ci"} and the float values {"duty_f", "ci_f"}."""
        h16, h14 = _half(fx.W16), _half(14)
        e = i_ref - i_meas
        di = i_ref - i_prev
        e_ff = (self.r.q * e_ref + self.r.d * abs(i_ref) + h16
                + self.l.q * (e_ref + self.e_prev) + self.l.d * abs(di) + h16)
        self.e_prev = e_ref
        inc = self.ki.v * e
        e_inc = self.ki.q * e_ref + self.ki.d * abs(e) + h16
        e_cp = self.e_c + e_inc
        v = self.r.v * i_ref + self.l.v * di + self.kp.v * e + ci + inc
        e_k = e_ff + self.kp.q * e_ref + self.kp.d * abs(e) + h16  # v's part besides the integrator
        e_v = e_k + e_cp
        V = self.v_sup
        c_new = _clamp(ci + inc if _pulls_back(v, -V, V, e) else ci, -V, V)
        e_c = _cond_integrator(self.e_c, e_inc, inc, v, e_k, -V, V, self.d_vsup, e, e_ref)
        self.e_c = min(max(e_c, self.d_vsup), 2.0 * V + self.d_vsup)  # the clamp; both sides within +-V
        v_out = _clamp(v, -V, V)
        e_vo = max(e_v, self.d_vsup)
        return {"duty": self.inv.q * e_vo + self.inv.d * abs(v_out) + h14, "ci": self.e_c,
                "duty_f": v_out / V, "ci_f": c_new}


def _follow(e_x: float, e_t: float, k: _Coef, dist: float, half: float) -> float:
    """x += k (t - x) in both arithmetics (`follow`, and the float twin's x = t + (x - t) a with
    a = 1 - k): |e'| <= |1 - k_q| |e_x| + k_q |e_t| + |dk| |t - x| + half, dist = |t - x| float."""
    return abs(1.0 - k.q) * e_x + k.q * e_t + k.d * dist + half


class PidBound:
    """Running bound of the PID stage (`oracle.FxPid`, spec section 2 steps 11-20) against
    `pid.PID`, for r and y with bounds e_r, e_y and a feedforward with bound e_ff, all in the float
    PID's units (the integer stage's e_frac/Q3.28 scaling is folded into its coefficients here).

        E_e = e_r + e_y;  E_D = ad_q E_D + |dad| |D| + kd_q (e_y + e_y,prev) + |dkd| |dy| + 2 h28
        E_P = kp_q E_e + |dkp| |e| + h28;  E_inc = ki_q E_e + |dki| |e| + h28
        E_I <- conditional integration (section comment), then the integrator's clamp to the
               output range less the feedforward: max(E_I, e_ff + e_lim)
        E_u = max(e_ff + E_P + E_D + E_I + E_inc, e_lim) + h14 (u holds the candidate I + inc;
              h14 the final rshr to Q3.14)
    kp, ki_dt, kd, ad: `_Coef`s of the stage; e_lim the output limits' quantization."""

    def __init__(self, kp: _Coef, ki_dt: _Coef, kd: _Coef, ad: _Coef, e_lim: float):
        self.kp, self.ki, self.kd, self.ad, self.e_lim = kp, ki_dt, kd, ad, e_lim
        self.e_i = self.e_d = 0.0
        self.e_y_prev = None

    def step(self, pid, r: float, y: float, e_r: float, e_y: float, ff: float, e_ff: float) -> dict:
        """`pid` the float PID *before* its step on (r, y, ff). Returns the bounds {"u", "integ"} and
        the float values {"u_f", "integ_f"} of that step (the float PID is not stepped here)."""
        h28, h14 = _half(fx.ST_FRAC), _half(fx.I_FRAC)
        e = r - y
        y_prev = y if pid.y_prev is None else pid.y_prev
        if self.e_y_prev is None:
            self.e_y_prev = e_y
        d_new = pid._a * pid.d - pid._b * (y - y_prev)
        self.e_d = (self.ad.q * self.e_d + self.ad.d * abs(pid.d) + self.kd.q * (e_y + self.e_y_prev)
                    + self.kd.d * abs(y - y_prev) + 2 * h28)
        self.e_y_prev = e_y
        e_e = e_r + e_y
        inc = pid.ki * pid.dt * e
        e_inc = self.ki.q * e_e + self.ki.d * abs(e) + h28
        u = ff + pid.kp * e + pid.integral + inc + d_new
        e_k = e_ff + self.kp.q * e_e + self.kp.d * abs(e) + h28 + self.e_d
        lo, hi = pid.u_min, pid.u_max
        integ = pid.integral + inc if _pulls_back(u, lo, hi, e) else pid.integral
        integ = _clamp(integ, lo - ff, hi - ff)
        e_u = max(e_k + self.e_i + e_inc, self.e_lim) + h14  # u holds the candidate I' before the switch
        e_u = min(e_u, hi - lo + self.e_lim + h14)  # both outputs lie within the limits
        e_i = _cond_integrator(self.e_i, e_inc, inc, u, e_k, lo, hi, self.e_lim, e, e_e)
        self.e_i = min(max(e_i, e_ff + self.e_lim), hi - lo + self.e_lim + e_ff)  # and both integrators
        return {"u": e_u, "integ": self.e_i,
                "u_f": _clamp(u, lo, hi), "integ_f": integ}


class _InvMap:
    """A float MonotoneMap's inverse in the chain's units (x scaled by sx, y by sy), its integer
    map's bound (`map_inverse_bound`, in x units) over the identified range and, larger, over
    [w_lo, w_hi] beyond it (the extrapolated ends), and its local slope bound."""

    def __init__(self, m: fx.FxMap, mono, sx: float, sy: float, x_frac: int, y_frac: int, w_lo: float, w_hi: float):
        self.xs = np.asarray(mono.x) * sx
        self.ys = np.asarray(mono.y) * sy
        self.w_lo, self.w_hi = w_lo, w_hi
        self.in_lo, self.in_hi = max(w_lo, float(self.ys[0])), min(w_hi, float(self.ys[-1]))
        q = 2.0 ** y_frac
        b = lambda lo, hi: map_inverse_bound(m, list(self.xs), list(self.ys), x_frac, y_frac,
                                             int(math.floor(lo * q)), int(math.ceil(hi * q))) * 2.0 ** -x_frac
        self.bound = b(w_lo, w_hi)
        self.inner = b(self.in_lo, self.in_hi)
        self.slopes = np.abs(np.diff(self.xs) / np.diff(self.ys))
        self.m, self.y_frac, self.half = m, y_frac, _half(x_frac)
        self.s_q = [m.s[k] * 2.0 ** (y_frac - m.s_f[k] - x_frac) for k in range(m.n - 1)]  # x per y unit

    def __call__(self, w: float) -> float:
        k = int(np.clip(np.searchsorted(self.ys, w, side="right") - 1, 0, len(self.ys) - 2))
        return float(self.xs[k] + (self.xs[k + 1] - self.xs[k]) / (self.ys[k + 1] - self.ys[k]) * (w - self.ys[k]))

    def error(self, w: float, e_w: float) -> float:
        """Bound on |x_fx(w') - x(w)| for |w' - w| <= e_w: |x_fx(w') - x(w')| + L |w' - w|, L the
        float map's steepest slope over [w - e_w, w + e_w] (inf outside the bounded range)."""
        if not (self.w_lo <= w - e_w and w + e_w <= self.w_hi):
            return math.inf
        k0, k1 = (int(np.clip(np.searchsorted(self.ys, v, side="right") - 1, 0, len(self.ys) - 2))
                  for v in (w - e_w, w + e_w))
        inside = self.in_lo <= w - e_w and w + e_w <= self.in_hi
        return (self.inner if inside else self.bound) + float(self.slopes[k0:k1 + 1].max()) * e_w

    def _seg_fx(self, w: float) -> int:
        wi = round(w * 2.0 ** self.y_frac)
        k = 0
        for j in range(1, self.m.n - 1):
            if self.m.y[j] <= wi:
                k = j
        return k

    def diff_error(self, w1: float, w0: float) -> float:
        """Bound on the error of x(w1) - x(w0): where both arguments share one segment of the integer
        map and one of the float map, the breakpoints' errors cancel, leaving the slopes' difference
        |s_q - s| |w1 - w0| and two roundings; else the two values' bounds, 2 `bound`."""
        k0, k1 = self._seg_fx(w0), self._seg_fx(w1)
        j0, j1 = (int(np.clip(np.searchsorted(self.ys, v, side="right") - 1, 0, len(self.ys) - 2)) for v in (w0, w1))
        if k0 != k1 or j0 != j1:
            return 2.0 * self.bound
        s = (self.xs[j0 + 1] - self.xs[j0]) / (self.ys[j0 + 1] - self.ys[j0])
        return min(2.0 * self.bound, abs(self.s_q[k0] - s) * abs(w1 - w0) + 2.0 * self.half)

    def __call__(self, w: float) -> float:
        k = int(np.clip(np.searchsorted(self.ys, w, side="right") - 1, 0, len(self.ys) - 2))
        return float(self.xs[k] + (self.xs[k + 1] - self.xs[k]) / (self.ys[k + 1] - self.ys[k]) * (w - self.ys[k]))

    def error(self, w: float, e_w: float) -> float:
        """Bound on |x_fx(w') - x(w)| for |w' - w| <= e_w: |x_fx(w') - x(w')| + L |w' - w|, L the
        float map's steepest slope over [w - e_w, w + e_w]."""
        if not (self.w_lo <= w - e_w and w + e_w <= self.w_hi):
            return math.inf  # outside the range the map's bound was computed for
        k0, k1 = (int(np.clip(np.searchsorted(self.ys, v, side="right") - 1, 0, len(self.ys) - 2))
                  for v in (w - e_w, w + e_w))
        return self.bound + float(self.slopes[k0:k1 + 1].max()) * e_w


class MractBound:
    """Running bound of the mract chain (`oracle.MractFx`, spec section 4) against the float
    `MractController` it was converted from, for the same Hall ADC codes and Q15.16 references.

    Units: Hall signals in ADC codes, dv in codes per tick (the float dv times dt), currents in A. Per step (h12 = 2^-13 codes,
    h14 = 2^-15 A, h28 = 2^-29 A the roundings):
        E_vref = map bound of t_of_h (+ its slope times the clamp limits' rounding when clamped)
        E_dv   = ad_q E_dv + |dad| |dv| + h12 + gd_q E_dvref + |dgd| |v_ref - v_prev| + h12, E_dvref the
                 error of v_ref - v_prev (`_InvMap.diff_error`: the slopes' difference times the step on
                 one segment, else E_vref + E_vprev)
        E_vs   = E_vref + tau_e,q E_dv + |dtau_e| |dv| + h12 (tau_e in ticks)
                 (dv, v_s and their products add how far the float value lies beyond the s32 range, `_excess`;
                 dv in codes per tick stays within |v_ref - v_prev|, so on its own it no longer saturates)
        branch: the same on both sides unless |dv| came within E_dv + |dth| of the threshold since
                the last certain switch; while it may differ E_iff adds |up^-1(v_s) - down^-1(v_s)|
        E_iff  = map error at v_s (`_InvMap.error`), creep: inv_q (E_iff + f_q (E_xs + h14) + |df| |x_s|
                 + h14) + |dinv| |i_ff - f x_s| + h14, clamp: max(., |di_max|)
        filters: `_follow` (k_h on v_ref, k_f on v_exp and on the reading), then `PidBound`
        E_xs   = `_follow`(E_xs, E_i, k_c, |i - x_s|, h28)
    """

    def __init__(self, p: fx.MractParams, ctrl, lsb_V: float, w_margin_codes: float | None = None):
        self.p, self.c, self.lsb = p, ctrl, lsb_V
        m, dt = ctrl.models, ctrl.dt
        cod = 1.0 / lsb_V
        t_lo, t_hi = p.t_lo * 2.0 ** -fx.W16, p.t_hi * 2.0 ** -fx.W16
        pad = 2.0 ** -fx.W16
        self.t_map = _InvMap(p.t_of_h, m.torque_of_hall, cod, 1.0, fx.H_FRAC, fx.W16, t_lo - pad, t_hi + pad)
        # the branch maps over their identified reading range, one span beyond either end (the lead
        # overshoots); `_InvMap.error` refuses an argument outside
        y = np.asarray(m.hall_of_current_up.y) * cod
        span = float(np.ptp(y)) if w_margin_codes is None else w_margin_codes
        lo, hi = float(y.min()) - span, float(y.max()) + span
        self.up = _InvMap(p.h_up, m.hall_of_current_up, 1.0, cod, fx.I_FRAC, fx.H_FRAC, lo, hi)
        self.down = _InvMap(p.h_down, m.hall_of_current_down, 1.0, cod, fx.I_FRAC, fx.H_FRAC, lo, hi)
        self.d_tlim = max(abs(t_lo - ctrl.t_lo), abs(t_hi - ctrl.t_hi))
        a = ctrl.tau_d / (ctrl.tau_d + dt)
        self.ad = _Coef(p.ad, 17, a)
        self.dt = dt
        self.gd = _Coef(p.gd, p.gd_f, 1.0 - a)  # dv in codes per tick
        self.tau_e = _Coef(p.tau_e, p.tau_e_f, ctrl.tau_e / dt)
        self.th = 1e-6 * cod * dt
        self.d_th = abs(p.dv_th * 2.0 ** -fx.H_FRAC - self.th)
        f = ctrl.f
        self.f = _Coef(p.f_c, 17, f)
        self.inv = _Coef(p.inv_1mf, p.inv_1mf_f, 1.0 / (1.0 - f))
        self.k_c = _Coef(p.k_c, p.k_c_f, 1.0 - ctrl.decay_c if f > 0 else 0.0)
        self.k_h = _Coef(p.k_h, p.k_h_f, 1.0 - ctrl.a_h)
        self.k_f = _Coef(p.k_f, p.k_f_f, 1.0 - ctrl.a_f)
        self.d_imax = abs(p.i_max * 2.0 ** -fx.I_FRAC - ctrl.i_max)
        pid = ctrl.pid
        zero = _Coef(0, 0, 0.0)
        self.pid = PidBound(_Coef(p.kp, p.kp_f, pid.kp * lsb_V), _Coef(p.ki, p.ki_f, pid.ki * pid.dt * lsb_V), zero, zero,
                            self.d_imax)
        self.e = dict.fromkeys(("dv", "v_prev", "v_exp", "v_exp_f", "v_meas_f", "x_s"), 0.0)
        self.may_differ = False  # the hysteresis branches of the two sides may differ
        self.r_prev, self.r_clamped = None, False

    def step(self, t: float, code: int) -> dict:
        """Steps the float controller on (t, Hall code) and returns the bounds and the float values
        of the integer chain's outputs, keyed by MractFx.OUTPUTS (`name`: bound, `name_f`: float)."""
        from mract.sim.layout import M_HALL0, N_M

        c, e, lsb = self.c, self.e, self.lsb
        h12, h14, h28 = _half(fx.H_FRAC), _half(fx.I_FRAC), _half(fx.ST_FRAC)
        first = c.v_prev is None
        r_prev = self.r_prev
        dv0, x_s0 = c.dv, c.x_s
        pid_before = _PidState(c.pid, lsb)
        r_raw = c.ref(t)
        r = _clamp(r_raw, c.t_lo, c.t_hi)
        v_ref = self.t_map(r)
        e_vref = self.t_map.error(r, 0.0 if r == r_raw else self.d_tlim)  # clamped: the limits' rounding
        v_prev0 = v_ref if first else c.v_prev * 1.0 / lsb
        # the error of v_ref - v_prev: 0 on the first step (both start with v_prev = v_ref), the slopes'
        # difference while the reference stays on one segment, else both values' bounds
        clamped = r != r_raw or self.r_clamped
        e_dvref = 0.0 if first else (e_vref + e["v_prev"]) if clamped else self.t_map.diff_error(r, r_prev)
        self.r_prev, self.r_clamped = r, r != r_raw
        if first:
            e["v_prev"] = e["v_exp"] = e["v_exp_f"] = e_vref
        v_exp0, v_exp_f0 = (v_ref, v_ref) if first else (c.v_exp / lsb, c.v_exp_f / lsb)
        v_hall = float(code)
        v_meas_f0 = v_hall if first else c.v_meas_f / lsb
        meas = np.zeros(N_M)
        meas[M_HALL0] = code * lsb
        i = c.step(t, meas)[0]
        # lead
        dv0c, dv = dv0 / lsb * self.dt, c.dv / lsb * self.dt  # codes per tick
        e["dv"] = (self.ad.q * e["dv"] + self.ad.d * abs(dv0c) + h12 + self.gd.q * e_dvref
                   + self.gd.d * abs(v_ref - v_prev0) + h12
                   + _excess(self.gd.v * (v_ref - v_prev0), fx.H_FRAC) + _excess(dv, fx.H_FRAC))
        e["v_prev"] = e_vref
        v_s = v_ref + self.tau_e.v * dv
        e_vs = (e_vref + self.tau_e.q * e["dv"] + self.tau_e.d * abs(dv) + h12
                + _excess(self.tau_e.v * dv, fx.H_FRAC) + _excess(v_s, fx.H_FRAC))
        # hysteresis branch
        if c.hyst:
            m = e["dv"] + self.d_th
            if abs(dv) > self.th + m:
                self.may_differ = False  # both switch (or hold) the same way
            elif abs(dv) >= self.th - m:
                self.may_differ = True
        branch = self.up if (c.rising or not c.hyst) else self.down
        i_ff = branch(v_s)
        e_iff = branch.error(v_s, e_vs)
        if c.hyst and self.may_differ:
            e_iff = max(self.up.error(v_s, e_vs), self.down.error(v_s, e_vs)) + abs(self.up(v_s) - self.down(v_s))
        if c.f > 0.0:
            inner = i_ff - c.f * x_s0
            e_fxs = self.f.q * (e["x_s"] + h14) + self.f.d * abs(x_s0) + h14
            e_iff = self.inv.q * (e_iff + e_fxs) + self.inv.d * abs(inner) + h14
            i_ff = inner / (1.0 - c.f)
        i_ff = _clamp(i_ff, -c.i_max, c.i_max)
        e_iff = min(max(e_iff, self.d_imax), 2.0 * c.i_max + self.d_imax)  # both sides within +-i_max
        # the expected reading and both low-passes
        e["v_exp"] = _follow(e["v_exp"], e_vref, self.k_h, abs(v_ref - v_exp0), h12)
        v_exp = c.v_exp / lsb
        e["v_exp_f"] = _follow(e["v_exp_f"], e["v_exp"], self.k_f, abs(v_exp - v_exp_f0), h12)
        e["v_meas_f"] = _follow(e["v_meas_f"], 0.0, self.k_f, abs(v_hall - v_meas_f0), h12)
        # PI with the feedforward, in codes (the float PID's state rescaled from volts)
        b = self.pid.step(pid_before, c.v_exp_f / lsb, c.v_meas_f / lsb, e["v_exp_f"], e["v_meas_f"], i_ff, e_iff)
        if abs(b["u_f"] - i) > 1e-9 or abs(b["integ_f"] - c.pid.integral) > 1e-9:
            raise AssertionError("the bound's replay of the float PID step differs from the controller")
        if c.f > 0.0:
            e["x_s"] = _follow(e["x_s"], b["u"], self.k_c, abs(i - x_s0), h28)
        return {"v_ref": e_vref, "v_s": e_vs, "i_ff": e_iff, "i_cmd": b["u"], "integ": b["integ"], "x_s": e["x_s"],
                "v_ref_f": v_ref, "v_s_f": v_s, "i_ff_f": i_ff, "i_cmd_f": i, "integ_f": c.pid.integral,
                "x_s_f": c.x_s}


class _PidState:
    """A copy of a float PID's state before its step (what `PidBound.step` reads), its input unit
    rescaled by `unit` (the mract chain: volts -> ADC codes, unit = V per code)."""

    def __init__(self, pid, unit: float = 1.0):
        self.kp, self.ki, self._b = pid.kp * unit, pid.ki * unit, pid._b * unit
        self.dt, self.u_min, self.u_max, self._a = pid.dt, pid.u_min, pid.u_max, pid._a
        self.integral, self.d = pid.integral, pid.d
        self.y_prev = None if pid.y_prev is None else pid.y_prev / unit


class PaperCBound:
    """Running bound of paper C's chain (`oracle.PaperCFx`, spec section 3) against its float
    twin (`paper_c_chain.PaperCFloat`), for the same encoder counts, Q15.16 references and Q3.14
    coil currents. h16 = 2^-17, h24 = 2^-25, h14 = 2^-15 (the roundings):

        E_raw = |dk_enc| |dq| + h24;  E_vel = |1 - a_q| E_vel + a_q E_raw + |da| |raw - vel| + h24
        E_I   = clamp-bound(E_I + ki_q E_vel + |dki| |e| + h16; int_lim's rounding): both sides on
                the same limit when the float value is beyond it by more than the bound
        E_T   = kp_q E_vel + |dkp| |e| + h16 + E_I + |dkff| |v_ref| + h16
        E_i   = max(|dbias| + inv_q (E_T + |ddb|) + |dinv| max(+-T - db, 0) + h14, |di_max|)  (the
                allocation is continuous in T: i_+ = min(bias + max(T - db, 0)/k_T, i_max), i_- alike)
        coils: `CoilBound` with e_ref = E_i;  motor: |dmotor_max|
        E_ek  = jh_q (2 |vel| + E_v12) E_v12 + |djh| vel^2 + h24, E_v12 = E_vel + 2^-13
    """

    def __init__(self, p: fx.PaperCParams, g):
        self.g = g
        k_enc = 2.0 * math.pi / 2.0 ** g.enc_bits / g.dt
        self.k_enc = _Coef(p.enc_k, p.enc_k_f, k_enc)
        self.a = _Coef(p.a_vel, 17, g.dt / (g.tau_vel_s + g.dt))
        self.kp = _Coef(p.kp, p.kp_f, g.kp)
        self.ki = _Coef(p.ki, p.ki_f, g.ki * g.dt)
        self.kff = _Coef(p.kff, p.kff_f, g.kff)
        self.inv = _Coef(p.inv_kt, p.inv_kt_f, 1.0 / g.torque_per_a)
        self.jh = _Coef(p.j_half, p.j_half_f, 0.5 * g.inertia)
        q16 = 2.0 ** -fx.W16
        self.d_lim = abs(p.int_lim * q16 - g.int_lim_Nm)
        self.d_db = abs(p.deadband * q16 - g.deadband_nm)
        self.d_bias = abs(p.bias * 2.0 ** -fx.I_FRAC - g.bias_a)
        self.d_imax = abs(p.i_max * 2.0 ** -fx.I_FRAC - g.i_max_a)
        self.d_motor = abs(p.motor_max * q16 - g.motor_max_rad_s)
        cp = fx.coil_params(p)
        self.coils = [CoilBound(cp, g), CoilBound(cp, g)]
        self.e_vel = self.e_i = 0.0

    def step(self, twin, q_rad: float, v_ref: float, i0: float, i1: float, motor_req: float) -> dict:
        """Steps the float twin on these inputs; returns the bounds keyed by PaperCFx.OUTPUTS (but
        "over") and the float values (`name_f`)."""
        g, h16, h24, h14 = self.g, _half(fx.W16), _half(fx.VEL_FRAC), _half(fx.I_FRAC)
        q_prev = q_rad if twin.q_prev is None else twin.q_prev
        vel0, integ0 = twin.vel, twin.integ
        ci0, ip0 = list(twin.ci), list(twin.i_prev)
        out = twin.row(q_rad, v_ref, i0, i1, motor_req)
        raw = (q_rad - q_prev) / g.dt
        dq = abs(raw) / self.k_enc.v
        e_raw = self.k_enc.d * dq + h24
        self.e_vel = abs(1.0 - self.a.q) * self.e_vel + self.a.q * e_raw + self.a.d * abs(raw - vel0) + h24
        vel = twin.vel
        e = v_ref - vel
        pre = integ0 + g.ki * e * g.dt
        e_pre = self.e_i + self.ki.q * self.e_vel + self.ki.d * abs(e) + h16
        L = g.int_lim_Nm
        both_on_limit = pre - e_pre >= L + self.d_lim or pre + e_pre <= -L - self.d_lim
        self.e_i = self.d_lim if both_on_limit else max(e_pre, self.d_lim)
        torque = out[1]
        e_t = (self.kp.q * self.e_vel + self.kp.d * abs(e) + h16 + self.e_i + self.kff.d * abs(v_ref) + h16
               + _excess(torque, fx.W16))
        e_ref = [max(self.d_bias + self.inv.q * (e_t + self.d_db) + self.inv.d * max(s * torque - g.deadband_nm, 0.0)
                     + h14, self.d_imax) for s in (1.0, -1.0)]
        coil = [self.coils[k].step(ci0[k], ip0[k], out[2 + k], (i0, i1)[k], e_ref[k]) for k in (0, 1)]
        e_v12 = self.e_vel + 2.0 ** -13
        e_ek = self.jh.q * (2.0 * abs(vel) + e_v12) * e_v12 + self.jh.d * vel * vel + h24
        b = {"vel": self.e_vel, "torque": e_t, "i0_ref": e_ref[0], "i1_ref": e_ref[1], "duty0": coil[0]["duty"],
             "duty1": coil[1]["duty"], "motor_cmd": self.d_motor, "e_k": e_ek, "integ": self.e_i,
             "ci0": coil[0]["ci"], "ci1": coil[1]["ci"]}
        names = [n for n in fx.PaperCFx.OUTPUTS if n != "over"]
        flt = dict(zip(fx.PaperCFx.OUTPUTS, out))
        flt.update(integ=twin.integ, ci0=twin.ci[0], ci1=twin.ci[1])
        b.update({n + "_f": float(flt[n]) for n in names})
        return b


class PaperABound:
    """Running bound of paper A's whole chain (`oracle.PaperAFx`) against the float `hall-pid`
    (`control.torque.HallPID`) it was converted from, for the same ADC codes and Q5.12 references:
    the static map and the estimate within `paper_a_bounds`' E_s and E_est on every tick, then the
    PID stage (`PidBound`: derivative filter on T^, P, conditional integration, clamps) driven by
    e_y = E_est, e_r = 0."""

    def __init__(self, p: fx.PaperAParams, ctrl, adc: fx.Adc):
        self.c, self.adc = ctrl, adc
        b = paper_a_bounds(ctrl, p, adc)
        self.e_s, self.e_est = b["static_bound_Nm"], b["estimate_bound_Nm"]
        pid = ctrl.pid
        lim = max(abs(p.i_max * 2.0 ** -fx.I_FRAC - pid.u_max), abs(p.i_min * 2.0 ** -fx.I_FRAC - pid.u_min))
        self.pid = PidBound(_Coef(p.kp, p.kp_f, pid.kp), _Coef(p.ki, p.ki_f, pid.ki * pid.dt), _Coef(p.kd, p.kd_f, pid._b),
                            _Coef(p.ad, 17, pid._a), lim)

    def step(self, t: float, code: int) -> dict:
        """Steps the float controller on (t, Hall code); bounds and float values keyed by
        PaperAFx.OUTPUTS (`name`, `name_f`)."""
        from mract.sim.layout import M_HALL0, N_M

        c = self.c
        before = _PidState(c.pid)
        meas = np.zeros(N_M)
        meas[M_HALL0] = code * self.adc.lsb_V
        r = _clamp(c.ref(t), c.t_lo, c.t_hi)
        ts = c.est.static(meas[M_HALL0])
        i = c.step(t, meas)[0]
        t_hat = c.est.y[0] if c.est.a else None
        if t_hat is None:
            raise ValueError("PaperABound needs an ARX with na >= 1 (T^ is read from its history)")
        b = self.pid.step(before, r, t_hat, 0.0, self.e_est, 0.0, 0.0)
        if abs(b["u_f"] - i) > 1e-9:
            raise AssertionError("the bound's replay of the float PID step differs from the controller")
        return {"t_s": self.e_s, "t_hat": self.e_est, "i_cmd": b["u"], "integ": b["integ"], "d": self.pid.e_d,
                "t_s_f": ts, "t_hat_f": t_hat, "i_cmd_f": i, "integ_f": c.pid.integral, "d_f": c.pid.d}
