/* The hardware interface: everything the application needs from a board, and nothing else.
 * Control and protocol code include only this; each target (stm32f4/, qemu/) implements it, so no
 * register definition is visible above this line. */
#ifndef MRACT_HAL_H
#define MRACT_HAL_H

#include <stddef.h>
#include <stdint.h>

/* One control tick's sensor reading, as integer codes. */
typedef struct {
    int32_t hall[2];   /* Hall-sensor ADC codes, one per clutch (12-bit on the STM32; wider in tests) */
    int32_t isense[2]; /* coil current sense (DRV8874 IPROPI) ADC codes */
    int32_t torque;     /* torque-sensor code (load cell), signed */
    int32_t speed;      /* slip/joint speed code (encoder counts per tick), signed */
} hal_sensors_t;

/* what hal_init found: a reset by the watchdog, a clock that did not start (the board then runs
 * on its internal oscillator); the application starts in FAULT on either */
enum { HAL_BOOT_OK = 0, HAL_BOOT_WATCHDOG = 1, HAL_BOOT_CLOCK = 2 };
/* the bridges' outputs start in the safe state (hal_safe_state); returns HAL_BOOT_* */
int hal_init(void);
/* targets with a control timer (stm32f4): call fn from the 1 kHz interrupt from now on, and start
 * the independent watchdog, which each completed tick kicks (a tick that stops resets the chip) */
void hal_start_tick(void (*fn)(void));
/* targets with sensors (stm32f4): this tick's reading; 0, or -1 when a conversion did not end
 * within its timeout (the reading is then not valid: the application takes the fault path) */
int hal_read_sensors(hal_sensors_t *s);
/* The safe state: both PWM compares zero, the timer's main output off (TIM1 MOE cleared) and the
 * drivers asleep (DRV8874 nSLEEP low). Idempotent; safe from any context, including a fault handler.
 * hal_outputs_on undoes it (MOE set, nSLEEP high); the application calls it only outside FAULT. */
void hal_safe_state(void);
void hal_outputs_on(void);
/* a fault handler's last call (HardFault, any unexpected exception: startup.c's Default_Handler):
 * the safe state, then the target's report; it does not return on a target (the watchdog resets) */
void hal_panic(void);
/* signed H-bridge duties, +-32767 = +-100 %: sign -> DRV8874 PH pin, magnitude -> EN PWM */
void hal_set_duty(int16_t d0, int16_t d1);
/* The motor's speed set-point, Q15.16 rad/s (paper C eq. 15's motor command): the STM32's BLDC
 * driver input (TIM4 CH1 PWM set value on PD12 and an enable on PD13, stm32f4/hal_stm32f4.c); the
 * QEMU build keeps it and the application reports it in the ACTUATORS frame. The safe state sets 0
 * and disables the driver. */
void hal_set_motor_speed(int32_t w_q16);
/* Lock-step targets (QEMU): a timer that expires when no SAMPLE came for `ms` milliseconds
 * (hal_sample_watchdog re-arms it; 0 stops it); its interrupt puts the outputs in the safe state
 * at once, and hal_sample_expired reports it (once) to the main loop. The STM32 build's ticks come
 * from its own timer: there both do nothing. */
void hal_sample_watchdog(uint32_t ms);
int hal_sample_expired(void);
/* 1 while the H-bridge driver reports a fault (DRV8874 nFAULT low) */
int hal_driver_fault(void);
/* next received byte, or -1 when none is waiting */
int hal_uart_getc(void);
void hal_uart_write(const uint8_t *p, size_t n);
/* free-running counter for timing one control step: CPU cycles (DWT) on the STM32, instructions
 * under QEMU -icount shift=0 */
uint32_t hal_counter(void);
/* sleep until an interrupt, unless a received byte is already waiting */
void hal_idle(void);
void hal_irq_disable(void);
void hal_irq_enable(void);
/* end the run (QEMU: semihosting SYS_EXIT); returns 0 where a target cannot halt */
int hal_halt(void);

#endif
