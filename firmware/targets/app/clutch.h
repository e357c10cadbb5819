/* The clutch state machine: disengaged / engaged / demagnetizing / fault.
 *
 * Pure integer logic (no hardware, no floats): each control tick it gets the sensor codes and the
 * controller's current commands and decides the current commands that are applied.
 *   - engaged: the controller's commands pass through; its peak |command| is remembered.
 *   - collision (torque sensor beyond collision_torque for collision_ticks ticks), over-speed
 *     (|speed| > overspeed_limit), over-current (|isense - isense_zero| > overcurrent_limit) or a
 *     driver fault: latch the fault and demagnetize, then hold zero current in FAULT until cleared.
 *   - disengage after high-current use (peak >= demag_trigger): demagnetize first.
 *   - demagnetizing: a decaying alternating current, +A, -A d, +A d^2, ... each held demag_half_ticks,
 *     until the amplitude falls below demag_min; it drives the fluid's remanent field (and so the
 *     remanent torque) towards zero. Currents are in the controller's output format.
 *   - the faults are checked in every state: disengaged, a fault latches it and demagnetizes into
 *     FAULT (a driver fault goes to FAULT at once); demagnetizing, a driver fault stops the routine
 *     (FAULT at once) and any other fault is latched and the routine then ends in FAULT; in FAULT the
 *     first fault stays latched.
 *
 * Concurrency: the control tick (an interrupt on the STM32) runs clutch_step; the commands run in
 * the main loop and the application calls them inside a critical section (app.c), so a fault the tick
 * latches is never overwritten by a command's write. The instance is volatile. CLUTCH_RACE_POINT()
 * marks, in each command, the place between its state check and its write: the host test defines
 * APP_RACE_HOOK and fires the tick there. */
#ifndef MRACT_CLUTCH_H
#define MRACT_CLUTCH_H

#include <stdint.h>

#include "hal.h"

#ifdef APP_RACE_HOOK
void app_race_hook(void); /* the host test's "the tick interrupt fires now" */
#define CLUTCH_RACE_POINT() app_race_hook()
#else
#define CLUTCH_RACE_POINT() ((void)0)
#endif

enum clutch_state { CL_DISENGAGED = 0, CL_ENGAGED = 1, CL_DEMAG = 2, CL_FAULT = 3 };
enum clutch_fault {
    CF_NONE = 0, CF_OVERSPEED = 1, CF_COLLISION = 2, CF_OVERCURRENT = 3, CF_DRIVER = 4,
    /* latched by the application (clutch_force_fault), FAULT at once with the outputs off: a reset by
     * the watchdog, a clock that did not start, an ADC conversion that did not end, a crash (reported
     * by the fault handler of a test build) */
    CF_WATCHDOG = 5, CF_CLOCK = 6, CF_ADC = 7, CF_CRASH = 8,
    /* sensor faults (the block's hall_min/hall_max, hall_stuck_ticks, encoder_jump) and, in lock-step,
     * SAMPLE frames that stopped for sample_timeout_ms */
    CF_HALL_RANGE = 9, CF_HALL_STUCK = 10, CF_ENCODER = 11, CF_SAMPLE_LOST = 12
};
/* The faults that go to FAULT at once (outputs in the safe state, no demagnetization: the bridge or
 * the readings the current depends on cannot be trusted): all but over-speed and collision, which
 * demagnetize first (the clutch's remanent torque is what must go). */
#define CLUTCH_FAULT_IS_HARD(f) ((f) != CF_NONE && (f) != CF_OVERSPEED && (f) != CF_COLLISION)

/* parameter block (PARAM chain 3, indices in this order) */
enum clutch_param {
    CP_OVERSPEED, CP_COLLISION_TORQUE, CP_COLLISION_TICKS, CP_ISENSE_ZERO, CP_OVERCURRENT, CP_DEMAG_AMP,
    CP_DEMAG_DECAY_Q15, CP_DEMAG_HALF_TICKS, CP_DEMAG_MIN, CP_DEMAG_TRIGGER, CP_DUTY_PER_A, CP_ISENSE_GAIN,
    /* appended (a 12-word block leaves them at their defaults, which check nothing): Hall codes
     * outside [hall_min, hall_max]; the same Hall code on hall_stuck_ticks ticks in a row while
     * engaged (0: off); |speed change| > encoder_jump counts/tick between two ticks; lock-step:
     * no SAMPLE for sample_timeout_ms while engaged or demagnetizing (0: off) */
    CP_HALL_MIN, CP_HALL_MAX, CP_HALL_STUCK_TICKS, CP_ENCODER_JUMP, CP_SAMPLE_TIMEOUT_MS, CP_COUNT
};

typedef struct {
    int32_t p[CP_COUNT];
} clutch_params_t;

typedef struct {
    clutch_params_t par;
    /* written by the tick and (inside a critical section) by the commands */
    uint8_t state, fault, after_demag; /* after_demag: the state demagnetizing ends in */
    int32_t peak;                      /* peak |current command| while engaged */
    int32_t demag_amp;                 /* current half-cycle's amplitude */
    int32_t demag_sign;
    int32_t demag_left;                /* ticks left in this half-cycle */
    int32_t collision_count;
    int32_t hall_last, hall_same; /* the last Hall code, and on how many ticks in a row it was seen */
    int32_t speed_last;
    uint8_t have_last;            /* hall_last/speed_last hold a reading */
} clutch_t;

/* 0 if the block is valid, else 1 + the index of the first bad parameter (the block is not used) */
int clutch_params_check(const clutch_params_t *p);
void clutch_default_params(clutch_params_t *p);
void clutch_init(volatile clutch_t *c, const clutch_params_t *p);

/* commands; each returns 0 or an MP_ST_* status (not allowed in this state) */
int clutch_engage(volatile clutch_t *c);
int clutch_disengage(volatile clutch_t *c);
int clutch_demagnetize(volatile clutch_t *c);
int clutch_clear_fault(volatile clutch_t *c);
/* FAULT at once with this fault latched (the first one stays if already in FAULT): no demagnetization */
void clutch_force_fault(volatile clutch_t *c, uint8_t fault);

/* One tick: i_ctrl are the controller's commands (used only while engaged); writes the applied
 * commands to i_out. driver_fault: the H-bridge's fault pin. */
void clutch_step(volatile clutch_t *c, const hal_sensors_t *s, int driver_fault, const int32_t i_ctrl[2], int32_t i_out[2]);

/* H-bridge duty of a coil current command (Q3.14 A): the coil's static feedforward
 * duty = i R / V_supply, with CP_DUTY_PER_A = 32767 R / V_supply (duty units per ampere),
 * rounded half away from zero and saturated to +-32767. */
int16_t clutch_duty(const volatile clutch_t *c, int32_t i_cmd);

/* A current-sense code as a coil current, Q3.14 A: (code - CP_ISENSE_ZERO) * CP_ISENSE_GAIN / 2^8
 * (the gain: Q3.14 A per code, with 8 more fraction bits), rounded half away, saturated to s18. */
int32_t clutch_isense_q14(const volatile clutch_t *c, int32_t code);

#endif
