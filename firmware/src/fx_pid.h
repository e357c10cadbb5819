/* PID stage shared by the chains (internal). */
#ifndef MRACT_FX_PID_H
#define MRACT_FX_PID_H

#include "fx_ops.h"
#include "mract_fx.h"

/* r, y in Q(e_frac) (s18), ff in Q3.28; returns the clamped current in Q3.14. */
int32_t fx_pid_step(mract_fx_pid *c, int32_t r, int32_t y, int32_t ff);
void fx_pid_reset(mract_fx_pid *c);
/* the shifts of the gains' fraction counts, once the gains and e_frac are set */
void fx_pid_setup(mract_fx_pid *c);

/* The stage itself, docs/fixed-point.md steps 11-20, for a signal width w_sig (18 or 32, c->w_sig):
 * inlined where the width is a constant (paper A's chain calls it with 18), so fx_sat's width
 * test folds away. */
static inline int32_t fx_pid_step_w(mract_fx_pid *c, int32_t r, int32_t y, int32_t ff, const int w_sig)
{
    const int32_t e = (int32_t)fx_sat((int64_t)r - y, w_sig);
    int32_t dy, integ;
    int64_t p, u, hi, lo, ilo, ihi, inew;

    if (!c->started) {
        c->y_prev = y;
        c->started = 1;
    }
    dy = (int32_t)fx_sat((int64_t)y - c->y_prev, w_sig);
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
    /* u within [i_min, i_max] 2^14, |i_min|, |i_max| <= 2^17: u + 2^13 fits 32 bits */
    return fx_rs32((int32_t)u, fx_shift_make(MRACT_FX_ST_FRAC - MRACT_FX_I_FRAC));
}

#endif
