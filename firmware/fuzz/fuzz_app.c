/* libFuzzer harness for the whole application on the host: the fuzzer's bytes become a sequence of
 * well-formed frames (valid CRC, fresh sequence numbers), so every message reaches dispatch: random
 * parameter blocks for every chain (validated by the library, never used when bad), commands in any
 * order, and lock-step samples with any inputs through whichever chain is active. ASan + UBSan
 * catch any overflow or out-of-bounds access in the application, the state machine or the library.
 * Input layout: repeated [type selector, payload length, payload...]. */
#include <string.h>

#include "app.h"
#include "chain.h"

/* host HAL: no hardware, replies discarded */
int hal_init(void) { return HAL_BOOT_OK; }
void hal_set_duty(int16_t d0, int16_t d1) { (void)d0, (void)d1; }
void hal_set_motor_speed(int32_t w) { (void)w; }
void hal_safe_state(void) {}
void hal_outputs_on(void) {}
void hal_panic(void) {}
int hal_driver_fault(void) { return 0; }
int hal_uart_getc(void) { return -1; }
void hal_uart_write(const uint8_t *p, size_t n) { (void)p, (void)n; }
uint32_t hal_counter(void) { return 0; }
void hal_idle(void) {}
void hal_irq_disable(void) {}
void hal_irq_enable(void) {}
int hal_halt(void) { return 0; }
void hal_sample_watchdog(uint32_t ms) { (void)ms; }
int hal_sample_expired(void) { return 0; }

static const uint8_t types[] = {MP_PARAM, MP_COMMIT, MP_COMMAND, MP_SAMPLE, MP_PING};

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint8_t wire[MP_MAX_WIRE], payload[MP_MAX_PAYLOAD];
    uint16_t seq = 0;
    app_init(HAL_BOOT_OK);
    for (size_t i = 0; i + 2 <= size;) {
        uint8_t type = types[data[i] % sizeof types];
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
        if (type == MP_COMMAND && payload[0] == MP_CMD_HALT) payload[0] = MP_CMD_STATS;
        size_t n = mp_encode(wire, sizeof wire, type, ++seq, payload, (uint8_t)len);
        for (size_t k = 0; k < n; k++) app_rx_byte(wire[k]);
    }
    return 0;
}
