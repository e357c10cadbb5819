/* PID stage, docs/fixed-point.md steps 11-20 (shared by the chains). */
#include "fx_pid.h"

#include "fx_ops.h"

int32_t fx_pid_step(mract_fx_pid *c, int32_t r, int32_t y, int32_t ff)
{
    const int32_t e = (int32_t)fx_sat((int64_t)r - y, c->w_sig);
    int32_t dy, integ;
    int64_t p, u, hi, lo, ilo, ihi, inew;

    if (!c->started) {
        c->y_prev = y;
        c->started = 1;
    }
    dy = (int32_t)fx_sat((int64_t)y - c->y_prev, c->w_sig);
    c->y_prev = y;
    /* with kd = 0 a zero derivative term stays zero: the same result without the two products */
    if (c->kd != 0 || c->d != 0) {
        c->d = fx_sat32(fx_rshr((int64_t)c->ad * c->d, 17) - fx_rs((int64_t)c->kd * dy, c->sh_d));
    }
    p = fx_sat(fx_rs((int64_t)c->kp * e, c->sh_p), 40);
    integ = fx_sat32((int64_t)c->integ + fx_sat32(fx_rs((int64_t)c->ki * e, c->sh_i)));
    u = (int64_t)ff + p + integ + c->d;
    hi = (int64_t)c->i_max * ((int64_t)1 << (MRACT_FX_ST_FRAC - MRACT_FX_I_FRAC));
    lo = (int64_t)c->i_min * ((int64_t)1 << (MRACT_FX_ST_FRAC - MRACT_FX_I_FRAC));
    inew = c->integ;
    if (u > hi) {
        if (e < 0) { /* the error pulls back out of the limit: the integrator follows */
            inew = integ;
        }
        u = hi;
    } else if (u < lo) {
        if (e > 0) {
            inew = integ;
        }
        u = lo;
    } else {
        inew = integ;
    }
    /* the integrator alone never holds more than the output range */
    ilo = lo - ff;
    ihi = hi - ff;
    inew = inew < ilo ? ilo : (inew > ihi ? ihi : inew);
    c->integ = fx_sat32(inew);
    return (int32_t)fx_rs(u, fx_shift_make(MRACT_FX_ST_FRAC - MRACT_FX_I_FRAC));
}

void fx_pid_setup(mract_fx_pid *c)
{
    const int sh = MRACT_FX_ST_FRAC - c->e_frac;
    c->sh_p = fx_shift_make(c->kp_f - sh);
    c->sh_i = fx_shift_make(c->ki_f - sh);
    c->sh_d = fx_shift_make(c->kd_f - sh);
}

void fx_pid_reset(mract_fx_pid *c)
{
    c->integ = 0;
    c->d = 0;
    c->y_prev = 0;
    c->started = 0;
}
