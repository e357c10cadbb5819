/* STM32F407 firmware: the 1 kHz TIM2 interrupt runs the control tick; the main loop serves the
 * bench protocol. */
#include "app.h"

static void control_tick(void)
{
    hal_sensors_t s;
    if (hal_read_sensors(&s) == 0) app_timer_tick(&s);
    else app_fault_tick(CF_ADC); /* a conversion that never ended: FAULT, outputs off */
}

/* startup.c's Default_Handler (HardFault and every unexpected exception): the safe state with
 * interrupts off; the handler then spins, the tick no longer kicks the watchdog, and the watchdog's
 * reset boots into FAULT (watchdog) with the outputs safe all along */
void panic_handler(void) { hal_panic(); }

int main(void)
{
    app_init(hal_init());
    hal_start_tick(control_tick);
    for (;;) {
        app_poll();
        hal_idle();
    }
}
