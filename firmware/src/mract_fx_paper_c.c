/* Paper C's chain, docs/fixed-point.md section 3, steps in order. */
#include <string.h>

#include "fx_ops.h"
#include "mract_fx.h"

#define VEL_FRAC 24

static int validate(const mract_fx_paper_c_params *p)
{
    int rc;
    if ((rc = fx_coef_ok(p->enc_k, p->enc_k_f, 1, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->kp, p->kp_f, 0, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->ki, p->ki_f, 0, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->kff, p->kff_f, 0, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->inv_kt, p->inv_kt_f, 1, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->r, p->r_f, 0, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->l_dt, p->l_dt_f, 0, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->ckp, p->ckp_f, 0, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->cki, p->cki_f, 0, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->inv_vsup, p->inv_vsup_f, 1, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->j_half, p->j_half_f, 0, 0, 30)) != 0) return rc;
    if (!fx_in(p->a_vel, 0, FX_M18)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->int_lim, 0, FX_S32_MAX)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->deadband, 0, FX_S32_MAX)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->motor_max, 0, FX_S32_MAX)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->i_max, 1, FX_M18)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->bias, 0, FX_M18)) return MRACT_FX_E_RANGE;
    if (!(p->bias < p->i_max)) return MRACT_FX_E_LIMITS;
    if (!fx_in(p->v_sup, 1, FX_S32_MAX)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->lambda_max, 1, FX_S32_MAX)) return MRACT_FX_E_RANGE;
    return MRACT_FX_OK;
}

int mract_fx_paper_c_reset(mract_fx_paper_c *s)
{
    if (s == NULL || !s->ready) return MRACT_FX_E_NULL;
    s->q_prev = 0;
    s->vel = 0;
    s->integ = 0;
    mract_fx_coil_reset(&s->coil[0]);
    mract_fx_coil_reset(&s->coil[1]);
    s->started = 0;
    return MRACT_FX_OK;
}

int mract_fx_paper_c_init(mract_fx_paper_c *s, const mract_fx_paper_c_params *p)
{
    mract_fx_coil_params c;
    int rc;
    if (s == NULL) return MRACT_FX_E_NULL;
    s->ready = 0;
    if (p == NULL) return MRACT_FX_E_NULL;
    rc = validate(p);
    if (rc != MRACT_FX_OK) return rc;
    if (&s->p != p) memcpy(&s->p, p, sizeof *p); /* a block written in place (s->p) is kept */
    c.r = p->r;
    c.r_f = p->r_f;
    c.l_dt = p->l_dt;
    c.l_dt_f = p->l_dt_f;
    c.ckp = p->ckp;
    c.ckp_f = p->ckp_f;
    c.cki = p->cki;
    c.cki_f = p->cki_f;
    c.v_sup = p->v_sup;
    c.inv_vsup = p->inv_vsup;
    c.inv_vsup_f = p->inv_vsup_f;
    if (mract_fx_coil_init(&s->coil[0], &c) != MRACT_FX_OK || mract_fx_coil_init(&s->coil[1], &c) != MRACT_FX_OK) {
        return MRACT_FX_E_RANGE; /* unreachable: validate() checked the same fields */
    }
    s->ready = 1;
    return mract_fx_paper_c_reset(s);
}

int mract_fx_paper_c_step(mract_fx_paper_c *s, int32_t q_count, int32_t v_ref, const int32_t i_meas[2],
                          int32_t motor_req, mract_fx_paper_c_out *out)
{
    const mract_fx_paper_c_params *p;
    int32_t dq, raw, e, torque, mag, extra, drive, v12;
    int64_t integ;
    if (s == NULL || out == NULL || i_meas == NULL || !s->ready) return MRACT_FX_E_NULL;
    p = &s->p;
    if (!s->started) {
        s->q_prev = q_count;
        s->started = 1;
    }
    dq = fx_sat18((int64_t)q_count - s->q_prev);
    s->q_prev = q_count;
    raw = (int32_t)fx_mul_sat(p->enc_k, dq, p->enc_k_f - VEL_FRAC, 32);
    s->vel = fx_sat32(s->vel + fx_rshr((int64_t)p->a_vel * ((int64_t)raw - s->vel), 17));
    e = fx_sat32((int64_t)v_ref * ((int64_t)1 << (VEL_FRAC - FX_W16)) - s->vel);
    integ = fx_sat32(s->integ + fx_mul_sat(p->ki, e, p->ki_f + VEL_FRAC - FX_W16, 32));
    s->integ = (int32_t)fx_clamp64(integ, -(int64_t)p->int_lim, p->int_lim);
    torque = fx_sat32(fx_mul_sat(p->kp, e, p->kp_f + VEL_FRAC - FX_W16, 32) + s->integ +
                      fx_mul_sat(p->kff, v_ref, p->kff_f, 32));
    /* antagonistic allocation, paper C eq. 3 */
    mag = fx_sat32(torque < 0 ? -(int64_t)torque : torque);
    extra = mag <= p->deadband ? 0
                               : (int32_t)fx_mul_sat(p->inv_kt, mag - p->deadband, p->inv_kt_f + FX_W16 - MRACT_FX_I_FRAC, 32);
    drive = fx_sat32((int64_t)p->bias + extra);
    if (drive > p->i_max) drive = p->i_max;
    out->i_ref[0] = torque >= 0 ? drive : p->bias;
    out->i_ref[1] = torque >= 0 ? p->bias : drive;
    mract_fx_coil_step(&s->coil[0], out->i_ref[0], i_meas[0], &out->duty[0]);
    mract_fx_coil_step(&s->coil[1], out->i_ref[1], i_meas[1], &out->duty[1]);
    out->motor_cmd = (int32_t)fx_clamp64(motor_req, -(int64_t)p->motor_max, p->motor_max); /* eq. 15 */
    v12 = (int32_t)fx_rshr(s->vel, VEL_FRAC - 12);                                      /* eq. 11 */
    out->e_k = (int32_t)fx_mul_sat64(p->j_half, (int64_t)v12 * v12, p->j_half_f, 32);
    out->over = out->e_k > p->lambda_max;
    out->vel = s->vel;
    out->torque = torque;
    return MRACT_FX_OK;
}
