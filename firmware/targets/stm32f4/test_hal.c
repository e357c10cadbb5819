/* Host test of the STM32F407 register layer (hal_stm32f4.c), unchanged, on a fake register block.
 *
 * Built with MRACT_FAKE_REGS: every register access of the HAL goes through fake_reg(address), a
 * table of cells with a small model of the peripherals' behaviour the HAL waits on or relies on
 * (HSE/PLL ready, the system clock switch, injected ADC conversions, GPIO BSRR -> ODR). The test
 * checks what hal_init writes (clocks, pins, the 20 kHz TIM1 PWM, the encoder, ADC sequences,
 * USART1, the NVIC), the duty -> PH/EN mapping (PH set before EN), the sensor reads, and then runs
 * the whole application (protocol over the fake USART1, the real paper-a chain, the clutch state
 * machine) from TIM2's interrupt: engaged duty, the demagnetization's decaying alternating current
 * on both bridges, and the over-speed, collision and driver-fault reactions, all read back from the
 * TIM1 compare registers and the PH pins. Prints "hal checks: P/N passed"; exit 0 iff all pass. */
#include <stdio.h>
#include <string.h>

#include "../check.h"
#include "app.h"
#include "chain.h"
#include "stm32f4_regs.h"

/* ---- the fake register block ---- */
#define NCELL 512
static struct {
    uint32_t addr, v;
} cell[NCELL];
static int ncell;
static int conversions, irq_masked, wfi;
static int hse_dead, adc_hang;                 /* injected: HSE never ready, no ADC conversion ends */
static int iwdg_unlocked, iwdg_started, kicks; /* what the IWDG key register saw */
static uint32_t seen_ccr[2];
static int ev, ph_ev[2], en_ev[2]; /* when each bridge's PH pin was last written and its EN changed */

static uint32_t *raw(uint32_t a)
{
    for (int i = 0; i < ncell; i++)
        if (cell[i].addr == a) return &cell[i].v;
    if (ncell == NCELL) {
        printf("FAIL: fake register table full\n");
        return &cell[0].v;
    }
    cell[ncell].addr = a;
    cell[ncell].v = 0;
    return &cell[ncell++].v;
}

/* the peripherals: applied before every access, so what the HAL wrote last is seen now */
static void model(void)
{
    uint32_t *cr = raw(RCC_BASE + 0x00u);
    if ((*cr & (1u << 16)) && !hse_dead) *cr |= 1u << 17; /* HSE on -> ready */
    if (!(*cr & (1u << 16))) *cr &= ~(1u << 17);
    uint32_t *csr = raw(RCC_BASE + 0x74u);
    if (*csr & RCC_CSR_RMVF) *csr &= 0x00FFFFFFu; /* RMVF clears every reset flag */
    uint32_t *kr = raw(0x40003000u);
    if (*kr == 0x5555u) iwdg_unlocked = 1;
    if (*kr == 0xCCCCu) iwdg_started = 1;
    if (*kr == 0xAAAAu) kicks++;
    *kr = 0;
    if (*cr & (1u << 24)) *cr |= 1u << 25; /* PLL on -> locked */
    uint32_t *cfgr = raw(RCC_BASE + 0x08u);
    *cfgr = (*cfgr & ~(3u << 2)) | ((*cfgr & 3u) << 2); /* SWS follows SW */
    const uint32_t adcs[2] = {ADC1, ADC2};
    for (int k = 0; k < 2; k++) { /* a software-started injected sequence completes at once */
        uint32_t *cr2 = raw(adcs[k] + 0x08u);
        if (*cr2 & ADC_CR2_JSWSTART) {
            *cr2 &= ~ADC_CR2_JSWSTART;
            if (!(adc_hang & (1 << k))) *raw(adcs[k] + 0x00u) |= ADC_SR_JEOC; /* bit k: ADC k+1 hung */
            conversions++;
        }
    }
    uint32_t ccr[2] = {*raw(TIM1 + 0x34u), *raw(TIM1 + 0x38u)};
    uint32_t *bsrr = raw(GPIOE + 0x18u), *odr = raw(GPIOE + 0x14u);
    for (int k = 0; k < 2; k++) {
        uint32_t ph = 1u << (8 + 2 * k);
        if (*bsrr & (ph | ph << 16)) ph_ev[k] = ++ev;
        if (ccr[k] != seen_ccr[k]) en_ev[k] = ++ev;
        seen_ccr[k] = ccr[k];
    }
    *odr = (*odr | (*bsrr & 0xFFFFu)) & ~(*bsrr >> 16); /* BSRR: set, then reset bits */
    *bsrr = 0;
    uint32_t *bsrr_d = raw(GPIOD + 0x18u), *odr_d = raw(GPIOD + 0x14u);
    *odr_d = (*odr_d | (*bsrr_d & 0xFFFFu)) & ~(*bsrr_d >> 16);
    *bsrr_d = 0;
    /* TIM1 break: nFAULT (PE15) low with BKE clears MOE (and keeps it clear) and latches BIF */
    uint32_t *bdtr = raw(TIM1 + 0x44u);
    if ((*bdtr & TIM_BDTR_BKE) && !(*raw(GPIOE + 0x10u) & (1u << 15))) {
        *bdtr &= ~TIM_BDTR_MOE;
        *raw(TIM1 + 0x10u) |= TIM_SR_BIF;
    }
}

/* the safe state on the pins: both compares zero, MOE clear, nSLEEP low */
static int safe_state(void)
{
    (void)GPIO_ODR(GPIOE);
    return TIM_CCR1(TIM1) == 0 && TIM_CCR2(TIM1) == 0 && !(TIM_BDTR(TIM1) & TIM_BDTR_MOE) &&
           !(GPIO_ODR(GPIOE) & (1u << 12));
}

volatile void *fake_reg(uint32_t addr)
{
    model();
    return raw(addr);
}

void fake_cpu(int op)
{
    if (op == 0) irq_masked = 1;
    if (op == 1) irq_masked = 0;
    if (op == 2) wfi++;
}

/* PH was written before EN changed, on both bridges (the bridge never drives the new magnitude in
 * the old direction) */
static int ph_first(void) { return ph_ev[0] && ph_ev[0] < en_ev[0] && ph_ev[1] && ph_ev[1] < en_ev[1]; }

void TIM2_IRQHandler(void);
void USART1_IRQHandler(void);

/* ---- checks ---- */

static uint32_t field(uint32_t v, unsigned sh, unsigned bits) { return (v >> sh) & ((1u << bits) - 1u); }

/* ---- the bench protocol over the fake USART1 ---- */
static uint16_t seq;
static mp_rx_t host_rx;
static mp_frame_t reply;

static int drain(void) /* the device's queued bytes, one TXE interrupt each; 1 if a frame came */
{
    int got = 0;
    USART_SR(USART1) = USART_SR_TXE;
    for (int guard = 0; guard < 100000 && (USART_CR1(USART1) & USART_CR1_TXEIE); guard++) {
        USART_DR(USART1) = 0x100u; /* not a byte: shows whether the handler wrote one */
        USART1_IRQHandler();
        uint32_t b = USART_DR(USART1);
        if (b < 0x100u) got |= mp_rx_byte(&host_rx, (uint8_t)b, &reply);
    }
    return got;
}

static int request(uint8_t type, const uint8_t *p, uint8_t len)
{
    uint8_t w[MP_MAX_WIRE];
    size_t n = mp_encode(w, sizeof w, type, ++seq, p, len);
    for (size_t i = 0; i < n; i++) { /* one RXNE interrupt per byte */
        USART_SR(USART1) = USART_SR_RXNE;
        USART_DR(USART1) = w[i];
        USART1_IRQHandler();
    }
    USART_SR(USART1) = 0;
    app_poll();
    return drain();
}

static int ack(uint8_t type, const uint8_t *p, uint8_t len)
{
    if (!request(type, p, len) || reply.type != MP_ACK) return -1;
    return reply.payload[3];
}

static int command(uint8_t code, int32_t arg)
{
    uint8_t p[5] = {code};
    mp_put_u32(p + 1, (uint32_t)arg);
    return ack(MP_COMMAND, p, 5);
}

static int upload(uint8_t chain, const int32_t *v, int n)
{
    for (int k = 0; k < n;) {
        uint8_t p[2 + 6 * 10];
        int m = n - k < 10 ? n - k : 10;
        p[0] = chain, p[1] = (uint8_t)m;
        for (int j = 0; j < m; j++) {
            mp_put_u16(p + 2 + 6 * j, (uint16_t)(k + j));
            mp_put_u32(p + 4 + 6 * j, (uint32_t)v[k + j]);
        }
        if (ack(MP_PARAM, p, (uint8_t)(2 + 6 * m)) != MP_ST_OK) return -1;
        k += m;
    }
    return ack(MP_COMMIT, &chain, 1);
}

/* ---- one control tick through TIM2's interrupt, with these ADC codes and encoder count ---- */
static void control_tick(void)
{
    hal_sensors_t s; /* as stm32f4/main.c's */
    if (hal_read_sensors(&s) == 0) app_timer_tick(&s);
    else app_fault_tick(CF_ADC);
}

static void set_adc(uint32_t hall0, uint32_t torque_code, uint16_t enc)
{
    ADC_JDR(ADC1, 0) = hall0;
    ADC_JDR(ADC1, 1) = 0;
    ADC_JDR(ADC1, 2) = 2048; /* IPROPI at its zero */
    ADC_JDR(ADC1, 3) = 2048;
    ADC_JDR(ADC2, 0) = torque_code;
    TIM_CNT(TIM3) = enc;
}

static void tick(void)
{
    TIM_SR(TIM2) = TIM_SR_UIF;
    TIM2_IRQHandler();
    (void)GPIO_ODR(GPIOE); /* one more access: the model applies the last writes */
}

/* the signed duty the bridges see: EN's compare value and PH's direction */
static int32_t bridge(int k)
{
    uint32_t ccr = k ? TIM_CCR2(TIM1) : TIM_CCR1(TIM1);
    int neg = (GPIO_ODR(GPIOE) >> (8 + 2 * k)) & 1u;
    return neg ? -(int32_t)ccr : (int32_t)ccr;
}

/* paper A's chain: a valid block (12-bit Hall ADC, Bingham static map, ARX 2/2/1, PI 0.5 A/(N m),
 * 0.5 A/(N m) per tick, output 0 .. 1 A) */
static const int32_t PAPER_A[38] = {12,     410,   70395, 11, 0,  651, 25876, 87250, -112925, 78903,
                                    13,     13,    11,    11, 12, 2,   2,     1,     -10525,  4716,
                                    0,      0,     82269, 42969, 0, 0, 17,   325,   325,     1,
                                    1,      1,     1,     0,  0,  0,   0,     16384};

int main(void)
{
    GPIO_IDR(GPIOE) = 1u << 15; /* nFAULT high: the drivers are fine */
    TIM_CNT(TIM3) = 1000;
    CHECK(hal_init() == HAL_BOOT_OK);
    /* the bridges boot in the safe state; the break input is armed, active low */
    CHECK(safe_state() && (TIM_BDTR(TIM1) & TIM_BDTR_BKE) && !(TIM_BDTR(TIM1) & TIM_BDTR_BKP));

    /* clocks: HSE, PLL 8 MHz / 8 * 336 / 2 = 168 MHz (48 MHz USB), APB1 /4, APB2 /2, 5 wait states */
    uint32_t pll = RCC_PLLCFGR;
    CHECK(field(pll, 0, 6) == 8 && field(pll, 6, 9) == 336 && field(pll, 16, 2) == 0 && field(pll, 22, 1) == 1);
    CHECK(8 / field(pll, 0, 6) * field(pll, 6, 9) / field(pll, 24, 4) == 48);
    CHECK(field(RCC_CFGR, 0, 2) == 2 && field(RCC_CFGR, 10, 3) == 5 && field(RCC_CFGR, 13, 3) == 4);
    CHECK((FLASH_ACR & 7u) == 5);
    CHECK((RCC_AHB1ENR & 0x13u) == 0x13u && (RCC_APB1ENR & 3u) == 3u && (RCC_APB2ENR & 0x311u) == 0x311u);

    /* pins: PE9/PE11 TIM1 CH1/CH2 (AF1), PE8/PE10 PH and PE12 nSLEEP outputs, PE15 nFAULT as
     * TIM1_BKIN (AF1) with pull-up, nSLEEP low (asleep until the first tick outside FAULT);
     * PA0/1/4/5/6 analog; PB4/PB5 TIM3 (AF2); PA9/PA10 USART1 (AF7) */
    uint32_t me = GPIO_MODER(GPIOE), ma = GPIO_MODER(GPIOA), mb = GPIO_MODER(GPIOB);
    CHECK(field(me, 18, 2) == 2 && field(me, 22, 2) == 2 && field(GPIO_AFRH(GPIOE), 4, 4) == 1 &&
          field(GPIO_AFRH(GPIOE), 12, 4) == 1);
    CHECK(field(me, 16, 2) == 1 && field(me, 20, 2) == 1 && field(me, 24, 2) == 1 && field(me, 30, 2) == 2 &&
          field(GPIO_AFRH(GPIOE), 28, 4) == 1);
    CHECK(field(GPIO_PUPDR(GPIOE), 30, 2) == 1 && !(GPIO_ODR(GPIOE) & (1u << 12)));
    CHECK(field(ma, 0, 2) == 3 && field(ma, 2, 2) == 3 && field(ma, 8, 2) == 3 && field(ma, 10, 2) == 3 &&
          field(ma, 12, 2) == 3 && field(ma, 4, 2) == 0);
    CHECK(field(mb, 8, 2) == 2 && field(mb, 10, 2) == 2 && field(GPIO_AFRL(GPIOB), 16, 4) == 2 &&
          field(GPIO_AFRL(GPIOB), 20, 4) == 2);
    CHECK(field(ma, 18, 2) == 2 && field(ma, 20, 2) == 2 && field(GPIO_AFRH(GPIOA), 4, 4) == 7 &&
          field(GPIO_AFRH(GPIOA), 8, 4) == 7);

    /* TIM1: 168 MHz / (PSC + 1) / (ARR + 1) = 20 kHz, PWM mode 1 with preload on CH1/CH2, both
     * outputs and the main output enabled, counting */
    CHECK(168000000u / (TIM_PSC(TIM1) + 1u) / (TIM_ARR(TIM1) + 1u) == 20000u);
    CHECK(field(TIM_CCMR1(TIM1), 4, 3) == 6 && field(TIM_CCMR1(TIM1), 3, 1) == 1 && field(TIM_CCMR1(TIM1), 12, 3) == 6 &&
          field(TIM_CCMR1(TIM1), 11, 1) == 1 && field(TIM_CCMR1(TIM1), 0, 2) == 0 && field(TIM_CCMR1(TIM1), 8, 2) == 0);
    CHECK((TIM_CCER(TIM1) & 0x11u) == 0x11u && (TIM_CR1(TIM1) & TIM_CR1_CEN));
    /* TIM3: encoder mode 3 (both edges), CH1/CH2 on TI1/TI2, full 16-bit range */
    CHECK(TIM_SMCR(TIM3) == 3u && field(TIM_CCMR1(TIM3), 0, 2) == 1 && field(TIM_CCMR1(TIM3), 8, 2) == 1 &&
          TIM_ARR(TIM3) == 0xFFFFu && (TIM_CR1(TIM3) & TIM_CR1_CEN));
    /* ADC1 injected IN0, IN1, IN4, IN5 (JL = 3); ADC2 IN6 alone (JL = 0 converts JSQ4); scan, on */
    uint32_t j1 = ADC_JSQR(ADC1), j2 = ADC_JSQR(ADC2);
    CHECK(field(j1, 20, 2) == 3 && field(j1, 0, 5) == 0 && field(j1, 5, 5) == 1 && field(j1, 10, 5) == 4 &&
          field(j1, 15, 5) == 5);
    CHECK(field(j2, 20, 2) == 0 && field(j2, 15, 5) == 6);
    CHECK((ADC_CR2(ADC1) & ADC_CR2_ADON) && (ADC_CR2(ADC2) & ADC_CR2_ADON) && (ADC_CR1(ADC1) & (1u << 8)));
    /* USART1: 84 MHz / BRR within 0.5 % of 921600 Bd; enabled, TX, RX, RX interrupt; NVIC IRQ 37 */
    uint32_t baud = 84000000u / USART_BRR(USART1);
    CHECK(baud > 917000u && baud < 926200u);
    CHECK((USART_CR1(USART1) & 0x202Cu) == 0x202Cu && !(USART_CR1(USART1) & USART_CR1_TXEIE));
    CHECK((NVIC_ISER(1) & (1u << 5)) && NVIC_IPR8(IRQ_USART1) == 0x40u);
    CHECK((DEMCR & (1u << 24)) && (DWT_CTRL & 1u));

    /* outputs on: MOE and nSLEEP; duties: +-32767 = +-100 % of ARR + 1 on EN, the sign on PH, PH
     * written before EN */
    hal_outputs_on();
    CHECK((TIM_BDTR(TIM1) & TIM_BDTR_MOE) && (GPIO_ODR(GPIOE) & (1u << 12)));
    hal_set_duty(16384, -32767);
    (void)GPIO_ODR(GPIOE);
    CHECK(ph_first());
    CHECK(TIM_CCR1(TIM1) == 4200u && TIM_CCR2(TIM1) == 8399u);
    CHECK(!(GPIO_ODR(GPIOE) & (1u << 8)) && (GPIO_ODR(GPIOE) & (1u << 10)) && (GPIO_ODR(GPIOE) & (1u << 12)));
    hal_set_duty(-100, 0);
    (void)GPIO_ODR(GPIOE);
    CHECK(ph_first());
    CHECK(TIM_CCR1(TIM1) == 25u && TIM_CCR2(TIM1) == 0u && bridge(0) == -25 && bridge(1) == 0);
    /* the motor set-point: TIM4 CH1 at 84 MHz / 4200 = 20 kHz, 50 % + 40 % w / 20 rad/s (10 .. 90 %),
     * the BLDC driver enabled on PD13; the safe state: no set value, disabled */
    CHECK(84000000u / (TIM_ARR(TIM4) + 1u) == 20000u && field(TIM_CCMR1(TIM4), 4, 3) == 6 && (TIM_CCER(TIM4) & 1u));
    CHECK(field(GPIO_MODER(GPIOD), 24, 2) == 2 && field(GPIO_AFRH(GPIOD), 16, 4) == 2 && field(GPIO_MODER(GPIOD), 26, 2) == 1);
    hal_set_motor_speed(0);
    (void)GPIO_ODR(GPIOD);
    CHECK(TIM_CCR1(TIM4) == 2100u && (GPIO_ODR(GPIOD) & (1u << 13)));
    hal_set_motor_speed(20 << 16);
    CHECK(TIM_CCR1(TIM4) == 3780u);
    hal_set_motor_speed(-(100 << 16)); /* beyond full scale: clamped */
    CHECK(TIM_CCR1(TIM4) == 420u);
    hal_set_motor_speed(5 << 16);
    CHECK(TIM_CCR1(TIM4) == 2520u);

    /* sensors: one injected conversion on each ADC, results from JDR1..4 / JDR1; the torque
     * amplifier is bipolar about mid-scale; the encoder difference wraps */
    ADC_JDR(ADC1, 0) = 1000, ADC_JDR(ADC1, 1) = 2000, ADC_JDR(ADC1, 2) = 2048, ADC_JDR(ADC1, 3) = 2100;
    ADC_JDR(ADC2, 0) = 2048 + 300;
    hal_sensors_t s;
    int conv0 = conversions;
    TIM_CNT(TIM3) = 994;
    hal_read_sensors(&s);
    CHECK(conversions == conv0 + 2);
    CHECK(s.hall[0] == 1000 && s.hall[1] == 2000 && s.isense[0] == 2048 && s.isense[1] == 2100 && s.torque == 300);
    CHECK(s.speed == -6);
    TIM_CNT(TIM3) = 65530, hal_read_sensors(&s);
    TIM_CNT(TIM3) = 4, hal_read_sensors(&s);
    CHECK(s.speed == 10); /* across the 16-bit wrap */
    /* the encoder where the application's ticks start (faults are checked while disengaged too, so a
     * stale count would read as an over-speed) */
    TIM_CNT(TIM3) = 1000, hal_read_sensors(&s);
    CHECK(!hal_driver_fault());
    /* nFAULT low: the break clears MOE in hardware before any software runs, and stays latched (BIF)
     * after the pin is released, until the outputs are switched on again */
    GPIO_IDR(GPIOE) = 0;
    CHECK(hal_driver_fault() && !(TIM_BDTR(TIM1) & TIM_BDTR_MOE));
    GPIO_IDR(GPIOE) = 1u << 15;
    CHECK(hal_driver_fault());
    hal_safe_state();
    CHECK(safe_state());
    hal_outputs_on();
    CHECK(!hal_driver_fault() && (TIM_BDTR(TIM1) & TIM_BDTR_MOE));
    hal_safe_state();
    (void)GPIO_ODR(GPIOD);
    CHECK(TIM_CCR1(TIM4) == 0u && !(GPIO_ODR(GPIOD) & (1u << 13)));
    hal_set_motor_speed(5 << 16); /* ignored in the safe state */
    CHECK(TIM_CCR1(TIM4) == 0u);
    CHECK(!irq_masked);

    /* the control tick: TIM2 at 84 MHz / (PSC + 1) / (ARR + 1) = 1 kHz, update interrupt at the
     * highest priority (IRQ 28) */
    app_init(HAL_BOOT_OK);
    mp_rx_init(&host_rx, 1);
    hal_start_tick(control_tick);
    /* the watchdog: unlocked, LSI / 4 with reload 39 (5 ms at 32 kHz), started */
    CHECK(iwdg_unlocked && iwdg_started && IWDG_PR == 0u && IWDG_RLR == 39u);
    CHECK(84000000u / (TIM_PSC(TIM2) + 1u) / (TIM_ARR(TIM2) + 1u) == 1000u);
    CHECK((TIM_DIER(TIM2) & 1u) && (TIM_CR1(TIM2) & TIM_CR1_CEN) && (NVIC_ISER(0) & (1u << 28)) &&
          NVIC_IPR8(IRQ_TIM2) == 0);
    CHECK(drain() && reply.type == MP_STATS); /* the boot announcement, out through USART1's TXE */

    /* the application through the interface: the paper-a chain, a clutch block (over-speed 50
     * counts/tick, collision 500 codes for 3 ticks, demag 0.5 A halved every 2 ticks down to
     * 1000 = 61 mA, after peaks >= 100, duty 16384 per A), 5 N m reference */
    const int32_t cl[12] = {50, 500, 3, 2048, 1000, 8192, 16384, 2, 1000, 100, 16384, 256};
    CHECK(upload(CHAIN_PAPER_A, PAPER_A, 38) == MP_ST_OK);
    CHECK(upload(APP_CHAIN_CLUTCH, cl, 12) == MP_ST_OK); /* the appended checks keep their defaults (off) */
    CHECK(command(MP_CMD_SET_REF, 5 << 12) == MP_ST_OK);
    set_adc(410, 2048, 1000);
    CHECK(safe_state());
    int kicks0 = kicks;
    tick();
    CHECK(kicks == kicks0 + 1); /* every completed tick kicks the watchdog */
    CHECK(app_clutch()->state == CL_DISENGAGED && bridge(0) == 0 && bridge(1) == 0);
    CHECK((TIM_BDTR(TIM1) & TIM_BDTR_MOE) && (GPIO_ODR(GPIOE) & (1u << 12))); /* outputs on outside FAULT */
    CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
    for (int k = 0; k < 5; k++) tick();
    /* the PI saturates at 1 A: duty 16384 = 50 %, forward, on clutch 0's bridge only */
    CHECK(app_clutch()->state == CL_ENGAGED && bridge(0) == 4200 && bridge(1) == 0);

    /* disengage after 1 A: the demagnetization, +0.5 A, -0.25 A, +0.125 A, -62.5 mA (2 ticks
     * each) on both bridges, then disengaged with zero duty */
    CHECK(command(MP_CMD_DISENGAGE, 0) == MP_ST_OK && app_clutch()->state == CL_DEMAG);
    const int32_t demag[8] = {2100, 2100, -1050, -1050, 525, 525, -262, -262};
    int ok = 1;
    for (int k = 0; k < 8; k++) {
        tick();
        ok &= bridge(0) == demag[k] && bridge(1) == demag[k];
    }
    CHECK(ok);
    CHECK(app_clutch()->state == CL_DISENGAGED);
    tick();
    CHECK(bridge(0) == 0 && bridge(1) == 0);

    /* over-speed: 60 encoder counts in one tick trips it; demagnetize, then zero in FAULT */
    CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
    tick();
    CHECK(bridge(0) == 4200);
    set_adc(410, 2048, 1060);
    tick();
    CHECK(app_clutch()->state == CL_DEMAG && app_clutch()->fault == CF_OVERSPEED && bridge(0) == 2100 &&
          bridge(1) == 2100);
    for (int k = 0; k < 8; k++) tick();
    CHECK(app_clutch()->state == CL_FAULT && bridge(0) == 0 && bridge(1) == 0);
    CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_STATE && command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK);

    /* collision: the torque amplifier beyond 500 codes for 3 ticks */
    CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
    set_adc(410, 2048 + 600, 1060);
    tick();
    tick();
    CHECK(app_clutch()->state == CL_ENGAGED && bridge(0) == 4200);
    tick();
    CHECK(app_clutch()->state == CL_DEMAG && app_clutch()->fault == CF_COLLISION);
    for (int k = 0; k < 8; k++) tick();
    CHECK(app_clutch()->state == CL_FAULT && command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK);

    /* driver fault (nFAULT low): trips, and stops even the demagnetization at the next tick */
    set_adc(410, 2048, 1060);
    CHECK(command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
    tick();
    GPIO_IDR(GPIOE) = 0;
    tick();
    CHECK(app_clutch()->fault == CF_DRIVER);
    tick();
    CHECK(app_clutch()->state == CL_FAULT && bridge(0) == 0 && bridge(1) == 0 && safe_state());
    GPIO_IDR(GPIOE) = 1u << 15;
    tick();
    CHECK(app_clutch()->state == CL_FAULT && safe_state()); /* latched until cleared */
    CHECK(!irq_masked);
    hal_idle(); /* nothing received: sleeps (WFI) with interrupts back on */
    CHECK(wfi == 1 && !irq_masked);
    /* every frame the device sent arrived whole: no stray byte between frames */
    CHECK(host_rx.cnt.truncated == 0 && host_rx.cnt.malformed == 0 && host_rx.cnt.crc == 0);
    /* a receive interrupt while the transmitter is busy (TXE clear) does not write DR */
    hal_uart_write((const uint8_t *)"\x7e\x7e", 2);
    USART_SR(USART1) = USART_SR_RXNE;
    USART_DR(USART1) = 0x41u;
    USART1_IRQHandler();
    CHECK(USART_DR(USART1) == 0x41u && (USART_CR1(USART1) & USART_CR1_TXEIE));
    (void)hal_uart_getc();
    drain();
    /* the TX queue (512 bytes, one slot kept free) takes 511 queued bytes and refuses a frame that would
     * fill it: the 511 come out, nothing is lost by the queue looking empty */
    {
        static uint8_t big[511];
        memset(big, 0x55, sizeof big);
        hal_uart_write(big, sizeof big);
        hal_uart_write(big, 1);
        int n = 0;
        USART_SR(USART1) = USART_SR_TXE;
        for (int guard = 0; guard < 2000 && (USART_CR1(USART1) & USART_CR1_TXEIE); guard++) {
            USART_DR(USART1) = 0x100u;
            USART1_IRQHandler();
            n += USART_DR(USART1) < 0x100u;
        }
        CHECK(n == 511);
    }
    /* critical sections nest: interrupts come back on with the outermost enable only */
    hal_irq_disable();
    hal_irq_disable();
    hal_irq_enable();
    CHECK(irq_masked);
    hal_irq_enable();
    CHECK(!irq_masked);

    /* a hung ADC: the tick's wait ends, FAULT (ADC) with the outputs safe, the watchdog still kicked */
    CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK && command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
    set_adc(410, 2048, 1060);
    tick();
    CHECK(app_clutch()->state == CL_ENGAGED && bridge(0) == 4200 && (TIM_BDTR(TIM1) & TIM_BDTR_MOE));
    adc_hang = 2; /* ADC2 alone (the torque amplifier) hung: the same fault */
    tick();
    CHECK(app_clutch()->state == CL_FAULT && app_clutch()->fault == CF_ADC && safe_state());
    CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK && command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
    adc_hang = 0;
    tick();
    CHECK(app_clutch()->state == CL_ENGAGED);
    adc_hang = 3;
    kicks0 = kicks;
    tick();
    int adc_safe = app_clutch()->state == CL_FAULT && app_clutch()->fault == CF_ADC && safe_state();
    CHECK(adc_safe && kicks == kicks0 + 1);
    /* read by the firmware experiment's fault injection (experiments/firmware_faults.py): the safe state
     * on the pins at the end of the very tick whose conversion hung */
    printf("reaction hung-adc: safe_state=%d ticks=0 fault=%s\n", adc_safe, app_clutch()->fault == CF_ADC ? "adc" : "other");
    adc_hang = 0;

    /* a crash: every fault handler's hal_panic leaves the outputs safe with interrupts off */
    CHECK(command(MP_CMD_CLEAR_FAULT, 0) == MP_ST_OK && command(MP_CMD_ENGAGE, 0) == MP_ST_OK);
    tick();
    CHECK(bridge(0) == 4200 && !safe_state());
    hal_panic();
    CHECK(safe_state() && irq_masked);
    irq_masked = 0;

    /* boots: after a watchdog reset, FAULT (watchdog) and the flag cleared; an HSE that never starts
     * leaves the board on HSI and boots into FAULT (clock) */
    RCC_CSR = RCC_CSR_IWDGRSTF;
    CHECK(hal_init() == HAL_BOOT_WATCHDOG && !(RCC_CSR & RCC_CSR_IWDGRSTF) && safe_state());
    app_init(HAL_BOOT_WATCHDOG);
    mp_rx_init(&host_rx, 1); /* the device's sequence numbers start again */
    CHECK(app_clutch()->state == CL_FAULT && app_clutch()->fault == CF_WATCHDOG);
    tick();
    CHECK(safe_state() && command(MP_CMD_ENGAGE, 0) == MP_ST_STATE);
    CHECK(hal_init() == HAL_BOOT_OK);
    hse_dead = 1;
    RCC_CR = 0, RCC_CFGR = 0;
    CHECK(hal_init() == HAL_BOOT_CLOCK && field(RCC_CFGR, 0, 2) == 0 && !(RCC_CR & (1u << 16)) && safe_state());
    hse_dead = 0;

    return check_summary("hal");
}
