"""board_s3e with the kit's chips and a host on the UART: parameters and commands as bench-protocol
frames, lock-step on the device's replies (first a block COMMIT must reject, then the valid one),
then closed-loop ticks. Checks: the boot STATS; every PARAM / COMMIT / COMMAND is ACKed with the
protocol's status (an index past the block, another chain, a refused engage, a command this
device lacks, writes while engaged); a bad-CRC, a truncated, a replayed and an unknown-type frame
are not acted on and STATS (PING, COMMAND 6) counts each; a rejected block raises fault 4 and
cannot be engaged; every SPI transfer meets the LTC6912-1 / LTC1407A-1 /
LTC2624 timing; each tick's Hall code is the ADC's sample in offset binary; the core's outputs
equal the integer oracle's from COMMIT on; the DAC gets the mapped command once engaged; the
TELEMETRY frames decode with the Python codec and carry the tick's values."""

import struct

import cocotb
from bfm.devices import Ltc1407a, Ltc2624, Ltc6912
from bfm.uart import UartTerminal
from cocotb.clock import Clock
from cocotb.simtime import get_sim_time
from cocotb.triggers import ClockCycles, ReadOnly, RisingEdge, Timer
from common import CLK_NS, rng
from fxparams import golden_cases

from mract.device import frames as F
from mract.fx import oracle as fx


def block_words(p):
    out = []
    for v in p.to_dict().values():
        out += list(v) if isinstance(v, list) else [v]
    return out


class Host:
    """The host side of the bench protocol, lock-step: each frame waits for the device's reply."""

    def __init__(self, term, bit_ns):
        self.term, self.bit_ns = term, bit_ns
        self.seq = 0
        self.dec = F.Decoder()
        self.frames = []           # every device frame, in order
        self._seen = 0

    def poll(self):
        data = bytes(self.term.received[self._seen:])
        self._seen += len(data)
        self.frames += self.dec.feed(data)

    async def reply(self, want_type, timeout_bits=2000):
        """The next device frame of want_type (TELEMETRY frames in between are kept, skipped)."""
        start = len([f for f in self.frames if f.type == want_type])
        for _ in range(timeout_bits // 20):
            self.poll()
            got = [f for f in self.frames if f.type == want_type]
            if len(got) > start:
                return got[start]
            await Timer(int(20 * self.bit_ns), "ns")
        raise AssertionError(f"no {F.TYPE_NAMES.get(want_type, want_type)} from the device")

    async def send(self, ftype, payload=b"", reply=F.ACK):
        self.seq += 1
        await self.term.send(F.encode(ftype, self.seq, payload))
        if reply is None:
            return None
        f = await self.reply(reply)
        if reply == F.ACK:
            seq, typ, status = F.parse_ack(f.payload)
            assert (seq, typ) == (self.seq, ftype), (seq, typ, self.seq, ftype)
            return status
        return F.parse_stats(f.payload) if reply == F.STATS else f


def board_block():
    """A dasa-hall block at the synthesized formats (vectors' closed-loop square), re-pointed to the
    board's 14-bit offset-binary ADC."""
    _, p, _ = next(c for c in golden_cases() if c[0] == "closed-loop-square")
    p.adc_bits, p.code0 = 14, 8192 - 700
    return p


async def upload(host, p) -> None:
    """The block as PARAM frames (ten words a frame), then its COMMIT: each must be ACKed with 0."""
    words = block_words(p)
    for k in range(0, len(words), 10):
        items = [(i, w) for i, w in enumerate(words) if k <= i < k + 10]
        assert await host.send(F.PARAM, F.param_payload(0, items)) == 0
    assert await host.send(F.COMMIT, bytes([0])) == 0


def kit(dut, volts: list[float]):
    """The kit's chips on the board's pins (the ADC reads `volts`) and a host on its UART:
    (host, amp, adc, dac)."""
    cpb = int(dut.CLKS_PER_BIT.value)
    amp = Ltc6912(dut.AMP_CS, dut.SPI_SCK, dut.SPI_MOSI, dut.AMP_SHDN)
    adc = Ltc1407a(dut.AD_CONV, dut.SPI_SCK, dut.SPI_MISO, amp, lambda: tuple(volts))
    dac = Ltc2624(dut.DAC_CS, dut.SPI_SCK, dut.SPI_MOSI, dut.DAC_CLR)
    term = UartTerminal(dut.RS232_DCE_RXD, dut.RS232_DCE_TXD, bit_ns=cpb * CLK_NS)
    return Host(term, cpb * CLK_NS), amp, adc, dac


async def recommit_then_track(dut, host, p, g, n: int = 10) -> None:
    """Once an ADC tick under way has ended: DISENGAGE, COMMIT the block again, ENGAGE; then n random
    SAMPLEs, each OUTPUT equal to a fresh oracle's row (the COMMIT restarted the chain)."""
    await Timer(2 * int(dut.TICK_DIV.value) * CLK_NS, "ns")
    assert await host.send(F.COMMAND, F.command_payload(F.CMD_DISENGAGE)) == 0
    assert await host.send(F.COMMIT, bytes([0])) == 0
    assert await host.send(F.COMMAND, F.command_payload(F.CMD_ENGAGE)) == 0
    oracle = fx.PaperAFx(p)
    for k in range(n):
        code, ref = g.randint(0, (1 << 14) - 1), g.randint(-(1 << 17), (1 << 17) - 1)
        out = F.parse_output((await host.send(F.SAMPLE, F.sample_payload(10 + k, [code, ref]),
                                              reply=F.OUTPUT)).payload)
        assert out.outputs == oracle.row(code, ref), (k, out.outputs, oracle.row(code, ref))


async def core_monitor(dut, log, starts):
    """(hall_code, t_ref, t_s, t_hat, i_cmd) of every control update, read at the core's ports."""
    u = dut.u_ctrl
    while True:
        await RisingEdge(u.start)
        await ReadOnly()
        starts.append(get_sim_time("ns"))
        ins = (int(u.hall_code.value), u.t_ref.value.to_signed())
        await RisingEdge(u.done)
        await ReadOnly()
        # before the first PARAM frames the block (and so the outputs) is undefined: None
        log.append(ins + tuple(v.value.to_signed() if v.value.is_resolvable else None
                               for v in (u.t_s, u.t_hat, u.i_cmd)))


async def commit_monitor(dut, inits):
    """The sim time of each clk where the core took a COMMIT's init (fx_core `ini`: an init that
    comes during an update waits for its done; tb_board_hang.py sweeps that race)."""
    while True:
        await RisingEdge(dut.u_ctrl.u_core.ini)
        await ReadOnly()
        inits.append(get_sim_time("ns"))


@cocotb.test()
async def closed_loop_with_frames(dut):
    shift = int(dut.DAC_SHIFT.value)
    g = rng("board")
    Clock(dut.CLK_50MHZ, CLK_NS, "ns", impl="gpi").start()
    dut.BTN_SOUTH.value = 1
    dut.AMP_DOUT.value = 0
    volts = [1.65, 1.65]
    host, amp, adc, dac = kit(dut, volts)
    log, starts, inits = [], [], []
    cocotb.start_soon(core_monitor(dut, log, starts))
    cocotb.start_soon(commit_monitor(dut, inits))
    await ClockCycles(dut.CLK_50MHZ, 8)
    dut.BTN_SOUTH.value = 0
    assert int(dut.SPI_SS_B.value) == 1 and int(dut.SF_CE0.value) == 1 and int(dut.FPGA_INIT_B.value) == 1
    boot = F.parse_stats((await host.reply(F.STATS)).payload)        # the boot announcement
    assert boot == {"ok": 0, "crc": 0, "truncated": 0, "malformed": 0, "replayed": 0, "last_accepted": 0,
                    "chain": None, "state": 0}, boot

    p = board_block()
    words = block_words(p)
    bad = list(words)
    bad[29] = -1                                       # kp < 0: validate_paper_a's E_RANGE
    for k in range(0, len(words), 10):
        items = [(i, w) for i, w in enumerate(bad) if k <= i < k + 10]
        assert await host.send(F.PARAM, F.param_payload(0, items)) == 0
    assert await host.send(F.PARAM, F.param_payload(0, [(3, 11), (38, 5)])) == 2    # index past the block
    assert await host.send(F.PARAM, F.param_payload(1, [(0, 1)])) == 1              # another chain
    assert await host.send(F.COMMIT, bytes([0])) == 16 - fx.E_RANGE                # 16 + k for error -k
    assert await host.send(F.COMMAND, F.command_payload(F.CMD_ENGAGE)) == 3        # refused: not committed
    assert dut.param_status.value.to_signed() == fx.E_RANGE
    assert int(dut.fault.value) == 4 and int(dut.engaged.value) == 0, "a rejected block must not run"
    assert await host.send(F.PARAM, F.param_payload(0, [(29, words[29])])) == 0
    t_ref = 5 << 12                                    # 5 N m in Q5.12
    assert await host.send(F.COMMIT, bytes([0])) == 0
    for payload in (F.command_payload(F.CMD_SET_REF, t_ref), F.command_payload(F.CMD_STREAM, 3),
                    F.command_payload(F.CMD_ENGAGE)):
        assert await host.send(F.COMMAND, payload) == 0
    assert await host.send(F.COMMAND, F.command_payload(F.CMD_HALT)) == 4          # not on this device
    assert await host.send(F.PARAM, F.param_payload(0, [(29, 1)])) == 3            # engaged: not allowed
    assert await host.send(F.COMMIT, bytes([0])) == 3
    good = host.seq
    # rejected frames are never acted on, only counted: a bad CRC, a truncated body, a replay, an unknown type
    f = bytearray(F.encode(F.COMMAND, host.seq + 1, F.command_payload(F.CMD_DISENGAGE)))
    f[-2] ^= 0x01 if f[-2] ^ 0x01 not in (0x7D, 0x7E) else 0x02
    await host.term.send(bytes(f))
    await host.term.send(F.encode(F.COMMAND, host.seq + 1, F.command_payload(F.CMD_DISENGAGE))[:5] + b"\x7e")
    await host.term.send(F.encode(F.COMMAND, host.seq, F.command_payload(F.CMD_DISENGAGE)))
    head = struct.pack("<BBH", 0, 0x09, host.seq + 1)                     # TYPE 0x09 does not exist
    await host.term.send(bytes((F.FLAG,)) + F.escape(head + struct.pack("<H", F.crc16(head))) + bytes((F.FLAG,)))
    st = await host.send(F.PING, reply=F.STATS)
    assert st == {"ok": good + 1, "crc": 1, "truncated": 1, "malformed": 1, "replayed": 1,
                  "last_accepted": good, "chain": 0, "state": 1}, st
    st = await host.send(F.COMMAND, F.command_payload(F.CMD_STATS), reply=F.STATS)
    assert st["ok"] == good + 2 and st["last_accepted"] == host.seq
    for _ in range(30):                                # ticks with a moving Hall signal
        volts[0] = g.uniform(0.6, 1.6)
        await RisingEdge(dut.u_ctrl.done)
    await Timer(int(dut.TICK_DIV.value) * CLK_NS * 4, "ns")
    adc.finish()

    assert int(dut.fault.value) == 0 and int(dut.engaged.value) == 1
    for bfm in (amp, adc, dac):
        assert not bfm.errors, bfm.errors[:5]
    assert amp.gain_code == {"A": 1, "B": 0}
    # the ADC's samples become the core's Hall codes, tick by tick
    assert len(adc.samples) >= len(log) > 30
    for (_, c0, _), row in zip(adc.samples, log):
        assert row[0] == (c0 + 8192) & 0x3FFF
    # from COMMIT on (init restarts the core's state), every update is the oracle's
    assert len(inits) == 1                             # the first update that starts with or after it
    commits = [next(k for k, t in enumerate(starts) if t >= inits[0])]
    oracle = fx.PaperAFx(p)
    for k in range(commits[0], len(log)):
        want = oracle.step(log[k][0], log[k][1])
        assert log[k][2:] == want, f"update {k}: RTL {log[k][2:]}, oracle {want}"
    assert len(log) - commits[0] > 30
    # one DAC write per update; engaged, it carries the mapped command
    assert len(dac.writes) == len(log)
    for w, r in list(zip(dac.writes, log))[-25:]:
        assert w[2] == 0 and w[3] == min(max(2048 + (r[4] >> shift), 0), 4095), (w, r)
    # telemetry frames
    host.poll()
    tel = [F.parse_telemetry(f.payload) for f in host.frames if f.type == F.TELEMETRY]
    assert host.dec.rejected == 0 and len(tel) >= 5
    assert [f.seq for f in host.frames] == list(range(1, len(host.frames) + 1))
    by_tick = {k + 1: r for k, r in enumerate(log)}
    for t in tel:
        r = by_tick[t["tick"]]
        assert t["state"] == 1 and t["fault"] == 0 and t["hall0"] == r[0] and t["out0"] == r[3], (t, r)


    # hardware in the loop: the first SAMPLE stops the ADC-driven ticks; then a fresh block state
    # (disengage, COMMIT = init, engage) and lock-step SAMPLE -> OUTPUT against a fresh oracle
    assert await host.send(F.SAMPLE, F.sample_payload(7, [8192, 0, 0])) == 2        # 3 inputs: not paper-a's
    out = F.parse_output((await host.send(F.SAMPLE, F.sample_payload(1, [8192, 0]), reply=F.OUTPUT)).payload)
    assert out.tick == 1 and out.state == 1 and len(out.outputs) == 5
    tick_ns = int(dut.TICK_DIV.value) * CLK_NS
    await Timer(tick_ns, "ns")                        # a tick already under way finishes
    n_dac = len(dac.writes)
    await Timer(3 * tick_ns, "ns")
    assert len(dac.writes) == n_dac, "in the loop, only a SAMPLE runs a control step"
    assert await host.send(F.COMMAND, F.command_payload(F.CMD_DISENGAGE)) == 0
    out = F.parse_output((await host.send(F.SAMPLE, F.sample_payload(2, [8192, 0]), reply=F.OUTPUT)).payload)
    assert out.state == 0 and out.outputs == () and out.duty == (0, 0)              # disengaged: no outputs
    assert await host.send(F.COMMIT, bytes([0])) == 0
    assert await host.send(F.COMMAND, F.command_payload(F.CMD_ENGAGE)) == 0
    oracle = fx.PaperAFx(p)
    for k in range(40):
        code = g.choice([g.randint(0, (1 << 14) - 1), g.randint(-(1 << 20), 1 << 20)])
        ref = g.choice([g.randint(-(1 << 17), (1 << 17) - 1), g.randint(-(1 << 24), 1 << 24)])
        f = await host.send(F.SAMPLE, F.sample_payload(100 + k, [code, ref]), reply=F.OUTPUT)
        out = F.parse_output(f.payload)
        want = oracle.row(code, ref)
        assert out.tick == 100 + k and out.state == 1 and out.outputs == want, (k, code, ref, out, want)
        assert out.duty[0] == min(max(2048 + (want[2] >> shift), 0), 4095) - 2048
    assert not dac.errors, dac.errors[:5]
