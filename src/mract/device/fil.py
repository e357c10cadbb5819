"""Firmware in the loop: the simulator's plant closed through a device's compiled controller.

`DeviceController` is `c-fixed` (paper A's chain in fixed point, `control.c_fixed`) whose integer
step runs on a device instead of in the host: every control tick it sends the Hall ADC code and the
Q5.12 reference as one SAMPLE and applies the Q3.14 current command of the device's OUTPUT, so the
device and the simulator run in lock-step. The SAMPLE is paper A's input vector (hall_code, t_ref).
`DeviceMract` does the same for `c-fixed` with chain="mract" (mract's controller: SAMPLE (hall_code,
Q15.16 reference), i_cmd the fourth output); `run_tracking_on_device` picks by `chain`.
`DevicePaperC` runs paper C's chain (`control.c_fixed.PaperCController`) on a device: SAMPLE the
encoder count, velocity reference, both coil currents and the motor request; OUTPUT its 12 outputs.
"""

from __future__ import annotations

import ctypes
import math
from contextlib import contextmanager

from mract.control.c_fixed import CFixedMract, CFixedPaperA, PaperCController
from mract.device import frames as F
from mract.device.bench import DeviceBench, DeviceError
from mract.fx.clib import mract_block
from mract.fx.oracle import I_FRAC, TQ_FRAC, W16, to_q
from mract.sim.layout import M_HALL0

CHAIN = F.CHAINS["paper-a"]
OUT_I_CMD = 2  # index of i_cmd in the paper-a output vector (t_s t_hat i_cmd integ d)
MRACT_I_CMD = 3  # ... and in the mract output vector (v_ref v_s i_ff i_cmd integ x_s)


def block_words(params) -> list[int]:
    """A parameter dataclass as int32 words in field order (arrays and the mract chain's maps
    flattened, `to_dict`): the C struct."""
    words: list[int] = []
    for v in params.to_dict().values():
        words.extend(int(x) for x in v) if isinstance(v, (list, tuple)) else words.append(int(v))
    return words


class _OnDevice:
    """A c-fixed controller (the class after this one in the bases) whose integer chain runs on a
    device (`DeviceBench`, already connected); subclasses say the chain's id, its input vector
    (`sample`), what the log keeps (`record`) and where i_cmd is among the outputs."""

    name = "c-fixed"

    def __init__(self, models, reference, motor_rpm, *, device: DeviceBench, words: list[int] | None = None,
                 clutch: list[int] | None = None, progress=None, before_step=None, **options):
        """words / clutch: parameter blocks to upload instead of the derived one (a controller.toml);
        progress(done_ticks) is called every tick; before_step(tick) before each SAMPLE (the
        `firmware` experiment injects bad frames there)."""
        self.device = device
        self.tick = 0
        self.records: list[tuple] = []  # (tick, code, ref, state, fault, duty0, duty1, insns, *outputs)
        self.progress = progress
        self.before_step = before_step
        self._words, self._clutch = words, clutch
        # the host-side chain is only the oracle's bookkeeping here: the device computes
        super().__init__(models, reference, motor_rpm, **{"backend": "python", **options})

    def reset(self):
        super().reset()
        if not hasattr(self, "params"):  # the base constructor resets before the block exists
            return
        d = self.device
        d.disengage()  # a previous run may have left it engaged or demagnetizing
        if self._clutch is not None:
            d.upload(F.CHAINS["clutch"], self._clutch)
        d.upload(self.chain, self._words if self._words is not None else self.block_words())
        d.command(F.CMD_ENGAGE)
        self.records.clear()

    def step(self, t, meas):
        ins = self.sample(t, meas)
        if self.before_step is not None:
            self.before_step(self.tick)
        out = self.device.step(self.tick, list(ins))
        self.tick += 1
        if out.state != 1 or len(out.outputs) <= self.i_cmd_index:
            raise DeviceError(f"device left the engaged state: {F.STATES[out.state]}, fault {F.FAULTS[out.fault]}")
        self.record(ins, out.outputs)
        self.records.append((self.tick, *ins, out.state, out.fault, *out.duty, out.step_insns, *out.outputs))
        if self.progress is not None:
            self.progress(len(self.records))
        return out.outputs[self.i_cmd_index] * 2.0 ** -I_FRAC, 0.0, self.motor_rpm


class DeviceController(_OnDevice, CFixedPaperA):
    """`c-fixed` (paper A's chain) on a device."""

    chain, i_cmd_index = CHAIN, OUT_I_CMD

    def block_words(self) -> list[int]:
        return block_words(self.params)

    def sample(self, t, meas) -> tuple[int, int]:
        """The chain's input vector this tick (the reference clamped as c-fixed clamps it)."""
        return self.adc.code(meas[M_HALL0]), to_q(self.reference(t), TQ_FRAC, name="torque reference")

    def record(self, ins, outputs):
        self.log.append((*ins, *outputs[:3]))


class DeviceMract(_OnDevice, CFixedMract):
    """`c-fixed` with chain="mract" on a device: mract's controller in fixed point."""

    chain, i_cmd_index = F.CHAINS["mract"], MRACT_I_CMD

    def block_words(self) -> list[int]:
        """The block as the C struct's int32 words (the maps padded to their fixed sizes)."""
        blk = mract_block(self.params)
        return list((ctypes.c_int32 * (ctypes.sizeof(blk) // 4)).from_buffer_copy(blk))

    def sample(self, t, meas) -> tuple[int, int]:
        return self.adc.code(meas[M_HALL0]), to_q(self.ref(t), W16, 32, name="torque reference")

    def record(self, ins, outputs):
        self.log.append((ins, tuple(outputs)))


class DevicePaperC(PaperCController):
    """Paper C's chain on a device (`DeviceBench`, already connected), in lock-step with the plant."""

    def __init__(self, gains, velocity_reference, motor_req_rad_s: float, *, device: DeviceBench,
                 words: list[int] | None = None, clutch: list[int] | None = None, progress=None):
        """words / clutch: blocks to upload instead of the one converted from `gains` (a
        controller.toml); progress(done_ticks) is called every tick."""
        self.device = device
        self.tick = 0
        self.records: list[tuple] = []  # (tick, state, fault, duty0, duty1, insns, *outputs)
        self.applied: list[tuple] = []  # ACTUATORS per tick: (motor Q15.16 rad/s, i0, i1 Q3.14 A, over)
        self._words, self._clutch, self.progress = words, clutch, progress
        super().__init__(gains, velocity_reference, motor_req_rad_s, backend="python")

    def reset(self):
        super().reset()
        d = self.device
        d.disengage()
        if self._clutch is not None:
            d.upload(F.CHAINS["clutch"], self._clutch)
        d.upload(F.CHAINS["paper-c"], self._words if self._words is not None else block_words(self.params))
        d.command(F.CMD_ENGAGE)
        self.records.clear()
        self.applied.clear()

    def step(self, t, meas):
        """One lock-step tick; the plant gets what the firmware applied (its ACTUATORS frame: the
        motor speed set-point and both clutch currents, the energy reaction included), not a host-side
        reading of the chain's outputs."""
        ins = self.inputs(t, meas)
        self.device.actuators = None
        out = self.device.step(self.tick, list(ins))
        self.tick += 1
        if out.state != 1 or len(out.outputs) < 7:
            raise DeviceError(f"device left the engaged state: {F.STATES[out.state]}, fault {F.FAULTS[out.fault]}")
        self.log.append((ins, tuple(out.outputs)))
        self.records.append((self.tick, out.state, out.fault, *out.duty, out.step_insns, *out.outputs))
        a = self.device.actuators
        if a is None or a["tick"] != out.tick:
            raise DeviceError(f"no ACTUATORS frame for tick {out.tick}: the firmware must report what it applies")
        self.applied.append((a["motor_q16"], *a["i_q14"], a["over"]))
        if self.progress is not None:
            self.progress(len(self.records))
        return (a["i_q14"][0] * 2.0 ** -I_FRAC, a["i_q14"][1] * 2.0 ** -I_FRAC,
                a["motor_q16"] * 2.0 ** -16 * 60.0 / (2.0 * math.pi))


ON_DEVICE = {"paper-a": DeviceController, "mract": DeviceMract}


def run_tracking_on_device(act, models, reference, duration_s: float, device: DeviceBench, *,
                           skip_s: float = 0.5, seed: int | None = None, before_step=None, chain: str = "paper-a",
                           **options):
    """`control.torque.run_tracking` for the device's `c-fixed` (chain paper-a or mract):
    (SimResult, metrics); the controller object is in `SimResult.extra["controller"]`."""
    from mract.control.torque import tracking_metrics
    from mract.errors import InputError
    from mract.sim.loop import simulate

    if chain not in ON_DEVICE:
        raise InputError("c-fixed chain on a device", chain, "one of " + ", ".join(ON_DEVICE))
    ctrl = ON_DEVICE[chain](models, reference, act.motor.speed_rpm, device=device, before_step=before_step,
                            **options)
    res = simulate(act, duration_s, controller=ctrl, seed=seed)
    res.extra["controller"] = ctrl
    m = {**tracking_metrics(act, res, reference, skip_s),
         "reference_clamped_fraction": ctrl.reference_clamped_fraction}
    m["instructions_per_step"] = max((rec[7] for rec in ctrl.records), default=0)
    return res, m


@contextmanager
def device_tracking(device: str | None):
    """A `run_tracking`-shaped function for experiments: `c-fixed` runs on `device` (a URL for
    `bench.open_device`, opened once for the whole block), every other controller (and every one
    when device is None) in the simulator as usual."""
    from mract.control.torque import run_tracking

    if device is None:
        yield run_tracking
        return
    from mract.device.bench import open_device

    with open_device(device) as dev:
        def track(act, models, name, reference, duration_s, **kw):
            if name == "c-fixed":
                return run_tracking_on_device(act, models, reference, duration_s, dev, **kw)
            return run_tracking(act, models, name, reference, duration_s, **kw)

        yield track
