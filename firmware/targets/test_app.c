/* Host test of the application layer: the clutch state machine, the demagnetization routine, the
 * fault reactions and protocol dispatch, on a host HAL and a test chain (out = ref - hall).
 * Prints one line per failed check and "app checks: P/N passed"; exit 0 iff all pass. */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "app.h"
#include "chain.h"

/* ---- host HAL: captures what the app sends ---- */
static uint8_t tx[1 << 16];
static size_t tx_n;
static int16_t duty[2];
static int driver_fault;
int hal_init(void) { return HAL_BOOT_OK; }
static int outputs_on, safe_calls;
void hal_set_duty(int16_t d0, int16_t d1) { duty[0] = d0, duty[1] = d1; }
static int32_t motor_sp;
void hal_set_motor_speed(int32_t w) { motor_sp = w; }
void hal_safe_state(void) { duty[0] = duty[1] = 0, outputs_on = 0, safe_calls++; }
void hal_outputs_on(void) { outputs_on = 1; }
void hal_panic(void) { hal_safe_state(); }
int hal_driver_fault(void) { return driver_fault; }
int hal_uart_getc(void) { return -1; }
void hal_uart_write(const uint8_t *p, size_t n)
{
    if (tx_n + n <= sizeof tx) memcpy(tx + tx_n, p, n), tx_n += n;
}
uint32_t hal_counter(void) { return 0; }
void hal_idle(void) {}
int hal_halt(void) { return 0; }
void hal_sample_watchdog(uint32_t ms) { (void)ms; }
static int stub_expired; /* the test's "the SAMPLE watchdog expired" */
int hal_sample_expired(void)
{
    int e = stub_expired;
    stub_expired = 0;
    return e;
}

/* ---- the tick as an interrupt (built with APP_RACE_HOOK): app_race_hook, at the place between a
 * command's state check and its write, raises it; masked (hal_irq_disable), it stays pending until
 * hal_irq_enable, as the NVIC holds TIM2's; unmasked, it runs there and then ---- */
static int irq_masked, tick_pending, race_armed, race_fired;
static hal_sensors_t race_sensors;
static void race_tick(void)
{
    race_fired++;
    app_timer_tick(&race_sensors);
}
void hal_irq_disable(void) { irq_masked++; }
void hal_irq_enable(void)
{
    if (irq_masked && --irq_masked == 0 && tick_pending) {
        tick_pending = 0;
        race_tick();
    }
}
void app_race_hook(void)
{
    if (!race_armed) return;
    race_armed = 0;
    if (irq_masked) tick_pending = 1;
    else race_tick();
}

/* ---- test chain: inputs (hall, ref); a block of 2 words {gain, limit}; limit <= 0 is rejected
 * (error 2); out = {gain (ref - hall), steps}, commands (out0, -out0) ---- */
static int active = -1, steps;
static int32_t gain;
void chain_init(void) { active = -1; }
int chain_param_count(int c) { return c == CHAIN_PAPER_A ? 2 : 0; }
int chain_input_count(int c) { return c == CHAIN_PAPER_A ? 2 : 0; }
static int32_t block[2];
int32_t *chain_param_words(int c)
{
    active = -1;
    return c == CHAIN_PAPER_A ? block : NULL;
}
int chain_configure(int c)
{
    if (block[1] <= 0) return 2;
    active = c, gain = block[0];
    return 0;
}
int chain_active(void) { return active; }
void chain_reset(void) { steps = 0; }
int chain_inputs(const hal_sensors_t *s, const int32_t i_meas[2], int32_t ref, int32_t aux, int32_t *in)
{
    (void)i_meas, (void)aux;
    in[0] = s->hall[0], in[1] = ref;
    return 2;
}
/* off by default: the test chain commands no motor; stub_motor on, it stands for paper-c's: motor
 * command 777, `over` as stub_over, braking current 4000 */
static int stub_motor, stub_over, stub_has_duty, stub_wide; /* stub_wide: 12 outputs, as paper-c's */
int chain_motor(int32_t *m, int *over, int32_t *i_brake)
{
    if (!stub_motor) return 0;
    *m = 777, *over = stub_over, *i_brake = 4000;
    return 1;
}
static hal_sensors_t next_sensors; /* what the test's SAMPLE stands for */
void chain_sensors(const int32_t *in, int n, hal_sensors_t *s)
{
    (void)n;
    *s = next_sensors;
    s->hall[0] = in[0];
}
int chain_step(const int32_t *in, int32_t *out, int32_t i_cmd[2], int16_t duty[2], int *has_duty)
{
    out[0] = gain * (in[1] - in[0]);
    out[1] = ++steps;
    i_cmd[0] = out[0], i_cmd[1] = -out[0];
    duty[0] = 1234, duty[1] = -1234; /* a chain with its own coil loop (stub_has_duty) */
    *has_duty = stub_has_duty;
    if (stub_wide) {
        for (int k = 2; k < CHAIN_MAX_OUT; k++) out[k] = k;
        return CHAIN_MAX_OUT;
    }
    return 2;
}

/* ---- helpers ---- */

static uint16_t seq;
static mp_rx_t host_rx;
static mp_frame_t reply;

static void feed(const uint8_t *w, size_t n)
{
    for (size_t i = 0; i < n; i++) app_rx_byte(w[i]);
}

/* send a frame; returns 1 and the device's (last) reply in `reply` if it answered */
static int request(uint8_t type, const uint8_t *p, uint8_t len)
{
    uint8_t w[MP_MAX_WIRE];
    tx_n = 0;
    feed(w, mp_encode(w, sizeof w, type, ++seq, p, len));
    int got = 0;
    for (size_t i = 0; i < tx_n; i++) got |= mp_rx_byte(&host_rx, tx[i], &reply);
    return got;
}

static int command(uint8_t code, int32_t arg)
{
    uint8_t p[5] = {code};
    mp_put_u32(p + 1, (uint32_t)arg);
    if (!request(MP_COMMAND, p, 5) || reply.type != MP_ACK) return -1;
    return reply.payload[3];
}

static int param(uint8_t chain, uint16_t idx, int32_t v)
{
    uint8_t p[8] = {chain, 1};
    mp_put_u16(p + 2, idx);
    mp_put_u32(p + 4, (uint32_t)v);
    if (!request(MP_PARAM, p, 8) || reply.type != MP_ACK) return -1;
    return reply.payload[3];
}

static int commit(uint8_t chain)
{
    if (!request(MP_COMMIT, &chain, 1) || reply.type != MP_ACK) return -1;
    return reply.payload[3];
}

static hal_sensors_t sensors(int32_t hall, int32_t torque, int32_t speed)
{
    hal_sensors_t s = {{hall, 0}, {2048, 2048}, torque, speed};
    return s;
}

/* SAMPLE in lock-step (the chain's inputs hall, ref; the rest of the reading through chain_sensors):
 * the state in the OUTPUT reply, its duty0 in *i0 */
static int sample(hal_sensors_t s, int32_t ref, int32_t *i0)
{
    uint8_t p[12];
    next_sensors = s;
    mp_put_u32(p, 0);
    mp_put_u32(p + 4, (uint32_t)s.hall[0]);
    mp_put_u32(p + 8, (uint32_t)ref);
    if (!request(MP_SAMPLE, p, 12) || reply.type != MP_OUTPUT) return -1;
    *i0 = (int16_t)mp_get_u16(reply.payload + 6);
    return reply.payload[4];
}

/* A command with the tick firing between its check and its write, the tick's reading an over-speed:
 * the fault must stay latched (the demagnetization, then FAULT), whichever the command. Prints
 * "RACE FAIL" lines (the racy build, APP_NO_CRITICAL, must print them: the negative control). */
static int race_passed, race_total;
#define RACE_CHECK(cond)                                                                              \
    do {                                                                                              \
        race_total++;                                                                                 \
        if (cond) race_passed++;                                                                      \
        else printf("RACE FAIL line %d: %s\n", __LINE__, #cond);                                     \
    } while (0)

static int latch_survives(int (*cmd)(void))
{
    int32_t i0;
    race_sensors = sensors(100, 0, -101); /* over-speed (limit 100) */
    race_fired = 0;
    cmd();
    int fired = race_fired == 1 && !tick_pending && irq_masked == 0;
    for (int n = 0; n < 100 && app_clutch()->state != CL_FAULT; n++) sample(sensors(100, 0, 0), 110, &i0);
    int ok = fired && app_clutch()->state == CL_FAULT && app_clutch()->fault == CF_OVERSPEED;
    /* back to disengaged for the next path */
    command(MP_CMD_CLEAR_FAULT, 0);
    for (int n = 0; n < 100 && app_clutch()->state != CL_DISENGAGED; n++) {
        sample(sensors(100, 0, 0), 110, &i0);
        command(MP_CMD_CLEAR_FAULT, 0);
    }
    return ok;
}
static int cmd_engage(void) { return command(MP_CMD_ENGAGE, 0); }
static int cmd_disengage(void)
{
    int32_t i0;
    command(MP_CMD_ENGAGE, 0);
    sample(sensors(100, 0, 0), 110, &i0); /* a small peak: disengage writes DISENGAGED directly */
    race_armed = 1;
    return command(MP_CMD_DISENGAGE, 0);
}
static int cmd_disengage_demag(void)
{
    int32_t i0;
    command(MP_CMD_ENGAGE, 0);
    sample(sensors(100, 0, 0), 150, &i0); /* peak >= trigger: disengage starts a demagnetization */
    race_armed = 1;
    return command(MP_CMD_DISENGAGE, 0);
}
static int cmd_demag(void) { return command(MP_CMD_DEMAG, 0); }
static int cmd_clear(void)
{
    int32_t i0;
    hal_sensors_t s = sensors(100, 0, 0);
    s.isense[0] = 2048 + 1001; /* an over-current latches FAULT from disengaged (demagnetizing first) */
    race_armed = 0;
    app_timer_tick(&s);
    for (int n = 0; n < 100 && app_clutch()->state != CL_FAULT; n++) sample(sensors(100, 0, 0), 110, &i0);
    race_armed = 1;
    return command(MP_CMD_CLEAR_FAULT, 0);
}
static int cmd_param(void) { return param(CHAIN_PAPER_A, 1, 10); }
static int cmd_commit(void) { return commit(CHAIN_PAPER_A); }

static void race_tests(void)
{
    int (*const paths[])(void) = {cmd_engage, cmd_disengage, cmd_disengage_demag, cmd_demag, cmd_clear,
                                  cmd_param, cmd_commit};
    int32_t i0;
    for (int n = 0; n < 100 && app_clutch()->state == CL_DEMAG; n++) sample(sensors(0, 0, 0), 0, &i0);
    command(MP_CMD_CLEAR_FAULT, 0);
    if (app_clutch()->state != CL_DISENGAGED) printf("RACE FAIL: not disengaged before the race tests\n");
    const char *names[] = {"engage", "disengage", "disengage+demag", "demagnetize", "clear-fault", "param",
                           "commit"};
    for (unsigned k = 0; k < sizeof paths / sizeof paths[0]; k++) {
        /* cmd_* re-arm themselves after their set-up; engage/demag/param/commit are armed here */
        int self_armed = paths[k] == cmd_disengage || paths[k] == cmd_disengage_demag || paths[k] == cmd_clear;
        race_armed = !self_armed;
        int ok = latch_survives(paths[k]);
        if (!ok) printf("RACE FAIL path %s: the fault latch was lost\n", names[k]);
        RACE_CHECK(ok);
        /* the path is left where it began: a chain configured, the clutch disengaged */
        commit(CHAIN_PAPER_A);
    }
    printf("race checks: %d/%d passed\n", race_passed, race_total);
}

static void set_clutch_params(void);

/* Boundaries and paths the C mutation run (scripts/mutation.py --target c) showed untested. */
static void mutant_killers(void)
{
    int32_t i0;
    /* a clutch block's every limit: the last valid value is accepted, the next one rejected */
    {
        const struct { int idx; int32_t ok, bad; } b[] = {
            {CP_OVERSPEED, 1, 0}, {CP_COLLISION_TORQUE, 1, 0}, {CP_COLLISION_TICKS, 1, 0},
            {CP_COLLISION_TICKS, 10000, 10001}, {CP_ISENSE_ZERO, 0, -1}, {CP_ISENSE_ZERO, 4095, 4096},
            {CP_OVERCURRENT, 1, 0}, {CP_DEMAG_AMP, 100, 0}, {CP_DEMAG_DECAY_Q15, 1, 0},
            {CP_DEMAG_DECAY_Q15, 32767, 32768}, {CP_DEMAG_HALF_TICKS, 1, 0}, {CP_DEMAG_HALF_TICKS, 10000, 10001},
            {CP_DEMAG_MIN, 1, 0}, {CP_DEMAG_MIN, 1000, 1001}, {CP_DEMAG_TRIGGER, 0, -1},
            {CP_DUTY_PER_A, 0, -1}, {CP_DUTY_PER_A, 8 * 32767, 8 * 32767 + 1}, {CP_ISENSE_GAIN, 0, -1},
            {CP_ISENSE_GAIN, 1 << 20, (1 << 20) + 1}, {CP_HALL_MAX, INT32_MIN, INT32_MIN},
            {CP_HALL_STUCK_TICKS, 0, -1}, {CP_HALL_STUCK_TICKS, 10000, 10001}, {CP_ENCODER_JUMP, 1, 0},
            {CP_SAMPLE_TIMEOUT_MS, 0, -1}, {CP_SAMPLE_TIMEOUT_MS, 60000, 60001}};
        clutch_params_t p;
        int ok = 1;
        for (unsigned k = 0; k < sizeof b / sizeof b[0]; k++) {
            clutch_default_params(&p);
            p.p[CP_DEMAG_AMP] = 1000;
            if (b[k].idx == CP_HALL_MAX) { /* hall_max may equal hall_min, not be below it */
                p.p[CP_HALL_MIN] = 5, p.p[CP_HALL_MAX] = 5;
                ok &= clutch_params_check(&p) == 0;
                p.p[CP_HALL_MAX] = 4;
                ok &= clutch_params_check(&p) == 1 + CP_HALL_MAX;
                continue;
            }
            p.p[b[k].idx] = b[k].ok;
            if (clutch_params_check(&p) != 0) ok = 0, printf("FAIL boundary %d ok %d\n", b[k].idx, (int)b[k].ok);
            p.p[b[k].idx] = b[k].bad;
            if (clutch_params_check(&p) != 1 + b[k].idx) ok = 0, printf("FAIL boundary %d bad %d\n", b[k].idx, (int)b[k].bad);
        }
        CHECK(ok);
    }
    /* every threshold at its equality: no trip; one beyond: the trip (a state machine alone) */
    {
        clutch_params_t p;
        clutch_t c;
        int32_t z[2] = {0, 0}, o[2];
        clutch_default_params(&p);
        p.p[CP_OVERSPEED] = 50, p.p[CP_COLLISION_TORQUE] = 300, p.p[CP_COLLISION_TICKS] = 1;
        p.p[CP_OVERCURRENT] = 100, p.p[CP_HALL_MIN] = 10, p.p[CP_HALL_MAX] = 20, p.p[CP_ENCODER_JUMP] = 30;
        p.p[CP_DEMAG_AMP] = 1000, p.p[CP_DEMAG_HALF_TICKS] = 2, p.p[CP_DEMAG_MIN] = 100;
        const struct { hal_sensors_t s; uint8_t f; } t[] = {
            {{{10, 0}, {2048, 2048}, 0, 0}, CF_NONE}, {{{20, 0}, {2048, 2048}, 0, 0}, CF_NONE},
            {{{9, 0}, {2048, 2048}, 0, 0}, CF_HALL_RANGE}, {{{21, 0}, {2048, 2048}, 0, 0}, CF_HALL_RANGE},
            {{{15, 0}, {2148, 1948}, 0, 0}, CF_NONE}, {{{15, 0}, {2149, 2048}, 0, 0}, CF_OVERCURRENT},
            {{{15, 0}, {2048, 1947}, 0, 0}, CF_OVERCURRENT}, {{{15, 0}, {2048, 2048}, 300, 0}, CF_NONE},
            {{{15, 0}, {2048, 2048}, -301, 0}, CF_COLLISION}, {{{15, 0}, {2048, 2048}, 0, 30}, CF_NONE},
            {{{15, 0}, {2048, 2048}, 0, -31}, CF_ENCODER}, {{{15, 0}, {2048, 2048}, 0, 50}, CF_NONE},
        };
        int ok = 1;
        for (unsigned k = 0; k < sizeof t / sizeof t[0]; k++) {
            clutch_init(&c, &p);
            CHECK(clutch_engage(&c) == MP_ST_OK);
            hal_sensors_t s0 = t[k].s;
            s0.speed = t[k].s.speed ? (t[k].s.speed > 0 ? t[k].s.speed - 30 : t[k].s.speed + 30) : 0;
            if (t[k].f == CF_ENCODER || (k == 9)) { /* the jump from a previous speed of 0 */
                s0.speed = 0;
            }
            if (k == 11) s0.speed = 30; /* 30 -> 50: jump 20, speed 50 = the over-speed limit: fine */
            clutch_step(&c, &s0, 0, z, o);
            clutch_step(&c, &t[k].s, 0, z, o);
            uint8_t f = c.state == CL_ENGAGED ? CF_NONE : c.fault;
            if (f != t[k].f) ok = 0, printf("FAIL threshold case %u: fault %d, want %d\n", k, f, t[k].f);
        }
        CHECK(ok);
        /* the encoder jump at -30 (equality): fine */
        clutch_init(&c, &p);
        clutch_engage(&c);
        hal_sensors_t sj = {{15, 0}, {2048, 2048}, 0, 0};
        clutch_step(&c, &sj, 0, z, o);
        sj.speed = -30;
        clutch_step(&c, &sj, 0, z, o);
        CHECK(c.state == CL_ENGAGED);
        /* over-speed one beyond */
        clutch_init(&c, &p);
        clutch_engage(&c);
        hal_sensors_t s = {{15, 0}, {2048, 2048}, 0, 30};
        clutch_step(&c, &s, 0, z, o);
        s.speed = 51;
        clutch_step(&c, &s, 0, z, o);
        CHECK(c.state == CL_DEMAG && c.fault == CF_OVERSPEED);
        /* demagnetizing: a healthy tick keeps the latched fault; a hard fault then keeps it too (only a
         * driver fault replaces it); the routine ends in FAULT */
        s.speed = 40;
        clutch_step(&c, &s, 0, z, o);
        CHECK(c.state == CL_DEMAG && c.fault == CF_OVERSPEED);
        s.torque = 400; /* a collision now: latched already, the first fault stays */
        clutch_step(&c, &s, 0, z, o);
        CHECK(c.state == CL_DEMAG && c.fault == CF_OVERSPEED && c.after_demag == CL_FAULT);
        s.torque = 0;
        s.isense[0] = 2048 + 500;
        clutch_step(&c, &s, 0, z, o);
        CHECK(c.state == CL_FAULT && c.fault == CF_OVERSPEED);
        /* clutch_force_fault in DEMAG replaces the fault; in FAULT the first stays */
        clutch_init(&c, &p);
        clutch_engage(&c);
        s.isense[0] = 2048, s.speed = 30;
        clutch_step(&c, &s, 0, z, o);
        s.speed = 51;
        clutch_step(&c, &s, 0, z, o);
        CHECK(c.state == CL_DEMAG);
        clutch_force_fault(&c, CF_ADC);
        CHECK(c.state == CL_FAULT && c.fault == CF_ADC);
        clutch_force_fault(&c, CF_CRASH);
        CHECK(c.fault == CF_ADC);
        /* disengage: in DISENGAGED ok, in FAULT refused; a peak equal to the trigger demagnetizes */
        CHECK(clutch_disengage(&c) == MP_ST_STATE);
        clutch_init(&c, &p);
        CHECK(clutch_disengage(&c) == MP_ST_OK);
        c.par.p[CP_DEMAG_TRIGGER] = 700;
        clutch_engage(&c);
        int32_t i7[2] = {700, -3};
        s.speed = 0;
        clutch_step(&c, &s, 0, i7, o);
        clutch_step(&c, &s, 0, i7, o);
        CHECK(c.peak == 700 && clutch_disengage(&c) == MP_ST_OK && c.state == CL_DEMAG);
        /* the routine ends when the amplitude falls below demag_min, not at it: 1000, 500, 250, 125 with
         * min 125 run four half-cycles */
        clutch_init(&c, &p);
        c.par.p[CP_DEMAG_AMP] = 1000, c.par.p[CP_DEMAG_DECAY_Q15] = 16384, c.par.p[CP_DEMAG_HALF_TICKS] = 1;
        c.par.p[CP_DEMAG_MIN] = 125;
        clutch_demagnetize(&c);
        int n = 0;
        while (c.state == CL_DEMAG && n < 100) clutch_step(&c, &s, 0, z, o), n++;
        CHECK(n == 4 && c.state == CL_DISENGAGED);
    }
    /* the application: STATS names chain 0; engage resets the chain; the timer tick builds the chain's
     * inputs for chain 0 too */
    {
        uint8_t p[5] = {MP_CMD_STATS};
        CHECK(request(MP_COMMAND, p, 5) && reply.type == MP_STATS && reply.payload[22] == CHAIN_PAPER_A);
        CHECK(command(MP_CMD_CLEAR_FAULT, 0) >= 0 && app_clutch()->state == CL_DISENGAGED);
        CHECK(command(MP_CMD_SET_REF, 160) == MP_ST_OK && command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
        CHECK(sample(sensors(100, 0, 0), 150, &i0) == CL_ENGAGED && (int32_t)mp_get_u32(reply.payload + 18) == 1);
        hal_sensors_t s = sensors(100, 0, 0);
        app_timer_tick(&s);
        CHECK(duty[0] == 3 * (160 - 100) && steps == 2); /* gain 3, ref 160 set by command */
        /* the widest output vector (12 words) fills OUTPUT exactly */
        stub_wide = 1;
        CHECK(sample(sensors(100, 0, 0), 150, &i0) == CL_ENGAGED && reply.len == 14 + 4 * CHAIN_MAX_OUT &&
              (int32_t)mp_get_u32(reply.payload + 14 + 4 * 11) == 11);
        stub_wide = 0;
        /* a chain with its own coil loop: its duties while engaged */
        stub_has_duty = 1;
        CHECK(sample(sensors(100, 0, 0), 150, &i0) == CL_ENGAGED && i0 == 1234);
        stub_has_duty = 0;
        /* the energy reaction: the motor command while engaged; over -> both clutches at i_brake */
        stub_motor = 1;
        motor_sp = -1;
        CHECK(sample(sensors(100, 0, 0), 150, &i0) == CL_ENGAGED && i0 == 150 && motor_sp == 777);
        stub_over = 1;
        CHECK(sample(sensors(100, 0, 0), 150, &i0) == CL_ENGAGED && i0 == 4000 &&
              (int16_t)mp_get_u16(reply.payload + 8) == 4000 && motor_sp == 777);
        stub_over = 0;
        CHECK(command(MP_CMD_DISENGAGE, 0) == MP_ST_OK);
        for (int n = 0; n < 100 && app_clutch()->state == CL_DEMAG; n++) sample(sensors(0, 0, 0), 0, &i0);
        CHECK(sample(sensors(100, 0, 0), 150, &i0) == CL_DISENGAGED && motor_sp == 0);
        stub_motor = 0;
        /* telemetry every 3rd tick, handed over by the tick, sent by the main loop */
        CHECK(command(MP_CMD_STREAM, 3) == MP_ST_OK);
        int tele = 0;
        for (int k = 0; k < 6; k++) {
            sample(sensors(100, 0, 0), 150, &i0);
            mp_rx_t r;
            mp_frame_t f;
            mp_rx_init(&r, 0);
            for (size_t i = 0; i < tx_n; i++)
                if (mp_rx_byte(&r, tx[i], &f) && f.type == MP_TELEMETRY) {
                    tele++;
                    CHECK(mp_get_u16(f.payload + 10) == 100);
                }
        }
        CHECK(tele == 2);
        CHECK(command(MP_CMD_STREAM, 0) == MP_ST_OK);
        /* the SAMPLE watchdog: latched while engaged (or demagnetizing), ignored while disengaged */
        stub_expired = 1;
        app_poll();
        CHECK(app_clutch()->state == CL_DISENGAGED);
        CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
        stub_expired = 1;
        app_poll();
        CHECK(app_clutch()->state == CL_FAULT && app_clutch()->fault == CF_SAMPLE_LOST);
        CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK && command(MP_CMD_DEMAG, 0) == MP_ST_OK);
        stub_expired = 1;
        app_poll();
        CHECK(app_clutch()->state == CL_FAULT && app_clutch()->fault == CF_SAMPLE_LOST);
        CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK);
    }
}

static void set_clutch_params(void)
{
    /* over-speed 100, collision 500 for 3 ticks, isense zero 2048 +- 1000, demag 1000 * 0.5 per
     * half-cycle of 2 ticks down to 100, demag after peaks >= 100, duty = command (16384 per A of Q3.14) */
    const int32_t v[12] = {100, 500, 3, 2048, 1000, 1000, 16384, 2, 100, 100, 16384, 256};
    for (int k = 0; k < 12; k++) param(APP_CHAIN_CLUTCH, (uint16_t)k, v[k]); /* the rest: defaults */
}

int main(void)
{
    int32_t i0;
    mp_rx_init(&host_rx, 1);
    app_init(HAL_BOOT_OK);
    CHECK(tx_n > 0); /* boot STATS */

    /* no chain yet: engage refused; a bad block is rejected and not used */
    CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_STATE);
    CHECK(param(CHAIN_PAPER_A, 0, 3) == MP_ST_OK);
    CHECK(param(CHAIN_PAPER_A, 1, -1) == MP_ST_OK);
    CHECK(commit(CHAIN_PAPER_A) == MP_ST_PARAM_BASE + 2);
    CHECK(chain_active() < 0);
    CHECK(param(CHAIN_PAPER_A, 2, 0) == MP_ST_INDEX);
    CHECK(param(7, 0, 0) == MP_ST_CHAIN);
    CHECK(param(CHAIN_PAPER_A, 1, 10) == MP_ST_OK);
    CHECK(commit(CHAIN_PAPER_A) == MP_ST_OK);
    /* clutch block: an invalid decay (0) is rejected */
    set_clutch_params();
    CHECK(param(APP_CHAIN_CLUTCH, CP_DEMAG_DECAY_Q15, 0) == MP_ST_OK);
    CHECK(commit(APP_CHAIN_CLUTCH) == MP_ST_PARAM_BASE + 1 + CP_DEMAG_DECAY_Q15);
    CHECK(param(APP_CHAIN_CLUTCH, CP_DEMAG_DECAY_Q15, 16384) == MP_ST_OK);
    CHECK(commit(APP_CHAIN_CLUTCH) == MP_ST_OK);

    /* disengaged: zero output; engaged: the chain's command passes */
    CHECK(sample(sensors(100, 0, 0), 150, &i0) == CL_DISENGAGED && i0 == 0 && reply.len == 14);
    CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
    CHECK(sample(sensors(100, 0, 0), 150, &i0) == CL_ENGAGED && i0 == 150 && reply.len == 22);
    CHECK(commit(CHAIN_PAPER_A) == MP_ST_STATE); /* no new parameters while engaged */
    CHECK(param(CHAIN_PAPER_A, 0, 3) == MP_ST_STATE && chain_active() == CHAIN_PAPER_A);

    /* a corrupt DISENGAGE and a replayed one are not acted on */
    {
        uint8_t p[5] = {MP_CMD_DISENGAGE, 0, 0, 0, 0}, w[MP_MAX_WIRE];
        size_t n = mp_encode(w, sizeof w, MP_COMMAND, ++seq, p, 5);
        w[4] ^= 0x01;
        const mp_counters_t *c = app_rx_counters();
        uint32_t crc0 = c->crc, rep0 = c->replayed;
        feed(w, n);
        CHECK(c->crc == crc0 + 1 && app_clutch()->state == CL_ENGAGED);
        n = mp_encode(w, sizeof w, MP_COMMAND, (uint16_t)(seq - 3), p, 5);
        feed(w, n);
        CHECK(c->replayed == rep0 + 1 && app_clutch()->state == CL_ENGAGED);
        feed(w, n - 3); /* truncated, then closed by the next frame's delimiter */
        CHECK(sample(sensors(100, 0, 0), 150, &i0) == CL_ENGAGED);
        CHECK(c->truncated == 1);
    }

    /* disengage after a peak >= trigger: demagnetize, +A, +A, -A/2, -A/2, +A/4, +A/4, -A/8, ... */
    CHECK(command(MP_CMD_DISENGAGE, 0) == MP_ST_OK && app_clutch()->state == CL_DEMAG);
    {
        const int32_t want[6] = {1000, 1000, -500, -500, 250, 250};
        int ok = 1, n = 0;
        for (int k = 0; k < 6; k++) ok &= sample(sensors(0, 0, 0), 0, &i0) == CL_DEMAG && i0 == want[k];
        CHECK(ok);
        while (app_clutch()->state == CL_DEMAG && n < 100) sample(sensors(0, 0, 0), 0, &i0), n++;
        CHECK(n == 2 && app_clutch()->state == CL_DISENGAGED); /* -125 twice, then 62 < 100: done */
        CHECK(sample(sensors(0, 0, 0), 0, &i0) == CL_DISENGAGED && i0 == 0);
    }

    /* a small peak: straight to disengaged */
    CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
    sample(sensors(100, 0, 0), 110, &i0);
    CHECK(command(MP_CMD_DISENGAGE, 0) == MP_ST_OK && app_clutch()->state == CL_DISENGAGED);

    /* collision: torque beyond 500 for 3 ticks -> demagnetize, then FAULT until cleared */
    CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
    sample(sensors(100, 600, 0), 110, &i0);
    sample(sensors(100, 600, 0), 110, &i0);
    CHECK(app_clutch()->state == CL_ENGAGED);
    CHECK(sample(sensors(100, 600, 0), 110, &i0) == CL_DEMAG && reply.payload[5] == CF_COLLISION && i0 == 1000);
    for (int k = 0; k < 20; k++) sample(sensors(100, 0, 0), 110, &i0);
    CHECK(app_clutch()->state == CL_FAULT && i0 == 0);
    CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_STATE);
    CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK && app_clutch()->state == CL_DISENGAGED);

    /* over-speed trips at once; over-current too; a driver fault stops even the demagnetization */
    CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
    CHECK(sample(sensors(100, 0, -101), 110, &i0) == CL_DEMAG && reply.payload[5] == CF_OVERSPEED);
    driver_fault = 1;
    CHECK(sample(sensors(100, 0, 0), 110, &i0) == CL_FAULT && i0 == 0 && reply.payload[5] == CF_DRIVER);
    driver_fault = 0;
    CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK && command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
    {
        /* over-current is checked on the timer tick's real reading (lock-step readings are neutral) */
        hal_sensors_t s = sensors(100, 0, 0);
        s.isense[1] = 2048 + 1001;
        app_timer_tick(&s);
        CHECK(app_clutch()->state == CL_FAULT && app_clutch()->fault == CF_OVERCURRENT && duty[0] == 0);
    }

    /* faults are checked in every state: demagnetizing, an over-speed is latched and the routine ends
     * in FAULT; disengaged, an over-current trips (demagnetize, then FAULT) and a driver fault goes to
     * FAULT at once */
    {
        for (int n = 0; n < 100 && app_clutch()->state == CL_DEMAG; n++) sample(sensors(0, 0, 0), 0, &i0);
        CHECK(app_clutch()->state == CL_FAULT && command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK);
        CHECK(command(MP_CMD_DEMAG, 0) == MP_ST_OK && app_clutch()->state == CL_DEMAG);
        CHECK(sample(sensors(0, 0, 500), 0, &i0) == CL_DEMAG && reply.payload[5] == CF_OVERSPEED);
        for (int n = 0; n < 100 && app_clutch()->state == CL_DEMAG; n++) sample(sensors(0, 0, 0), 0, &i0);
        CHECK(sample(sensors(0, 0, 0), 0, &i0) == CL_FAULT && app_clutch()->fault == CF_OVERSPEED && i0 == 0);
        CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK && app_clutch()->state == CL_DISENGAGED);
        hal_sensors_t s = sensors(0, 0, 0);
        s.isense[0] = 2048 - 1001;
        app_timer_tick(&s);
        CHECK(app_clutch()->state == CL_FAULT && app_clutch()->fault == CF_OVERCURRENT);
        CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK);
        driver_fault = 1;
        CHECK(sample(sensors(0, 0, 0), 0, &i0) == CL_FAULT && reply.payload[5] == CF_DRIVER && i0 == 0);
        driver_fault = 0;
        CHECK(sample(sensors(0, 0, 0), 0, &i0) == CL_FAULT); /* latched until cleared */
        CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK && command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
        s.isense[0] = 2048 + 1001;
        app_timer_tick(&s);
        CHECK(app_clutch()->state == CL_FAULT && app_clutch()->fault == CF_OVERCURRENT);
    }

    /* the sensor faults of the appended block words: each FAULT at once, outputs safe */
    {
        CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK);
        CHECK(param(APP_CHAIN_CLUTCH, CP_HALL_MIN, 50) == MP_ST_OK && param(APP_CHAIN_CLUTCH, CP_HALL_MAX, 4000) == MP_ST_OK);
        CHECK(param(APP_CHAIN_CLUTCH, CP_HALL_STUCK_TICKS, 3) == MP_ST_OK && param(APP_CHAIN_CLUTCH, CP_ENCODER_JUMP, 40) == MP_ST_OK);
        CHECK(commit(APP_CHAIN_CLUTCH) == MP_ST_OK);
        CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
        CHECK(sample(sensors(100, 0, 0), 110, &i0) == CL_ENGAGED && sample(sensors(101, 0, 0), 110, &i0) == CL_ENGAGED);
        CHECK(sample(sensors(4001, 0, 0), 110, &i0) == CL_FAULT && reply.payload[5] == CF_HALL_RANGE && i0 == 0);
        CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK && command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
        CHECK(sample(sensors(100, 0, 0), 110, &i0) == CL_ENGAGED && sample(sensors(101, 0, 0), 110, &i0) == CL_ENGAGED);
        CHECK(sample(sensors(101, 0, 0), 110, &i0) == CL_ENGAGED); /* twice the same: still fine */
        CHECK(sample(sensors(101, 0, 0), 110, &i0) == CL_FAULT && reply.payload[5] == CF_HALL_STUCK);
        CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK && command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
        CHECK(sample(sensors(100, 0, 30), 110, &i0) == CL_ENGAGED && sample(sensors(101, 0, -9), 110, &i0) == CL_ENGAGED);
        CHECK(sample(sensors(102, 0, 32), 110, &i0) == CL_FAULT && reply.payload[5] == CF_ENCODER); /* 41 > 40 */
        CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK);
        CHECK(param(APP_CHAIN_CLUTCH, CP_ENCODER_JUMP, 0) == MP_ST_OK && commit(APP_CHAIN_CLUTCH) == MP_ST_PARAM_BASE + 1 + CP_ENCODER_JUMP);
        CHECK(param(APP_CHAIN_CLUTCH, CP_ENCODER_JUMP, INT32_MAX) == MP_ST_OK && param(APP_CHAIN_CLUTCH, CP_HALL_STUCK_TICKS, 0) == MP_ST_OK);
        CHECK(param(APP_CHAIN_CLUTCH, CP_HALL_MIN, INT32_MIN) == MP_ST_OK && param(APP_CHAIN_CLUTCH, CP_HALL_MAX, INT32_MAX) == MP_ST_OK);
        CHECK(commit(APP_CHAIN_CLUTCH) == MP_ST_OK);
        /* a SAMPLE's extra words: the current-sense codes and the driver fault pin */
        uint8_t p[24];
        CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
        const int32_t w[6] = {0, 100, 110, 2048, 2048 + 1001, 0};
        for (int k = 0; k < 6; k++) mp_put_u32(p + 4 * k, (uint32_t)w[k]);
        next_sensors = sensors(100, 0, 0);
        CHECK(request(MP_SAMPLE, p, 24) && reply.type == MP_OUTPUT && reply.payload[4] == CL_FAULT &&
              reply.payload[5] == CF_OVERCURRENT);
        CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK && command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
        mp_put_u32(p + 16, 2048), mp_put_u32(p + 20, 1);
        CHECK(request(MP_SAMPLE, p, 24) && reply.type == MP_OUTPUT && reply.payload[4] == CL_FAULT &&
              reply.payload[5] == CF_DRIVER);
        CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK && command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
        mp_put_u32(p + 20, 0);
        CHECK(request(MP_SAMPLE, p, 24) && reply.type == MP_OUTPUT && reply.payload[4] == CL_ENGAGED);
        CHECK(request(MP_SAMPLE, p, 20) && reply.type == MP_ACK && reply.payload[3] == MP_ST_INDEX);
        hal_sensors_t s = sensors(100, 0, 0);
        s.isense[0] = 2048 + 1001;
        app_timer_tick(&s);
    }

    /* explicit demagnetization only from disengaged; unknown command refused */
    CHECK(command(MP_CMD_DEMAG, 0) == MP_ST_STATE);
    CHECK(command(42, 0) == MP_ST_COMMAND);
    /* the demagnetization always ends, even with the default block (amplitude 1, decay 1/2) */
    {
        clutch_params_t p;
        clutch_t c;
        hal_sensors_t s = sensors(0, 0, 0);
        int32_t z[2] = {0, 0}, o[2];
        int n = 0;
        clutch_default_params(&p);
        CHECK(clutch_params_check(&p) == 0);
        clutch_init(&c, &p);
        CHECK(clutch_demagnetize(&c) == MP_ST_OK);
        while (c.state == CL_DEMAG && n < 1000) clutch_step(&c, &s, 0, z, o), n++;
        CHECK(c.state == CL_DISENGAGED && n == 1);
    }
    /* a SAMPLE of the wrong length for the chain is refused (status 2), not run */
    {
        uint8_t p[8] = {0};
        CHECK(request(MP_SAMPLE, p, 8) && reply.type == MP_ACK && reply.payload[3] == MP_ST_INDEX);
    }
    /* current sense to Q3.14 A: (code - zero) * gain / 2^8 */
    CHECK(clutch_isense_q14(app_clutch(), 2048 + 100) == 100 && clutch_isense_q14(app_clutch(), 2048 - 3) == -3);
    /* STATS reports the counters */
    {
        uint8_t p[5] = {MP_CMD_STATS};
        CHECK(request(MP_COMMAND, p, 5) && reply.type == MP_STATS && mp_get_u32(reply.payload + 4) == 1);
    }
    mutant_killers();
    race_tests();

    /* the safe state: held in FAULT whatever the fault, outputs on outside it; a tick without a valid
     * reading (the ADC timed out) latches FAULT at once; a watchdog reset or a failed clock start-up
     * boots into FAULT */
    {
        hal_sensors_t s = sensors(100, 0, 0);
        app_timer_tick(&s);
        CHECK(app_clutch()->state == CL_DISENGAGED && outputs_on);
        CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
        app_timer_tick(&s);
        CHECK(outputs_on && app_clutch()->state == CL_ENGAGED);
        app_fault_tick(CF_ADC);
        CHECK(app_clutch()->state == CL_FAULT && app_clutch()->fault == CF_ADC && !outputs_on && duty[0] == 0);
        app_timer_tick(&s);
        CHECK(app_clutch()->state == CL_FAULT && !outputs_on && duty[0] == 0 && duty[1] == 0);
        CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK);
        app_timer_tick(&s);
        CHECK(outputs_on && app_clutch()->state == CL_DISENGAGED);
        app_init(HAL_BOOT_WATCHDOG);
        CHECK(app_clutch()->state == CL_FAULT && app_clutch()->fault == CF_WATCHDOG && !outputs_on);
        app_init(HAL_BOOT_CLOCK);
        CHECK(app_clutch()->state == CL_FAULT && app_clutch()->fault == CF_CLOCK);
        app_init(HAL_BOOT_OK);
        CHECK(app_clutch()->state == CL_DISENGAGED && app_clutch()->fault == CF_NONE && !outputs_on);
        tx_n = 0;
        app_panic_report(CF_CRASH);
        mp_frame_t f;
        mp_rx_t r;
        int got = 0;
        mp_rx_init(&r, 0);
        for (size_t i = 0; i < tx_n; i++) got |= mp_rx_byte(&r, tx[i], &f);
        CHECK(got && f.type == MP_STATS && f.payload[23] == CL_FAULT && app_clutch()->fault == CF_CRASH);
    }
    int rc = check_summary("app");
    return rc || race_passed != race_total;
}
