"""amp_ltc6912 against the LTC6912-1 model: the gains it programs and the SPI timing."""

import cocotb
from cocotb.triggers import ClockCycles, RisingEdge

from bfm.devices import AMP_GAINS, Ltc6912
from common import n_random, rng, start


@cocotb.test()
async def programs_every_gain_pair(dut):
    r = rng("amp")
    dut.start.value = 0
    dut.amp_dout.value = 0
    amp = Ltc6912(dut.amp_cs, dut.spi_sck, dut.spi_mosi, dut.amp_shdn)
    await start(dut)
    pairs = [(a, b) for a in AMP_GAINS for b in AMP_GAINS]
    pairs += [(r.choice(list(AMP_GAINS)), r.choice(list(AMP_GAINS))) for _ in range(n_random(10000))]
    for a, b in pairs:
        dut.gain_a.value, dut.gain_b.value = a, b
        dut.start.value = 1
        await RisingEdge(dut.clk)
        dut.start.value = 0
        await RisingEdge(dut.done)
        await ClockCycles(dut.clk, 2)
        assert amp.gain_code == {"A": a, "B": b}, f"sent A={a} B={b}, amplifier holds {amp.gain_code}"
        assert amp.gain("A") == AMP_GAINS[a]
    assert not amp.errors, "\n".join(amp.errors[:10])
    assert len(amp.words) == len(pairs)
