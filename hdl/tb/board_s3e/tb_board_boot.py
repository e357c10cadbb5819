"""board_s3e starting from random flip-flop values, with no button press.

The equivalent of Verilator's `--x-initial unique --x-assign unique` under Icarus: at time 0,
before the first clock edge, every register and every memory word of every module in the design
(found from the RTL's `reg` declarations, by module, walked through the instance hierarchy) gets a
random value of its width; only the registers the RTL initialises (`reg ... = value`, the
power-on-reset shift register, and the microprogram ROM's `initial` contents, which configuration
loads) keep theirs. BTN_SOUTH stays low throughout. The board must then boot by itself: send its
STATS announcement, take a block, COMMIT it, engage, and answer SAMPLE -> OUTPUT equal to the
integer oracle. MRACT_BOOT_SEED picks the random values. The negative control builds the board
with MRACT_MUTANT_NO_POR (reset from the button only): it then never boots. (MRACT_DEFINES names
the build's defines, so that the registers are read from the RTL as compiled.)
"""

import os
import random
import re

import cocotb
from board_s3e.tb_board_s3e import board_block, kit, recommit_then_track, upload  # (its test is not collected here)
from cocotb.clock import Clock
from cocotb.handle import ArrayObject, HierarchyObject, LogicObject, _LogicArrayObjectBase
from cocotb.triggers import Timer
from common import CLK_NS

from mract.device import frames as F
from mract.fpga import sim

ROM = {"fx_core": {"rom"}}        # contents from `initial` (the bitstream's block RAM INIT)


def preprocess(text, defines):
    """The text the simulator compiles: `ifdef / `else / `endif resolved for `defines` (the
    formal-only registers under `ifdef FORMAL are not in the simulation)."""
    keep, stack = [], []
    for line in text.splitlines():
        m = re.match(r"\s*`(ifdef|ifndef|else|endif)\b\s*(\w*)", line)
        if m:
            kind, name = m.groups()
            if kind in ("ifdef", "ifndef"):
                stack.append((name in defines) == (kind == "ifdef"))
            elif kind == "else":
                stack[-1] = not stack[-1]
            else:
                stack.pop()
            continue
        if all(stack):
            keep.append(line)
    return "\n".join(keep)


def module_regs(defines=()):
    """{module: {reg name: initialised?}} from hdl/rtl/*.v as compiled (function bodies left out)."""
    out = {}
    for path in sim.RTL.glob("*.v"):
        src = re.sub(r"//[^\n]*", "", preprocess(path.read_text(), set(defines)))
        src = re.sub(r"\bfunction\b.*?\bendfunction\b", "", src, flags=re.S)
        for mod in re.finditer(r"\bmodule\s+(\w+)(.*?)\bendmodule\b", src, flags=re.S):
            regs = {}
            body = mod.group(2)
            for m in re.finditer(r"\boutput\s+reg\s+(?:signed\s+)?(?:\[[^\]]+\]\s*)?(\w+)", body):
                regs[m.group(1)] = False
            for m in re.finditer(r"(?<!output)\s\breg\s+(?:signed\s+)?(?:\[[^\]]+\]\s*)?([^;]+);", body):
                for item in m.group(1).split(","):
                    name = re.match(r"\s*(\w+)", item).group(1)
                    regs[name] = regs.get(name, True) and "=" in item   # (every declaration of it)
            out[mod.group(1)] = regs
    return out


def randomize(dut, g):
    """Deposit random values into every register and memory word; returns how many were set."""
    regs = module_regs([d for d in os.environ.get("MRACT_DEFINES", "").split(",") if d])
    n = 0

    def fill(h):
        nonlocal n
        if isinstance(h, ArrayObject):
            for e in h:
                fill(e)
        elif isinstance(h, LogicObject):
            h.value = g.getrandbits(1)
            n += 1
        elif isinstance(h, _LogicArrayObjectBase):    # vectors, packed or not
            h.value = g.getrandbits(len(h))
            n += 1

    seen = set()

    def walk(inst):
        mod = inst._def_name
        seen.add(mod)
        for name, initialised in regs.get(mod, {}).items():
            if initialised or name in ROM.get(mod, ()):
                continue
            n0 = n
            fill(getattr(inst, name))
            assert n > n0, f"{mod}.{name} not randomized"
        for child in inst:
            if isinstance(child, HierarchyObject) and child._def_name in regs:
                walk(child)

    walk(dut)
    cocotb.log.info(f"randomized {n} registers / memory words in {sorted(seen)}")
    return n


@cocotb.test()
async def boots_from_random_flip_flops_without_a_button(dut):
    g = random.Random(int(os.environ.get("MRACT_BOOT_SEED", "1")))
    dut.BTN_SOUTH.value = 0
    dut.AMP_DOUT.value = 0
    dut.RS232_DCE_RXD.value = 1
    dut.SPI_MISO.value = 0
    n = randomize(dut, g)
    assert n > 300, n                 # registers and memory words
    await Timer(1, "ns")
    Clock(dut.CLK_50MHZ, CLK_NS, "ns", impl="gpi").start()
    volts = [1.65, 1.65]
    host, _, _, _ = kit(dut, volts)
    boot = F.parse_stats((await host.reply(F.STATS)).payload)        # the boot announcement
    assert boot == {"ok": 0, "crc": 0, "truncated": 0, "malformed": 0, "replayed": 0, "last_accepted": 0,
                    "chain": None, "state": 0}, boot
    p = board_block()
    await upload(host, p)
    assert await host.send(F.COMMAND, F.command_payload(F.CMD_ENGAGE)) == 0
    first = F.parse_output((await host.send(F.SAMPLE, F.sample_payload(1, [8192, 0]), reply=F.OUTPUT)).payload)
    assert first.tick == 1 and first.state == 1
    await recommit_then_track(dut, host, p, g)
    st = await host.send(F.PING, reply=F.STATS)
    assert st["state"] == 1 and st["chain"] == 0, st
