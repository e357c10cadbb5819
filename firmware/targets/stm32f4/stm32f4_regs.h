/* The few STM32F405/F407 registers the firmware touches (RM0090), defined here because Debian
 * ships no CMSIS device headers. Only the hal_*.c files include this.
 *
 * MRACT_FAKE_REGS (the host test, targets/stm32f4/test_hal.c): every register access goes through
 * fake_reg(address), which returns the register's cell in the test's model of the peripherals, and
 * the interrupt mask and WFI instructions become the test's counters, so the register layer runs
 * unchanged on the host. */
#ifndef STM32F4_REGS_H
#define STM32F4_REGS_H

#include <stdint.h>

#ifdef MRACT_FAKE_REGS
volatile void *fake_reg(uint32_t addr);
void fake_cpu(int op); /* 0: cpsid i, 1: cpsie i, 2: wfi */
#define REG_PTR(addr) ((volatile uint32_t *)fake_reg(addr))
#define REG8_PTR(addr) ((volatile uint8_t *)fake_reg(addr))
#define CPU_IRQ_OFF() fake_cpu(0)
#define CPU_IRQ_ON() fake_cpu(1)
#define CPU_WFI() fake_cpu(2)
#else
#define REG_PTR(addr) ((volatile uint32_t *)(addr))
#define REG8_PTR(addr) ((volatile uint8_t *)(addr))
#define CPU_IRQ_OFF() __asm volatile("cpsid i" ::: "memory")
#define CPU_IRQ_ON() __asm volatile("cpsie i" ::: "memory")
#define CPU_WFI() __asm volatile("wfi")
#endif
#define REG(addr) (*REG_PTR(addr))

/* core */
#define SCB_CPACR REG(0xE000ED88u)
#define NVIC_ISER(n) REG(0xE000E100u + 4u * (n))
#define NVIC_IPR8(irq) (*REG8_PTR(0xE000E400u + (irq)))
#define DEMCR REG(0xE000EDFCu)
#define DWT_CTRL REG(0xE0001000u)
#define DWT_CYCCNT REG(0xE0001004u)

/* RCC, flash */
#define RCC_BASE 0x40023800u
#define RCC_CR REG(RCC_BASE + 0x00u)
#define RCC_PLLCFGR REG(RCC_BASE + 0x04u)
#define RCC_CFGR REG(RCC_BASE + 0x08u)
#define RCC_AHB1ENR REG(RCC_BASE + 0x30u)
#define RCC_APB1ENR REG(RCC_BASE + 0x40u)
#define RCC_APB2ENR REG(RCC_BASE + 0x44u)
#define RCC_CSR REG(RCC_BASE + 0x74u)
#define RCC_CSR_RMVF (1u << 24)
#define RCC_CSR_IWDGRSTF (1u << 29)

/* independent watchdog (LSI, ~32 kHz) */
#define IWDG_KR REG(0x40003000u)
#define IWDG_PR REG(0x40003004u)
#define IWDG_RLR REG(0x40003008u)
#define FLASH_ACR REG(0x40023C00u)

/* GPIO ports */
#define GPIOA 0x40020000u
#define GPIOB 0x40020400u
#define GPIOD 0x40020C00u
#define GPIOE 0x40021000u
#define GPIO_MODER(p) REG((p) + 0x00u)
#define GPIO_OSPEEDR(p) REG((p) + 0x08u)
#define GPIO_PUPDR(p) REG((p) + 0x0Cu)
#define GPIO_IDR(p) REG((p) + 0x10u)
#define GPIO_ODR(p) REG((p) + 0x14u)
#define GPIO_BSRR(p) REG((p) + 0x18u)
#define GPIO_AFRL(p) REG((p) + 0x20u)
#define GPIO_AFRH(p) REG((p) + 0x24u)

/* timers: TIM1 (advanced, PWM), TIM2 (1 kHz tick / free-running counter), TIM3 (encoder) */
#define TIM1 0x40010000u
#define TIM2 0x40000000u
#define TIM3 0x40000400u
#define TIM4 0x40000800u /* the motor's speed set-point PWM */
#define TIM_CR1(t) REG((t) + 0x00u)
#define TIM_SMCR(t) REG((t) + 0x08u)
#define TIM_DIER(t) REG((t) + 0x0Cu)
#define TIM_SR(t) REG((t) + 0x10u)
#define TIM_EGR(t) REG((t) + 0x14u)
#define TIM_CCMR1(t) REG((t) + 0x18u)
#define TIM_CCER(t) REG((t) + 0x20u)
#define TIM_CNT(t) REG((t) + 0x24u)
#define TIM_PSC(t) REG((t) + 0x28u)
#define TIM_ARR(t) REG((t) + 0x2Cu)
#define TIM_CCR1(t) REG((t) + 0x34u)
#define TIM_CCR2(t) REG((t) + 0x38u)
#define TIM_BDTR(t) REG((t) + 0x44u)

/* ADC1/ADC2 (injected sequences) */
#define ADC1 0x40012000u
#define ADC2 0x40012100u
#define ADC_SR(a) REG((a) + 0x00u)
#define ADC_CR1(a) REG((a) + 0x04u)
#define ADC_CR2(a) REG((a) + 0x08u)
#define ADC_SMPR2(a) REG((a) + 0x10u)
#define ADC_JSQR(a) REG((a) + 0x38u)
#define ADC_JDR(a, k) REG((a) + 0x3Cu + 4u * (k))
#define ADC_CCR REG(0x40012304u)

/* USART1 */
#define USART1 0x40011000u
#define USART_SR(u) REG((u) + 0x00u)
#define USART_DR(u) REG((u) + 0x04u)
#define USART_BRR(u) REG((u) + 0x08u)
#define USART_CR1(u) REG((u) + 0x0Cu)

/* bits */
#define USART_SR_RXNE (1u << 5)
#define USART_SR_TXE (1u << 7)
#define USART_CR1_UE (1u << 13)
#define USART_CR1_TXEIE (1u << 7)
#define USART_CR1_RXNEIE (1u << 5)
#define USART_CR1_TE (1u << 3)
#define USART_CR1_RE (1u << 2)
#define TIM_CR1_CEN 1u
#define TIM_CR1_OPM (1u << 3)
#define TIM_SR_BIF (1u << 7)
#define TIM_BDTR_MOE (1u << 15)
#define TIM_BDTR_BKE (1u << 12)
#define TIM_BDTR_BKP (1u << 13)
#define TIM_SR_UIF 1u
#define ADC_SR_JEOC (1u << 2)
#define ADC_CR2_ADON 1u
#define ADC_CR2_JSWSTART (1u << 22)

/* interrupt numbers */
#define IRQ_TIM2 28
#define IRQ_TIM3 29
#define IRQ_USART1 37

#endif
