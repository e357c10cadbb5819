"""What `mract bench` does with a device (see device/cli.py): upload, run, record."""

from __future__ import annotations

import time
from pathlib import Path

from mract.device import controller_file
from mract.device import frames as F
from mract.device.bench import open_device
from mract.device.fil import block_words
from mract.errors import InputError

OUTPUT_NAMES = {  # each chain's output vector (docs/protocol.md, SAMPLE / OUTPUT)
    "paper-a": ("t_s_q", "t_hat_q", "i_cmd_q", "integ_q", "d_q"),
    "mract": ("v_ref_q", "v_s_q", "i_ff_q", "i_cmd_q", "integ_q", "x_s_q"),
    "paper-c": ("vel_q", "torque_q", "i0_ref_q", "i1_ref_q", "duty0_q", "duty1_q", "motor_cmd_q", "e_k_q", "over",
                "integ_q", "ci0_q", "ci1_q"),
}
# per chain: the virtual plant, the reference (torque in N m; paper-c: joint velocity in rad/s) and
# the fraction bits of COMMAND set-reference's argument
DEFAULTS = {"paper-a": ("dasa-hall", "sine:amp=2,offset=5,freq=1", 12),
            "mract": ("mra-150", "sine:amp=4,offset=20,freq=5", 16),
            "paper-c": ("antagonistic-joint", "square:amp=0.06,offset=0,freq=2", 16)}


def _derived_controller(chain, act, models, ref, tuned: dict | None = None):
    """The chain's integer block converted from its float controller on the virtual plant (with the
    gains of a `mract tune` controller.toml where the chain takes them): paper-a from hall-pid,
    mract from the mract controller (both on the identified bench), paper-c from the compiled
    antagonistic velocity controller (`paper_c_gains`)."""
    from mract.control.c_fixed import CFixedMract, CFixedPaperA
    from mract.control.cli import controller_options
    from mract.fx.oracle import paper_c_from_gains

    if chain == "paper-c":
        return paper_c_from_gains(paper_c_gains(act, ref))
    if chain == "mract":
        return CFixedMract(models, ref, act.motor.speed_rpm, backend="python", adc_bits=16,
                           **controller_options("mract", tuned)).params
    return CFixedPaperA(models, ref, act.motor.speed_rpm, backend="python",
                        **controller_options("hall-pid", tuned)).params


def paper_c_gains(act, vref):
    """Paper C's float chain around the compiled velocity controller, as safe-energy sets it up."""
    return paper_c_setup(act, vref)[1]


def paper_c_setup(act, vref):
    """(the compiled float velocity controller, its paper-C chain gains) on an antagonistic pair,
    with safe-energy's energy bound and clutch current."""
    from mract.control.controllers import antagonistic_velocity
    from mract.control.paper_c_chain import gains_from_velocity
    from mract.control.safety import I_MAX_A, LAMBDA_MAX_J, EnergyLimit

    ctrl = antagonistic_velocity(rate_hz=act.control.rate_Hz, motor_rpm=EnergyLimit(LAMBDA_MAX_J).motor_rpm(act),
                                 reference=vref, i_max_a=I_MAX_A)
    return ctrl, gains_from_velocity(ctrl, act=act, lambda_max_j=LAMBDA_MAX_J)


def _is_block_file(path: Path) -> bool:
    """A controller.toml with integer blocks (`chain = ...`), rather than `mract tune`'s gains."""
    import tomllib

    try:
        return "chain" in tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError):
        return True  # let controller_file.load name the problem


def run_bench(device: str, controller: Path | None, config_ref: str | None, reference: str | None, duration_s: float,
              out: Path, progress=None, chain: str | None = None) -> dict:
    import pandas as pd

    from mract import config
    from mract.sim.signals import parse_reference
    from mract.sysid.bench import identify_bench

    if not (duration_s > 0):
        raise InputError("--duration", duration_s, "a positive number of seconds")
    if chain is not None and chain not in DEFAULTS:
        raise InputError("--chain", chain, "one of " + ", ".join(DEFAULTS))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    words = clutch = None
    if controller is not None and _is_block_file(controller):
        file_chain, words, clutch = controller_file.load(controller)
        if chain is not None and chain != file_chain:
            raise InputError("--chain", chain, f"the chain of {controller} ({file_chain}) or none")
        chain = file_chain
    chain = chain or "paper-a"
    if chain not in DEFAULTS:  # e.g. a coil block: no plant of its own to close
        raise InputError("controller.chain", chain, "one of " + ", ".join(DEFAULTS) + " for mract bench")
    plant, default_ref, _ = DEFAULTS[chain]
    act = config.load(config_ref or plant)
    if chain == "paper-c":
        act = config.as_antagonistic_pair(act)
    ref = parse_reference(reference or default_ref)
    models = None if chain == "paper-c" else identify_bench(act)  # the torque bench, identified from its sensors
    if words is not None:
        (out / "controller.toml").write_text(Path(controller).read_text())
    else:
        from mract.control.cli import load_controller_config

        tuned = None if controller is None else load_controller_config(controller)
        params = _derived_controller(chain, act, models, ref, tuned)
        words = block_words(params)
        source = f"the gains of {controller}" if controller else "the default gains"
        (out / "controller.toml").write_text(controller_file.dumps(
            chain, params, f"c-fixed block derived by `mract bench` from the {config_ref or plant} virtual plant, "
                           f"{source}"))
    with open_device(device) as dev:
        if dev.lockstep():
            frame = _lockstep(dev, chain, act, models, ref, duration_s, words, clutch, progress)
            mode = "lock-step (firmware in the loop on the virtual plant)"
        else:
            frame = _free_running(dev, ref, duration_s, chain, words, clutch, progress)
            mode = "free-running (telemetry stream)"
        stats = dev.stats()
    path = out / "telemetry.parquet"
    pd.DataFrame(frame).to_parquet(path, index=False)
    rejected = sum(stats[k] for k in F.REJECT_KINDS)
    return {"mode": mode, "chain": chain, "ticks": len(next(iter(frame.values()))), "telemetry": str(path),
            "device_frames_ok": stats["ok"], "device_frames_rejected": rejected}


INPUT_NAMES = {"paper-a": ("hall_code", "ref_q"), "mract": ("hall_code", "ref_q"),
               "paper-c": ("q_count", "v_ref_q", "i0_meas_q", "i1_meas_q", "motor_req_q")}


def _lockstep(dev, chain, act, models, ref, duration_s, words, clutch, progress) -> dict:
    """The chain's device controller closing the loop on the virtual plant, one SAMPLE/OUTPUT per
    tick: paper-a and mract on the torque bench (Hall code and torque reference in), paper-c on the
    antagonistic joint (encoder count, velocity reference, coil currents, motor request in)."""
    import numpy as np

    from mract.sim.layout import M_QD_TRUE, M_TORQUE
    from mract.sim.loop import RPM, simulate

    total = int(round(duration_s * act.control.rate_Hz))
    state = lambda: F.STATES[ctrl.records[-1][-len(OUTPUT_NAMES[chain]) - 5]] if ctrl.records else "-"
    report = None if progress is None else (lambda n: progress(n, total, dev.rx.rejected, state()))
    if chain == "paper-c":
        from mract.device.fil import DevicePaperC

        ctrl = DevicePaperC(paper_c_gains(act, ref), ref, act.motor.speed_limit_rpm * RPM, device=dev, words=words,
                            clutch=clutch, progress=report)
    else:
        from mract.device.fil import ON_DEVICE

        ctrl = ON_DEVICE[chain](models, ref, act.motor.speed_rpm, device=dev, words=words, clutch=clutch,
                                progress=report, **({"adc_bits": 16} if chain == "mract" else {}))
    res = simulate(act, duration_s, controller=ctrl)
    dev.command(F.CMD_DISENGAGE)
    n_out = len(OUTPUT_NAMES[chain])
    rec = np.array([r[:1] + r[-n_out - 5:] for r in ctrl.records], dtype=np.int64)  # tick, state .. outputs
    ins = np.array([r[0] for r in ctrl.log] if chain == "paper-c" else [r[1:3] for r in ctrl.records], dtype=np.int64)
    cols = {"tick": rec[:, 0], "t_s": res.t_tick[: len(rec)]}
    cols.update({name: ins[:, j] for j, name in enumerate(INPUT_NAMES[chain])})
    cols.update({"state": rec[:, 1], "fault": rec[:, 2], "duty0": rec[:, 3], "duty1": rec[:, 4], "step_insns": rec[:, 5]})
    cols.update({name: rec[:, 6 + j] for j, name in enumerate(OUTPUT_NAMES[chain])})
    if chain == "paper-c":
        cols["velocity_rad_s"] = res.meas[: len(rec), M_QD_TRUE]
    else:
        cols["torque_meas_Nm"] = res.meas[: len(rec), M_TORQUE]
    return cols


def _free_running(dev, ref, duration_s, chain, words, clutch, progress) -> dict:
    from mract.fx.oracle import to_q

    frac = DEFAULTS[chain][2]

    if words is None:
        raise InputError("--controller", None, "a controller.toml for a free-running device")
    if clutch is not None:
        dev.upload(F.CHAINS["clutch"], clutch)
    dev.upload(F.CHAINS[chain], words)
    dev.command(F.CMD_SET_REF, to_q(float(ref(0.0)), frac, 32))
    dev.command(F.CMD_STREAM, 1)
    dev.command(F.CMD_ENGAGE)
    t0 = time.monotonic()
    total = int(round(duration_s * 1000))
    while (t := time.monotonic() - t0) < duration_s:
        # the reference at 100 Hz; telemetry frames collect while the ACKs are awaited
        dev.command(F.CMD_SET_REF, to_q(float(ref(t)), frac, 32))
        if progress is not None:
            progress(min(len(dev.telemetry_frames), total), total, dev.rx.rejected, "engaged")
        time.sleep(0.01)
    dev.command(F.CMD_DISENGAGE)
    dev.command(F.CMD_STREAM, 0)
    rows = dev.telemetry_frames
    if not rows:
        raise InputError("device", "no telemetry", "a device that streams TELEMETRY")
    return {k: [r[k] for r in rows] for k in rows[0]}
