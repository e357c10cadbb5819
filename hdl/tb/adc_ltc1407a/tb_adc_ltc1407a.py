"""adc_ltc1407a against the LTC1407A-1 model: every conversion's codes and the serial timing."""

import cocotb
from cocotb.triggers import ClockCycles, ReadOnly, RisingEdge

from bfm.devices import Ltc1407a
from common import n_random, rng, start


async def convert(dut):
    dut.start.value = 1
    await RisingEdge(dut.clk)
    dut.start.value = 0
    await RisingEdge(dut.done)
    await ReadOnly()
    return int(dut.ch0.value.to_signed()), int(dut.ch1.value.to_signed())


@cocotb.test()
async def random_conversions(dut):
    r = rng("adc")
    volts = [1.65, 1.65]
    dut.start.value = 0
    adc = Ltc1407a(dut.ad_conv, dut.spi_sck, dut.spi_miso, None, lambda: tuple(volts), fixed_gain=-1)
    await start(dut)
    # the full-scale ends, mid scale, then random inputs over and beyond the +-1.25 V span
    cases = [(0.4, 2.9), (2.9, 0.4), (1.65, 1.65), (0.0, 3.3)]
    cases += [(r.uniform(0.2, 3.1), r.uniform(0.2, 3.1)) for _ in range(n_random(10000))]
    for va, vb in cases:
        volts[:] = [va, vb]
        got = await convert(dut)
        _, c0, c1 = adc.samples[-1]
        assert got == (c0, c1), f"V=({va:.4f}, {vb:.4f}): RTL read {got}, ADC sent {(c0, c1)}"
        await ClockCycles(dut.clk, r.randint(1, 4))
    adc.finish()
    assert not adc.errors, "\n".join(adc.errors[:10])
    assert len(adc.samples) == len(cases)
