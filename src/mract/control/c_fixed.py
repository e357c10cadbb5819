"""Software in the loop: the fixed-point chains as simulator controllers (`c-fixed`), run by the host
build of the C library (`mract.fx.clib`) or by the Python oracle (`mract.fx.oracle`).

The controller is the float `hall-pid` (control.torque.HallPID) converted to the integer block of
`docs/fixed-point.md` (`control.to_fixed.paper_a_from_hall_pid`), then run in integers: by default the
host build of the C library, loaded with ctypes, or the Python oracle (backend="python"). It sees
what the firmware sees: the Hall ADC code (the reading's volts turned back into the code of the
firmware's ADC, `adc_bits` over `adc_range_V`) and the reference in Q5.12; its current command
(Q3.14) is scaled to amperes for the amplifier.
"""

from __future__ import annotations

import math

import numpy as np

from mract.control.to_fixed import paper_a_from_hall_pid
from mract.control.torque import HallPID, MractController
from mract.errors import InputError
from mract.fx.clib import MractC, PaperAC, PaperCC, host_vectors
from mract.fx.oracle import I_FRAC, TQ_FRAC, Adc, PaperAFx, to_q
from mract.sim.layout import M_HALL0

BACKENDS = ("c", "python")


def _backend_adc(backend: str, adc_bits, adc_range_V) -> "Adc":
    """Check the backend name of a `c-fixed` controller and build the ADC its Hall input goes through."""
    if backend not in BACKENDS:
        raise InputError("c-fixed backend", backend, "one of " + ", ".join(BACKENDS))
    return Adc(int(adc_bits), float(adc_range_V))


class CFixedPaperA(HallPID):
    """`c-fixed` (chain paper-a): hall-pid's gains and estimator, in fixed point."""

    name = "c-fixed"

    def __init__(self, models, reference, motor_rpm, *, backend: str = "c", adc_bits: int = 12,
                 adc_range_V: float = 5.0, **gains):
        self.adc = _backend_adc(backend, adc_bits, adc_range_V)
        super().__init__(models, reference, motor_rpm, **gains)
        self.params = paper_a_from_hall_pid(self, self.adc)
        self.fx = PaperAFx(self.params) if backend == "python" else PaperAC(self.params)
        self.log: list[tuple[int, int, int, int, int]] = []  # (code, t_ref, t_s, t_hat, i_cmd) per tick

    def reset(self):
        super().reset()
        if hasattr(self, "fx"):
            self.fx.reset()
            self.log.clear()

    def step(self, t, meas):
        code = self.adc.code(meas[M_HALL0])
        r = to_q(self.reference(t), TQ_FRAC, name="torque reference")  # clamped as hall-pid clamps it
        ts, t_hat, i_cmd = self.fx.step(code, r)
        self.log.append((code, r, ts, t_hat, i_cmd))
        return i_cmd * 2.0 ** -I_FRAC, 0.0, self.motor_rpm


class PaperCController:
    """Paper C's chain closing the loop on an antagonistic joint in the simulator.

    Reads the encoder (turned back into counts of the `enc_bits` encoder) and both coil-current
    monitors, runs the integer chain (oracle or C library), and gives the plant the allocated
    current references (the plant's amplifier stands in for the DRV8874 loop whose duty the chain
    computes) and the eq. 15-limited motor speed. `log` keeps every tick's inputs and outputs.
    """

    def __init__(self, gains, velocity_reference, motor_req_rad_s: float, backend: str = "python",
                 energy_reaction: bool = False):
        """energy_reaction: apply the firmware's reaction to `over` (both clutches braking at i_max,
        firmware/targets/app/app.c) on the host too; off, the chain's own allocation is applied (paper C)."""
        from mract.fx.oracle import PaperCFx, paper_c_from_gains

        self.energy_reaction = energy_reaction
        if backend not in BACKENDS:
            raise InputError("paper-c backend", backend, "one of " + ", ".join(BACKENDS))
        self.gains = gains
        self.params = paper_c_from_gains(gains)
        self.fx = PaperCFx(self.params) if backend == "python" else PaperCC(self.params)
        self.vref = velocity_reference
        self.motor_req = motor_req_rad_s
        self.res = 2.0 * math.pi / 2.0 ** gains.enc_bits
        self.log: list[tuple] = []

    def reset(self):
        self.fx.reset()
        self.log.clear()

    def inputs(self, t, meas) -> tuple[int, ...]:
        """The chain's input vector: encoder count, Q15.16 velocity reference, Q3.14 coil currents,
        Q15.16 motor speed request."""
        from mract.fx.oracle import W16
        from mract.sim.layout import M_I0, M_I1, M_Q

        return (int(round(meas[M_Q] / self.res)), to_q(float(self.vref(np.array([t]))[0]), W16, 32),
                to_q(meas[M_I0], I_FRAC, 32), to_q(meas[M_I1], I_FRAC, 32), to_q(self.motor_req, W16, 32))

    def command(self, out) -> tuple[float, float, float]:
        """The plant's command from the chain's outputs: both current references (A) and the eq. 15
        motor command (rpm). With `energy_reaction` (as the firmware's app.c applies them), while
        `over` (E_k > lambda_max) both clutches brake at i_max."""
        from mract.fx.oracle import W16

        brake = self.energy_reaction and out[8]
        i0, i1 = (self.params.i_max, self.params.i_max) if brake else (out[2], out[3])
        return i0 * 2.0 ** -I_FRAC, i1 * 2.0 ** -I_FRAC, out[6] * 2.0 ** -W16 * 60.0 / (2.0 * math.pi)

    def step(self, t, meas):
        ins = self.inputs(t, meas)
        out = self.fx.row(*ins)
        self.log.append((ins, out))
        return self.command(out)


class CFixedMract(MractController):
    """`c-fixed` with chain="mract": mract's controller (its identified maps and tuned gains) in
    fixed point. Inputs: the Hall ADC code and the torque reference in Q15.16."""

    name = "c-fixed"

    def __init__(self, models, reference, motor_rpm, *, backend: str = "c", adc_bits: int = 12,
                 adc_range_V: float = 5.0, **options):
        from mract.control.to_fixed import mract_from_controller
        from mract.fx.oracle import MractFx

        self.adc = _backend_adc(backend, adc_bits, adc_range_V)
        super().__init__(models, reference, motor_rpm, **options)
        self.params = mract_from_controller(self, self.adc)
        self.fx = MractFx(self.params) if backend == "python" else MractC(self.params)
        self.log: list[tuple] = []

    def reset(self):
        super().reset()
        if hasattr(self, "fx"):
            self.fx.reset()
            self.log.clear()

    def step(self, t, meas):
        from mract.fx.oracle import W16

        ins = (self.adc.code(meas[M_HALL0]), to_q(self.ref(t), W16, 32, name="torque reference"))
        out = self.fx.row(*ins)
        self.log.append((ins, out))
        return out[3] * 2.0 ** -I_FRAC, 0.0, self.motor_rpm


CHAINS = {"paper-a": CFixedPaperA, "mract": CFixedMract}


def CFixedController(models, reference, motor_rpm, *, chain: str = "paper-a", **options):
    """`c-fixed`: the fixed-point chain `chain` (paper-a: hall-pid's; mract: mract's) as a controller."""
    if chain not in CHAINS:
        raise InputError("c-fixed chain", chain, "one of " + ", ".join(CHAINS))
    return CHAINS[chain](models, reference, motor_rpm, **options)


# ---------------------------------------------------------------------------------------------
# what the `firmware` experiment reports from this library


def firmware_metrics(duration_s: float = 2.0) -> dict:
    """vectors_matched / vectors_total (the C host build over every checked-in vector file) and
    max_abs_diff_vs_float: on paper A's hall-tracking square reference (dasa-hall), with the C chain
    closing the loop, the largest |T^_fixed - T^_float| over all ticks (N m), the float estimator
    fed the same ADC codes; `estimate_bound_Nm` is the analysis' bound on it (fx_bounds)."""
    from mract import config
    from mract.control.estimators import ArxEstimator
    from mract.fx.bounds import paper_a_bounds
    from mract.sim.loop import simulate
    from mract.sim.signals import PAPER_A_REFERENCES as REFERENCES
    from mract.sim.signals import parse_reference
    from mract.sysid.bench import identify_bench

    per_chain = host_vectors()
    act = config.load("dasa-hall")
    models = identify_bench(act)
    ctrl = CFixedController(models, parse_reference(REFERENCES["square"]), act.motor.speed_rpm, backend="c")
    simulate(act, duration_s, controller=ctrl)
    est = ArxEstimator(models.arx, models.static_hall)
    est.reset(y0=models.static_hall(models.hall_v0_V))
    diff = max(abs(est.from_hall(code * ctrl.adc.lsb_V) - t_hat * 2.0 ** -TQ_FRAC) for code, _, _, t_hat, _ in ctrl.log)
    return {"vectors_matched": sum(m for m, _ in per_chain.values()),
            "vectors_total": sum(t for _, t in per_chain.values()),
            "vectors_by_chain": {k: {"matched": m, "total": t} for k, (m, t) in per_chain.items()},
            "max_abs_diff_vs_float": float(diff),
            "estimate_bound_Nm": float(paper_a_bounds(ctrl, ctrl.params, ctrl.adc)["estimate_bound_Nm"])}


# issue 18 item 7: the lead's dv on large reference steps (mra-150, paper B's bench)
DV_STEPS = {"20->60": (20.0, 60.0), "20->120": (20.0, 120.0), "120->20": (120.0, 20.0)}  # N m


def dv_step_max_diff(act, models, steps: dict | None = None, duration_s: float = 0.3, t_step_s: float = 0.05,
                     backend: str = "c", block=None) -> dict:
    """{step: max over every tick of |i_fixed - i_float|, A} for torque reference steps a -> b (N m).

    The mract chain in fixed point (`c-fixed`, chain="mract", the bench's Hall ADC) closes the loop on
    `act` with the step reference (at `t_step_s`, `duration_s` long: > 100 lead filter time constants);
    the float `MractController` with the same gains is then fed the same ticks (the same Hall ADC codes,
    as volts, and the same reference). The difference is the larger of the feedforward's |i_ff| and
    the command's |i_cmd| on each tick. `block`, if given, maps the converted parameter block to the
    one run (a negative control: the old codes-per-second lead)."""
    from mract.fx.oracle import W16, MractFx
    from mract.sim.layout import N_M
    from mract.sim.loop import simulate
    from mract.sim.signals import parse_reference

    out = {}
    for key, (a, b) in (steps or DV_STEPS).items():
        ref = parse_reference(f"step:amp={b - a},offset={a},t0={t_step_s}")
        ctrl = CFixedMract(models, ref, act.motor.speed_rpm, backend=backend, adc_bits=act.sensors.hall_adc_bits,
                           adc_range_V=act.sensors.hall_adc_range_V)
        if block is not None:
            ctrl.params = block(ctrl, ctrl.params)
            ctrl.fx = MractFx(ctrl.params) if backend == "python" else MractC(ctrl.params)
        simulate(act, duration_s, controller=ctrl)
        t_q = np.array([r for (_, r), _ in ctrl.log]) * 2.0 ** -W16  # the references the chain saw
        n, dt = len(t_q), models.dt
        flt = MractController(models, lambda t: t_q[np.minimum(np.round(np.asarray(t) / dt).astype(int), n - 1)], act.motor.speed_rpm,
                              gains=ctrl.gains)
        meas, worst = np.zeros(N_M), 0.0
        for k, ((code, _), o) in enumerate(ctrl.log):
            meas[M_HALL0] = code * ctrl.adc.lsb_V
            i = flt.step(k * models.dt, meas)[0]
            worst = max(worst, abs(o[2] * 2.0 ** -I_FRAC - flt.i_ff), abs(o[3] * 2.0 ** -I_FRAC - i))
        out[key] = float(worst)
    return out
