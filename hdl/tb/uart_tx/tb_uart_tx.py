"""uart_tx against the terminal model: every byte value, back to back, at the bit time it claims."""

import os

import cocotb
from cocotb.triggers import ClockCycles, FallingEdge, RisingEdge, Timer

from bfm.uart import UartTerminal
from common import CLK_NS, rng, start


@cocotb.test()
async def sends_every_byte(dut):
    cpb = int(dut.CLKS_PER_BIT.value)
    dut.start.value = 0
    term = UartTerminal(None, dut.txd, bit_ns=cpb * CLK_NS)
    await start(dut)
    n = int(os.environ.get("MRACT_UART_BYTES", "320"))   # every byte value, then random ones
    r = rng("uart_tx")
    data = (list(range(256)) + [r.randrange(256) for _ in range(max(n - 256, 0))])[:n]
    for b in data:                      # back to back: the next start one clk after busy falls
        await RisingEdge(dut.clk)
        dut.data.value = b
        dut.start.value = 1
        await RisingEdge(dut.clk)
        dut.start.value = 0
        await FallingEdge(dut.busy)
    await Timer(2 * cpb * CLK_NS, "ns")
    assert term.received == data, f"sent {len(data)} bytes, terminal got {len(term.received)}: {term.received[:8]}..."
    assert not term.errors, term.errors[:5]
    await ClockCycles(dut.clk, 2)
