"""fx_rshr (combinational) against the oracle's rshr over its whole shift range."""

import cocotb
from cocotb.triggers import Timer
from common import n_random, rng

from mract.fx import oracle as fx


@cocotb.test()
async def rshr_random(dut):
    g = rng("fx_rshr")
    edge = [(x, s) for x in (-(1 << 54), -3, -2, -1, 0, 1, 2, 3, (1 << 54) - 1) for s in (-1, 0, 1, 2, 30)]
    for k, (x, s) in enumerate(edge + [(0, 0)] * n_random(10000)):
        if k >= len(edge):
            s = g.randint(-16, 46)
            bits = g.randint(1, 55 - max(0, -s))       # left shifts stay inside s56
            x = g.randint(-(1 << (bits - 1)), (1 << (bits - 1)) - 1)
        dut.x.value, dut.s.value, dut.half.value, dut.negb.value = x, s, 1, 1
        await Timer(1, "ns")
        assert dut.y.value.to_signed() == fx.rshr(x, s), f"rshr({x}, {s}): RTL {dut.y.value.to_signed()}"


def _floor_or_no_borrow(x: int, s: int, negb: int) -> int:
    """half = 0: floor(x 2^-s); half = 1, negb = 0: floor((x + 2^(s-1)) 2^-s) (s > 0)."""
    return x >> s if not negb else (x + (1 << (s - 1))) >> s


@cocotb.test()
async def rshr_split_modes(dut):
    """The two other modes fx_core uses: floor (half = negb = 0) and round without the borrow."""
    g = rng("fx_rshr_modes")
    for _ in range(n_random(10000)):
        s, half = g.randint(1, 40), g.randint(0, 1)
        x = g.randint(-(1 << 54), (1 << 54) - 1)
        dut.x.value, dut.s.value, dut.half.value, dut.negb.value = x, s, half, 0
        await Timer(1, "ns")
        want = _floor_or_no_borrow(x, s, half)
        assert dut.y.value.to_signed() == want, f"half {half} ({x}, {s}): RTL {dut.y.value.to_signed()}, {want}"


@cocotb.test()
async def rshr_four_stages(dut):
    """BIG > 0: shift by stg[0] + 2 stg[1] + 4 stg[2] + BIG stg[3], in every rounding mode, also
    folded into an adder as floor((t + c) / 2)."""
    g = rng("fx_rshr_four")
    w, big = len(dut.x), int(dut.BIG.value)
    for _ in range(n_random(10000)):
        stg, half, negb = g.randrange(16), g.randint(0, 1), g.randint(0, 1)
        s = (stg & 1) + 2 * (stg >> 1 & 1) + 4 * (stg >> 2 & 1) + big * (stg >> 3)
        x = g.choice([g.randint(-(1 << (w - 1)), (1 << (w - 1)) - 1), g.randint(-(1 << 20), 1 << 20),
                      g.choice([-1, 1]) * (g.randint(0, 1 << 12) << s)])
        x = max(min(x, (1 << (w - 1)) - 1), -(1 << (w - 1)))
        dut.x.value, dut.stg.value, dut.half.value, dut.negb.value = x, stg, half, negb
        await Timer(1, "ns")
        if s == 0 or (half and negb):
            want = fx.rshr(x, s)
        elif not half:
            want = x >> s
        else:
            want = (x + (1 << (s - 1))) >> s
        got = dut.y.value.to_signed()
        fold = (dut.t.value.to_signed() + int(dut.c.value)) >> 1
        assert got == want == fold, f"x {x} stg {stg:04b} half {half} negb {negb}: y {got} t+c {fold}, {want}"
