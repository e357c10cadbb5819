"""Float controllers converted to the integer blocks of `docs/fixed-point.md`.

The conversions read the float controllers' internals (their identified estimators, filters and PID
gains), so they live with the controllers; the integer blocks and their arithmetic are `mract.fx`'s.
"""

from __future__ import annotations

import math

from mract.control.torque import HallPID, MractController
from mract.errors import InputError
from mract.fx.oracle import (
    H_FRAC,
    I_FRAC,
    M18,
    TQ_FRAC,
    U_FRAC,
    W16,
    Adc,
    MractParams,
    PaperAParams,
    _s32,
    _stage_fracs,
    _static_poly,
    fx_map,
    quantize,
    round_half_away,
    to_q,
)


def paper_a_from_hall_pid(ctrl, adc: Adc = Adc()) -> PaperAParams:
    """The integer block of a float `HallPID` (control.torque): its static map, ARX and PID gains."""

    if not isinstance(ctrl, HallPID):
        raise InputError("controller", type(ctrl).__name__, "a hall-pid controller")
    est, pid, models = ctrl.est, ctrl.pid, ctrl.models
    odd, x_clip, c = _static_poly(est.static, adc)
    g, gs = quantize((1 << U_FRAC) / x_clip, "u_gain", max_frac=40)
    if g < 0:
        raise InputError("u_gain", g, ">= 0")
    fr = _stage_fracs(c)
    pc = [round_half_away(c[j] * 2.0 ** fr[j]) for j in range(5)]
    a, b = list(est.a), list(est.b)
    if len(a) > 4 or not 1 <= len(b) <= 4 or not 0 <= est.nk <= 2:
        raise InputError("arx order", (len(a), len(b), est.nk), "na <= 4, 1 <= nb <= 4, 0 <= nk <= 2")
    peak = max(abs(v) for v in a + b)
    arx_f = min(24, int(math.floor(math.log2(M18 / peak))))
    q = lambda v: round_half_away(v * 2.0 ** arx_f)
    y0 = models.static_hall(models.hall_v0_V)
    u0 = y0 / est.model.dc_gain if est.model.dc_gain not in (0.0, math.inf) else 0.0
    kp, kp_f = quantize(pid.kp, "kp")
    ki, ki_f = quantize(pid.ki * pid.dt, "ki_dt")
    kd, kd_f = quantize(pid._b, "kd")
    ad = min(round_half_away(pid._a * (1 << 17)), M18)
    return PaperAParams(
        adc_bits=adc.bits, code0=adc.code(models.hall_v0_V), u_gain=g, u_shift=gs, poly_odd=odd,
        poly_c=pc, poly_f=fr, arx_na=len(a), arx_nb=len(b), arx_nk=int(est.nk),
        arx_a=[q(v) for v in a] + [0] * (4 - len(a)), arx_b=[q(v) for v in b] + [0] * (4 - len(b)), arx_f=arx_f,
        y_init=to_q(y0, TQ_FRAC), u_init=to_q(u0, TQ_FRAC),
        kp=kp, kp_f=kp_f, ki=ki, ki_f=ki_f, kd=kd, kd_f=kd_f, ad=ad,
        i_min=to_q(pid.u_min, I_FRAC), i_max=to_q(pid.u_max, I_FRAC))


def mract_from_controller(ctrl, adc: Adc) -> MractParams:
    """The integer block of a float `MractController` (control.torque) on a bench with this ADC."""

    if not isinstance(ctrl, MractController):
        raise InputError("controller", type(ctrl).__name__, "an mract controller")
    m, dt = ctrl.models, ctrl.dt
    lsb = adc.lsb_V
    codes = lambda v: [x / lsb for x in v]  # volts -> ADC codes
    if not (math.isfinite(ctrl.t_lo) and math.isfinite(ctrl.t_hi)):
        raise InputError("torque floor/ceiling", (ctrl.t_lo, ctrl.t_hi), "finite identified limits")
    t_of_h = fx_map(codes(m.torque_of_hall.x), m.torque_of_hall.y, H_FRAC, W16, "torque_of_hall")
    h_up = fx_map(m.hall_of_current_up.x, codes(m.hall_of_current_up.y), I_FRAC, H_FRAC, "hall_of_current_up")
    h_dn = fx_map(m.hall_of_current_down.x, codes(m.hall_of_current_down.y), I_FRAC, H_FRAC, "hall_of_current_down")
    a = ctrl.tau_d / (ctrl.tau_d + dt)
    q = quantize
    # the lead's dv is held in codes per tick (docs/fixed-point.md section 4): its gain is 1 - a in
    # Q0.17 beside a (so a + g = 1 exactly and |dv| follows |v_ref - v_prev|, proofs
    # `mract_lead_dv_bounded`), the eddy lag is in ticks and the branch threshold in codes per tick
    ad = min(round_half_away(a * (1 << 17)), M18)
    gd, gd_f = min((1 << 17) - ad, M18), 17
    tau_e, tau_e_f = q(ctrl.tau_e / dt, "tau_e/dt")
    f = ctrl.f
    inv, inv_f = q(1.0 / (1.0 - f), "1/(1-f)")
    k_c, k_c_f = q(1.0 - ctrl.decay_c if f > 0 else 0.0, "creep step", max_frac=40)
    k_h, k_h_f = q(1.0 - ctrl.a_h, "hall lag step", max_frac=40)
    k_f, k_f_f = q(1.0 - ctrl.a_f, "hall filter step", max_frac=40)
    kp, kp_f = q(ctrl.pid.kp * lsb, "kp", min_frac=16)  # A per ADC code
    ki, ki_f = q(ctrl.pid.ki * ctrl.pid.dt * lsb, "ki_dt", min_frac=16)
    return MractParams(
        adc_bits=adc.bits, t_lo=_s32(ctrl.t_lo, W16, "t_lo"), t_hi=_s32(ctrl.t_hi, W16, "t_hi"), t_of_h=t_of_h,
        h_up=h_up, h_down=h_dn, hyst=int(bool(ctrl.hyst)), dv_th=_s32(1e-6 / lsb * dt, H_FRAC, "dv_th"),
        ad=ad, gd=gd, gd_f=gd_f, tau_e=tau_e, tau_e_f=tau_e_f,
        creep=int(f > 0), f_c=min(round_half_away(f * (1 << 17)), M18), inv_1mf=inv, inv_1mf_f=inv_f,
        k_c=k_c, k_c_f=k_c_f, k_h=k_h, k_h_f=k_h_f, k_f=k_f, k_f_f=k_f_f, kp=kp, kp_f=kp_f, ki=ki, ki_f=ki_f,
        i_max=to_q(ctrl.i_max, I_FRAC))
