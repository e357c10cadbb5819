"""Paper A's parameter block on the RTL's ports and write bus, golden vectors and random blocks for the tests.

Every RTL module of the chain names its parameter ports as the fields of
`mract.fx.oracle.PaperAParams`; list fields are packed, element 0 in the low bits.
"""

from __future__ import annotations

import random

from mract.fpga.sim import ROOT
from mract.fx import oracle as fx
from mract.fx import vectors as vformat

VECTORS = ROOT / "vectors" / "paper-a.txt"
PACKED = {"poly_c": 18, "poly_f": 5, "arx_a": 18, "arx_b": 18}
# the fraction counts the board build synthesizes (fx_core / fx_regs FIXED defaults)
FIXED_FORMATS = {"u_shift": 11, "poly_f": [13, 13, 11, 11, 12], "arx_f": 17, "kp_f": 18, "ki_f": 20, "kd_f": 30}


def at_fixed_formats(p: fx.PaperAParams) -> fx.PaperAParams:
    """The block with the board build's fraction counts."""
    for name, v in FIXED_FORMATS.items():
        setattr(p, name, list(v) if isinstance(v, list) else v)
    return p


def fits_fixed(p: fx.PaperAParams) -> bool:
    return all(getattr(p, k) == v for k, v in FIXED_FORMATS.items())


def pack(values, width: int) -> int:
    out = 0
    for k, v in enumerate(values):
        out |= (int(v) & ((1 << width) - 1)) << (width * k)
    return out


def apply(dut, p: fx.PaperAParams) -> None:
    """Drive every parameter port the DUT has from the block."""
    if hasattr(dut, "code_top"):                     # fx_core: the ADC mask fx_regs derives
        dut.code_top.value = (1 << min(p.adc_bits, 16)) - 1
    for name, value in p.to_dict().items():
        try:
            port = getattr(dut, name)
        except AttributeError:
            continue
        if name in PACKED:
            port.value = pack(value, PACKED[name])
        else:
            width = len(port)
            port.value = int(value) & ((1 << width) - 1)


def words(p: fx.PaperAParams) -> list[int]:
    """The block as the i32 words of mract_fx_paper_a_params, in index order (the PARAM indices)."""
    out = []
    for v in p.to_dict().values():
        out += list(v) if isinstance(v, list) else [v]
    return out


async def write_words(dut, p: fx.PaperAParams) -> None:
    """Write every word of the block through the DUT's we / addr / wdata bus, one per clk."""
    from cocotb.triggers import RisingEdge

    for k, w in enumerate(words(p)):
        dut.we.value, dut.addr.value, dut.wdata.value = 1, k, w & 0xFFFFFFFF
        await RisingEdge(dut.clk)
    dut.we.value = 0


def golden_cases(rejected: bool = False):
    """(name, PaperAParams, rows) of every accepted case in vectors/paper-a.txt; rejected=True:
    (name, PaperAParams, init code) of every case instead."""
    vf = vformat.read(VECTORS)
    if rejected:
        return [(c.name, fx.PaperAParams(**c.params), c.init) for c in vf.cases]
    return [(c.name, fx.PaperAParams(**c.params), c.rows) for c in vf.cases if c.init == 0]


def random_block(rng: random.Random) -> fx.PaperAParams:
    """A valid block drawn uniformly over every field's declared range (docs/fixed-point.md)."""
    bits = rng.randint(1, 16)
    s18 = lambda: rng.randint(-fx.M18 - 1, fx.M18)
    c18 = lambda: rng.randint(-fx.M18, fx.M18)
    na, nb = rng.randint(0, 4), rng.randint(1, 4)
    lo = rng.randint(-fx.M18 - 1, fx.M18 - 1)
    p = fx.PaperAParams(
        adc_bits=bits, code0=rng.randint(0, (1 << bits) - 1), u_gain=rng.randint(0, fx.M18),
        u_shift=rng.randint(0, 40), poly_odd=rng.randint(0, 1), poly_c=[c18() for _ in range(5)],
        poly_f=[rng.randint(0, 30) for _ in range(5)], arx_na=na, arx_nb=nb, arx_nk=rng.randint(0, 2),
        arx_a=[c18() if j < na else 0 for j in range(4)], arx_b=[c18() if j < nb else 0 for j in range(4)],
        arx_f=rng.randint(0, 24), y_init=s18(), u_init=s18(), kp=rng.randint(0, fx.M18), kp_f=rng.randint(0, 30),
        ki=rng.randint(0, fx.M18), ki_f=rng.randint(0, 30), kd=rng.randint(0, fx.M18), kd_f=rng.randint(0, 30),
        ad=rng.randint(0, fx.M18), i_min=lo, i_max=rng.randint(lo + 1, fx.M18))
    assert fx.validate_paper_a(p)[0] == fx.OK
    return p


def random_inputs(rng: random.Random, p: fx.PaperAParams) -> tuple[int, int]:
    """A Hall code (beyond both rails too) and a reference (beyond s18 too)."""
    top = (1 << p.adc_bits) - 1
    code = rng.choice([rng.randint(0, top), rng.randint(-(1 << 17), top + (1 << 17)), 0, top, p.code0])
    ref = rng.choice([rng.randint(-(1 << 17), (1 << 17) - 1), rng.randint(-(1 << 24), 1 << 24)])
    return code, ref
