/* Instruction counts of the library's step functions on a Cortex-M4 in QEMU (netduinoplus2).
 * With -icount shift=0 QEMU runs one instruction per virtual nanosecond and clocks TIM2 at 1 GHz,
 * so a TIM2 difference around a call is its instruction count (plus the two counter reads).
 * The inputs and expected outputs (bench_data.h, written by mract.fx.clib.qemu_bench) are
 * a vector file's closed-loop case; every step's outputs are compared with the vectors. Results go
 * out by semihosting; SYS_EXIT ends QEMU. */
#include <stdint.h>

#include "bench_data.h"
#include "mract_fx.h"

#define REG(a) (*(volatile uint32_t *)(a))
#define TIM2 0x40000000u

extern uint32_t _estack, _sidata, _sdata, _edata, _sbss, _ebss;
void reset(void);
__attribute__((section(".isr_vector"), used)) static void (*const vectors[2])(void) = {
    (void (*)(void))(uintptr_t)&_estack, reset};

static int semihost(int op, const void *arg)
{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

static void put(const char *s) { semihost(0x04, s); }

static void put_u(const char *label, uint32_t v)
{
    char buf[16];
    int i = 15;
    buf[i] = '\0';
    do {
        buf[--i] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v && i > 0);
    put(label);
    put(buf + i);
    put("\n");
}

static uint32_t worst, total, mismatches;

static void count(uint32_t n)
{
    if (n > worst) worst = n;
    total += n;
}

static void run(void)
{
    uint32_t k, t0, t1;
#if BENCH_CHAIN == 0
    static mract_fx_paper_a s;
    mract_fx_paper_a_out o;
    if (mract_fx_paper_a_init(&s, &bench_params) != 0) put("init failed\n");
    for (k = 0; k < BENCH_N; ++k) {
        t0 = REG(TIM2 + 0x24u);
        mract_fx_paper_a_step(&s, bench_in[k][0], bench_in[k][1], &o);
        t1 = REG(TIM2 + 0x24u);
        count(t1 - t0);
        mismatches += o.t_s != bench_out[k][0] || o.t_hat != bench_out[k][1] || o.i_cmd != bench_out[k][2];
    }
#elif BENCH_CHAIN == 1
    static mract_fx_mract s;
    mract_fx_mract_out o;
    if (mract_fx_mract_init(&s, &bench_params) != 0) put("init failed\n");
    for (k = 0; k < BENCH_N; ++k) {
        t0 = REG(TIM2 + 0x24u);
        mract_fx_mract_step(&s, bench_in[k][0], bench_in[k][1], &o);
        t1 = REG(TIM2 + 0x24u);
        count(t1 - t0);
        mismatches += o.v_ref != bench_out[k][0] || o.v_s != bench_out[k][1] || o.i_ff != bench_out[k][2] ||
                      o.i_cmd != bench_out[k][3];
    }
#else
    static mract_fx_paper_c s;
    mract_fx_paper_c_out o;
    if (mract_fx_paper_c_init(&s, &bench_params) != 0) put("init failed\n");
    for (k = 0; k < BENCH_N; ++k) {
        int32_t im[2];
        im[0] = bench_in[k][2];
        im[1] = bench_in[k][3];
        t0 = REG(TIM2 + 0x24u);
        mract_fx_paper_c_step(&s, bench_in[k][0], bench_in[k][1], im, bench_in[k][4], &o);
        t1 = REG(TIM2 + 0x24u);
        count(t1 - t0);
        mismatches += o.vel != bench_out[k][0] || o.torque != bench_out[k][1] || o.i_ref[0] != bench_out[k][2] ||
                      o.i_ref[1] != bench_out[k][3] || o.duty[0] != bench_out[k][4] || o.duty[1] != bench_out[k][5] ||
                      o.motor_cmd != bench_out[k][6] || o.e_k != bench_out[k][7] || o.over != bench_out[k][8];
    }
#endif
    /* the cost of the two counter reads alone */
    t0 = REG(TIM2 + 0x24u);
    t1 = REG(TIM2 + 0x24u);
    put_u("overhead ", t1 - t0);
    put_u("max ", worst);
    put_u("mean ", total / BENCH_N);
    put_u("mismatches ", mismatches);
}

void reset(void)
{
    uint32_t *src = &_sidata, *dst = &_sdata;
    while (dst < &_edata) *dst++ = *src++;
    for (dst = &_sbss; dst < &_ebss;) *dst++ = 0;
    REG(TIM2 + 0x28u) = 0;           /* PSC */
    REG(TIM2 + 0x2Cu) = 0xFFFFFFFFu; /* ARR */
    REG(TIM2 + 0x14u) = 1u;          /* EGR: load */
    REG(TIM2 + 0x00u) = 1u;          /* CEN */
    run();
    semihost(0x18, (const void *)0x20026); /* ADP_Stopped_ApplicationExit: QEMU exits 0 */
    for (;;) {
    }
}
