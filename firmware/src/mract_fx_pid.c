/* PID stage, docs/fixed-point.md steps 11-20 (shared by the chains). */
#include "fx_pid.h"

int32_t fx_pid_step(mract_fx_pid *c, int32_t r, int32_t y, int32_t ff)
{
    /* each signal width its own copy, so the saturations are constants (fx_pid_step_w) */
    if (c->w_sig == 18) return fx_pid_step_w(c, r, y, ff, 18);
    if (c->w_sig == 32) return fx_pid_step_w(c, r, y, ff, 32);
    return fx_pid_step_w(c, r, y, ff, c->w_sig);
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
