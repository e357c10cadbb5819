/* The controller chains of the C fixed-point library behind chain.h. A parameter block is a run of
 * int32 words in the library's struct field order (every field of a params struct is an int32, so
 * the words are the struct), and the output vector is the golden vectors' `outputs` order. */
#include "chain.h"

#include <string.h>

#include "mract_fx.h"

#define WORDS(t) ((int)(sizeof(t) / sizeof(int32_t)))
_Static_assert(sizeof(mract_fx_paper_a_params) == 38 * sizeof(int32_t), "paper-a block: 38 int32 words");

static int active = -1, editing = -1;
/* one instance at a time: the blocks live in the instances (see chain.h) */
static union {
    mract_fx_paper_a a;
    mract_fx_paper_c c;
    mract_fx_mract m;
    mract_fx_coil coil;
} inst;
static int32_t q_count; /* paper-c: the encoder's multi-turn count, summed from the per-tick counts */
static int32_t last_motor, last_over; /* paper-c: the last step's motor_cmd and over */

void chain_init(void)
{
    memset(&inst, 0, sizeof inst);
    active = editing = -1;
    q_count = 0;
}

int chain_param_count(int chain)
{
    switch (chain) {
    case CHAIN_PAPER_A: return WORDS(mract_fx_paper_a_params);
    case CHAIN_MRACT: return WORDS(mract_fx_mract_params);
    case CHAIN_PAPER_C: return WORDS(mract_fx_paper_c_params);
    case CHAIN_COIL: return WORDS(mract_fx_coil_params);
    default: return 0;
    }
}

int chain_input_count(int chain)
{
    switch (chain) {
    case CHAIN_PAPER_A: return 2;
    case CHAIN_MRACT: return 2;
    case CHAIN_PAPER_C: return 5;
    case CHAIN_COIL: return 2;
    default: return 0;
    }
}

int32_t *chain_param_words(int chain)
{
    if (chain_param_count(chain) == 0) return NULL;
    active = -1;
    if (editing != chain) {
        memset(&inst, 0, sizeof inst);
        editing = chain;
    }
    switch (chain) {
    case CHAIN_PAPER_A: return (int32_t *)&inst.a.p;
    case CHAIN_MRACT: return (int32_t *)&inst.m.p;
    case CHAIN_COIL: return (int32_t *)&inst.coil.p;
    default: return (int32_t *)&inst.c.p;
    }
}

int chain_configure(int chain)
{
    int err;
    if (chain != editing) return -MRACT_FX_E_NULL; /* nothing written for it since the last switch */
    switch (chain) {
    case CHAIN_PAPER_A: err = mract_fx_paper_a_init(&inst.a, &inst.a.p); break;
    case CHAIN_MRACT: err = mract_fx_mract_init(&inst.m, &inst.m.p); break;
    case CHAIN_PAPER_C: err = mract_fx_paper_c_init(&inst.c, &inst.c.p); break;
    case CHAIN_COIL: err = mract_fx_coil_init(&inst.coil, &inst.coil.p); break;
    default: return 1;
    }
    active = err == MRACT_FX_OK ? chain : -1;
    return -err;
}

int chain_active(void) { return active; }

void chain_reset(void)
{
    last_motor = last_over = 0;
    if (active == CHAIN_PAPER_A) mract_fx_paper_a_reset(&inst.a);
    if (active == CHAIN_MRACT) mract_fx_mract_reset(&inst.m);
    if (active == CHAIN_PAPER_C) mract_fx_paper_c_reset(&inst.c);
    if (active == CHAIN_COIL) mract_fx_coil_reset(&inst.coil);
}

int chain_inputs(const hal_sensors_t *s, const int32_t i_meas[2], int32_t ref, int32_t aux, int32_t *in)
{
    if (active == CHAIN_COIL) { /* clutch 0's current loop alone: ref is the current reference */
        in[0] = ref;
        in[1] = i_meas[0];
        return 2;
    }
    if (active != CHAIN_PAPER_C) {
        in[0] = s->hall[0];
        in[1] = ref;
        return 2;
    }
    q_count += s->speed;
    in[0] = q_count;
    in[1] = ref;
    in[2] = i_meas[0];
    in[3] = i_meas[1];
    in[4] = aux;
    return 5;
}

void chain_sensors(const int32_t *in, int n, hal_sensors_t *s)
{
    *s = (hal_sensors_t){{0, 0}, {0, 0}, 0, 0};
    if (n < 1) return;
    if (active == CHAIN_PAPER_C) {
        s->speed = (int32_t)((uint32_t)in[0] - (uint32_t)q_count); /* counts this tick, wrap-safe */
        q_count = in[0];
    } else if (active != CHAIN_COIL) {
        s->hall[0] = in[0];
    }
}

static int16_t duty_q15(int32_t d_q14)
{
    int32_t d = d_q14 * 2; /* Q1.14 (+-16384) -> +-32768 */
    return (int16_t)(d > 32767 ? 32767 : d < -32767 ? -32767 : d);
}

int chain_step(const int32_t *in, int32_t *out, int32_t i_cmd[2], int16_t duty[2], int *has_duty)
{
    *has_duty = 0;
    i_cmd[1] = 0;
    if (active == CHAIN_PAPER_A) {
        mract_fx_paper_a_out o;
        mract_fx_paper_a_step(&inst.a, in[0], in[1], &o);
        out[0] = o.t_s;
        out[1] = o.t_hat;
        out[2] = o.i_cmd;
        out[3] = inst.a.pid.integ;
        out[4] = inst.a.pid.d;
        i_cmd[0] = o.i_cmd;
        return 5;
    }
    if (active == CHAIN_MRACT) {
        mract_fx_mract_out o;
        mract_fx_mract_step(&inst.m, in[0], in[1], &o);
        out[0] = o.v_ref;
        out[1] = o.v_s;
        out[2] = o.i_ff;
        out[3] = o.i_cmd;
        out[4] = inst.m.pid.integ;
        out[5] = inst.m.x_s;
        i_cmd[0] = o.i_cmd;
        return 6;
    }
    if (active == CHAIN_COIL) {
        int32_t d;
        mract_fx_coil_step(&inst.coil, in[0], in[1], &d);
        out[0] = d;
        out[1] = inst.coil.ci;
        i_cmd[0] = in[0];
        duty[0] = duty_q15(d);
        duty[1] = 0;
        *has_duty = 1;
        return 2;
    }
    mract_fx_paper_c_out o;
    mract_fx_paper_c_step(&inst.c, in[0], in[1], in + 2, in[4], &o);
    const int32_t v[CHAIN_MAX_OUT] = {o.vel, o.torque, o.i_ref[0], o.i_ref[1], o.duty[0], o.duty[1], o.motor_cmd,
                                      o.e_k, o.over, inst.c.integ, inst.c.coil[0].ci, inst.c.coil[1].ci};
    memcpy(out, v, sizeof v);
    last_motor = o.motor_cmd;
    last_over = o.over;
    i_cmd[0] = o.i_ref[0];
    i_cmd[1] = o.i_ref[1];
    duty[0] = duty_q15(o.duty[0]);
    duty[1] = duty_q15(o.duty[1]);
    *has_duty = 1;
    return CHAIN_MAX_OUT;
}

int chain_motor(int32_t *motor_q16, int *over, int32_t *i_brake)
{
    if (active != CHAIN_PAPER_C) return 0;
    *motor_q16 = last_motor;
    *over = last_over != 0;
    *i_brake = inst.c.p.i_max;
    return 1;
}
