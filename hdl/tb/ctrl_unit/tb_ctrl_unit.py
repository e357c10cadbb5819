"""ctrl_unit: the parameter block written word by word through fx_regs, then the core, bit-exact
against the vectors / oracle. With FIXED_FORMATS = 1 only blocks with the synthesized fraction
counts apply: the closed-loop dasa-hall cases and random mantissas at those formats."""

import cocotb
from cocotb.triggers import ReadOnly, RisingEdge
from common import LATENCY_MAX, latency_clks, n_random, rng, start
from fxparams import at_fixed_formats, fits_fixed, golden_cases, random_block, random_inputs, words

from mract.fx import oracle as fx


async def settle(dut):
    """Wait until `status` covers every word written (fx_regs' scanner: 39 clks, 103 after reset)."""
    for _ in range(200):
        await RisingEdge(dut.clk)
        if int(dut.status_valid.value):
            return
    raise AssertionError("status_valid never rose")


async def load(dut, p):
    await settle(dut)                    # after reset the flags are cleared first
    for k, w in enumerate(words(p)):
        dut.we.value, dut.addr.value, dut.wdata.value = 1, k, w & 0xFFFFFFFF
        await RisingEdge(dut.clk)
    dut.we.value = 0
    dut.init.value = 1
    await RisingEdge(dut.clk)
    dut.init.value = 0
    await RisingEdge(dut.clk)
    while int(dut.busy.value):           # the core fills its histories
        await RisingEdge(dut.clk)


async def update(dut, code, ref):
    dut.hall_code.value = min(max(code, 0), 65535)       # the core clamps to the ADC range again
    dut.t_ref.value = fx.sat(ref, 18)                     # the core saturates the reference to s18
    dut.start.value = 1
    await RisingEdge(dut.clk)
    dut.start.value = 0
    await RisingEdge(dut.done)
    await ReadOnly()
    v = (dut.t_s.value.to_signed(), dut.t_hat.value.to_signed(), dut.i_cmd.value.to_signed())
    await RisingEdge(dut.clk)
    return v


@cocotb.test()
async def golden_vectors_through_the_register_bus(dut):
    fixed = int(dut.FIXED_FORMATS.value) != 0
    dut.we.value = dut.start.value = dut.init.value = 0
    await start(dut)
    n = 0
    for name, p, rows in golden_cases():
        if fixed and not fits_fixed(p):
            continue
        await load(dut, p)
        for (code, ref), want in rows:
            got = await update(dut, code, ref)
            assert got == tuple(want[:3]), f"{name} row {n}: RTL {got}, vector {want[:3]}"
            n += 1
    assert n >= (1000 if fixed else 3000), n


@cocotb.test()
async def validation_codes_of_every_vector_block(dut):
    """`status` after writing a block = the vectors' init code (validate_paper_a); with fixed
    formats a block at other fraction counts is a format error (-5)."""
    fixed = int(dut.FIXED_FORMATS.value) != 0
    dut.we.value = dut.start.value = dut.init.value = 0
    await start(dut)
    await settle(dut)
    assert dut.status.value.to_signed() == fx.E_RANGE          # nothing written since reset
    for name, p, code in golden_cases(rejected=True):
        await load(dut, p)
        await settle(dut)
        want = code
        if fixed and code == fx.OK and not fits_fixed(p):
            want = fx.E_FORMAT
        assert dut.status.value.to_signed() == want, f"{name}: RTL status {dut.status.value.to_signed()}, vector {want}"
    g = rng(f"status{int(fixed)}")
    for k in range(n_random(300)):                 # single-field corruptions of a valid block
        p = random_block(g)
        if fixed:
            at_fixed_formats(p)
        w = words(p)
        i = g.randrange(len(w))
        w[i] = g.choice([g.randint(-(1 << 31), (1 << 31) - 1), w[i] + g.choice([-1, 1]) * g.randint(1, 40)])
        q = _block_of(w)
        want, _ = fx.validate_paper_a(q)
        if fixed and want == fx.OK and not fits_fixed(q):
            want = fx.E_FORMAT
        await load(dut, q)
        await settle(dut)
        assert dut.status.value.to_signed() == want, f"word {i} = {w[i]}: RTL {dut.status.value.to_signed()}, oracle {want}"


def _block_of(w):
    """PaperAParams from the i32 words (index order)."""
    names = list(fx.PaperAParams.__dataclass_fields__)
    sizes = {"poly_c": 5, "poly_f": 5, "arx_a": 4, "arx_b": 4}
    vals, k = {}, 0
    for n in names:
        m = sizes.get(n, 1)
        vals[n] = list(w[k:k + m]) if n in sizes else w[k]
        k += m
    return fx.PaperAParams(**vals)


async def run_block(dut, g, p, steps):
    """Load the block, then `steps` random inputs, each equal to the oracle's step."""
    await load(dut, p)
    oracle = fx.PaperAFx(p)
    for k in range(steps):
        code, ref = random_inputs(g, p)
        want = oracle.step(code, ref)
        got = await update(dut, code, ref)
        assert got == want, f"block {p.to_dict()} step {k}: in {(code, ref)}: RTL {got}, oracle {want}"


@cocotb.test()
async def random_blocks_at_the_built_formats(dut):
    fixed = int(dut.FIXED_FORMATS.value) != 0
    g = rng(f"ctrl_unit{int(fixed)}")
    dut.we.value = dut.start.value = dut.init.value = 0
    await start(dut)
    k = 0
    while k < n_random(2000):
        p = random_block(g)
        if fixed:
            at_fixed_formats(p)
        await run_block(dut, g, p, 50)
        k += 50


@cocotb.test()
async def arx_sums_at_the_extremes(dut):
    """ARX sums up to 8 (2^17 - 1)^2 ~ 2^37 of either sign (the fixed build's shifter is 36 bits wide
    and saturates T^ from the sum's own sign beyond that), with the PID at its extremes too."""
    fixed = int(dut.FIXED_FORMATS.value) != 0
    g = rng(f"ctrl_unit_extremes{int(fixed)}")
    dut.we.value = dut.start.value = dut.init.value = 0
    await start(dut)
    for sign in (1, -1, 1, -1):
        p = random_block(g)
        if fixed:
            at_fixed_formats(p)
        m = fx.M18
        p.arx_na, p.arx_nb, p.arx_nk = 4, 4, 0
        p.arx_b, p.arx_a = [sign * m] * 4, [-sign * m] * 4
        p.u_init, p.y_init = m, m
        p.poly_c = [sign * m] * 5
        p.kp, p.ki, p.kd, p.ad = m, m, m, m
        assert fx.validate_paper_a(p)[0] == fx.OK
        await run_block(dut, g, p, 30)


@cocotb.test()
async def init_at_random_phases(dut):
    """The hang probe on the board build's controller (the cheap path of tests/hdl/test_board.py's
    COMMIT sweep): MRACT_HANG_N (default 1,000) `init` pulses, each at a random clk from 3 before
    an update's start to 3 after its done. Every update raises `done` within the bound; one whose
    start comes with or after the init runs on the fresh state, one already running finishes on the
    old state (the init waits for its done); the next update (the lock-step SAMPLE -> OUTPUT the
    board would run) equals the fresh oracle's step."""
    import os

    from cocotb.triggers import with_timeout

    from common import CLK_NS

    g = rng("ctrl_unit_init_phases")
    dut.we.value = dut.start.value = dut.init.value = 0
    await start(dut)
    n = int(os.environ.get("MRACT_HANG_N", "1000"))
    bound = 12 + LATENCY_MAX + 3          # a fill, the longest update, margin
    k = 0
    while k < n:
        p = random_block(g)
        at_fixed_formats(p)
        await load(dut, p)
        old = fx.PaperAFx(p)
        lat = latency_clks(p.arx_na, p.arx_nb)
        for _ in range(min(100, n - k)):
            ph = g.randint(-3, lat + 3)
            code, ref = random_inputs(g, p)
            new = fx.PaperAFx(p)
            if ph < 0:                    # init first: the start comes during the fill
                dut.init.value = 1
                for _ in range(-ph):
                    await RisingEdge(dut.clk)
                    dut.init.value = 0
            dut.hall_code.value, dut.t_ref.value = min(max(code, 0), 65535), fx.sat(ref, 18)
            dut.start.value = 1
            if ph == 0:
                dut.init.value = 1
            await RisingEdge(dut.clk)
            dut.start.value = dut.init.value = 0
            if ph > 0:                    # init while the update runs (or just after its done)
                for _ in range(ph - 1):
                    await RisingEdge(dut.clk)
                dut.init.value = 1
                await RisingEdge(dut.clk)
                dut.init.value = 0
            if ph <= lat - 1:             # done is still to come
                await with_timeout(RisingEdge(dut.done), bound * CLK_NS, "ns")
            await ReadOnly()
            got = (dut.t_s.value.to_signed(), dut.t_hat.value.to_signed(), dut.i_cmd.value.to_signed())
            want = (new if ph <= 0 else old).step(code, ref)
            assert got == want, f"init at phase {ph} of {lat}: RTL {got}, oracle {want}"
            await RisingEdge(dut.clk)
            code, ref = random_inputs(g, p)
            got = await with_timeout(update(dut, code, ref), bound * CLK_NS, "ns")
            assert got == new.step(code, ref), f"the update after an init at phase {ph}: RTL {got}"
            old = new
            k += 1
