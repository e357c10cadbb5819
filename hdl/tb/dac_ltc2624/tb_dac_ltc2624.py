"""dac_ltc2624 against the LTC2624 model: every written code and the SPI timing."""

import cocotb
from cocotb.triggers import ClockCycles, RisingEdge

from bfm.devices import Ltc2624
from common import n_random, rng, start


@cocotb.test()
async def writes_every_code(dut):
    r = rng("dac")
    dut.start.value = 0
    dut.dac_out.value = 0
    dac = Ltc2624(dut.dac_cs, dut.spi_sck, dut.spi_mosi, dut.dac_clr)
    await start(dut)
    cases = [(0, 0), (0, 4095), (1, 2048), (2, 1), (3, 4094), (15, 0xA5A)]
    cases += [(r.choice([0, 1, 2, 3, 15]), r.randrange(4096)) for _ in range(n_random(10000))]
    for addr, code in cases:
        dut.address.value, dut.code.value = addr, code
        dut.start.value = 1
        await RisingEdge(dut.clk)
        dut.start.value = 0
        await RisingEdge(dut.done)
        await ClockCycles(dut.clk, 1 + r.randrange(3))
        _, cmd, a, c = dac.writes[-1]
        assert (cmd, a, c) == (0b0011, addr, code), f"sent {addr}/{code}, DAC decoded {cmd:04b}/{a}/{c}"
        targets = range(4) if addr == 15 else [addr]
        assert all(dac.codes[k] == code for k in targets)
    assert dac.voltage(0) == dac.codes[0] / 4096 * 3.3
    assert not dac.errors, "\n".join(dac.errors[:10])
    assert len(dac.writes) == len(cases)
