/* QEMU firmware in the loop: the host's simulator paces every control tick with a SAMPLE frame. */
#include "app.h"

/* startup.c's Default_Handler (HardFault and every unexpected exception): the safe state, then one
 * STATS frame saying FAULT / crash over the polled USART1; the handler then spins */
void panic_handler(void)
{
    hal_panic();
    app_panic_report(CF_CRASH);
}

int main(void)
{
    app_init(hal_init());
    for (;;) {
        app_poll();
        hal_idle();
    }
}
