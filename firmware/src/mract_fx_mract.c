/* The mract chain, docs/fixed-point.md section 4, steps in order. */
#include <string.h>

#include "fx_ops.h"
#include "fx_pid.h"
#include "mract_fx.h"

#define H_FRAC 12

static int map_ok(const mract_fx_map *m)
{
    int k;
    if (!fx_in(m->n, 2, MRACT_FX_MAP_MAX)) return 0;
    for (k = 0; k + 1 < m->n; ++k) {
        if (!(m->y[k] < m->y[k + 1])) return 0;
        if (!fx_in(m->s[k], -FX_M18, FX_M18) || !fx_in(m->s_f[k], 0, 40)) return 0;
    }
    return 1;
}

static int validate(const mract_fx_mract_params *p)
{
    int rc;
    if (!fx_in(p->adc_bits, 1, 16)) return MRACT_FX_E_RANGE;
    if (!(p->t_lo < p->t_hi)) return MRACT_FX_E_LIMITS;
    if (!map_ok(&p->t_of_h) || !map_ok(&p->h_up) || !map_ok(&p->h_down)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->hyst, 0, 1) || !fx_in(p->creep, 0, 1)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->dv_th, 0, FX_S32_MAX)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->ad, 0, FX_M18) || !fx_in(p->f_c, 0, FX_M18)) return MRACT_FX_E_RANGE;
    if ((rc = fx_coef_ok(p->gd, p->gd_f, 0, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->tau_e, p->tau_e_f, 0, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->inv_1mf, p->inv_1mf_f, 1, 0, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->k_c, p->k_c_f, 0, 0, 40)) != 0) return rc;
    if ((rc = fx_coef_ok(p->k_h, p->k_h_f, 0, 0, 40)) != 0) return rc;
    if ((rc = fx_coef_ok(p->k_f, p->k_f_f, 0, 0, 40)) != 0) return rc;
    if ((rc = fx_coef_ok(p->kp, p->kp_f, 0, 16, 30)) != 0) return rc;
    if ((rc = fx_coef_ok(p->ki, p->ki_f, 0, 16, 30)) != 0) return rc;
    if (!fx_in(p->i_max, 1, FX_M18)) return MRACT_FX_E_RANGE;
    return MRACT_FX_OK;
}

int mract_fx_mract_reset(mract_fx_mract *s)
{
    if (s == NULL || !s->ready) return MRACT_FX_E_NULL;
    fx_pid_reset(&s->pid);
    s->started = 0;
    s->rising = 1;
    s->v_prev = s->dv = s->x_s = 0;
    s->v_exp = s->v_exp_f = s->v_meas_f = 0;
    return MRACT_FX_OK;
}

int mract_fx_mract_init(mract_fx_mract *s, const mract_fx_mract_params *p)
{
    int rc;
    if (s == NULL) return MRACT_FX_E_NULL;
    s->ready = 0;
    if (p == NULL) return MRACT_FX_E_NULL;
    rc = validate(p);
    if (rc != MRACT_FX_OK) return rc;
    if (&s->p != p) memcpy(&s->p, p, sizeof *p); /* a block written in place (s->p) is kept */
    memset(&s->pid, 0, sizeof s->pid);
    s->pid.kp = p->kp;
    s->pid.kp_f = p->kp_f;
    s->pid.ki = p->ki;
    s->pid.ki_f = p->ki_f;
    s->pid.kd = 0;
    s->pid.kd_f = 16;
    s->pid.ad = 0;
    s->pid.i_min = -p->i_max;
    s->pid.i_max = p->i_max;
    s->pid.e_frac = H_FRAC;
    s->pid.w_sig = 32;
    fx_pid_setup(&s->pid);
    s->ready = 1;
    return mract_fx_mract_reset(s);
}

/* x(w) through the map's inverse: binary search for the last k <= n-2 with y[k] <= w */
static int32_t map_inverse(const mract_fx_map *m, int32_t w)
{
    int lo = 0, hi = m->n - 2;
    while (lo < hi) {
        const int mid = (lo + hi + 1) / 2;
        if (m->y[mid] <= w) lo = mid;
        else hi = mid - 1;
    }
    return fx_sat32(m->x[lo] + fx_rshr((int64_t)m->s[lo] * fx_sat32((int64_t)w - m->y[lo]), m->s_f[lo]));
}

/* x += k (target - x), the exact first-order step in its (1 - a) form */
static int32_t follow(int32_t x, int32_t target, int32_t k, int32_t k_f)
{
    return fx_sat32(x + fx_mul_sat(k, fx_sat32((int64_t)target - x), k_f, 32));
}

int mract_fx_mract_step(mract_fx_mract *s, int32_t hall_code, int32_t t_ref, mract_fx_mract_out *out)
{
    const mract_fx_mract_params *p;
    const mract_fx_map *branch;
    int32_t top, code, v_hall, r, v_ref, v_s, i_ff, i;
    if (s == NULL || out == NULL || !s->ready) return MRACT_FX_E_NULL;
    p = &s->p;
    top = (1 << p->adc_bits) - 1;
    code = hall_code < 0 ? 0 : (hall_code > top ? top : hall_code);
    v_hall = code * (1 << H_FRAC);
    r = t_ref < p->t_lo ? p->t_lo : (t_ref > p->t_hi ? p->t_hi : t_ref); /* 1 */
    v_ref = map_inverse(&p->t_of_h, r);                                  /* 2 */
    if (!s->started) {
        s->started = 1;
        s->v_prev = v_ref;
        s->v_exp = s->v_exp_f = v_ref;
        s->v_meas_f = v_hall;
    }
    /* 3: lead, dv in Q19.12 codes per tick (gain 1 - a, tau_e in ticks): it follows v_ref - v_prev, one LSB of rounding above it at most */
    s->dv = fx_sat32(fx_rshr((int64_t)p->ad * s->dv, 17) + fx_mul_sat(p->gd, fx_sat32((int64_t)v_ref - s->v_prev), p->gd_f, 32));
    s->v_prev = v_ref;
    v_s = fx_sat32(v_ref + fx_mul_sat(p->tau_e, s->dv, p->tau_e_f, 32));
    /* 4: hysteresis branch */
    if (p->hyst) {
        if (s->dv > p->dv_th) s->rising = 1;
        else if (s->dv < -(int64_t)p->dv_th) s->rising = 0;
    }
    branch = (s->rising || !p->hyst) ? &p->h_up : &p->h_down;
    i_ff = map_inverse(branch, v_s);
    /* 5: creep inverse */
    if (p->creep) {
        const int64_t fx_s = fx_rshr((int64_t)p->f_c * fx_rshr(s->x_s, MRACT_FX_ST_FRAC - MRACT_FX_I_FRAC), 17);
        i_ff = (int32_t)fx_mul_sat(p->inv_1mf, fx_sat32(i_ff - fx_s), p->inv_1mf_f, 32);
    }
    i_ff = i_ff < -p->i_max ? -p->i_max : (i_ff > p->i_max ? p->i_max : i_ff);
    /* 6: expected reading and the loop's low-pass */
    s->v_exp = follow(s->v_exp, v_ref, p->k_h, p->k_h_f);
    s->v_exp_f = follow(s->v_exp_f, s->v_exp, p->k_f, p->k_f_f);
    s->v_meas_f = follow(s->v_meas_f, v_hall, p->k_f, p->k_f_f);
    /* 7: PI + feedforward */
    i = fx_pid_step(&s->pid, s->v_exp_f, s->v_meas_f, i_ff * (1 << (MRACT_FX_ST_FRAC - MRACT_FX_I_FRAC)));
    /* 8: the slow part follows the applied current */
    if (p->creep) s->x_s = follow(s->x_s, i * (1 << (MRACT_FX_ST_FRAC - MRACT_FX_I_FRAC)), p->k_c, p->k_c_f);
    out->v_ref = v_ref;
    out->v_s = v_s;
    out->i_ff = i_ff;
    out->i_cmd = i;
    return MRACT_FX_OK;
}
