"""fx_core bit-exact against the integer oracle (PaperAFx): every golden-vector row, random blocks
and inputs, and the latency of a control update in clks."""

import json
import os

import cocotb
from cocotb.simtime import get_sim_time
from cocotb.triggers import ReadOnly, RisingEdge, with_timeout
from common import CLK_NS, LATENCY_MAX, latency_clks, n_random, rng, start
from fxparams import apply, at_fixed_formats, fits_fixed, golden_cases, random_block, random_inputs, write_words

from mract.fx import oracle as fx

OUTS = ("t_s", "t_hat", "i_cmd", "integ", "d")


async def init(dut):
    """Pulse `init`, then wait out the history fill (`busy`)."""
    dut.init.value = 1
    await RisingEdge(dut.clk)
    dut.init.value = 0
    await RisingEdge(dut.clk)
    while int(dut.busy.value):
        await RisingEdge(dut.clk)


def lat(dut, na, nb):
    """latency_clks for this build: II has a WRITE phase too where sat32 can act on its product
    (the formats-as-inputs core, or fixed formats with ki_f < 19; not the board build's)."""
    fixed, ki_f = int(dut.FIXED.value), int(dut.KI_F.value)
    return latency_clks(na, nb) + (1 if fixed == 0 or ki_f - 16 < 3 else 0)


async def update(dut, code, ref):
    """One control update; returns the outputs and the latency: clk edges from the one that
    samples `start` to the one that registers the outputs (and raises `done`)."""
    dut.hall_code.value, dut.t_ref.value = code, ref
    dut.start.value = 1
    await RisingEdge(dut.clk)
    t0 = get_sim_time("ns")
    dut.start.value = 0
    await RisingEdge(dut.done)
    clks = round((get_sim_time("ns") - t0) / CLK_NS)
    await ReadOnly()
    v = tuple(getattr(dut, o).value.to_signed() for o in OUTS)
    await RisingEdge(dut.clk)
    return v, clks


@cocotb.test()
async def golden_vectors(dut):
    dut.start.value = dut.init.value = dut.we.value = 0
    await start(dut)
    fixed = int(dut.FIXED.value) != 0       # the board build: only blocks at its formats apply
    n, latency = 0, {}
    for name, p, rows in golden_cases():
        if fixed and not fits_fixed(p):
            continue
        apply(dut, p)
        await write_words(dut, p)
        await init(dut)
        for (code, ref), want in rows:
            got, clks = await update(dut, code, ref)
            assert got == tuple(want), f"{name} row {n}: RTL {dict(zip(OUTS, got))}, vector {dict(zip(OUTS, want))}"
            latency.setdefault((p.arx_na, p.arx_nb), set()).add(clks)
            n += 1
    assert n > (1000 if fixed else 3000)
    for (na, nb), clks in latency.items():
        assert clks == {lat(dut, na, nb)}, (na, nb, clks)
    out = os.environ.get("MRACT_HDL_LATENCY_JSON")
    if out:
        json.dump({f"na{na}_nb{nb}": min(c) for (na, nb), c in latency.items()}, open(out, "w"))


@cocotb.test()
async def random_blocks(dut):
    g = rng(f"fx_core{int(dut.FIXED.value)}")
    dut.start.value = dut.init.value = dut.we.value = 0
    await start(dut)
    total, k = n_random(10000), 0
    fixed = int(dut.FIXED.value) != 0
    while k < total:
        p = random_block(g)
        if fixed:
            at_fixed_formats(p)
        apply(dut, p)
        await write_words(dut, p)
        await init(dut)
        oracle = fx.PaperAFx(p)
        for _ in range(40):
            code, ref = random_inputs(g, p)
            want = oracle.row(code, ref)
            got, clks = await update(dut, code, ref)
            assert got == want, f"block {p.to_dict()} step {k}: in {(code, ref)}: RTL {got}, oracle {want}"
            assert clks == lat(dut, p.arx_na, p.arx_nb) <= LATENCY_MAX + 1
            k += 1


@cocotb.test()
async def start_during_the_fill(dut):
    """A `start` while init's FILL runs: its inputs are sampled then, the update runs after the
    fill and equals the oracle's first step; the next update runs as usual."""
    g = rng(f"fx_core_fill{int(dut.FIXED.value)}")
    dut.start.value = dut.init.value = dut.we.value = 0
    await start(dut)
    for n in range(12):
        p = random_block(g)
        if int(dut.FIXED.value):
            at_fixed_formats(p)
        apply(dut, p)
        await write_words(dut, p)
        oracle = fx.PaperAFx(p)
        code, ref = random_inputs(g, p)
        dut.init.value = 1
        wait = -1 if n < 2 else g.randint(0, 10)   # -1: start in the clk of init itself
        if wait >= 0:
            await RisingEdge(dut.clk)
            dut.init.value = 0
            for _ in range(wait):
                await RisingEdge(dut.clk)
            if wait:                             # (read at an edge: the clk before it, in FILL)
                assert int(dut.busy.value) == 1
        dut.hall_code.value, dut.t_ref.value = code, ref
        dut.start.value = 1
        await RisingEdge(dut.clk)
        dut.start.value = dut.init.value = 0
        dut.hall_code.value, dut.t_ref.value = random_inputs(g, p)   # not these
        await with_timeout(RisingEdge(dut.done), (13 + LATENCY_MAX) * CLK_NS, "ns")
        await ReadOnly()
        got = tuple(getattr(dut, o).value.to_signed() for o in OUTS)
        assert got == oracle.row(code, ref), f"block {p.to_dict()}: RTL {got}"
        await RisingEdge(dut.clk)
        code, ref = random_inputs(g, p)
        got, clks = await update(dut, code, ref)
        assert got == oracle.row(code, ref) and clks == lat(dut, p.arx_na, p.arx_nb)
