"""Shared cocotb helpers: the 50 MHz board clock and a synchronous reset."""

from __future__ import annotations

import os
import random

from cocotb.clock import Clock
from cocotb.triggers import ClockCycles, RisingEdge

CLK_NS = 20   # 50 MHz, the Spartan-3E Starter Kit oscillator
def latency_clks(na: int, nb: int) -> int:
    """fx_core's clks from the edge that samples `start` to the one that raises `done`: each operation
    takes its phases (FETCH + MUL where it multiplies, SHIFT where it shifts, EXEC, WRITE where it
    saturates): 67 clks besides the ARX products, 3 each (91 at na = nb = 4)."""
    return 67 + 3 * (na + nb)


LATENCY_MAX = latency_clks(4, 4)


async def start(dut, cycles: int = 4):
    """Start clk and hold rst for a few cycles."""
    Clock(dut.clk, CLK_NS, "ns", impl="gpi").start()
    dut.rst.value = 1
    await ClockCycles(dut.clk, cycles)
    dut.rst.value = 0
    await RisingEdge(dut.clk)


def rng(name: str) -> random.Random:
    """A test's random generator, seeded from MRACT_HDL_SEED (default 1) and its name."""
    return random.Random(f"{os.environ.get('MRACT_HDL_SEED', '1')}:{name}")


def n_random(default: int) -> int:
    """How many randomized cases a test runs (MRACT_HDL_N overrides, e.g. for a quick local run)."""
    return int(os.environ.get("MRACT_HDL_N", default))
