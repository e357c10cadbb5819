"""fx_sat (combinational) against the oracle's sat, at the instance's IW / OW."""

import cocotb
from cocotb.triggers import Timer
from common import n_random, rng

from mract.fx import oracle as fx


@cocotb.test()
async def sat_random(dut):
    iw, ow = int(dut.IW.value), int(dut.OW.value)
    g = rng(f"fx_sat{iw}_{ow}")
    edge = [-(1 << (iw - 1)), -(1 << (ow - 1)) - 1, -(1 << (ow - 1)), -1, 0, 1, (1 << (ow - 1)) - 1, 1 << (ow - 1),
            (1 << (iw - 1)) - 1]
    for k in range(len(edge) + n_random(10000)):
        if k < len(edge):
            x = edge[k]
        else:
            b = g.randint(1, iw)
            x = g.randint(-(1 << (b - 1)), (1 << (b - 1)) - 1)
        dut.x.value = x
        await Timer(1, "ns")
        assert dut.y.value.to_signed() == fx.sat(x, ow), f"sat{ow}({x}): RTL {dut.y.value.to_signed()}"
