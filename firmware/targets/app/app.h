/* The application shared by every target: protocol dispatch, parameter upload, the control tick. */
#ifndef MRACT_APP_H
#define MRACT_APP_H

#include <stdint.h>

#include "clutch.h"
#include "hal.h"
#include "mract_proto.h"

/* APP_LOCKSTEP (the QEMU build): a SAMPLE frame carries one tick's chain input vector and runs one
 * control step, answered by OUTPUT. A SAMPLE may carry APP_SAMPLE_EXTRA more words after the chain's
 * inputs: the two current-sense ADC codes and the driver's fault pin (nonzero: nFAULT low), what the
 * state machine checks (without them: neutral readings, no driver fault); fault injection uses them. Otherwise the timer interrupt calls app_timer_tick and SAMPLE
 * is refused (status 3). */
#ifndef APP_LOCKSTEP
#define APP_LOCKSTEP 0
#endif

enum { APP_CHAIN_CLUTCH = 3, APP_SAMPLE_EXTRA = 3 }; /* PARAM/COMMIT chain id of the clutch state machine's block */

/* boot: hal_init's HAL_BOOT_* (a watchdog reset or a failed clock start-up latch FAULT at once) */
void app_init(int boot);
/* main loop: parse every waiting byte and act on accepted frames */
void app_poll(void);
/* one control tick: the sensor reading the clutch state machine checks and the chain's input vector */
void app_tick(const hal_sensors_t *s, const int32_t *in);
/* the timer interrupt's tick: the chain's inputs from the sensors and the commanded references */
void app_timer_tick(const hal_sensors_t *s);
/* a tick without a valid reading (hal_read_sensors timed out): latch `fault`, outputs safe */
void app_fault_tick(uint8_t fault);
/* the fault handler's report (hal_panic of a target that can still talk, the QEMU build): FAULT with
 * `fault` latched, and one STATS frame sent from the handler (the main loop never runs again) */
void app_panic_report(uint8_t fault);
/* feed one received byte (app_poll does this for hal_uart_getc's bytes) */
void app_rx_byte(uint8_t b);

const mp_counters_t *app_rx_counters(void);
const volatile clutch_t *app_clutch(void);
/* TELEMETRY payloads the tick could not hand over (the main loop had not sent the last one) */
uint32_t app_telemetry_dropped(void);

#endif
