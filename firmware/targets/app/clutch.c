/* Clutch state machine and demagnetization routine (see clutch.h). */
#include "clutch.h"

#include "mract_proto.h"

static int32_t iabs(int32_t v) { return v < 0 ? (v == INT32_MIN ? INT32_MAX : -v) : v; }

void clutch_default_params(clutch_params_t *p)
{
    /* conservative: everything beyond the 12-bit sensor range trips nothing; demag off until set */
    static const int32_t d[CP_COUNT] = {INT32_MAX, INT32_MAX, 1, 2048, 4096, 1, 16384, 1, 1, INT32_MAX, 0, 0,
                                        INT32_MIN, INT32_MAX, 0, INT32_MAX, 0};
    for (int i = 0; i < CP_COUNT; i++) p->p[i] = d[i];
}

int clutch_params_check(const clutch_params_t *p)
{
    const int32_t *v = p->p;
    if (v[CP_OVERSPEED] <= 0) return 1 + CP_OVERSPEED;
    if (v[CP_COLLISION_TORQUE] <= 0) return 1 + CP_COLLISION_TORQUE;
    if (v[CP_COLLISION_TICKS] < 1 || v[CP_COLLISION_TICKS] > 10000) return 1 + CP_COLLISION_TICKS;
    if (v[CP_ISENSE_ZERO] < 0 || v[CP_ISENSE_ZERO] > 4095) return 1 + CP_ISENSE_ZERO;
    if (v[CP_OVERCURRENT] <= 0) return 1 + CP_OVERCURRENT;
    if (v[CP_DEMAG_AMP] <= 0) return 1 + CP_DEMAG_AMP;
    /* the decay must shrink the amplitude, else the routine never ends */
    if (v[CP_DEMAG_DECAY_Q15] < 1 || v[CP_DEMAG_DECAY_Q15] > 32767) return 1 + CP_DEMAG_DECAY_Q15;
    if (v[CP_DEMAG_HALF_TICKS] < 1 || v[CP_DEMAG_HALF_TICKS] > 10000) return 1 + CP_DEMAG_HALF_TICKS;
    if (v[CP_DEMAG_MIN] < 1 || v[CP_DEMAG_MIN] > v[CP_DEMAG_AMP]) return 1 + CP_DEMAG_MIN;
    if (v[CP_DEMAG_TRIGGER] < 0) return 1 + CP_DEMAG_TRIGGER;
    if (v[CP_DUTY_PER_A] < 0 || v[CP_DUTY_PER_A] > 8 * 32767) return 1 + CP_DUTY_PER_A;
    if (v[CP_ISENSE_GAIN] < 0 || v[CP_ISENSE_GAIN] > (1 << 20)) return 1 + CP_ISENSE_GAIN;
    if (v[CP_HALL_MAX] < v[CP_HALL_MIN]) return 1 + CP_HALL_MAX;
    if (v[CP_HALL_STUCK_TICKS] < 0 || v[CP_HALL_STUCK_TICKS] > 10000) return 1 + CP_HALL_STUCK_TICKS;
    if (v[CP_ENCODER_JUMP] <= 0) return 1 + CP_ENCODER_JUMP;
    if (v[CP_SAMPLE_TIMEOUT_MS] < 0 || v[CP_SAMPLE_TIMEOUT_MS] > 60000) return 1 + CP_SAMPLE_TIMEOUT_MS;
    return 0;
}

void clutch_init(volatile clutch_t *c, const clutch_params_t *p)
{
    *c = (clutch_t){0};
    for (int i = 0; i < CP_COUNT; i++) c->par.p[i] = p->p[i];
    c->state = CL_DISENGAGED;
}

static void start_demag(volatile clutch_t *c, uint8_t then)
{
    c->state = CL_DEMAG;
    c->after_demag = then;
    c->demag_amp = c->par.p[CP_DEMAG_AMP];
    c->demag_sign = 1;
    c->demag_left = c->par.p[CP_DEMAG_HALF_TICKS];
    c->peak = 0;
}

static void trip(volatile clutch_t *c, uint8_t fault)
{
    c->fault = fault;
    start_demag(c, CL_FAULT);
}

int clutch_engage(volatile clutch_t *c)
{
    if (c->state != CL_DISENGAGED) return MP_ST_STATE;
    CLUTCH_RACE_POINT();
    c->state = CL_ENGAGED;
    c->peak = 0;
    c->collision_count = 0;
    return MP_ST_OK;
}

int clutch_disengage(volatile clutch_t *c)
{
    if (c->state != CL_ENGAGED) return c->state == CL_DISENGAGED ? MP_ST_OK : MP_ST_STATE;
    CLUTCH_RACE_POINT();
    if (c->peak >= c->par.p[CP_DEMAG_TRIGGER])
        start_demag(c, CL_DISENGAGED);
    else
        c->state = CL_DISENGAGED;
    return MP_ST_OK;
}

int clutch_demagnetize(volatile clutch_t *c)
{
    if (c->state != CL_DISENGAGED) return MP_ST_STATE;
    CLUTCH_RACE_POINT();
    start_demag(c, CL_DISENGAGED);
    return MP_ST_OK;
}

int clutch_clear_fault(volatile clutch_t *c)
{
    if (c->state != CL_FAULT) return MP_ST_STATE;
    CLUTCH_RACE_POINT();
    c->state = CL_DISENGAGED;
    c->fault = CF_NONE;
    return MP_ST_OK;
}

void clutch_force_fault(volatile clutch_t *c, uint8_t fault)
{
    if (c->state != CL_FAULT || c->fault == CF_NONE) c->fault = fault;
    c->state = CL_FAULT;
}

static void demag_step(volatile clutch_t *c, int32_t i_out[2])
{
    int32_t i = c->demag_sign * c->demag_amp;
    i_out[0] = i_out[1] = i;
    if (--c->demag_left > 0) return;
    /* next half-cycle: flip the sign, shrink the amplitude (Q15 product, rounded down: with a decay
     * below 1 the amplitude strictly falls, so the routine always ends) */
    c->demag_sign = -c->demag_sign;
    c->demag_amp = (int32_t)(((int64_t)c->demag_amp * c->par.p[CP_DEMAG_DECAY_Q15]) >> 15);
    c->demag_left = c->par.p[CP_DEMAG_HALF_TICKS];
    if (c->demag_amp < c->par.p[CP_DEMAG_MIN]) c->state = c->after_demag;
}

/* which fault, if any, the sensors show (checked in every state) */
static uint8_t check_faults(volatile clutch_t *c, const hal_sensors_t *s, int driver_fault)
{
    const volatile int32_t *p = c->par.p;
    /* the counters run every tick, whichever fault is reported first */
    c->collision_count = iabs(s->torque) > p[CP_COLLISION_TORQUE] ? c->collision_count + 1 : 0;
    int same = c->have_last && s->hall[0] == c->hall_last;
    c->hall_same = c->state == CL_ENGAGED && same ? c->hall_same + 1 : 1;
    int64_t jump = c->have_last ? (int64_t)s->speed - c->speed_last : 0;
    c->hall_last = s->hall[0];
    c->speed_last = s->speed;
    c->have_last = 1;
    if (driver_fault) return CF_DRIVER;
    for (int k = 0; k < 2; k++) {
        int64_t d = (int64_t)s->isense[k] - p[CP_ISENSE_ZERO];
        if (d > p[CP_OVERCURRENT] || -d > p[CP_OVERCURRENT]) return CF_OVERCURRENT;
    }
    if (s->hall[0] < p[CP_HALL_MIN] || s->hall[0] > p[CP_HALL_MAX]) return CF_HALL_RANGE;
    if (p[CP_HALL_STUCK_TICKS] > 0 && c->hall_same >= p[CP_HALL_STUCK_TICKS]) return CF_HALL_STUCK;
    if (jump > p[CP_ENCODER_JUMP] || -jump > p[CP_ENCODER_JUMP]) return CF_ENCODER;
    if (iabs(s->speed) > p[CP_OVERSPEED]) return CF_OVERSPEED;
    if (c->collision_count >= p[CP_COLLISION_TICKS]) return CF_COLLISION;
    return CF_NONE;
}

void clutch_step(volatile clutch_t *c, const hal_sensors_t *s, int driver_fault, const int32_t i_ctrl[2], int32_t i_out[2])
{
    i_out[0] = i_out[1] = 0;
    uint8_t f = check_faults(c, s, driver_fault);
    if (CLUTCH_FAULT_IS_HARD(f) && c->state != CL_FAULT) { /* FAULT at once, in every state */
        if (c->state != CL_DEMAG || c->fault == CF_NONE || f == CF_DRIVER) c->fault = f;
        c->state = CL_FAULT;
        return;
    }
    switch (c->state) {
    case CL_ENGAGED:
        if (f == CF_NONE) {
            for (int k = 0; k < 2; k++) {
                i_out[k] = i_ctrl[k];
                if (iabs(i_ctrl[k]) > c->peak) c->peak = iabs(i_ctrl[k]);
            }
            return;
        }
        trip(c, f); /* and its first demagnetization step this tick */
        break;
    case CL_DISENGAGED:
        if (f == CF_NONE) return;
        trip(c, f);
        break;
    case CL_DEMAG:
        if (f != CF_NONE && c->fault == CF_NONE) c->fault = f; /* the routine then ends in FAULT */
        if (f != CF_NONE) c->after_demag = CL_FAULT;
        break;
    default: /* CL_FAULT: the first fault stays latched, zero current */
        return;
    }
    demag_step(c, i_out);
}

int16_t clutch_duty(const volatile clutch_t *c, int32_t i_cmd)
{
    int64_t p = (int64_t)i_cmd * c->par.p[CP_DUTY_PER_A];
    int64_t d = p >= 0 ? (p + (1 << 13)) >> 14 : -((-p + (1 << 13)) >> 14);
    return (int16_t)(d > 32767 ? 32767 : d < -32767 ? -32767 : d);
}

int32_t clutch_isense_q14(const volatile clutch_t *c, int32_t code)
{
    int64_t p = ((int64_t)code - c->par.p[CP_ISENSE_ZERO]) * c->par.p[CP_ISENSE_GAIN];
    int64_t i = p >= 0 ? (p + (1 << 7)) >> 8 : -((-p + (1 << 7)) >> 8);
    return (int32_t)(i > 131071 ? 131071 : i < -131072 ? -131072 : i);
}
