/* The three primitives of docs/fixed-point.md section 1 (internal to the library). */
#ifndef MRACT_FX_OPS_H
#define MRACT_FX_OPS_H

#include <stdint.h>

#include "mract_fx.h"

/* x 2^-s rounded half away from zero (s > 0); the exact x 2^-s for s <= 0 (-20 <= s <= 62).
 * Only non-negative values are shifted right, so no implementation-defined >> is involved. */
static inline int64_t fx_rshr(int64_t x, int s)
{
    int64_t half;
    if (s <= 0) {
        return x * ((int64_t)1 << -s);
    }
    half = (int64_t)1 << (s - 1);
    return x >= 0 ? (x + half) >> s : -((-x + half) >> s);
}

/* A shift fixed at init: rshr(x, s) with the rounding constant precomputed (s > 0), or the exact
 * left shift as a multiplication (s <= 0). Same results as fx_rshr; fewer instructions per step. */

/* fx_rs relies on what GCC and Clang define for every target here: >> of a negative integer is
 * arithmetic, and unsigned -> signed conversions wrap (two's complement). */
#if ((-1) >> 1) != -1
#error "fx_rs needs an arithmetic right shift of negative integers"
#endif

static inline mract_fx_shift fx_shift_make(int s)
{
    mract_fx_shift r;
    r.s = s;
    r.k = s > 0 ? (int64_t)1 << (s - 1) : (int64_t)1 << -s;
    return r;
}

/* rshr(x, s): for x < 0, (x + h - 1) >> s (arithmetic shift, i.e. floor) equals -((-x + h) >> s) */
static inline int64_t fx_rs(int64_t x, mract_fx_shift sh)
{
    uint64_t v;
    uint32_t lo, hi;
    if (sh.s <= 0) return x * sh.k;
    if (sh.s >= 32) return (x + sh.k - (int64_t)(x < 0)) >> sh.s;
    /* 0 < s < 32: the arithmetic 64-bit shift from the two words (the compiler's generic sequence
     * also handles s >= 32, at twice the instructions) */
    v = (uint64_t)(x + sh.k - (int64_t)(x < 0));
    lo = (uint32_t)v;
    hi = (uint32_t)(v >> 32);
    lo = (lo >> sh.s) | (hi << (32 - sh.s));
    return (int64_t)(((uint64_t)(uint32_t)((int32_t)hi >> sh.s) << 32) | lo);
}

static inline int32_t fx_sat18(int64_t x)
{
    /* a value that fits 32 bits is clamped in 32-bit arithmetic (one SSAT on Cortex-M) */
    const int32_t lo = (int32_t)(uint32_t)(uint64_t)x;
    if ((int64_t)lo == x) return lo > 131071 ? 131071 : (lo < -131072 ? -131072 : lo);
    return x < 0 ? -131072 : 131071;
}
static inline int32_t fx_sat32(int64_t x)
{
    const int32_t lo = (int32_t)(uint32_t)(uint64_t)x;
    if ((int64_t)lo == x) return lo;
    return x < 0 ? INT32_MIN : INT32_MAX;
}

/* Saturate to a signed width-bit value (2 <= width <= 63); 18 and 32 take the 32-bit paths above. */
static inline int64_t fx_sat(int64_t x, int width)
{
    int64_t hi, lo;
    if (width == 18) return fx_sat18(x);
    if (width == 32) return fx_sat32(x);
    hi = ((int64_t)1 << (width - 1)) - 1;
    lo = -hi - 1;
    return x > hi ? hi : (x < lo ? lo : x);
}

/* sat_width(rshr(a b, s)); int32 operands, so the product is one 32x32->64 multiply */
static inline int64_t fx_mul_sat(int32_t a, int32_t b, int s, int width)
{
    return fx_sat(fx_rshr((int64_t)a * b, s), width);
}

/* the same with a 64-bit second operand (|b| < 2^39) */
static inline int64_t fx_mul_sat64(int32_t a, int64_t b, int s, int width)
{
    return fx_sat(fx_rshr(a * b, s), width);
}

/* clamp to [lo, hi] (lo <= hi): the explicit limits of the spec (integrators, voltages, eq. 15) */
static inline int64_t fx_clamp64(int64_t x, int64_t lo, int64_t hi) { return x < lo ? lo : (x > hi ? hi : x); }

static inline int fx_in(int32_t x, int32_t lo, int32_t hi) { return x >= lo && x <= hi; }

#define FX_M18 ((int32_t)131071)
#define FX_S32_MAX INT32_MAX
#define FX_W16 16 /* fraction bits of the Q15.16 signals (torque, volts, speeds) */

/* a coefficient's validation, in the block's order: its s18 mantissa in [lo, 2^17 - 1], then its
 * fraction count in [flo, fhi] */
static inline int fx_coef_ok(int32_t m, int32_t f, int32_t lo, int32_t flo, int32_t fhi)
{
    if (!fx_in(m, lo, FX_M18)) return MRACT_FX_E_RANGE;
    if (!fx_in(f, flo, fhi)) return MRACT_FX_E_FORMAT;
    return MRACT_FX_OK;
}

#endif
