/* Hardware layer of the QEMU build (netduinoplus2, STM32F405, QEMU 7.2).
 *
 * QEMU emulates this SoC's USARTs and general-purpose timers (TIM2-5) but not RCC, TIM1 (PWM) or real
 * ADC readings, so the firmware in the loop gets its sensor samples over USART1 (SAMPLE frames, see
 * app.h's APP_LOCKSTEP; so neither hal_start_tick nor hal_read_sensors exists here) and reports its duties in OUTPUT frames instead of driving pins. TIM2 is the
 * step counter: QEMU clocks it at 1 GHz of virtual time, and with -icount shift=0 one instruction is
 * one nanosecond, so a count difference is an instruction count. Received bytes are taken by the
 * USART1 interrupt and the main loop sleeps (WFI) while none waits: a busy-polling guest would let
 * QEMU's I/O thread deliver bytes only every few tens of milliseconds. */
#include "hal.h"
#include "stm32f4_regs.h"

static int16_t duty[2];
static int32_t motor_q16; /* the motor set-point (reported by the application in ACTUATORS) */
static volatile int outputs_on = 0; /* the safe state's stand-in: QEMU has no TIM1 or bridge pins */
static volatile uint8_t rx_buf[256];
static volatile uint8_t rx_head, rx_tail; /* uint8_t indices wrap with the 256-byte buffer */

int hal_init(void)
{
    USART_CR1(USART1) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
    NVIC_ISER(IRQ_USART1 / 32) = 1u << (IRQ_USART1 % 32);
    TIM_PSC(TIM2) = 0;
    TIM_ARR(TIM2) = 0xFFFFFFFFu;
    TIM_EGR(TIM2) = 1u; /* load the prescaler */
    TIM_CR1(TIM2) = TIM_CR1_CEN;
    hal_safe_state();
    return HAL_BOOT_OK;
}

void hal_safe_state(void)
{
    duty[0] = duty[1] = 0;
    motor_q16 = 0;
    outputs_on = 0;
}

void hal_outputs_on(void) { outputs_on = 1; }

void hal_set_motor_speed(int32_t w_q16) { motor_q16 = outputs_on ? w_q16 : 0; }

/* TIM3 as the SAMPLE watchdog, counting QEMU's 1 GHz virtual clock undivided (QEMU 7.2's timer model
 * mis-times its alarm with a prescaler; its registers are 32-bit), ARR = 10^6 counts per ms; every
 * SAMPLE restarts it (one-pulse mode: it stops after expiring). */
static volatile int sample_expired;

void hal_sample_watchdog(uint32_t ms)
{
    TIM_CR1(TIM3) = 0;
    TIM_SR(TIM3) = 0;
    if (ms == 0) return;
    TIM_PSC(TIM3) = 0u;
    TIM_ARR(TIM3) = 1000000u * (ms > 4000u ? 4000u : ms);
    TIM_CNT(TIM3) = 0;
    TIM_DIER(TIM3) = 1u;
    NVIC_ISER(IRQ_TIM3 / 32) = 1u << (IRQ_TIM3 % 32);
    TIM_CR1(TIM3) = TIM_CR1_CEN | TIM_CR1_OPM;
}

int hal_sample_expired(void)
{
    if (!sample_expired) return 0;
    sample_expired = 0;
    return 1;
}

void TIM3_IRQHandler(void)
{
    TIM_SR(TIM3) = 0;
    TIM_CR1(TIM3) = 0;
    hal_safe_state();
    sample_expired = 1;
}

void hal_panic(void)
{
    hal_irq_disable();
    hal_safe_state();
}

void hal_set_duty(int16_t d0, int16_t d1)
{
    if (!outputs_on) d0 = d1 = 0;
    duty[0] = d0;
    duty[1] = d1;
}

int hal_driver_fault(void) { return 0; }

void USART1_IRQHandler(void)
{
    /* QEMU holds further input until DR is read, so the buffer cannot overrun by more than the host's
     * one outstanding request; a full buffer drops the byte (the frame is then rejected) */
    uint8_t b = (uint8_t)USART_DR(USART1);
    if ((uint8_t)(rx_head + 1u) != rx_tail) rx_buf[rx_head++] = b;
}

int hal_uart_getc(void)
{
    if (rx_tail == rx_head) return -1;
    return rx_buf[rx_tail++];
}

void hal_idle(void)
{
    hal_irq_disable();
    if (rx_tail == rx_head) __asm volatile("wfi");
    hal_irq_enable();
}

void hal_uart_write(const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        while (!(USART_SR(USART1) & USART_SR_TXE)) {
        }
        USART_DR(USART1) = p[i];
    }
}

uint32_t hal_counter(void) { return TIM_CNT(TIM2); }

void hal_irq_disable(void) { __asm volatile("cpsid i" ::: "memory"); }
void hal_irq_enable(void) { __asm volatile("cpsie i" ::: "memory"); }

int hal_halt(void)
{
    /* semihosting SYS_EXIT (0x18) with ADP_Stopped_ApplicationExit: QEMU exits with status 0 */
    register uint32_t r0 __asm("r0") = 0x18u;
    register uint32_t r1 __asm("r1") = 0x20026u;
    __asm volatile("bkpt 0xAB" : : "r"(r0), "r"(r1) : "memory");
    return 1;
}
