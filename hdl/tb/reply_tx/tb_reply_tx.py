"""reply_tx (proto_tx + crc16 + uart_tx): TELEMETRY, ACK and STATS frames decoded by the bench
protocol's Python codec."""

import cocotb
from cocotb.triggers import FallingEdge, ReadOnly, RisingEdge, Timer

from bfm.uart import UartTerminal
from common import CLK_NS, n_random, rng, start
from mract.device import frames


@cocotb.test()
async def frames_decode_with_the_python_codec(dut):
    cpb = int(dut.CLKS_PER_BIT.value)
    g = rng("telemetry")
    dut.send.value = dut.ack.value = dut.stats.value = dut.outp.value = 0
    term = UartTerminal(None, dut.txd, bit_ns=cpb * CLK_NS)
    await start(dut)
    sent = []
    # values that need escaping (0x7E, 0x7D) in every field, then random ones
    special = dict(tick=0x7E7D7E7D, state=0x7E, fault=0x7D, duty0=0x7D7E, duty1=0xFFFF,
                   adc=[0x7E7E, 0x7D7D, 0, 0xFFFF], out0=0x80000000)
    cases = [special] + [dict(tick=g.getrandbits(32), state=g.randrange(4), fault=g.randrange(5),
                              duty0=g.getrandbits(16), duty1=g.getrandbits(16),
                              adc=[g.getrandbits(16) for _ in range(4)], out0=g.getrandbits(32))
                         for _ in range(n_random(40))]
    for c in cases:
        dut.tick.value, dut.state.value, dut.fault.value = c["tick"], c["state"], c["fault"]
        dut.duty0.value, dut.duty1.value, dut.out0.value = c["duty0"], c["duty1"], c["out0"]
        dut.adc.value = sum(v << (16 * k) for k, v in enumerate(c["adc"]))
        dut.send.value = 1
        await RisingEdge(dut.clk)
        dut.send.value = 0
        await RisingEdge(dut.clk)
        await FallingEdge(dut.busy)
        sent.append(c)
    await Timer(3 * cpb * CLK_NS, "ns")
    dec = frames.Decoder()
    got = dec.feed(bytes(term.received))
    assert dec.rejected == 0, dec.__dict__
    assert len(got) == len(sent)
    s16 = lambda v: v - 0x10000 if v & 0x8000 else v
    s32 = lambda v: v - (1 << 32) if v & 0x80000000 else v
    for k, (f, c) in enumerate(zip(got, sent)):
        assert f.type == 0x83 and f.seq == k + 1
        t = frames.parse_telemetry(f.payload)
        want = {"tick": c["tick"], "state": c["state"], "fault": c["fault"], "duty0": s16(c["duty0"]),
                "duty1": s16(c["duty1"]), "hall0": c["adc"][0], "hall1": c["adc"][1], "isense0": c["adc"][2],
                "isense1": c["adc"][3], "out0": s32(c["out0"])}
        assert t == want, (k, t, want)
    assert not term.errors, term.errors[:3]


async def idle(dut):
    """Until `busy` is low at a clk edge (it is combinational: a falling-edge trigger can fire on
    the zero-time glitch between a request's flag and the frame start)."""
    while True:
        await RisingEdge(dut.clk)
        await ReadOnly()
        if not int(dut.busy.value):
            await RisingEdge(dut.clk)
            return


@cocotb.test()
async def acks_and_stats_decode_with_the_python_codec(dut):
    """ACK and STATS requests, some while a frame is going out (they wait), in sequence order."""
    cpb = int(dut.CLKS_PER_BIT.value)
    g = rng("replies")
    dut.send.value = dut.ack.value = dut.stats.value = dut.outp.value = 0
    term = UartTerminal(None, dut.txd, bit_ns=cpb * CLK_NS)
    await start(dut)
    want = []
    for _ in range(n_random(60)):
        if g.random() < 0.5:
            a = (g.getrandbits(16), g.choice([0x01, 0x02, 0x03, 0x04, 0x7E]), g.choice([0, 1, 2, 3, 4, 14, 0x7D]))
            dut.ack_seq.value, dut.ack_type.value, dut.ack_status.value = a
            dut.ack.value = 1
            want.append(("ack", a))
        else:
            vals = [g.getrandbits(32) for _ in range(5)] + [g.getrandbits(16), g.choice([0, 255]), g.randrange(4)]
            packed = sum(v << (32 * k) for k, v in enumerate(vals[:5])) | vals[5] << 160 | vals[6] << 176 | vals[7] << 184
            dut.stats_fields.value = packed
            dut.stats.value = 1
            want.append(("stats", vals))
        await RisingEdge(dut.clk)
        dut.ack.value = dut.stats.value = 0
        await idle(dut)
    await Timer(3 * cpb * CLK_NS, "ns")
    dec = frames.Decoder()
    got = dec.feed(bytes(term.received))
    assert dec.rejected == 0 and len(got) == len(want)
    for k, (f, (kind, v)) in enumerate(zip(got, want)):
        assert f.seq == k + 1
        if kind == "ack":
            assert f.type == frames.ACK and frames.parse_ack(f.payload) == v
        else:
            st = frames.parse_stats(f.payload)
            assert f.type == frames.STATS and [st[n] for n in ("ok", "crc", "truncated", "malformed", "replayed",
                                                                "last_accepted")] == v[:6]
            assert st["chain"] == (None if v[6] == 255 else v[6]) and st["state"] == v[7]
    assert not term.errors, term.errors[:3]
