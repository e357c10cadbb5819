/* libFuzzer harness for the whole application on the host: the fuzzer's bytes become a sequence of
 * well-formed frames (valid CRC, fresh sequence numbers), so every message reaches dispatch: random
 * parameter blocks for every chain (validated by the library, never used when bad), commands in any
 * order, and lock-step samples with any inputs through whichever chain is active. ASan + UBSan
 * catch any overflow or out-of-bounds access in the application, the state machine or the library.
 *
 * Invariants (a broken one aborts, which libFuzzer reports as a crash):
 *   - a frame the fuzzer corrupts (one flipped bit in its body, the CRC left as it was) is rejected
 *     and changes no state: the clutch instance, the active chain and the accepted-frame counter are
 *     as they were, and nothing is answered;
 *   - a request the device refuses (ACK status != 0) changes no state either;
 *   - every OUTPUT that carries outputs equals a shadow instance of the same chain, driven directly
 *     through the library (mract_fx.h) with the blocks the accepted PARAM frames wrote, initialised at
 *     each accepted COMMIT and reset at each accepted ENGAGE: the application passes the block, the
 *     inputs and the outputs through unchanged (the library itself equals the Python oracle bit for
 *     bit on the golden vectors).
 * Input layout: repeated [type selector, payload length, payload...]; the selector's top bit asks for
 * the frame to be corrupted. */
#include <stdlib.h>
#include <string.h>

#include "app.h"
#include "chain.h"
#include "mract_fx.h"

/* host HAL: no hardware; replies decoded by a host receiver */
static mp_rx_t host;
static int replied, ack_status, got_output;
static mp_frame_t last_reply;
int hal_init(void) { return HAL_BOOT_OK; }
void hal_set_duty(int16_t d0, int16_t d1) { (void)d0, (void)d1; }
void hal_set_motor_speed(int32_t w) { (void)w; }
void hal_safe_state(void) {}
void hal_outputs_on(void) {}
void hal_panic(void) {}
int hal_driver_fault(void) { return 0; }
int hal_uart_getc(void) { return -1; }
void hal_uart_write(const uint8_t *p, size_t n)
{
    mp_frame_t f;
    for (size_t i = 0; i < n; i++) {
        if (!mp_rx_byte(&host, p[i], &f)) continue;
        replied = 1;
        if (f.type == MP_ACK) ack_status = f.payload[3];
        if (f.type == MP_OUTPUT) got_output = 1, last_reply = f;
    }
}
uint32_t hal_counter(void) { return 0; }
void hal_idle(void) {}
void hal_irq_disable(void) {}
void hal_irq_enable(void) {}
int hal_halt(void) { return 0; }
void hal_sample_watchdog(uint32_t ms) { (void)ms; }
int hal_sample_expired(void) { return 0; }

static const uint8_t types[] = {MP_PARAM, MP_COMMIT, MP_COMMAND, MP_SAMPLE, MP_PING};

/* ---- the shadow: the blocks as the accepted PARAMs wrote them, instances driven directly ---- */
static int32_t blocks[5][sizeof(mract_fx_mract_params) / 4];
static int editing = -1, active = -1;
static union {
    mract_fx_paper_a a;
    mract_fx_mract m;
    mract_fx_paper_c c;
    mract_fx_coil coil;
} sh;

static void shadow_param(const uint8_t *p)
{
    int chain = p[0];
    if (chain == APP_CHAIN_CLUTCH) return;
    if (editing != chain) memset(blocks[chain], 0, sizeof blocks[chain]), editing = chain;
    active = -1;
    for (int k = 0; k < p[1]; k++) blocks[chain][mp_get_u16(p + 2 + 6 * k)] = mp_get_i32(p + 4 + 6 * k);
}

static void shadow_commit(int chain)
{
    int err = 0;
    if (chain == APP_CHAIN_CLUTCH) return;
    if (chain == CHAIN_PAPER_A) err = mract_fx_paper_a_init(&sh.a, (const mract_fx_paper_a_params *)blocks[0]);
    if (chain == CHAIN_MRACT) err = mract_fx_mract_init(&sh.m, (const mract_fx_mract_params *)blocks[1]);
    if (chain == CHAIN_PAPER_C) err = mract_fx_paper_c_init(&sh.c, (const mract_fx_paper_c_params *)blocks[2]);
    if (chain == CHAIN_COIL) err = mract_fx_coil_init(&sh.coil, (const mract_fx_coil_params *)blocks[4]);
    if (err != MRACT_FX_OK) abort(); /* the device accepted a block the library rejects */
    active = chain;
}

static void shadow_reset(void)
{
    if (active == CHAIN_PAPER_A) mract_fx_paper_a_reset(&sh.a);
    if (active == CHAIN_MRACT) mract_fx_mract_reset(&sh.m);
    if (active == CHAIN_PAPER_C) mract_fx_paper_c_reset(&sh.c);
    if (active == CHAIN_COIL) mract_fx_coil_reset(&sh.coil);
}

/* the shadow's output vector for one sample; returns its length */
static int shadow_step(const int32_t *in, int32_t *o)
{
    if (active == CHAIN_PAPER_A) {
        mract_fx_paper_a_out r;
        mract_fx_paper_a_step(&sh.a, in[0], in[1], &r);
        o[0] = r.t_s, o[1] = r.t_hat, o[2] = r.i_cmd, o[3] = sh.a.pid.integ, o[4] = sh.a.pid.d;
        return 5;
    }
    if (active == CHAIN_MRACT) {
        mract_fx_mract_out r;
        mract_fx_mract_step(&sh.m, in[0], in[1], &r);
        o[0] = r.v_ref, o[1] = r.v_s, o[2] = r.i_ff, o[3] = r.i_cmd, o[4] = sh.m.pid.integ, o[5] = sh.m.x_s;
        return 6;
    }
    if (active == CHAIN_COIL) {
        mract_fx_coil_step(&sh.coil, in[0], in[1], &o[0]);
        o[1] = sh.coil.ci;
        return 2;
    }
    mract_fx_paper_c_out r;
    mract_fx_paper_c_step(&sh.c, in[0], in[1], in + 2, in[4], &r);
    const int32_t v[12] = {r.vel, r.torque, r.i_ref[0], r.i_ref[1], r.duty[0], r.duty[1], r.motor_cmd,
                           r.e_k, r.over, sh.c.integ, sh.c.coil[0].ci, sh.c.coil[1].ci};
    memcpy(o, v, sizeof v);
    return 12;
}

/* what must not change under a rejected or refused frame */
typedef struct {
    clutch_t clutch;
    int chain;
    uint32_t ok;
} snap_t;

static snap_t snap(void)
{
    snap_t s;
    memset(&s, 0, sizeof s);
    const volatile clutch_t *c = app_clutch();
    s.clutch.par = *(const clutch_params_t *)&c->par;
    s.clutch.state = c->state, s.clutch.fault = c->fault, s.clutch.after_demag = c->after_demag;
    s.clutch.peak = c->peak, s.clutch.demag_amp = c->demag_amp, s.clutch.demag_sign = c->demag_sign;
    s.clutch.demag_left = c->demag_left, s.clutch.collision_count = c->collision_count;
    s.clutch.hall_last = c->hall_last, s.clutch.hall_same = c->hall_same, s.clutch.speed_last = c->speed_last;
    s.clutch.have_last = c->have_last;
    s.chain = chain_active();
    s.ok = app_rx_counters()->ok;
    return s;
}

static int same(const snap_t *a, const snap_t *b)
{
    return memcmp(&a->clutch, &b->clutch, sizeof a->clutch) == 0 && a->chain == b->chain;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t wire[MP_MAX_WIRE], payload[MP_MAX_PAYLOAD];
    uint16_t seq = 0;
    mp_rx_init(&host, 1);
    app_init(HAL_BOOT_OK);
    editing = active = -1;
    for (size_t i = 0; i + 2 <= size;) {
        int corrupt = data[i] & 0x80;
        uint8_t type = types[(data[i] & 0x7F) % sizeof types];
        size_t len = data[i + 1] % (MP_MAX_PAYLOAD + 1);
        i += 2;
        if (len > size - i) len = size - i;
        memcpy(payload, data + i, len);
        i += len;
        if (type == MP_PARAM && len >= 2) { /* a whole number of (index, value) items */
            len = 2 + 6 * ((len - 2) / 6 > 10 ? 10 : (len - 2) / 6);
            payload[1] = (uint8_t)((len - 2) / 6);
            payload[0] %= 5;
        }
        if (type == MP_COMMIT && len >= 1) len = 1, payload[0] %= 5;
        if (type == MP_COMMAND) len = 5;
        if (type == MP_COMMAND && (payload[0] == MP_CMD_HALT || payload[0] == MP_CMD_TEST_CRASH))
            payload[0] = MP_CMD_STATS;
        size_t n = mp_encode(wire, sizeof wire, type, ++seq, payload, (uint8_t)len);
        if (n == 0) continue;
        snap_t before = snap();
        replied = got_output = 0;
        ack_status = -1;
        if (corrupt && n > 4) {
            wire[1 + (data[i - 1] % (n - 3))] ^= 0x10; /* one bit of the body or CRC, never a delimiter */
            if (wire[1 + (data[i - 1] % (n - 3))] == MP_FLAG || wire[1 + (data[i - 1] % (n - 3))] == MP_ESC) {
                wire[1 + (data[i - 1] % (n - 3))] ^= 0x10; /* the flip made a delimiter or escape: leave it */
                corrupt = 0;
            }
        } else {
            corrupt = 0;
        }
        for (size_t k = 0; k < n; k++) app_rx_byte(wire[k]);
        snap_t after = snap();
        if (corrupt) {
            /* the flipped frame may still be a different valid frame only if the CRC matched: 1 in 65536;
             * an accepted one is then checked like any other below, else nothing may have changed */
            if (after.ok == before.ok && (replied || !same(&before, &after))) abort();
            if (after.ok == before.ok) {
                --seq; /* the device never saw this sequence number */
                continue;
            }
        }
        if (after.ok != before.ok + 1) abort(); /* a well-formed frame is always accepted */
        if (ack_status > 0 && !same(&before, &after)) abort(); /* refused: nothing changed */
        if (ack_status == MP_ST_OK && type == MP_PARAM) shadow_param(payload);
        if (ack_status == MP_ST_OK && type == MP_COMMIT) shadow_commit(payload[0]);
        if (ack_status == MP_ST_OK && type == MP_COMMAND && payload[0] == MP_CMD_ENGAGE) shadow_reset();
        if (type == MP_SAMPLE && got_output && last_reply.len > 14) {
            int32_t in[CHAIN_MAX_IN] = {0}, o[CHAIN_MAX_OUT];
            int nin = (int)(len - 4) / 4;
            for (int k = 0; k < nin && k < CHAIN_MAX_IN; k++) in[k] = mp_get_i32(payload + 4 + 4 * k);
            int nout = shadow_step(in, o);
            if (active < 0 || last_reply.len != 14 + 4 * nout) abort();
            for (int k = 0; k < nout; k++)
                if ((int32_t)mp_get_u32(last_reply.payload + 14 + 4 * k) != o[k]) abort();
        }
    }
    return 0;
}
