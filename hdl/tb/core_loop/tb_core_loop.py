"""RTL in the loop: fx_core closes the torque loop on the virtual plant, one update per 500 Hz tick.

Run by the `fpga-tracking` experiment with a job file (env MRACT_FPGA_JOB, JSON): the actuator
config, the identified bench models (a pickle written by the experiment: what the rig's
identification measured, never the plant's config), the references and the run length. For each
reference the float `hall-pid` is converted to paper A's integer block exactly as the `c-fixed`
controller does (same ADC model), and the core replaces the integer chain: every tick the plant's
Hall reading becomes an ADC code, cocotb drives it with the reference into the core, waits for
`done` and hands the current command back to the simulator. The simulator runs in a cocotb bridge
thread (`bridge` / `resume`), so the plant and the RTL advance in lock-step; only the core's
update clks are simulated (the 99,980 idle clks of each 2 ms period change no state). The Python
oracle runs beside it on the same inputs and every tick's outputs must agree bit for bit.
"""

import json
import os
import pickle
from pathlib import Path

import cocotb
import numpy as np
from cocotb.task import bridge, resume
from cocotb.triggers import ReadOnly, RisingEdge
from common import start
from fxparams import FIXED_FORMATS, apply, fits_fixed, words, write_words

from mract.fx import oracle as fx

OUTS = ("t_s", "t_hat", "i_cmd")


class RtlChain:
    """The RTL behind the oracle's interface (`step(hall_code, t_ref)`, `reset()`), checked per tick:
    `fx_core` (formats as inputs, FIXED = 0) or the synthesized `ctrl_unit` (FIXED_FORMATS = 1:
    the board build, its block written word by word through fx_regs, whose `status` must be 0)."""

    def __init__(self, dut, params: fx.PaperAParams):
        self.dut, self.params = dut, params
        self.oracle = fx.PaperAFx(params)
        self.ticks = 0
        self.mismatches: list[str] = []
        self.unit = hasattr(dut, "status_valid")

    async def _load_unit(self):
        d = self.dut
        for k, w in enumerate(words(self.params)):
            d.we.value, d.addr.value, d.wdata.value = 1, k, w & 0xFFFFFFFF
            await RisingEdge(d.clk)
        d.we.value = 0
        for _ in range(200):
            await RisingEdge(d.clk)
            if int(d.status_valid.value):
                break
        assert d.status.value.to_signed() == 0, f"ctrl_unit rejects the block: {d.status.value.to_signed()}"

    async def _init(self):
        if self.unit:
            await self._load_unit()
        else:
            apply(self.dut, self.params)
            await write_words(self.dut, self.params)
        self.dut.init.value = 1
        await RisingEdge(self.dut.clk)
        self.dut.init.value = 0
        await RisingEdge(self.dut.clk)
        while int(self.dut.busy.value):  # the core fills its histories
            await RisingEdge(self.dut.clk)

    async def _update(self, code, ref):
        d = self.dut
        if self.unit:                   # a 16-bit code and an s18 reference at the unit's ports
            d.hall_code.value, d.t_ref.value = min(max(code, 0), 65535), fx.sat(ref, 18)
        else:
            d.hall_code.value, d.t_ref.value = code, ref
        d.start.value = 1
        await RisingEdge(d.clk)
        d.start.value = 0
        await RisingEdge(d.done)
        await ReadOnly()
        out = tuple(getattr(d, o).value.to_signed() for o in OUTS)
        await RisingEdge(d.clk)
        return out

    def reset(self):
        self.oracle.reset()
        resume(self._init)()

    def step(self, code: int, ref: int):
        got = resume(self._update)(code, ref)
        want = self.oracle.step(code, ref)
        self.ticks += 1
        if got != want and len(self.mismatches) < 20:
            self.mismatches.append(f"tick {self.ticks}: in {(code, ref)}: RTL {got}, oracle {want}")
        return got


def run_job(dut, job: dict) -> dict:
    """Blocking: runs in the bridge thread; one closed-loop run per reference."""
    from mract import config
    from mract.control.c_fixed import CFixedController
    from mract.control.torque import tracking_metrics
    from mract.sim.loop import simulate
    from mract.sim.signals import parse_reference

    act = config.load(job["config"])
    models = pickle.loads(Path(job["models"]).read_bytes())
    out_dir = Path(job["out"])
    results = {}
    for key, text in job["references"].items():
        ref = parse_reference(text)
        ctrl = CFixedController(models, ref, act.motor.speed_rpm, backend="python", **job.get("options", {}))
        if hasattr(dut, "status_valid") and not fits_fixed(ctrl.params):
            # the synthesized build holds dasa-hall's fraction counts; fx_check would refuse (E_FORMAT) this
            # bench's block, which needs its own synthesis: say so instead of tracking nothing
            wanted = {k: getattr(ctrl.params, k) for k in FIXED_FORMATS}
            return {"skipped": f"this bench's block needs fraction counts {wanted}; the build has {FIXED_FORMATS}"}
        ctrl.fx = RtlChain(dut, ctrl.params)
        ctrl.reset()
        res = simulate(act, job["duration_s"], controller=ctrl)
        m = tracking_metrics(act, res, ref, job["skip_s"])
        np.savez(out_dir / f"rtl{job.get('tag', '')}_{key}.npz", t=res.t_tick, ref=ref(res.t_tick), torque=res.meas[:, 3],
                 i_cmd=res.i_cmd[:, 0])
        results[key] = {**m, "ticks": ctrl.fx.ticks, "mismatches": ctrl.fx.mismatches}
    return results


@cocotb.test()
async def closed_loop(dut):
    job = json.loads(Path(os.environ["MRACT_FPGA_JOB"]).read_text())
    dut.start.value = dut.init.value = 0
    dut.hall_code.value = dut.t_ref.value = 0
    if hasattr(dut, "status_valid"):
        dut.we.value = 0
    await start(dut)
    results = await bridge(run_job)(dut, job)
    Path(job["out"], f"rtl_results{job.get('tag', '')}.json").write_text(json.dumps(results, indent=2))
    if "skipped" in results:
        return
    for key, r in results.items():
        assert not r["mismatches"], f"{key}: RTL and oracle differ:\n" + "\n".join(r["mismatches"])
        assert r["ticks"] > 0
