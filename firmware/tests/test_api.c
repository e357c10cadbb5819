/* API contract of the paper-A chain: bad blocks are rejected and never used, null pointers and
 * uninitialised instances are errors, reset restores init's state. */
#include <stdio.h>
#include <string.h>

#include "mract_fx.h"

static int failures = 0;
#define CHECK(cond)                                                            \
    do {                                                                       \
        if (!(cond)) {                                                         \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
            ++failures;                                                        \
        }                                                                      \
    } while (0)

static mract_fx_paper_a_params good(void)
{
    mract_fx_paper_a_params p;
    memset(&p, 0, sizeof p);
    p.adc_bits = 12;
    p.code0 = 410;
    p.u_gain = 70395;
    p.u_shift = 11;
    p.poly_c[1] = 25876;
    p.poly_f[0] = p.poly_f[1] = p.poly_f[2] = p.poly_f[3] = p.poly_f[4] = 12;
    p.arx_na = 1;
    p.arx_nb = 1;
    p.arx_nk = 1;
    p.arx_a[0] = -4000;
    p.arx_b[0] = 28000;
    p.arx_f = 15;
    p.kp = 65620;
    p.kp_f = 18;
    p.ki = 103171;
    p.ki_f = 20;
    p.kd_f = 30;
    p.ad = 65536;
    p.i_min = 0;
    p.i_max = 32768;
    return p;
}

int main(void)
{
    mract_fx_paper_a s, s2;
    mract_fx_paper_a_params p = good(), bad;
    mract_fx_paper_a_out o, o2;
    int k;

    CHECK(mract_fx_paper_a_init(NULL, &p) == MRACT_FX_E_NULL);
    CHECK(mract_fx_paper_a_init(&s, NULL) == MRACT_FX_E_NULL);
    CHECK(mract_fx_paper_a_init(&s, &p) == MRACT_FX_OK);
    CHECK(mract_fx_paper_a_step(&s, 2000, 20000, NULL) == MRACT_FX_E_NULL);
    CHECK(mract_fx_paper_a_step(NULL, 2000, 20000, &o) == MRACT_FX_E_NULL);

    /* a rejected block leaves the instance unusable, even one that was running */
    bad = p;
    bad.i_min = bad.i_max;
    CHECK(mract_fx_paper_a_init(&s, &bad) == MRACT_FX_E_LIMITS);
    CHECK(mract_fx_paper_a_step(&s, 2000, 20000, &o) == MRACT_FX_E_NULL);
    CHECK(mract_fx_paper_a_reset(&s) == MRACT_FX_E_NULL);
    bad = p;
    bad.arx_nk = 3;
    CHECK(mract_fx_paper_a_init(&s, &bad) == MRACT_FX_E_ORDER);
    bad = p;
    bad.kp_f = 31;
    CHECK(mract_fx_paper_a_init(&s, &bad) == MRACT_FX_E_FORMAT);
    bad = p;
    bad.u_gain = -1;
    CHECK(mract_fx_paper_a_init(&s, &bad) == MRACT_FX_E_RANGE);

    /* reset returns to init's state: the same inputs give the same outputs */
    CHECK(mract_fx_paper_a_init(&s, &p) == MRACT_FX_OK);
    CHECK(mract_fx_paper_a_init(&s2, &p) == MRACT_FX_OK);
    for (k = 0; k < 50; ++k) CHECK(mract_fx_paper_a_step(&s, 400 + 30 * k, 20000, &o) == MRACT_FX_OK);
    CHECK(mract_fx_paper_a_reset(&s) == MRACT_FX_OK);
    for (k = 0; k < 50; ++k) {
        mract_fx_paper_a_step(&s, 900 + 7 * k, 16000, &o);
        mract_fx_paper_a_step(&s2, 900 + 7 * k, 16000, &o2);
        CHECK(memcmp(&o, &o2, sizeof o) == 0);
        CHECK(o.i_cmd >= p.i_min && o.i_cmd <= p.i_max);
    }
    /* a block written into the instance itself (as a bench upload does) inits in place */
    s2.p = p;
    CHECK(mract_fx_paper_a_init(&s2, &s2.p) == MRACT_FX_OK);
    CHECK(mract_fx_paper_a_init(&s, &p) == MRACT_FX_OK);
    for (k = 0; k < 20; ++k) {
        mract_fx_paper_a_step(&s, 900 + 11 * k, 16000, &o);
        mract_fx_paper_a_step(&s2, 900 + 11 * k, 16000, &o2);
        CHECK(memcmp(&o, &o2, sizeof o) == 0);
    }
    s2.p.i_min = s2.p.i_max; /* and a bad one written in place is still rejected */
    CHECK(mract_fx_paper_a_init(&s2, &s2.p) == MRACT_FX_E_LIMITS);
    CHECK(mract_fx_paper_a_step(&s2, 900, 16000, &o2) == MRACT_FX_E_NULL);
    CHECK(mract_fx_sizeof(0) == sizeof(mract_fx_paper_a_params));
    CHECK(mract_fx_sizeof(1) == sizeof(mract_fx_paper_a));
    CHECK(mract_fx_sizeof(99) == 0);
    printf("api: %d failures\n", failures);
    /* paper-c and mract: null pointers and an uninitialised instance are errors whichever argument */
    {
        mract_fx_paper_c_params pc;
        mract_fx_paper_c c, c0;
        mract_fx_paper_c_out co;
        const int32_t im[2] = {0, 0};
        memset(&pc, 0, sizeof pc);
        pc.enc_k = pc.inv_kt = pc.i_max = pc.inv_vsup = pc.v_sup = pc.lambda_max = 1;
        memset(&c0, 0, sizeof c0);
        CHECK(mract_fx_paper_c_init(&c, &pc) == MRACT_FX_OK);
        CHECK(mract_fx_paper_c_step(&c, 0, 0, im, 0, &co) == MRACT_FX_OK);
        CHECK(mract_fx_paper_c_step(NULL, 0, 0, im, 0, &co) == MRACT_FX_E_NULL);
        CHECK(mract_fx_paper_c_step(&c, 0, 0, NULL, 0, &co) == MRACT_FX_E_NULL);
        CHECK(mract_fx_paper_c_step(&c, 0, 0, im, 0, NULL) == MRACT_FX_E_NULL);
        CHECK(mract_fx_paper_c_step(&c0, 0, 0, im, 0, &co) == MRACT_FX_E_NULL);
        CHECK(mract_fx_paper_c_reset(NULL) == MRACT_FX_E_NULL && mract_fx_paper_c_reset(&c0) == MRACT_FX_E_NULL);
        mract_fx_mract m0;
        mract_fx_mract_out mo;
        memset(&m0, 0, sizeof m0);
        CHECK(mract_fx_mract_step(NULL, 0, 0, &mo) == MRACT_FX_E_NULL);
        CHECK(mract_fx_mract_step(&m0, 0, 0, &mo) == MRACT_FX_E_NULL);
        CHECK(mract_fx_mract_reset(NULL) == MRACT_FX_E_NULL && mract_fx_mract_reset(&m0) == MRACT_FX_E_NULL);
    }
    return failures != 0;
}
