/* Cortex-M4F startup for the STM32F405/F407: vector table, .data/.bss set-up, FPU enable.
 * Shared by the stm32f4 and qemu builds (same core and vector layout). */
#include <stdint.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);
void panic_handler(void); /* the target's (main.c): the outputs to the safe state */

void Reset_Handler(void);
void Default_Handler(void);
void TIM2_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void USART1_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void TIM3_IRQHandler(void) __attribute__((weak, alias("Default_Handler"))); /* QEMU: the SAMPLE watchdog */

#define N_IRQ 82
typedef void (*vector_t)(void);

/* core exceptions (16 entries) then the device interrupts; unused ones trap in Default_Handler */
__attribute__((section(".isr_vector"), used)) static const vector_t vectors[16 + N_IRQ] = {
    [0] = (vector_t)(uintptr_t)&_estack,
    [1] = Reset_Handler,
    [2 ... 15] = Default_Handler,
    [16 ... 16 + 27] = Default_Handler,
    [16 + 28] = TIM2_IRQHandler,
    [16 + 29] = TIM3_IRQHandler,
    [16 + 30 ... 16 + 36] = Default_Handler,
    [16 + 37] = USART1_IRQHandler,
    [16 + 38 ... 16 + N_IRQ - 1] = Default_Handler,
};

void Reset_Handler(void)
{
    uint32_t *src = &_sidata, *dst = &_sdata;
    while (dst < &_edata) *dst++ = *src++;
    for (dst = &_sbss; dst < &_ebss;) *dst++ = 0;
    /* full access to CP10/CP11 (the FPU) before any code may use it */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm volatile("dsb\n isb");
    main();
    for (;;) {
    }
}

/* HardFault and every other unexpected exception or interrupt: never leave the coils driven */
void Default_Handler(void)
{
    panic_handler();
    for (;;) {
    }
}
