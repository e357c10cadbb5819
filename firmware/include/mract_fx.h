/*
 * mract_fx.h -- mract's fixed-point controller chains, C99, no heap, no floating point.
 *
 * The arithmetic is specified in docs/fixed-point.md and held bit-identical to the Python oracle
 * (src/mract/fx/oracle.py) by the golden vectors in vectors/. CMSIS-DSP style: every chain
 * has a parameter block (validated by init, never used when bad), an instance struct (all state,
 * caller-allocated) and init / step functions. Integers only: rounding is round-half-away-from-zero
 * on every right shift, every stored value saturates to its declared width, nothing wraps.
 *
 * Formats (docs/fixed-point.md section 1):
 *   torque   int32 holding s18 Q5.12 N m     current  int32 holding s18 Q3.14 A
 *   PID state int32 Q3.28 A                  coefficients: s18 mantissa + fraction-bit count
 */
#ifndef MRACT_FX_H
#define MRACT_FX_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Return codes of every init / step. */
#define MRACT_FX_OK 0
#define MRACT_FX_E_NULL (-1)   /* null pointer, or an instance that is not initialised */
#define MRACT_FX_E_RANGE (-2)  /* a parameter outside its declared range */
#define MRACT_FX_E_ORDER (-3)  /* ARX orders outside 0 <= na <= 4, 1 <= nb <= 4, 0 <= nk <= 2 */
#define MRACT_FX_E_LIMITS (-4) /* output limits not ordered (min >= max) */
#define MRACT_FX_E_FORMAT (-5) /* a fraction-bit count (shift) outside its range */

#define MRACT_FX_TQ_FRAC 12 /* torque Q5.12 */
#define MRACT_FX_I_FRAC 14  /* current Q3.14 */
#define MRACT_FX_ST_FRAC 28 /* PID state Q3.28 */

/* A shift of the spec fixed by a parameter block, set up by init (internal to the library):
 * s > 0 rounds half away from zero with k = 2^(s-1); s <= 0 is the exact multiply by k = 2^-s. */
typedef struct {
    int32_t s;
    int64_t k;
} mract_fx_shift;

/* ---------------------------------------------------------------------------------------------
 * PID stage (docs/fixed-point.md "PID"): P on the error, backward-Euler filtered derivative on the
 * measurement, conditional-integration anti-windup, integrator clamped to the output range,
 * output clamp. Embedded in the chains; its fields are set by their init.
 */
typedef struct {
    int32_t kp, kp_f;  /* Kp: s18 >= 0 mantissa, fraction bits 0..30 */
    int32_t ki, ki_f;  /* Ki*dt */
    int32_t kd, kd_f;  /* Kd/(Tf + dt) */
    int32_t ad;        /* Tf/(Tf + dt) in Q0.17, 0..2^17-1 */
    int32_t i_min;     /* output clamp, Q3.14 */
    int32_t i_max;
    int32_t e_frac;    /* fraction bits of error and measurement */
    int32_t w_sig;     /* width of r, y, e, dy: 18 (paper A) or 32 (mract) */
    int32_t integ;     /* state: integrator, Q3.28 */
    int32_t d;         /* state: derivative term, Q3.28 */
    int32_t y_prev;    /* state: last measurement */
    int32_t started;   /* state: 0 until the first step */
    mract_fx_shift sh_p, sh_i, sh_d; /* set up by the chain's init */
} mract_fx_pid;

/* ---------------------------------------------------------------------------------------------
 * Paper A's chain (docs/fixed-point.md section 2): Hall ADC code -> static torque T_s (a Horner
 * polynomial in the clipped, normalised field reading: paper A's line k (V - V0) or the Bingham
 * curve) -> ARX estimate T^ (paper A eq. 6) -> PID on T_ref - T^ -> current command.
 * Field order and meaning exactly as the spec's table (and fx.oracle.PaperAParams).
 */
typedef struct {
    int32_t adc_bits;     /* 1..16 */
    int32_t code0;        /* ADC code at zero field, 0..2^bits-1 */
    int32_t u_gain;       /* 0..2^17-1 */
    int32_t u_shift;      /* 0..40 */
    int32_t poly_odd;     /* 0: T_s = P(u); 1: T_s = sign(x) P(u) */
    int32_t poly_c[5];    /* s18 Horner coefficients c0..c4 */
    int32_t poly_f[5];    /* 0..30 fraction bits of Horner stage j */
    int32_t arx_na;       /* 0..4 */
    int32_t arx_nb;       /* 1..4 */
    int32_t arx_nk;       /* 0..2 */
    int32_t arx_a[4];     /* s18, entries beyond na ignored */
    int32_t arx_b[4];     /* s18, entries beyond nb ignored */
    int32_t arx_f;        /* 0..24 common fraction bits of a and b */
    int32_t y_init;       /* s18 Q5.12 ARX output history at init */
    int32_t u_init;       /* s18 Q5.12 ARX input history at init */
    int32_t kp, kp_f;     /* PID gains as in mract_fx_pid */
    int32_t ki, ki_f;
    int32_t kd, kd_f;
    int32_t ad;
    int32_t i_min;        /* s18 Q3.14 output clamp = current limit, i_min < i_max */
    int32_t i_max;
} mract_fx_paper_a_params;

typedef struct {
    mract_fx_paper_a_params p; /* validated copy */
    int32_t y_h[4];            /* y_h[j] = T^(t-1-j) */
    int32_t u_h[6];            /* u_h[j] = T_s(t-j) */
    mract_fx_pid pid;
    mract_fx_shift sh_u, sh_h[4], sh_ts, sh_arx; /* set up by init */
    int32_t ready;             /* 1 after a successful init */
} mract_fx_paper_a;

typedef struct {
    int32_t t_s;   /* static torque, Q5.12 */
    int32_t t_hat; /* ARX estimate, Q5.12 */
    int32_t i_cmd; /* current command, Q3.14, within [i_min, i_max] */
} mract_fx_paper_a_out;

/* Validate *p (fields in table order; the first bad one decides the code) and, when valid, copy it
 * into *s and reset the state. On an error *s is marked unusable and its step returns E_NULL.
 * p may be &s->p (a block written into the instance in place); every chain's init allows that. */
int mract_fx_paper_a_init(mract_fx_paper_a *s, const mract_fx_paper_a_params *p);

/* Reset the state of an initialised instance to what init leaves (parameters kept). */
int mract_fx_paper_a_reset(mract_fx_paper_a *s);

/* One control update. hall_code: the unsigned ADC code (saturated to 0..2^bits-1); t_ref: the
 * torque reference in Q5.12 (saturated to s18). Writes *out, returns MRACT_FX_OK. */
int mract_fx_paper_a_step(mract_fx_paper_a *s, int32_t hall_code, int32_t t_ref, mract_fx_paper_a_out *out);

/* ---------------------------------------------------------------------------------------------
 * Coil current loop (docs/fixed-point.md section 3, steps 10-16), one per clutch, for a DRV8874
 * H-bridge: v = R i_ref + (L/dt)(i_ref - i_ref_prev) + Kp e + C, clamped to +-v_sup with
 * conditional integration, duty = v / v_sup in Q1.14 (-16384..16384, sign = bridge direction).
 * Paper C's chain runs two of these; any chain's current command can drive one.
 */
typedef struct {
    int32_t r, r_f;               /* s18 >= 0: coil R, V per A */
    int32_t l_dt, l_dt_f;         /* s18 >= 0: L/dt, V per A per tick */
    int32_t ckp, ckp_f;           /* s18 >= 0: Kp, V per A */
    int32_t cki, cki_f;           /* s18 >= 0: Ki dt */
    int32_t v_sup;                /* Q15.16 V > 0 */
    int32_t inv_vsup, inv_vsup_f; /* s18 > 0: 1/v_sup */
} mract_fx_coil_params;

typedef struct {
    mract_fx_coil_params p;
    int32_t ci;     /* integrator, Q15.16 V */
    int32_t i_prev; /* last reference, Q3.14 */
    int32_t ready;
} mract_fx_coil;

int mract_fx_coil_init(mract_fx_coil *s, const mract_fx_coil_params *p);
int mract_fx_coil_reset(mract_fx_coil *s);
/* i_ref, i_meas in Q3.14 A; writes the duty (Q1.14) to *duty. */
int mract_fx_coil_step(mract_fx_coil *s, int32_t i_ref, int32_t i_meas, int32_t *duty);

/* ---------------------------------------------------------------------------------------------
 * Paper C's chain (docs/fixed-point.md section 3), 1 kHz on the STM32F407: encoder velocity ->
 * PI with clamped integrator + damping feedforward -> signed torque -> antagonistic allocation
 * (paper C eq. 3: bias + (|T| - deadband)/k_T on the driving clutch, clipped at the current limit,
 * bias on the other) -> per clutch the DRV8874 coil current loop (R/L feedforward + PI, clamped
 * to the supply, duty = v / V_supply) ; motor speed clipped at paper C eq. 15; kinetic energy
 * E_k = J q'^2 / 2 (eq. 11) against lambda_max.
 * Formats: velocity state Q7.24 rad/s; torque, volts, speeds Q15.16; currents Q3.14; duty Q1.14.
 */
typedef struct {
    int32_t enc_k, enc_k_f;   /* s18 > 0: rad/s per encoder count per tick */
    int32_t a_vel;            /* 0..2^17-1: dt/(tau_vel + dt), Q0.17 */
    int32_t kp, kp_f;         /* s18 >= 0: N m per rad/s */
    int32_t ki, ki_f;         /* s18 >= 0: Ki dt */
    int32_t kff, kff_f;       /* s18 >= 0: N m per rad/s of reference */
    int32_t int_lim;          /* Q15.16 N m >= 0 */
    int32_t inv_kt, inv_kt_f; /* s18 > 0: A per N m */
    int32_t bias;             /* Q3.14 A, 0 <= bias < i_max */
    int32_t deadband;         /* Q15.16 N m >= 0 */
    int32_t i_max;            /* Q3.14 A, 1..2^17-1: the current limit */
    int32_t r, r_f;           /* s18 >= 0: coil R, V per A */
    int32_t l_dt, l_dt_f;     /* s18 >= 0: L/dt, V per A per tick */
    int32_t ckp, ckp_f;       /* s18 >= 0: current-loop Kp, V per A */
    int32_t cki, cki_f;       /* s18 >= 0: current-loop Ki dt */
    int32_t v_sup;            /* Q15.16 V > 0: H-bridge supply */
    int32_t inv_vsup, inv_vsup_f; /* s18 > 0: 1/V_sup */
    int32_t motor_max;        /* Q15.16 rad/s >= 0: eq. 15 limit */
    int32_t j_half, j_half_f; /* s18 >= 0: J/2, kg m^2 */
    int32_t lambda_max;       /* Q7.24 J > 0 */
} mract_fx_paper_c_params;

typedef struct {
    mract_fx_paper_c_params p;
    int32_t q_prev, vel, integ;
    mract_fx_coil coil[2]; /* the two clutches' current loops */
    int32_t started;
    int32_t ready;
} mract_fx_paper_c;

typedef struct {
    int32_t vel;       /* filtered joint velocity, Q7.24 rad/s */
    int32_t torque;    /* signed torque command, Q15.16 N m */
    int32_t i_ref[2];  /* allocated clutch currents (CCW, CW), Q3.14 A */
    int32_t duty[2];   /* H-bridge duties, Q1.14, -16384..16384 */
    int32_t motor_cmd; /* motor speed command, Q15.16 rad/s */
    int32_t e_k;       /* kinetic energy, Q7.24 J */
    int32_t over;      /* 1 when e_k > lambda_max */
} mract_fx_paper_c_out;

int mract_fx_paper_c_init(mract_fx_paper_c *s, const mract_fx_paper_c_params *p);
int mract_fx_paper_c_reset(mract_fx_paper_c *s);
/* q_count: encoder counts (multi-turn); v_ref, motor_req: Q15.16 rad/s; i_meas: Q3.14 A. */
int mract_fx_paper_c_step(mract_fx_paper_c *s, int32_t q_count, int32_t v_ref, const int32_t i_meas[2],
                          int32_t motor_req, mract_fx_paper_c_out *out);

/* ---------------------------------------------------------------------------------------------
 * The mract chain (docs/fixed-point.md section 4): torque reference (clamped to the identified
 * floor/ceiling) -> Hall target through the inverse torque(Hall) map -> lead (inverse eddy lag) ->
 * inverse of the ascending or descending current->Hall branch -> creep inverse -> feedforward
 * current, plus a PI on the low-passed Hall reading against the expected one; output +-i_max.
 * Formats: Hall signals in ADC codes Q19.12; torque Q15.16; currents Q3.14; slow state Q3.28.
 */
#define MRACT_FX_MAP_MAX 64

/* An increasing piecewise-linear map used through its inverse: on segment k (the last k <= n-2
 * with y[k] <= w, else 0) x = x[k] + rshr(s[k] (w - y[k]), s_f[k]); the ends extrapolate. */
typedef struct {
    int32_t n;                        /* 2..64 breakpoints */
    int32_t y[MRACT_FX_MAP_MAX];      /* strictly increasing over the first n */
    int32_t x[MRACT_FX_MAP_MAX];
    int32_t s[MRACT_FX_MAP_MAX - 1];  /* s18 slopes dx/dy */
    int32_t s_f[MRACT_FX_MAP_MAX - 1]; /* 0..40 */
} mract_fx_map;

typedef struct {
    int32_t adc_bits;       /* 1..16 */
    int32_t t_lo, t_hi;     /* Q15.16 N m, t_lo < t_hi: reference floor and ceiling */
    mract_fx_map t_of_h;    /* y torque Q15.16 -> x Hall Q19.12 */
    mract_fx_map h_up;      /* y Hall Q19.12 -> x current Q3.14, ascending branch */
    mract_fx_map h_down;    /* descending branch */
    int32_t hyst;           /* 0/1 */
    int32_t dv_th;          /* >= 0, Q19.12 codes/s */
    int32_t ad;             /* 0..2^17-1: tau_d/(tau_d + dt) */
    int32_t gd, gd_f;       /* s18 >= 0: (1 - ad)/dt; 0..30 */
    int32_t tau_e, tau_e_f; /* s18 >= 0: eddy lag, s; 0..30 */
    int32_t creep;          /* 0/1 */
    int32_t f_c;            /* 0..2^17-1: slow fraction f, Q0.17 */
    int32_t inv_1mf, inv_1mf_f; /* s18 > 0: 1/(1 - f); 0..30 */
    int32_t k_c, k_c_f;     /* s18 >= 0: 1 - exp(-dt/tau_c); 0..40 */
    int32_t k_h, k_h_f;     /* s18 >= 0: 1 - exp(-dt/tau_hall); 0..40 */
    int32_t k_f, k_f_f;     /* s18 >= 0: 1 - exp(-dt/tau_f); 0..40 */
    int32_t kp, kp_f;       /* s18 >= 0: A per code; 16..30 */
    int32_t ki, ki_f;       /* s18 >= 0: Ki dt; 16..30 */
    int32_t i_max;          /* Q3.14, 1..2^17-1 */
} mract_fx_mract_params;

typedef struct {
    mract_fx_mract_params p;
    mract_fx_pid pid;
    int32_t started, rising;
    int32_t v_prev, dv, x_s;
    int32_t v_exp, v_exp_f, v_meas_f;
    int32_t ready;
} mract_fx_mract;

typedef struct {
    int32_t v_ref; /* Hall target, Q19.12 codes */
    int32_t v_s;   /* with the lead, Q19.12 */
    int32_t i_ff;  /* feedforward current, Q3.14 */
    int32_t i_cmd; /* current command, Q3.14, within +-i_max */
} mract_fx_mract_out;

int mract_fx_mract_init(mract_fx_mract *s, const mract_fx_mract_params *p);
int mract_fx_mract_reset(mract_fx_mract *s);
/* hall_code: unsigned ADC code (saturated to 0..2^bits-1); t_ref: Q15.16 N m. */
int mract_fx_mract_step(mract_fx_mract *s, int32_t hall_code, int32_t t_ref, mract_fx_mract_out *out);

/* sizeof the public structs, so a host binding (ctypes) can check its layout. */
size_t mract_fx_sizeof(int which); /* 0: paper_a_params, 1: paper_a, 2: paper_c_params, 3: paper_c, 4: coil_params, 5: coil,
                                    6: mract_params, 7: mract */

#ifdef __cplusplus
}
#endif
#endif /* MRACT_FX_H */
