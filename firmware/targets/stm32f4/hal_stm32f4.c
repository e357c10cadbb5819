/* Hardware layer of the STM32F407VE board: clocks, ADC sampling, H-bridge PWM, encoder, USART1.
 *
 * Pins (chosen for this board; one DRV8874 per clutch in PH/EN mode):
 *   PA0/PA1  ADC1 IN0/IN1   Hall sensors 0/1          PE9/PE11  TIM1 CH1/CH2  EN (PWM, 20 kHz)
 *   PA4/PA5  ADC1 IN4/IN5   DRV8874 IPROPI 0/1        PE8/PE10  GPIO          PH (direction)
 *   PA6      ADC2 IN6       torque sensor amplifier   PE12      GPIO out      nSLEEP (high: awake)
 *   PB4/PB5  TIM3 CH1/CH2   encoder (slip speed)      PE15      TIM1_BKIN     nFAULT (low: fault; both
 *   PA9/PA10 USART1 TX/RX   bench protocol, 921600 Bd                          drivers' open drains)
 *   PD12     TIM4 CH1       BLDC driver speed set value (PWM, 20 kHz: 10 % = -full scale, 50 % = 0,
 *                           90 % = +full scale, MOTOR_FULL_SCALE_Q16)
 *   PD13     GPIO out       BLDC driver enable (high: enabled)
 * TIM2 raises the 1 kHz control interrupt (main.c). Clock: 8 MHz HSE -> PLL 168 MHz, APB1 42 MHz,
 * APB2 84 MHz (timers at 84 / 168 MHz).
 *
 * Safe state (hal_safe_state): TIM1 compares zero, TIM1 MOE cleared (EN low), nSLEEP low. It is
 * where hal_init leaves the bridges, what the application holds in FAULT, and what hal_panic (every
 * fault handler) sets. nFAULT is TIM1's break input (active low): a driver fault clears MOE in
 * hardware at once, and latches BIF, which hal_driver_fault reports. The independent watchdog (about
 * 5 ms) is kicked at the end of every control tick; its reset boots into FAULT (HAL_BOOT_WATCHDOG).
 * Every wait for the hardware is bounded: HSE, PLL and the clock switch (on a timeout the board stays
 * on the 16 MHz HSI and boots into FAULT, HAL_BOOT_CLOCK) and the ADC's end of conversion in the tick
 * (hal_read_sensors returns -1; the application latches the ADC fault). */
#include "hal.h"
#include "stm32f4_regs.h"

#define PWM_ARR 8399u /* 168 MHz / 20 kHz - 1 */
#define MOTOR_ARR 4199u /* TIM4: 84 MHz / 20 kHz - 1 */
#define MOTOR_FULL_SCALE_Q16 (20 << 16) /* 20 rad/s at the motor shaft = the set value's 90 % (board choice) */
#define TX_SIZE 512u

static volatile uint8_t rx_buf[256];
static volatile uint8_t rx_head, rx_tail;
static volatile uint8_t tx_buf[TX_SIZE];
static volatile uint16_t tx_head, tx_tail;
static uint16_t enc_last;

static void gpio_mode(uint32_t port, unsigned pin, unsigned mode, unsigned af)
{
    GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << (2 * pin))) | (mode << (2 * pin));
    GPIO_OSPEEDR(port) |= 2u << (2 * pin);
    if (mode == 2u) {
        volatile uint32_t *afr = pin < 8 ? &GPIO_AFRL(port) : &GPIO_AFRH(port);
        unsigned sh = 4u * (pin % 8u);
        *afr = (*afr & ~(0xFu << sh)) | (af << sh);
    }
}

/* bounded waits: loop iterations (a few cycles each) far beyond what the hardware needs */
#define CLOCK_WAIT_LOOPS 200000u /* HSE start-up is ~2 ms at most; >= 10 ms at 16 MHz HSI */
#define ADC_WAIT_LOOPS 2000u     /* the 4 + 1 conversions take ~5 us; this is >= 20 us, << 1 ms */

static int wait_bits(uint32_t addr, uint32_t mask, uint32_t want, uint32_t loops)
{
    for (uint32_t n = 0; n < loops; n++)
        if ((REG(addr) & mask) == want) return 0;
    return -1;
}

/* 0, or -1 when a clock did not start in time (the board is then left on HSI) */
static int clock_init(void)
{
    RCC_CR |= 1u << 16; /* HSE on */
    if (wait_bits(RCC_BASE + 0x00u, 1u << 17, 1u << 17, CLOCK_WAIT_LOOPS)) {
        RCC_CR &= ~(1u << 16);
        return -1;
    }
    FLASH_ACR = (1u << 8) | (1u << 9) | (1u << 10) | 5u; /* prefetch, caches, 5 wait states */
    /* PLLM 8, PLLN 336, PLLP 2 (00), PLLQ 7, source HSE */
    RCC_PLLCFGR = 8u | (336u << 6) | (0u << 16) | (1u << 22) | (7u << 24);
    RCC_CR |= 1u << 24;
    if (wait_bits(RCC_BASE + 0x00u, 1u << 25, 1u << 25, CLOCK_WAIT_LOOPS)) return -1;
    RCC_CFGR = (5u << 10) | (4u << 13) | 2u; /* APB1 /4, APB2 /2, SYSCLK = PLL */
    if (wait_bits(RCC_BASE + 0x08u, 3u << 2, 2u << 2, CLOCK_WAIT_LOOPS)) {
        RCC_CFGR = 0; /* back to HSI */
        return -1;
    }
    return 0;
}

static volatile int outputs_enabled; /* by hal_outputs_on, since the last hal_safe_state */

void hal_safe_state(void)
{
    outputs_enabled = 0;
    TIM_CCR1(TIM1) = 0;
    TIM_CCR2(TIM1) = 0;
    TIM_BDTR(TIM1) &= ~TIM_BDTR_MOE;
    GPIO_BSRR(GPIOE) = 1u << (12 + 16); /* nSLEEP low */
    TIM_CCR1(TIM4) = 0;                 /* no set value (0 %: outside 10..90 %, the driver stops) */
    GPIO_BSRR(GPIOD) = 1u << (13 + 16); /* BLDC driver disabled */
}

void hal_set_motor_speed(int32_t w_q16)
{
    if (!outputs_enabled) return;
    int64_t w = w_q16 > MOTOR_FULL_SCALE_Q16 ? MOTOR_FULL_SCALE_Q16 : w_q16 < -MOTOR_FULL_SCALE_Q16 ? -MOTOR_FULL_SCALE_Q16 : w_q16;
    /* 50 % + 40 % w / full scale, of ARR + 1 */
    int64_t c = (int64_t)(MOTOR_ARR + 1u) / 2 + (w * (int64_t)(MOTOR_ARR + 1u) * 2 / 5) / MOTOR_FULL_SCALE_Q16;
    TIM_CCR1(TIM4) = (uint32_t)c;
    GPIO_BSRR(GPIOD) = 1u << 13;
}

void hal_outputs_on(void)
{
    if (outputs_enabled) return; /* MOE may have been cleared by a break since: the fault path decides */
    /* off -> on (clear fault): a break latched while off is forgotten; while nFAULT is still low the
     * hardware keeps MOE cleared, and the next tick reads the fault again */
    TIM_SR(TIM1) = ~TIM_SR_BIF;
    GPIO_BSRR(GPIOE) = 1u << 12;
    TIM_BDTR(TIM1) |= TIM_BDTR_MOE;
    outputs_enabled = 1;
}

void hal_panic(void)
{
    CPU_IRQ_OFF();
    hal_safe_state();
}

int hal_init(void)
{
    int boot = (RCC_CSR & RCC_CSR_IWDGRSTF) ? HAL_BOOT_WATCHDOG : HAL_BOOT_OK;
    RCC_CSR |= RCC_CSR_RMVF; /* clear the reset flags for the next boot */
    if (clock_init() != 0 && boot == HAL_BOOT_OK) boot = HAL_BOOT_CLOCK;
    RCC_AHB1ENR |= (1u << 0) | (1u << 1) | (1u << 3) | (1u << 4); /* GPIOA, GPIOB, GPIOD, GPIOE */
    RCC_APB1ENR |= (1u << 0) | (1u << 1) | (1u << 2);             /* TIM2, TIM3, TIM4 */
    RCC_APB2ENR |= (1u << 0) | (1u << 4) | (1u << 8) | (1u << 9); /* TIM1, USART1, ADC1, ADC2 */

    /* analog inputs */
    for (unsigned pin = 0; pin <= 6; pin++)
        if (pin != 2 && pin != 3) gpio_mode(GPIOA, pin, 3u, 0);
    ADC_CCR = 1u << 16; /* ADC clock = APB2 / 4 = 21 MHz */
    ADC_SMPR2(ADC1) = 0x09249249u; /* 001 in every 3-bit field: 15 cycles on channels 0..9 */
    ADC_SMPR2(ADC2) = 0x09249249u;
    /* injected sequences: ADC1 IN0, IN1, IN4, IN5 (JL = 3); ADC2 IN6 (JL = 0) */
    ADC_JSQR(ADC1) = (3u << 20) | (0u << 0) | (1u << 5) | (4u << 10) | (5u << 15);
    ADC_JSQR(ADC2) = 6u << 15;
    ADC_CR1(ADC1) = ADC_CR1(ADC2) = 1u << 8; /* scan */
    ADC_CR2(ADC1) = ADC_CR2(ADC2) = ADC_CR2_ADON;

    /* H-bridges: EN on TIM1 CH1/CH2 (AF1), PH and nSLEEP outputs (nSLEEP low first: asleep),
     * nFAULT on TIM1_BKIN (PE15, AF1) with pull-up */
    GPIO_BSRR(GPIOE) = 1u << (12 + 16);
    gpio_mode(GPIOE, 9, 2u, 1u);
    gpio_mode(GPIOE, 11, 2u, 1u);
    gpio_mode(GPIOE, 8, 1u, 0);
    gpio_mode(GPIOE, 10, 1u, 0);
    gpio_mode(GPIOE, 12, 1u, 0);
    gpio_mode(GPIOE, 15, 2u, 1u);
    GPIO_PUPDR(GPIOE) |= 1u << (2 * 15);
    TIM_PSC(TIM1) = 0;
    TIM_ARR(TIM1) = PWM_ARR;
    TIM_CCR1(TIM1) = 0;
    TIM_CCR2(TIM1) = 0;
    TIM_CCMR1(TIM1) = (6u << 4) | (1u << 3) | (6u << 12) | (1u << 11); /* PWM mode 1, preload */
    TIM_CCER(TIM1) = (1u << 0) | (1u << 4);
    /* break input on, active low (BKP = 0), no automatic output enable: MOE stays off until
     * hal_outputs_on (the application's first tick outside FAULT) */
    TIM_BDTR(TIM1) = TIM_BDTR_BKE;
    TIM_EGR(TIM1) = 1u;
    TIM_CR1(TIM1) = TIM_CR1_CEN;

    /* the BLDC driver: set value on TIM4 CH1 (PD12, AF2), PWM mode 1 with preload; enable PD13 low */
    GPIO_BSRR(GPIOD) = 1u << (13 + 16);
    gpio_mode(GPIOD, 13, 1u, 0);
    gpio_mode(GPIOD, 12, 2u, 2u);
    TIM_PSC(TIM4) = 0;
    TIM_ARR(TIM4) = MOTOR_ARR;
    TIM_CCR1(TIM4) = 0;
    TIM_CCMR1(TIM4) = (6u << 4) | (1u << 3);
    TIM_CCER(TIM4) = 1u;
    TIM_EGR(TIM4) = 1u;
    TIM_CR1(TIM4) = TIM_CR1_CEN;

    /* encoder on TIM3 CH1/CH2 (AF2), both edges */
    gpio_mode(GPIOB, 4, 2u, 2u);
    gpio_mode(GPIOB, 5, 2u, 2u);
    TIM_SMCR(TIM3) = 3u;
    TIM_CCMR1(TIM3) = 1u | (1u << 8);
    TIM_ARR(TIM3) = 0xFFFFu;
    TIM_CR1(TIM3) = TIM_CR1_CEN;
    enc_last = (uint16_t)TIM_CNT(TIM3);

    /* USART1 on PA9/PA10 (AF7), 921600 Bd from 84 MHz: BRR 91 gives 84e6 / 91 = 923 kBd (+0.16 %) */
    gpio_mode(GPIOA, 9, 2u, 7u);
    gpio_mode(GPIOA, 10, 2u, 7u);
    USART_BRR(USART1) = 91u;
    USART_CR1(USART1) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
    NVIC_IPR8(IRQ_USART1) = 0x40u; /* below the control tick (TIM2 at 0x00) */
    NVIC_ISER(IRQ_USART1 / 32) = 1u << (IRQ_USART1 % 32);

    /* cycle counter for step timing */
    DEMCR |= 1u << 24;
    DWT_CYCCNT = 0;
    DWT_CTRL |= 1u;
    hal_safe_state();
    return boot;
}

static void (*tick_fn)(void);

void hal_start_tick(void (*fn)(void))
{
    tick_fn = fn;
    /* TIM2: 84 MHz / 84 = 1 MHz, 1000 counts = 1 kHz update interrupt, above the USART's priority */
    TIM_PSC(TIM2) = 83u;
    TIM_ARR(TIM2) = 999u;
    TIM_EGR(TIM2) = 1u;
    TIM_SR(TIM2) = 0;
    TIM_DIER(TIM2) = 1u;
    NVIC_IPR8(IRQ_TIM2) = 0x00u;
    NVIC_ISER(IRQ_TIM2 / 32) = 1u << (IRQ_TIM2 % 32);
    /* IWDG: LSI 32 kHz / 4 = 8 kHz, reload 39: 5 ms (2.7 .. 9.4 ms over the LSI's 17 .. 47 kHz),
     * at least two ticks; started last, kicked by every completed tick */
    IWDG_KR = 0x5555u;
    IWDG_PR = 0u;
    IWDG_RLR = 39u;
    IWDG_KR = 0xAAAAu;
    IWDG_KR = 0xCCCCu;
    TIM_CR1(TIM2) = TIM_CR1_CEN;
}

void TIM2_IRQHandler(void)
{
    TIM_SR(TIM2) = 0;
    tick_fn();
    IWDG_KR = 0xAAAAu; /* the tick completed */
}

int hal_read_sensors(hal_sensors_t *s)
{
    ADC_SR(ADC1) = 0;
    ADC_SR(ADC2) = 0;
    ADC_CR2(ADC1) |= ADC_CR2_JSWSTART;
    ADC_CR2(ADC2) |= ADC_CR2_JSWSTART;
    if (wait_bits(ADC1 + 0x00u, ADC_SR_JEOC, ADC_SR_JEOC, ADC_WAIT_LOOPS) ||
        wait_bits(ADC2 + 0x00u, ADC_SR_JEOC, ADC_SR_JEOC, ADC_WAIT_LOOPS))
        return -1;
    s->hall[0] = (int32_t)ADC_JDR(ADC1, 0);
    s->hall[1] = (int32_t)ADC_JDR(ADC1, 1);
    s->isense[0] = (int32_t)ADC_JDR(ADC1, 2);
    s->isense[1] = (int32_t)ADC_JDR(ADC1, 3);
    s->torque = (int32_t)ADC_JDR(ADC2, 0) - 2048; /* bipolar amplifier centred at mid-scale */
    uint16_t enc = (uint16_t)TIM_CNT(TIM3);
    s->speed = (int16_t)(uint16_t)(enc - enc_last); /* counts per tick, wrap-safe */
    enc_last = enc;
    return 0;
}

static uint32_t duty_to_ccr(int16_t d)
{
    int32_t m = d < 0 ? -(int32_t)d : d;
    return (uint32_t)(((int64_t)m * (PWM_ARR + 1u)) >> 15);
}

void hal_set_duty(int16_t d0, int16_t d1)
{
    /* PH first, then EN: the bridge never drives the new magnitude in the old direction */
    GPIO_BSRR(GPIOE) = d0 < 0 ? (1u << 8) : (1u << (8 + 16));
    GPIO_BSRR(GPIOE) = d1 < 0 ? (1u << 10) : (1u << (10 + 16));
    TIM_CCR1(TIM1) = duty_to_ccr(d0);
    TIM_CCR2(TIM1) = duty_to_ccr(d1);
}

/* nFAULT low now, or a break latched while the outputs were on (one that came and went between two
 * ticks); a break latched while they were off (safe state) is forgotten when they are switched on */
int hal_driver_fault(void)
{
    return !(GPIO_IDR(GPIOE) & (1u << 15)) || (outputs_enabled && (TIM_SR(TIM1) & TIM_SR_BIF));
}

void USART1_IRQHandler(void)
{
    uint32_t sr = USART_SR(USART1);
    if (sr & USART_SR_RXNE) {
        uint8_t b = (uint8_t)USART_DR(USART1);
        if ((uint8_t)(rx_head + 1u) != rx_tail) rx_buf[rx_head++] = b; /* full: dropped, frame rejected */
    }
    if ((sr & USART_SR_TXE) && (USART_CR1(USART1) & USART_CR1_TXEIE)) {
        if (tx_tail == tx_head) {
            USART_CR1(USART1) &= ~USART_CR1_TXEIE;
        } else {
            USART_DR(USART1) = tx_buf[tx_tail];
            tx_tail = (uint16_t)((tx_tail + 1u) % TX_SIZE);
        }
    }
}

int hal_uart_getc(void)
{
    if (rx_tail == rx_head) return -1;
    return rx_buf[rx_tail++];
}

void hal_uart_write(const uint8_t *p, size_t n)
{
    /* called from the main loop and the control tick: the queue is updated with interrupts off;
     * a frame that does not fit whole is dropped (telemetry is lossy, the host retries requests) */
    hal_irq_disable();
    uint16_t used = (uint16_t)((tx_head + TX_SIZE - tx_tail) % TX_SIZE);
    if (used + n < TX_SIZE) {
        for (size_t i = 0; i < n; i++) {
            tx_buf[tx_head] = p[i];
            tx_head = (uint16_t)((tx_head + 1u) % TX_SIZE);
        }
        USART_CR1(USART1) |= USART_CR1_TXEIE;
    }
    hal_irq_enable();
}

uint32_t hal_counter(void) { return DWT_CYCCNT; }

static volatile uint32_t irq_nest;
void hal_irq_disable(void)
{
    CPU_IRQ_OFF();
    irq_nest++;
}
void hal_irq_enable(void)
{
    if (irq_nest && --irq_nest == 0) CPU_IRQ_ON();
}

void hal_idle(void)
{
    hal_irq_disable();
    if (rx_tail == rx_head) CPU_WFI();
    hal_irq_enable();
}

int hal_halt(void) { return 0; }

/* the ticks come from TIM2 here: no SAMPLE stream to watch */
void hal_sample_watchdog(uint32_t ms) { (void)ms; }
int hal_sample_expired(void) { return 0; }
