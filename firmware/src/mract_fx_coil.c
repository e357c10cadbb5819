/* Coil current loop, docs/fixed-point.md section 3, steps 10-16. */
#include "fx_ops.h"
#include "mract_fx.h"

#define DUTY_FULL 16384

int mract_fx_coil_init(mract_fx_coil *s, const mract_fx_coil_params *p)
{
    int rc;
    if (s == NULL) return MRACT_FX_E_NULL;
    s->ready = 0;
    if (p == NULL) return MRACT_FX_E_NULL;
    /* in the block's order: each coefficient's range, then its fraction count */
    if ((rc = fx_coef_ok(p->r, p->r_f, 0, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->l_dt, p->l_dt_f, 0, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->ckp, p->ckp_f, 0, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->cki, p->cki_f, 0, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->inv_vsup, p->inv_vsup_f, 1, 0, 30)) != 0) return rc;
    if (!fx_in(p->v_sup, 1, FX_S32_MAX)) return MRACT_FX_E_RANGE;
    if (&s->p != p) s->p = *p; /* a block written in place (s->p) is kept */
    s->ready = 1;
    return mract_fx_coil_reset(s);
}

int mract_fx_coil_reset(mract_fx_coil *s)
{
    if (s == NULL || !s->ready) return MRACT_FX_E_NULL;
    s->ci = 0;
    s->i_prev = 0;
    return MRACT_FX_OK;
}

int mract_fx_coil_step(mract_fx_coil *s, int32_t i_ref, int32_t i_meas, int32_t *duty)
{
    const mract_fx_coil_params *p;
    int32_t e, di;
    int64_t v_ff, v, ci, cnew;
    if (s == NULL || duty == NULL || !s->ready) return MRACT_FX_E_NULL;
    p = &s->p;
    e = fx_sat32((int64_t)i_ref - i_meas);
    di = fx_sat32((int64_t)i_ref - s->i_prev);
    s->i_prev = i_ref;
    v_ff = fx_mul_sat(p->r, i_ref, p->r_f + MRACT_FX_I_FRAC - FX_W16, 32) +
           fx_mul_sat(p->l_dt, di, p->l_dt_f + MRACT_FX_I_FRAC - FX_W16, 32);
    ci = fx_sat32(s->ci + fx_mul_sat(p->cki, e, p->cki_f + MRACT_FX_I_FRAC - FX_W16, 32));
    v = v_ff + fx_mul_sat(p->ckp, e, p->ckp_f + MRACT_FX_I_FRAC - FX_W16, 32) + ci;
    cnew = s->ci;
    if (v > p->v_sup) {
        if (e < 0) cnew = ci;
        v = p->v_sup;
    } else if (v < -(int64_t)p->v_sup) {
        if (e > 0) cnew = ci;
        v = -(int64_t)p->v_sup;
    } else {
        cnew = ci;
    }
    s->ci = (int32_t)fx_clamp64(cnew, -(int64_t)p->v_sup, p->v_sup);
    *duty = (int32_t)fx_clamp64(fx_mul_sat(p->inv_vsup, (int32_t)v, p->inv_vsup_f + FX_W16 - 14, 32), -DUTY_FULL, DUTY_FULL);
    return MRACT_FX_OK;
}
