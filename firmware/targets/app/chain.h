/* The controller chains (docs/fixed-point.md: paper-a, mract, paper-c) behind one interface,
 * so that the application does not depend on which chain runs. Implemented in chain.c on the C
 * fixed-point library (firmware/include/mract_fx.h).
 *
 * A chain's input vector is its golden vectors' `inputs` line (paper-a: hall_code t_ref; paper-c:
 * q_count v_ref i0_meas i1_meas motor_req; mract: hall_code t_ref; coil: i_ref i_meas), its output vector their `outputs`
 * line; a SAMPLE frame carries the input vector, an OUTPUT frame the output vector.
 *
 * Each chain's parameter block exists once, inside its instance (the mract chain's maps make it
 * ~3 KiB, and all chains share one instance's memory): PARAM frames write into it through
 * chain_param_words, which unconfigures the chain until chain_configure validates the block. */
#ifndef MRACT_CHAIN_H
#define MRACT_CHAIN_H

#include <stdint.h>

#include "hal.h"

/* 3 is the clutch state machine's block (app.h); 4 one coil current loop alone (its vectors) */
enum { CHAIN_PAPER_A = 0, CHAIN_MRACT = 1, CHAIN_PAPER_C = 2, CHAIN_COIL = 4 };
#define CHAIN_MAX_IN 12
#define CHAIN_MAX_OUT 12

/* forget every block and instance: no chain active (at boot) */
void chain_init(void);
/* words in the chain's parameter block / input vector; 0 for a chain the library does not have */
int chain_param_count(int chain);
int chain_input_count(int chain);
/* The chain's parameter block as words (chain_param_count of them) for PARAM to write; from now on
 * no chain is active. Switching to another chain's block starts it from zeros. NULL for an unknown chain. */
int32_t *chain_param_words(int chain);
/* validates the block written through chain_param_words and, if valid, makes that chain the one
 * that runs (its state reset); returns 0 or the library's error code as a positive number (the
 * block is then never used, and no chain is active) */
int chain_configure(int chain);
int chain_active(void); /* -1 until a chain has been configured */
void chain_reset(void);

/* The timer tick (stm32f4): the active chain's input vector from a sensor reading, the coil
 * currents (Q3.14 A) and the references set by command (ref: the chain's reference; aux: paper-c's
 * motor speed request). Returns the vector's length. */
int chain_inputs(const hal_sensors_t *s, const int32_t i_meas[2], int32_t ref, int32_t aux, int32_t *in);
/* Lock-step (qemu): what the clutch state machine checks, from a SAMPLE's input vector. */
void chain_sensors(const int32_t *in, int n, hal_sensors_t *s);

/* One control step: the output vector (returns its length), the two clutch current commands
 * (Q3.14) and, for chains with their own coil current loop (paper-c), the duties (+-32767):
 * *has_duty = 1 then. */
int chain_step(const int32_t *in, int32_t *out, int32_t i_cmd[2], int16_t duty[2], int *has_duty);

/* Chains that command the motor (paper-c): 1, and the last step's eq. 15 motor command (Q15.16 rad/s),
 * its energy flag `over` (E_k > lambda_max) and the block's current limit i_max (Q3.14 A), the
 * braking current of the energy reaction (app.c); 0 for the other chains. */
int chain_motor(int32_t *motor_q16, int *over, int32_t *i_brake);

#endif
