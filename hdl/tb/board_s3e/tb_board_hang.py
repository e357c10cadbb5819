"""board_s3e under COMMITs at every clock phase of a control update (the hang probe).

A COMMIT re-initializes the core; one that lands while an update runs used to cut it short, its
`done` never came, the tick sequencer waited forever and the protocol handler with it (no OUTPUT,
no STATS). The host here, on the UART, places each COMMIT's init pulse at a chosen clk of an
ADC-driven update: the tick period is exact (TICK_DIV clks) and the delay from a frame's first
bit to the init pulse is a constant number of clks, measured once. The sweep covers every clk
from two before the update's start to two after its done; then MRACT_HANG_N
COMMITs at random phases (tests/hdl runs 24 here; 1,000 run on the board build's controller
alone, tb_ctrl_unit's init_at_random_phases, the cheap path). After each: the COMMIT is ACKed 0, PING answers STATS, every update
finishes (no update waits past the latency bound for its done) and every update equals the
integer oracle, re-initialized at the clk where the core took the init (an update in flight
finishes on the old state). At the end SAMPLE -> OUTPUT answers, lock-step, equal to the oracle.
The number of COMMITs and of hangs is written to MRACT_HANG_OUT (JSON) when set.
"""

import json
import os

import cocotb
from board_s3e.tb_board_s3e import board_block, kit, recommit_then_track, upload  # (its test is not collected here)
from cocotb.clock import Clock
from cocotb.simtime import get_sim_time
from cocotb.triggers import ClockCycles, ReadOnly, RisingEdge, Timer
from common import CLK_NS, LATENCY_MAX, latency_clks, rng

from mract.device import frames as F
from mract.fx import oracle as fx

LATENCY_BOUND = 12 + LATENCY_MAX + 2     # a fill, then the longest update (na = nb = 4: 90 clks) with margin


class Probe:
    """Every update (its start time, inputs, outputs) and every clk at which the core took an init."""

    def __init__(self, dut):
        self.dut = dut
        self.updates = []          # [t_start, hall, t_ref, outputs or None (still running)]
        self.inits = []            # sim times (ns) of the clks where init acted (fx_core `ini`)
        self.pos, self.epoch, self.oracle, self.checked = 0, -1, None, 0
        cocotb.start_soon(self._updates())
        cocotb.start_soon(self._inits())

    async def _updates(self):
        u = self.dut.u_ctrl
        while True:
            await RisingEdge(u.start)
            await ReadOnly()
            row = [get_sim_time("ns"), int(u.hall_code.value), u.t_ref.value.to_signed(), None]
            self.updates.append(row)
            await RisingEdge(u.done)
            await ReadOnly()
            row[3] = tuple(v.value.to_signed() if v.value.is_resolvable else None
                           for v in (u.t_s, u.t_hat, u.i_cmd))

    async def _inits(self):
        core = self.dut.u_ctrl.u_core
        while True:
            await RisingEdge(core.ini)
            await ReadOnly()
            self.inits.append(get_sim_time("ns"))

    def check(self, p, upto_ns):
        """Every update started before upto_ns finished within the bound and equals the oracle,
        re-initialized at each init (an update whose start clk is at or after it runs fresh; one
        in flight finishes on the old state). Updates before the first init (no block) are skipped."""
        while self.pos < len(self.updates) and self.updates[self.pos][0] < upto_ns:
            t0, code, ref, out = self.updates[self.pos]
            assert out is not None, f"update started at {t0} ns never raised done"
            e = sum(1 for ti in self.inits if ti <= t0)
            if e != self.epoch:
                self.oracle, self.epoch = fx.PaperAFx(p), e
            if e > 0:
                want = self.oracle.step(code, ref)
                assert out == want, f"update at {t0} ns: RTL {out}, oracle {want}"
                self.checked += 1
            self.pos += 1


@cocotb.test()
async def commit_at_every_phase(dut):
    cpb = int(dut.CLKS_PER_BIT.value)
    tick_clks = int(dut.TICK_DIV.value)
    g = rng("board-hang")
    Clock(dut.CLK_50MHZ, CLK_NS, "ns", impl="gpi").start()
    dut.BTN_SOUTH.value = 1
    dut.AMP_DOUT.value = 0
    volts = [1.65, 1.65]
    host, amp, adc, dac = kit(dut, volts)
    probe = Probe(dut)
    await ClockCycles(dut.CLK_50MHZ, 8)
    dut.BTN_SOUTH.value = 0
    await host.reply(F.STATS)
    p = board_block()
    await upload(host, p)

    async def commit_at(phase):
        """A COMMIT whose init pulse comes `phase` clks after an update's start; returns the phase
        at which init was asked for (u_ctrl.init) relative to that start."""
        host.seq += 1
        frame = F.encode(F.COMMIT, host.seq, bytes([0]))
        await RisingEdge(dut.CLK_50MHZ)
        now = get_sim_time("ns")
        t_last = max(r[0] for r in probe.updates)
        t_next = t_last + tick_clks * CLK_NS
        t_send = t_next + phase * CLK_NS - delay_ns[0] - frame_ns(frame)   # (escapes lengthen it)
        while t_send < now + CLK_NS:
            t_send += tick_clks * CLK_NS
            t_next += tick_clks * CLK_NS
        await Timer(t_send - now, "ns")
        n_init = len(inits_asked)
        await host.term.send(frame)
        f = await host.reply(F.ACK)
        assert F.parse_ack(f.payload) == (host.seq, F.COMMIT, 0)
        assert len(inits_asked) == n_init + 1
        return round((inits_asked[-1] - t_next) / CLK_NS)

    inits_asked = []

    async def watch_init():
        while True:
            await RisingEdge(dut.u_ctrl.init)
            inits_asked.append(get_sim_time("ns"))
    cocotb.start_soon(watch_init())

    # calibration: the delay from a COMMIT frame's last bit to its init request
    delay_ns = [0]

    def frame_ns(frame):
        return len(frame) * 10 * cpb * CLK_NS
    while not probe.updates:
        await RisingEdge(dut.CLK_50MHZ)
    await RisingEdge(dut.CLK_50MHZ)
    host.seq += 1
    t0 = get_sim_time("ns")
    frame = F.encode(F.COMMIT, host.seq, bytes([0]))
    await host.term.send(frame)
    await host.reply(F.ACK)
    delay_ns[0] = inits_asked[-1] - t0 - frame_ns(frame)     # from the frame's last bit
    assert delay_ns[0] % CLK_NS == 0

    latency = latency_clks(p.arx_na, p.arx_nb)
    phases = list(range(-2, latency + 3))
    n_rand = int(os.environ.get("MRACT_HANG_N", "1000"))
    phases += [g.randint(-tick_clks // 2, tick_clks // 2) if k % 4 == 0 else g.randint(-2, latency + 2)
               for k in range(n_rand)]
    hit = set()
    out_path = os.environ.get("MRACT_HANG_OUT")

    def record(n, hangs):
        if out_path:
            with open(out_path, "w") as fh:
                json.dump({"hang_probe_commits": n, "hangs": hangs, "phases_swept": len(hit)}, fh)

    for k, ph in enumerate(phases):
        volts[0] = g.uniform(0.6, 1.6)
        try:
            got = await commit_at(ph)
            hit.add(got)
            st = await host.send(F.PING, reply=F.STATS)
            assert st["last_accepted"] == host.seq - 1 and st["chain"] == 0, st
            probe.check(p, get_sim_time("ns") - LATENCY_BOUND * CLK_NS)
        except AssertionError:
            record(k + 1, 1)             # the board stopped answering, or an update never ended
            raise
        assert got == ph, f"COMMIT {k}: init asked at phase {got}, wanted {ph}"
    assert set(range(-2, latency + 3)) <= hit
    # every update ends: wait one more tick, then all of them equal the oracle
    await Timer(2 * tick_clks * CLK_NS, "ns")
    probe.check(p, get_sim_time("ns") - LATENCY_BOUND * CLK_NS)
    n_commits = len(phases)
    assert probe.checked > n_commits
    # the board still answers SAMPLE -> OUTPUT, lock-step and exact (a fresh block state first)
    assert await host.send(F.COMMIT, bytes([0])) == 0
    assert await host.send(F.COMMAND, F.command_payload(F.CMD_ENGAGE)) == 0
    first = F.parse_output((await host.send(F.SAMPLE, F.sample_payload(1, [8192, 0]), reply=F.OUTPUT)).payload)
    assert first.tick == 1 and first.state == 1
    await recommit_then_track(dut, host, p, g)
    st = await host.send(F.PING, reply=F.STATS)
    assert st["state"] == 1
    adc.finish()
    for bfm in (amp, adc, dac):
        assert not bfm.errors, bfm.errors[:5]
    record(n_commits, 0)
