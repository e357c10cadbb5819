/* Protocol dispatch, parameter staging and the control tick (see app.h, docs/protocol.md).
 *
 * Two contexts: the main loop (app_poll: every frame, every command) and the control tick (the TIM2
 * interrupt on the STM32, app_timer_tick; under lock-step the SAMPLE frame, in the main loop too).
 *   - Everything the tick reads or writes and the main loop touches is volatile (the clutch instance,
 *     the references, telemetry_every, tick_count, the telemetry hand-over).
 *   - A command's check and its write (clutch commands, a chain's block) run inside a critical
 *     section (APP_CRIT_ENTER/EXIT: interrupts off), so the tick can never latch a fault between them
 *     that the write would overwrite.
 *   - The main loop alone owns tx_seq and the UART: the tick only leaves its TELEMETRY payload in
 *     `tele` and raises tele_ready; app_poll sends it. */
#include "app.h"

#include "chain.h"

#ifdef APP_NO_CRITICAL /* the race test's negative control only (make host-test-racy): no masking */
#define APP_CRIT_ENTER() ((void)0)
#define APP_CRIT_EXIT() ((void)0)
#else
#define APP_CRIT_ENTER() hal_irq_disable()
#define APP_CRIT_EXIT() hal_irq_enable()
#endif

static mp_rx_t rx;                        /* main loop only */
static volatile clutch_t clutch;          /* tick, and commands inside a critical section */
static uint16_t tx_seq;                   /* main loop only */
static clutch_params_t staged_clutch;     /* main loop only; copied to clutch.par masked */
static volatile int32_t reference, aux_reference;
static volatile uint32_t tick_count;
static volatile uint32_t telemetry_every; /* 0: no telemetry stream */
/* the tick's TELEMETRY payload: written by the tick while tele_ready is 0, sent by the main loop */
#define TELE_LEN 22
static volatile uint8_t tele[TELE_LEN];
static volatile uint8_t tele_ready;
static volatile uint32_t tele_dropped; /* telemetry ticks whose payload the main loop had not yet sent */
static int sample_driver_fault; /* lock-step: the SAMPLE's driver fault word (main loop only) */

/* what the last tick did, for OUTPUT and TELEMETRY */
static struct {
    hal_sensors_t s;
    int16_t duty[2];
    int32_t out[CHAIN_MAX_OUT];
    int n_out;
    uint32_t insns;
    int has_motor, over;  /* a chain that commands the motor ran; its energy reaction was on */
    int32_t motor;        /* the motor set-point applied, Q15.16 rad/s */
    int32_t i_applied[2]; /* the clutch current commands applied, Q3.14 A */
} last;

static void send(uint8_t type, const uint8_t *payload, uint8_t len)
{
    uint8_t wire[MP_MAX_WIRE];
    size_t n = mp_encode(wire, sizeof wire, type, ++tx_seq, payload, len);
    hal_uart_write(wire, n);
}

static void send_ack(const mp_frame_t *f, uint8_t status)
{
    uint8_t p[4];
    mp_put_u16(p, f->seq);
    p[2] = f->type;
    p[3] = status;
    send(MP_ACK, p, 4);
}

static void send_stats(void)
{
    uint8_t p[24];
    const mp_counters_t *c = &rx.cnt;
    mp_put_u32(p, c->ok);
    mp_put_u32(p + 4, c->crc);
    mp_put_u32(p + 8, c->truncated);
    mp_put_u32(p + 12, c->malformed);
    mp_put_u32(p + 16, c->replayed);
    mp_put_u16(p + 20, rx.last_seq);
    p[22] = (uint8_t)(chain_active() < 0 ? 255 : chain_active());
    p[23] = clutch.state;
    send(MP_STATS, p, 24);
}

static void put_head(uint8_t *p)
{
    mp_put_u32(p, tick_count);
    p[4] = clutch.state;
    p[5] = clutch.fault;
    mp_put_u16(p + 6, (uint16_t)last.duty[0]);
    mp_put_u16(p + 8, (uint16_t)last.duty[1]);
}

static void send_output(void)
{
    uint8_t p[14 + 4 * CHAIN_MAX_OUT];
    put_head(p);
    mp_put_u32(p + 10, last.insns);
    for (int k = 0; k < last.n_out; k++) mp_put_u32(p + 14 + 4 * k, (uint32_t)last.out[k]);
    send(MP_OUTPUT, p, (uint8_t)(14 + 4 * last.n_out));
}

/* lock-step: the motor set-point and clutch currents this tick applied (the QEMU build's telemetry
 * channel for what the STM32 drives on its pins) */
static void send_actuators(void)
{
    uint8_t p[20] = {0};
    mp_put_u32(p, tick_count);
    mp_put_u32(p + 4, (uint32_t)last.motor);
    mp_put_u32(p + 8, (uint32_t)last.i_applied[0]);
    mp_put_u32(p + 12, (uint32_t)last.i_applied[1]);
    p[16] = (uint8_t)last.over;
    send(MP_ACTUATORS, p, 20);
}

/* tick context: leave this tick's TELEMETRY payload for the main loop */
static void post_telemetry(void)
{
    uint8_t p[TELE_LEN];
    if (tele_ready) {
        tele_dropped++;
        return;
    }
    put_head(p);
    for (int k = 0; k < 2; k++) {
        mp_put_u16(p + 10 + 2 * k, (uint16_t)last.s.hall[k]);
        mp_put_u16(p + 14 + 2 * k, (uint16_t)last.s.isense[k]);
    }
    mp_put_u32(p + 18, (uint32_t)(last.n_out ? last.out[0] : 0));
    for (int k = 0; k < TELE_LEN; k++) tele[k] = p[k];
    tele_ready = 1; /* volatile stores stay in program order: the payload is complete first */
}

/* main loop: send the payload the tick left, if any */
static void flush_telemetry(void)
{
    uint8_t p[TELE_LEN];
    if (!tele_ready) return;
    for (int k = 0; k < TELE_LEN; k++) p[k] = tele[k];
    tele_ready = 0;
    send(MP_TELEMETRY, p, TELE_LEN);
}

void app_init(int boot)
{
    chain_init();
    mp_rx_init(&rx, 1);
    clutch_default_params(&staged_clutch);
    clutch_init(&clutch, &staged_clutch);
    tx_seq = 0;
    tick_count = 0;
    telemetry_every = 0;
    tele_ready = 0;
    tele_dropped = 0;
    reference = aux_reference = 0;
    hal_safe_state();
    if (boot == HAL_BOOT_WATCHDOG) clutch_force_fault(&clutch, CF_WATCHDOG);
    if (boot == HAL_BOOT_CLOCK) clutch_force_fault(&clutch, CF_CLOCK);
    /* announce the boot: a host may have sent bytes before the UART was enabled (they are lost) */
    send_stats();
}

/* the bridges: in FAULT the safe state (compares zero, main output off, drivers asleep), whatever the
 * fault; otherwise outputs on and this tick's duties */
static void apply_outputs(void)
{
    if (clutch.state == CL_FAULT) {
        last.duty[0] = last.duty[1] = 0;
        last.motor = 0;
        hal_safe_state();
        return;
    }
    hal_outputs_on();
    hal_set_duty(last.duty[0], last.duty[1]);
    if (last.has_motor) hal_set_motor_speed(last.motor);
}

void app_fault_tick(uint8_t fault)
{
    last.n_out = 0;
    last.i_applied[0] = last.i_applied[1] = 0;
    last.insns = 0;
    clutch_force_fault(&clutch, fault);
    apply_outputs();
    tick_count = tick_count + 1;
}

void app_panic_report(uint8_t fault)
{
    clutch_force_fault(&clutch, fault);
    send_stats();
}

/* The energy limit, acted on (paper C, docs/firmware.md "Energy limit"): the chain's eq. 15 motor
 * command goes to the motor's speed set-point while engaged (0 otherwise: the safe state stops the
 * motor), and while E_k > lambda_max (`over`) both clutches brake: both current commands go to the
 * block's i_max (the coil feedforward duty, not the chain's coil loops). With the joint faster than
 * both clutch inputs, both clutch torques oppose the motion. */
static void energy_reaction(int ran, int32_t i_ctrl[2], int *has_duty)
{
    int32_t motor = 0, i_brake = 0;
    int over = 0;
    last.has_motor = chain_motor(&motor, &over, &i_brake);
    last.over = ran && last.has_motor && over;
    last.motor = ran ? motor : 0;
    if (last.over) {
        i_ctrl[0] = i_ctrl[1] = i_brake;
        *has_duty = 0;
    }
}

void app_tick(const hal_sensors_t *s, const int32_t *in)
{
    int32_t i_ctrl[2] = {0, 0}, i_out[2];
    int16_t duty[2] = {0, 0};
    int has_duty = 0, ran = 0;
    last.s = *s;
    last.n_out = 0;
    last.insns = 0;
    if (clutch.state == CL_ENGAGED && chain_active() >= 0) {
        uint32_t t0 = hal_counter();
        last.n_out = chain_step(in, last.out, i_ctrl, duty, &has_duty);
        last.insns = hal_counter() - t0;
        ran = 1;
    }
    energy_reaction(ran, i_ctrl, &has_duty);
    clutch_step(&clutch, s, hal_driver_fault() || sample_driver_fault, i_ctrl, i_out);
    if (clutch.state != CL_ENGAGED) last.motor = 0, last.over = 0;
    last.i_applied[0] = i_out[0];
    last.i_applied[1] = i_out[1];
    /* the chain's own coil loop drives the bridges while it is in charge; otherwise (demagnetizing,
     * or a chain without one) the coil's feedforward of the applied commands */
    for (int k = 0; k < 2; k++)
        last.duty[k] = (has_duty && clutch.state == CL_ENGAGED) ? duty[k] : clutch_duty(&clutch, i_out[k]);
    apply_outputs();
    uint32_t n = tick_count + 1, every = telemetry_every;
    tick_count = n;
    if (every && n % every == 0) post_telemetry();
}

void app_timer_tick(const hal_sensors_t *s)
{
    int32_t in[CHAIN_MAX_IN], i_meas[2];
    for (int k = 0; k < 2; k++) i_meas[k] = clutch_isense_q14(&clutch, s->isense[k]);
    if (chain_active() >= 0) chain_inputs(s, i_meas, reference, aux_reference, in);
    app_tick(s, in);
}

static uint8_t on_param(const mp_frame_t *f)
{
    int chain = f->payload[0], n = f->payload[1];
    if (f->len != 2 + 6 * n) return MP_ST_INDEX;
    int count = chain == APP_CHAIN_CLUTCH ? CP_COUNT : chain_param_count(chain);
    if (count == 0) return MP_ST_CHAIN;
    for (int k = 0; k < n; k++) /* all indices first: a frame is applied whole or not at all */
        if (mp_get_u16(f->payload + 2 + 6 * k) >= count) return MP_ST_INDEX;
    if (chain == APP_CHAIN_CLUTCH) { /* staged: the tick never reads it */
        for (int k = 0; k < n; k++) {
            const uint8_t *q = f->payload + 2 + 6 * k;
            staged_clutch.p[mp_get_u16(q)] = mp_get_i32(q + 2);
        }
        return MP_ST_OK;
    }
    /* a chain's block is its instance's: only while disengaged, and it stops being usable; the
     * check and the write are one critical section (the tick runs the active chain) */
    uint8_t st = MP_ST_OK;
    APP_CRIT_ENTER();
    if (clutch.state != CL_DISENGAGED) {
        st = MP_ST_STATE;
    } else {
        CLUTCH_RACE_POINT();
        int32_t *dst = chain_param_words(chain);
        for (int k = 0; k < n; k++) {
            const uint8_t *q = f->payload + 2 + 6 * k;
            dst[mp_get_u16(q)] = mp_get_i32(q + 2);
        }
    }
    APP_CRIT_EXIT();
    return st;
}

static uint8_t on_commit(const mp_frame_t *f)
{
    int chain = f->payload[0];
    if (chain != APP_CHAIN_CLUTCH && chain_param_count(chain) == 0) return MP_ST_CHAIN;
    int err;
    APP_CRIT_ENTER();
    if (clutch.state != CL_DISENGAGED) {
        APP_CRIT_EXIT();
        return MP_ST_STATE;
    }
    CLUTCH_RACE_POINT();
    if (chain == APP_CHAIN_CLUTCH) {
        err = clutch_params_check(&staged_clutch);
        if (!err)
            for (int i = 0; i < CP_COUNT; i++) clutch.par.p[i] = staged_clutch.p[i];
    } else {
        err = chain_configure(chain);
    }
    APP_CRIT_EXIT();
    return err ? (uint8_t)(MP_ST_PARAM_BASE + (err > 200 ? 200 : err)) : MP_ST_OK;
}

/* a clutch command, its state check and its write masked from the tick */
static uint8_t clutch_command(int code)
{
    int st;
    APP_CRIT_ENTER();
    switch (code) {
    case MP_CMD_ENGAGE:
        if (chain_active() < 0) {
            st = MP_ST_STATE;
            break;
        }
        st = clutch.state == CL_DISENGAGED ? MP_ST_OK : MP_ST_STATE;
        if (st == MP_ST_OK) chain_reset();
        if (st == MP_ST_OK) st = clutch_engage(&clutch);
        break;
    case MP_CMD_DISENGAGE: st = clutch_disengage(&clutch); break;
    case MP_CMD_DEMAG: st = clutch_demagnetize(&clutch); break;
    default: st = clutch_clear_fault(&clutch); break;
    }
    APP_CRIT_EXIT();
    return (uint8_t)st;
}

static uint8_t on_command(const mp_frame_t *f)
{
    int32_t arg = mp_get_i32(f->payload + 1);
    switch (f->payload[0]) {
    case MP_CMD_ENGAGE:
    case MP_CMD_DISENGAGE:
    case MP_CMD_DEMAG:
    case MP_CMD_CLEAR_FAULT: return clutch_command(f->payload[0]);
    case MP_CMD_SET_REF: reference = arg; return MP_ST_OK;
    case MP_CMD_SET_AUX: aux_reference = arg; return MP_ST_OK;
    case MP_CMD_STREAM: telemetry_every = arg > 0 ? (uint32_t)arg : 0; return MP_ST_OK;
    case MP_CMD_HALT: return hal_halt() ? MP_ST_OK : MP_ST_COMMAND;
#ifdef APP_TEST_COMMANDS
    case MP_CMD_TEST_CRASH: /* a HardFault: an undefined instruction (no UsageFault enabled: escalates) */
        __asm volatile("udf #0");
        return MP_ST_OK;
#endif
    default: return MP_ST_COMMAND;
    }
}

static void on_sample(const mp_frame_t *f)
{
    int n = (f->len - 4) / 4, want = chain_active() >= 0 ? chain_input_count(chain_active()) : n;
    int extra = n == want + APP_SAMPLE_EXTRA && chain_active() >= 0;
    if (!APP_LOCKSTEP || (n != want && !extra)) {
        send_ack(f, APP_LOCKSTEP ? MP_ST_INDEX : MP_ST_STATE);
        return;
    }
    hal_sample_watchdog((uint32_t)clutch.par.p[CP_SAMPLE_TIMEOUT_MS]);
    int32_t in[CHAIN_MAX_IN + APP_SAMPLE_EXTRA];
    hal_sensors_t s;
    for (int k = 0; k < n; k++) in[k] = mp_get_i32(f->payload + 4 + 4 * k);
    chain_sensors(in, want, &s);
    /* the IPROPI readings are not part of a chain's inputs: a neutral reading for the checks, or the
     * SAMPLE's extra words */
    s.isense[0] = extra ? in[want] : clutch.par.p[CP_ISENSE_ZERO];
    s.isense[1] = extra ? in[want + 1] : clutch.par.p[CP_ISENSE_ZERO];
    sample_driver_fault = extra && in[want + 2] != 0;
    app_tick(&s, in);
    sample_driver_fault = 0;
    if (last.has_motor) send_actuators(); /* before OUTPUT: the host has it when OUTPUT arrives */
    send_output();
}

static void dispatch(const mp_frame_t *f)
{
    switch (f->type) {
    case MP_PING: send_stats(); break;
    case MP_PARAM: send_ack(f, on_param(f)); break;
    case MP_COMMIT: send_ack(f, on_commit(f)); break;
    case MP_COMMAND:
        if (f->payload[0] == MP_CMD_STATS) send_stats();
        else send_ack(f, on_command(f));
        break;
    case MP_SAMPLE: on_sample(f); break;
    default: break; /* device-to-host types: valid frames, nothing to do on a device */
    }
}

void app_rx_byte(uint8_t b)
{
    mp_frame_t f;
    if (mp_rx_byte(&rx, b, &f)) dispatch(&f);
    flush_telemetry();
}

void app_poll(void)
{
    int c;
    while ((c = hal_uart_getc()) >= 0) app_rx_byte((uint8_t)c);
    /* lock-step: the SAMPLE stream stopped while the clutch was driven (the outputs went safe in the
     * timer's interrupt already): latch it */
    if (hal_sample_expired() && (clutch.state == CL_ENGAGED || clutch.state == CL_DEMAG))
        app_fault_tick(CF_SAMPLE_LOST);
    flush_telemetry();
}

const mp_counters_t *app_rx_counters(void) { return &rx.cnt; }
const volatile clutch_t *app_clutch(void) { return &clutch; }
uint32_t app_telemetry_dropped(void) { return tele_dropped; }
