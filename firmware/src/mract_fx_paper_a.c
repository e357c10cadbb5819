/* Paper A's chain, docs/fixed-point.md section 2, steps 1-20 in order. */
#include <string.h>

#include "fx_ops.h"
#include "fx_pid.h"
#include "mract_fx.h"

static int validate(const mract_fx_paper_a_params *p)
{
    int j;
    if (!fx_in(p->adc_bits, 1, 16)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->code0, 0, (1 << p->adc_bits) - 1)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->u_gain, 0, FX_M18)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->u_shift, 0, 40)) return MRACT_FX_E_FORMAT;
    if (!fx_in(p->poly_odd, 0, 1)) return MRACT_FX_E_RANGE;
    for (j = 0; j < 5; ++j) {
        if (!fx_in(p->poly_c[j], -FX_M18, FX_M18)) return MRACT_FX_E_RANGE;
        if (!fx_in(p->poly_f[j], 0, 30)) return MRACT_FX_E_FORMAT;
    }
    if (!(fx_in(p->arx_na, 0, 4) && fx_in(p->arx_nb, 1, 4) && fx_in(p->arx_nk, 0, 2))) return MRACT_FX_E_ORDER;
    for (j = 0; j < 4; ++j) {
        if (!fx_in(p->arx_a[j], -FX_M18, FX_M18)) return MRACT_FX_E_RANGE;
        if (!fx_in(p->arx_b[j], -FX_M18, FX_M18)) return MRACT_FX_E_RANGE;
    }
    if (!fx_in(p->arx_f, 0, 24)) return MRACT_FX_E_FORMAT;
    if (!fx_in(p->y_init, -FX_M18 - 1, FX_M18)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->u_init, -FX_M18 - 1, FX_M18)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->kp, 0, FX_M18)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->kp_f, 0, 30)) return MRACT_FX_E_FORMAT;
    if (!fx_in(p->ki, 0, FX_M18)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->ki_f, 0, 30)) return MRACT_FX_E_FORMAT;
    if (!fx_in(p->kd, 0, FX_M18)) return MRACT_FX_E_RANGE;
    if (!fx_in(p->kd_f, 0, 30)) return MRACT_FX_E_FORMAT;
    if (!fx_in(p->ad, 0, FX_M18)) return MRACT_FX_E_RANGE;
    if (!(fx_in(p->i_min, -FX_M18 - 1, FX_M18) && fx_in(p->i_max, -FX_M18 - 1, FX_M18))) return MRACT_FX_E_RANGE;
    if (!(p->i_min < p->i_max)) return MRACT_FX_E_LIMITS;
    return MRACT_FX_OK;
}

int mract_fx_paper_a_reset(mract_fx_paper_a *s)
{
    int j;
    if (s == NULL || !s->ready) return MRACT_FX_E_NULL;
    for (j = 0; j < 4; ++j) s->y_h[j] = s->p.y_init;
    for (j = 0; j < 6; ++j) s->u_h[j] = s->p.u_init;
    fx_pid_reset(&s->pid);
    return MRACT_FX_OK;
}

int mract_fx_paper_a_init(mract_fx_paper_a *s, const mract_fx_paper_a_params *p)
{
    int rc;
    if (s == NULL) return MRACT_FX_E_NULL;
    s->ready = 0;
    if (p == NULL) return MRACT_FX_E_NULL;
    rc = validate(p);
    if (rc != MRACT_FX_OK) return rc;
    if (&s->p != p) memcpy(&s->p, p, sizeof *p); /* a block written in place (s->p) is kept */
    s->pid.kp = p->kp;
    s->pid.kp_f = p->kp_f;
    s->pid.ki = p->ki;
    s->pid.ki_f = p->ki_f;
    s->pid.kd = p->kd;
    s->pid.kd_f = p->kd_f;
    s->pid.ad = p->ad;
    s->pid.i_min = p->i_min;
    s->pid.i_max = p->i_max;
    s->pid.e_frac = MRACT_FX_TQ_FRAC;
    s->pid.w_sig = 18;
    fx_pid_setup(&s->pid);
    s->sh_u = fx_shift_make(p->u_shift);
    {
        int j;
        for (j = 0; j < 4; ++j) s->sh_h[j] = fx_shift_make(16 + p->poly_f[j + 1] - p->poly_f[j]);
    }
    s->sh_ts = fx_shift_make(p->poly_f[0] - MRACT_FX_TQ_FRAC);
    s->sh_arx = fx_shift_make(p->arx_f);
    s->ready = 1;
    return mract_fx_paper_a_reset(s);
}

/* steps 1-6: Hall code -> T_s (Q5.12) */
static int32_t static_torque(const mract_fx_paper_a *s, int32_t hall_code)
{
    const mract_fx_paper_a_params *p = &s->p;
    const int32_t top = (1 << p->adc_bits) - 1;
    const int32_t code = hall_code < 0 ? 0 : (hall_code > top ? top : hall_code);
    const int32_t x = code - p->code0;
    const int32_t ax = x < 0 ? -x : x; /* |x| < 2^16 */
    const int64_t u64 = fx_rs((int64_t)ax * p->u_gain, s->sh_u);
    const int32_t u = u64 > 65536 ? 65536 : (int32_t)u64; /* u in Q1.16, 0..1.0 */
    int32_t h = p->poly_c[4];
    int32_t ts;
    /* Horner, stages 3..0 (unrolled) */
    h = fx_sat18(p->poly_c[3] + fx_rs((int64_t)h * u, s->sh_h[3]));
    h = fx_sat18(p->poly_c[2] + fx_rs((int64_t)h * u, s->sh_h[2]));
    h = fx_sat18(p->poly_c[1] + fx_rs((int64_t)h * u, s->sh_h[1]));
    h = fx_sat18(p->poly_c[0] + fx_rs((int64_t)h * u, s->sh_h[0]));
    ts = fx_sat18(fx_rs(h, s->sh_ts));
    return (p->poly_odd && x < 0) ? fx_sat18(-(int64_t)ts) : ts;
}

/* steps 7-10: ARX in free run */
static int32_t arx(mract_fx_paper_a *s, int32_t ts)
{
    const mract_fx_paper_a_params *p = &s->p;
    int64_t acc = 0;
    int32_t t_hat;
    int j;
    s->u_h[5] = s->u_h[4];
    s->u_h[4] = s->u_h[3];
    s->u_h[3] = s->u_h[2];
    s->u_h[2] = s->u_h[1];
    s->u_h[1] = s->u_h[0];
    s->u_h[0] = ts;
    for (j = 0; j < p->arx_nb; ++j) acc += (int64_t)p->arx_b[j] * s->u_h[p->arx_nk + j];
    for (j = 0; j < p->arx_na; ++j) acc -= (int64_t)p->arx_a[j] * s->y_h[j];
    t_hat = fx_sat18(fx_rs(acc, s->sh_arx));
    if (p->arx_na > 0) {
        s->y_h[3] = s->y_h[2];
        s->y_h[2] = s->y_h[1];
        s->y_h[1] = s->y_h[0];
        s->y_h[0] = t_hat;
    }
    return t_hat;
}

int mract_fx_paper_a_step(mract_fx_paper_a *s, int32_t hall_code, int32_t t_ref, mract_fx_paper_a_out *out)
{
    int32_t ts, t_hat;
    if (s == NULL || out == NULL || !s->ready) return MRACT_FX_E_NULL;
    ts = static_torque(s, hall_code);
    t_hat = arx(s, ts);
    out->t_s = ts;
    out->t_hat = t_hat;
    out->i_cmd = fx_pid_step(&s->pid, fx_sat18(t_ref), t_hat, 0);
    return MRACT_FX_OK;
}

size_t mract_fx_sizeof(int which)
{
    switch (which) {
    case 0: return sizeof(mract_fx_paper_a_params);
    case 1: return sizeof(mract_fx_paper_a);
    case 2: return sizeof(mract_fx_paper_c_params);
    case 3: return sizeof(mract_fx_paper_c);
    case 4: return sizeof(mract_fx_coil_params);
    case 5: return sizeof(mract_fx_coil);
    case 6: return sizeof(mract_fx_mract_params);
    case 7: return sizeof(mract_fx_mract);
    default: return 0;
    }
}
