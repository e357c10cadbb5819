"""fx_core bit-exact against the integer oracle (PaperAFx): every golden-vector row, random blocks
and inputs, and the latency of a control update in clks."""

import json
import os

import cocotb
from cocotb.simtime import get_sim_time
from cocotb.triggers import ReadOnly, RisingEdge

from common import CLK_NS, n_random, rng, start
from fxparams import apply, at_fixed_formats, fits_fixed, golden_cases, random_block, random_inputs, write_words
from mract.control import fixed_point as fx

OUTS = ("t_s", "t_hat", "i_cmd", "integ", "d")
LATENCY = 22   # clks per update besides the na + nb ARX products (fx_core's program)


async def init(dut):
    """Pulse `init`, then wait out the history fill (`busy`)."""
    dut.init.value = 1
    await RisingEdge(dut.clk)
    dut.init.value = 0
    await RisingEdge(dut.clk)
    while int(dut.busy.value):
        await RisingEdge(dut.clk)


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
        assert clks == {LATENCY + na + nb}, (na, nb, clks)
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
            assert clks == LATENCY + p.arx_na + p.arx_nb <= 32
            k += 1
