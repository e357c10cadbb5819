"""uart_rx against the terminal model: every byte value, +-2 % baud error, framing errors."""

import os

import cocotb
from cocotb.triggers import First, ReadOnly, RisingEdge, Timer

from bfm.uart import UartTerminal
from common import CLK_NS, rng, start


async def collect(dut, out):
    while True:
        fired = await First(RisingEdge(dut.valid), RisingEdge(dut.frame_err))
        await ReadOnly()
        out.append(("byte", int(dut.data.value)) if fired.signal is dut.valid else ("frame_err", None))


@cocotb.test()
async def receives_every_byte(dut):
    cpb = int(dut.CLKS_PER_BIT.value)
    bit = cpb * CLK_NS
    term = UartTerminal(dut.rxd, dut.rxd, bit_ns=bit)    # TXD side: ignore what we send ourselves
    await start(dut)
    got = []
    cocotb.start_soon(collect(dut, got))
    n = int(os.environ.get("MRACT_UART_BYTES", "320"))
    r = rng("uart_rx")       # every byte value, then random ones; a tenth each at -2 % / +2 % baud
    m = max(n - 2 * (n // 10), 8)
    data = (list(range(256)) + [r.randrange(256) for _ in range(max(m - 256, 0))])[:m]
    await term.send(bytes(data))
    fast = [r.randrange(256) for _ in range(n // 10)]
    await term.send(bytes(fast), bit_ns=bit * 0.98)
    slow = [r.randrange(256) for _ in range(n // 10)]
    await term.send(bytes(slow), bit_ns=bit * 1.02)
    await term.send(b"\x55", stop_bit=0)
    await Timer(3 * bit, "ns")
    await term.send(b"\xa7")
    await Timer(2 * bit, "ns")
    expect = [("byte", b) for b in data + fast + slow] + [("frame_err", None), ("byte", 0xA7)]
    assert got == expect, f"got {len(got)} events; first differences: " + str(
        [(k, g, e) for k, (g, e) in enumerate(zip(got, expect)) if g != e][:4])
