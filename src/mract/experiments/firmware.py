"""`firmware`: the controller you simulate is the controller you flash.

1. Builds the STM32F407 firmware and its QEMU twin (`firmware/targets`, arm-none-eabi-gcc -O2,
   Cortex-M4F hard float) and reads `arm-none-eabi-size`: flash = text + data, RAM = data + bss
   (the 2 KiB stack is reserved in bss). Targets: flash <= 32 KiB, RAM <= 8 KiB.
2. Fuzzes the protocol receiver with libFuzzer (clang, ASan + UBSan) for `fuzz_s` seconds
   (`fuzz_execs`), and the whole application on the host for half as long (`fuzz_app_execs`).
   `fuzz_s` = 0 (the quick mode) builds and runs no fuzzer: the three metrics are then None.
3. `vectors_matched` / `vectors_total`, `max_abs_diff_vs_float` (paper A's torque estimate, fixed vs
   float, N m) and `estimate_bound_Nm` (its analytic bound) come from the C library's host build
   (`control.c_fixed.firmware_metrics`). Then the QEMU firmware (netduinoplus2, `-icount shift=0`)
   runs every golden vector file (`vectors_qemu`: each init and each step row, bit for bit;
   `max_vector_steps` caps the rows per case, for a quick check).
4. Closes paper A's tracking references through the QEMU firmware (firmware in the loop), `c-fixed`
   on the device beside the float `hall-pid`; on the first reference it injects corrupt, truncated,
   replayed and malformed frames between the samples. `frames_rejected` is what the device counted;
   the device's outputs over that run must equal the Python oracle replayed on the same samples (an
   injected frame that had been acted on would change them, or disengage the clutch).
   `instructions_per_step` is the largest count of one chain step seen anywhere: every vector row run
   and the closed loop; `instructions_per_step_closed_loop` the largest in closed loop only (these runs
   and the chains' closed-loop vector cases);
   `closed_loop_diff_vs_float` the largest closed-loop differences from the float hall-pid run (same
   plant, reference and noise): measured torque (N m) and current command (A).
7. `properties_proved`: the z3 bit-vector proofs of `mract.fx.proofs` (output bounds of the chains
   for every input, state and valid block) that hold. `dv_step_max_diff_A`: the mract chain (C host
   build) closing mra-150's loop on 20 -> 60, 20 -> 120 and 120 -> 20 N m steps, the largest
   |i_fixed - i_float| (i_ff and i_cmd, A) over every tick against the float controller fed the same
   Hall codes (`control.c_fixed.dv_step_max_diff`; target <= 0.05 A, `dv_step_target_A`).
6. Fault injection (`experiments/firmware_faults.py`): over-current, Hall out of range and stuck, an
   encoder jump, lost SAMPLE frames, a driver fault and a HardFault in QEMU, a hung ADC on the host's
   register-layer test: `fault_reactions` (per fault: `safe_state`, `ticks_to_safe_state`, the fault
   latched, where), `faults_missed` (not safe, or more than 2 ticks) and the negative control.
5. The other two chains close their loops the same way, float, SIL (the C host build, `c-fixed`) and
   QEMU, for `duration_s` each (`fil_chains`): the mract chain on the same torque bench (its 16-bit
   Hall ADC, `MRACT_REFERENCE`; RMSE against the torque sensor) and paper C's chain on the
   antagonistic joint (safe-energy's setup, `PAPER_C_REFERENCE`; velocity RMSE against the
   reference). `sil_equals_qemu`: the device's integer outputs equal the host build's on every tick.
"""

from __future__ import annotations

import re
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np

from mract import config
from mract.device import frames as F
from mract.errors import InputError
from mract.experiments.registry import register
from mract.report import figures
from mract.report.metrics import write_metrics
from mract.sim.signals import PAPER_A_REFERENCES as REFERENCES

ROOT = Path(__file__).resolve().parents[3]
TARGETS = ROOT / "firmware" / "targets"
FUZZ = ROOT / "firmware" / "fuzz"
VECTORS = ROOT / "vectors"
FLASH_TARGET, RAM_TARGET = 32 * 1024, 8 * 1024
INSN_TARGETS = {"paper-a": 500, "mract": 1500}
DV_STEP_TARGET_A = 0.05  # issue 18 item 7: |i_fixed - i_float| on every tick of the three steps
CHAIN_NAMES = ("paper-a", "mract", "paper-c")
SKIP_S = 0.5
MRACT_REFERENCE = "sine:amp=1,offset=4,freq=2"  # within dasa-hall's identified range
PAPER_C_REFERENCE = "square:amp=0.06,offset=0,freq=2"  # rad/s


def _need(tool: str) -> str:
    path = shutil.which(tool)
    if path is None:
        raise InputError("firmware toolchain", tool, f"{tool} on PATH (scripts/install-system-deps.sh installs it)")
    return path


def _make(directory: Path, build: Path, *targets: str) -> str:
    _need("make")
    res = subprocess.run(["make", "-s", "-C", str(directory), f"BUILD={build}", *targets],
                         capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"make -C {directory} {' '.join(targets)} failed:\n{res.stdout[-3000:]}{res.stderr[-3000:]}")
    return res.stdout


def build_targets(build: Path) -> dict[str, Path]:
    """Both ARM images (stm32f4.elf, qemu.elf) in `build`."""
    _need("arm-none-eabi-gcc")
    _make(TARGETS, build, "stm32f4", "qemu")
    return {"stm32f4": build / "stm32f4.elf", "qemu": build / "qemu.elf"}


def elf_size(elf: Path) -> dict[str, int]:
    """arm-none-eabi-size (Berkeley): text, data, bss; flash = text + data, ram = data + bss."""
    res = subprocess.run([_need("arm-none-eabi-size"), str(elf)], capture_output=True, text=True, check=True)
    text, data, bss = (int(x) for x in res.stdout.splitlines()[1].split()[:3])
    return {"text": text, "data": data, "bss": bss, "flash_bytes": text + data, "ram_bytes": data + bss}


def _run_fuzzer(exe: Path, seconds: int, corpus: Path) -> int:
    res = subprocess.run([str(exe), f"-max_total_time={seconds}", "-seed=1", "-print_final_stats=1", str(corpus)],
                         capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"{exe.name} failed (exit {res.returncode}):\n{res.stderr[-3000:]}")
    m = re.search(r"stat::number_of_executed_units:\s*(\d+)", res.stderr)
    if m is None:
        raise RuntimeError(f"no libFuzzer statistics in its output:\n{res.stderr[-2000:]}")
    return int(m.group(1))


def fuzz(build: Path, seconds: float, corpus: Path) -> dict:
    """Build the libFuzzer harnesses; run the protocol receiver's for `seconds` on a corpus seeded
    with the frame vectors, and the whole application's (well-formed frames of every kind into
    dispatch, the library's chains behind it) for half as long. Returns {execs, app_execs, seconds}.
    A crash, a sanitizer report or a broken invariant raises."""
    from mract.device import vectors as frame_vectors

    _make(FUZZ, build, "all")
    seeds = corpus / "parser"
    seeds.mkdir(parents=True, exist_ok=True)
    for i, (_, _, wire) in enumerate(frame_vectors._cases()):
        (seeds / f"vector-{i:02d}").write_bytes(bytes((1,)) + wire)  # first byte odd: replay check on
    (corpus / "app").mkdir(parents=True, exist_ok=True)
    for chain, data in app_seeds().items():
        (corpus / "app" / f"seed-{chain}").write_bytes(data)
    s = max(1, int(round(seconds)))
    return {"execs": _run_fuzzer(build / "fuzz_parser", s, seeds),
            "app_execs": _run_fuzzer(build / "fuzz_app", max(1, s // 2), corpus / "app"), "seconds": s}


def app_seeds(rows: int = 20) -> dict[str, bytes]:
    """fuzz_app inputs that reach an engaged chain: per chain, its first golden-vector case's block as
    PARAM frames, COMMIT, ENGAGE, then `rows` SAMPLEs of that case's inputs (fuzz_app.c's layout:
    [type selector, length, payload], selectors PARAM 0, COMMIT 1, COMMAND 2, SAMPLE 3)."""
    from mract.fx.vectors import read

    def item(sel: int, payload: bytes) -> bytes:
        return bytes((sel, len(payload))) + payload

    out = {}
    for name in ("paper-a", "mract", "paper-c", "coil"):
        vf = read(VECTORS / f"{name}.txt")
        case = next(c for c in vf.cases if c.init == 0 and c.rows)
        words: list[int] = []
        for v in case.params.values():
            words.extend(v if isinstance(v, (list, tuple)) else [v])
        chain = F.CHAINS[name]
        data = b""
        for k in range(0, len(words), 10):
            part = words[k:k + 10]
            data += item(0, bytes((chain, len(part))) + b"".join(struct.pack("<Hi", k + j, int(w))
                                                                   for j, w in enumerate(part)))
        data += item(1, bytes((chain,))) + item(2, F.command_payload(F.CMD_ENGAGE))
        for t, (ins, _) in enumerate(case.rows[:rows]):
            data += item(3, F.sample_payload(t, list(ins)))
        out[name] = data
    return out


class Injector:
    """Bad frames between the samples of a firmware-in-the-loop run, every `every` ticks, cycling
    through the four rejection kinds (two kinds of replay). Counts what it sent, by kind."""

    KINDS = ("crc", "truncated", "replayed-command", "replayed-sample", "malformed")

    def __init__(self, dev, every: int = 25):
        self.dev = dev
        self.every = every
        self.sent = {"crc": 0, "truncated": 0, "replayed": 0, "malformed": 0}
        self.n = 0

    @staticmethod
    def _wire(body: bytes) -> bytes:
        return bytes((F.FLAG,)) + F.escape(body) + bytes((F.FLAG,))

    def __call__(self, tick: int) -> None:
        if tick % self.every != self.every // 2:
            return
        kind = self.KINDS[self.n % len(self.KINDS)]
        self.n += 1
        dev, nxt = self.dev, (self.dev.seq + 1) & 0xFFFF
        disengage = F.command_payload(F.CMD_DISENGAGE)
        head = struct.pack("<BBH", len(disengage), F.COMMAND, nxt) + disengage
        crc = struct.pack("<H", F.crc16(head))
        if kind == "crc":  # a flipped bit in the command byte, the CRC of the original
            bad = bytearray(head)
            bad[4] ^= 0x04
            dev.send_raw(self._wire(bytes(bad) + crc))
        elif kind == "truncated":  # the last three bytes lost
            dev.send_raw(self._wire((head + crc)[:-3]))
        elif kind == "replayed-command":  # a fresh-looking frame with the last sequence number used
            dev.send_raw(F.encode(F.COMMAND, dev.seq, disengage))
        elif kind == "replayed-sample":  # an old sample with other readings
            dev.send_raw(F.encode(F.SAMPLE, (dev.seq - 3) & 0xFFFF, F.sample_payload(tick, [4095, 0, 0, 0, 0, 0, 0])))
        else:  # valid CRC, unknown type
            body = struct.pack("<BBH", 0, 0x42, nxt)
            dev.send_raw(self._wire(body + struct.pack("<H", F.crc16(body))))
        self.sent["replayed" if kind.startswith("replayed") else kind] += 1


def _insns_per_step(chains: dict, fil: list[int], fil_chains: dict) -> dict:
    """Per chain, the largest step count in closed loop: its closed-loop golden-vector cases (recorded
    on the virtual bench) and its firmware-in-the-loop runs; None for a chain the firmware does not
    have yet."""
    out = {}
    for c in CHAIN_NAMES:
        closed = [n for name, n in chains.get(c, {}).get("step_insns", {}).items() if name.startswith("closed-loop")]
        closed += fil if c == "paper-a" else [fil_chains[c]["instructions_per_step"]] if c in fil_chains else []
        out[c] = max(closed) if closed else None
    return out


def _mract_fil(act, models, dev, duration_s: float) -> dict:
    """The mract chain closing the torque bench: float `mract`, SIL and QEMU (module docstring, 5)."""
    from mract.control.torque import run_tracking
    from mract.device.fil import run_tracking_on_device
    from mract.sim.signals import parse_reference

    ref = parse_reference(MRACT_REFERENCE)
    flt = run_tracking(act, models, "mract", ref, duration_s, skip_s=SKIP_S)[1]
    res_s, sil = run_tracking(act, models, "c-fixed", ref, duration_s, skip_s=SKIP_S, chain="mract", adc_bits=16)
    res_q, qemu = run_tracking_on_device(act, models, ref, duration_s, dev, skip_s=SKIP_S, chain="mract", adc_bits=16)
    rmse = {"mract": flt["rmse_Nm"], "c-fixed@sil": sil["rmse_Nm"], "c-fixed@qemu": qemu["rmse_Nm"]}
    return {"reference": MRACT_REFERENCE, "rmse_Nm": rmse, "qemu_over_float_rmse": rmse["c-fixed@qemu"] / rmse["mract"],
            "sil_over_float_rmse": rmse["c-fixed@sil"] / rmse["mract"],
            "sil_equals_qemu": bool(np.array_equal(res_s.i_cmd, res_q.i_cmd)),
            "instructions_per_step": qemu["instructions_per_step"]}


def _paper_c_fil(dev, duration_s: float) -> dict:
    """Paper C's chain closing the antagonistic joint: the compiled float velocity controller, SIL
    and QEMU (module docstring, 5); RMSE of the joint velocity against the reference."""
    from mract.control.c_fixed import PaperCController
    from mract.device.fil import DevicePaperC
    from mract.device.session import paper_c_setup
    from mract.sim.layout import M_QD_TRUE
    from mract.sim.loop import RPM, simulate
    from mract.sim.signals import parse_reference

    act = config.as_antagonistic_pair(config.load("antagonistic-joint"))
    vref = parse_reference(PAPER_C_REFERENCE)
    ctrl, gains = paper_c_setup(act, vref)
    motor = act.motor.speed_limit_rpm * RPM
    runs = {"float": simulate(act, duration_s, controller=ctrl),
            "c-fixed@sil": simulate(act, duration_s, controller=PaperCController(gains, vref, motor, backend="c"))}
    pc = DevicePaperC(gains, vref, motor, device=dev)
    runs["c-fixed@qemu"] = simulate(act, duration_s, controller=pc)

    def rmse(res):
        s = res.t_tick >= SKIP_S
        return float(np.sqrt(np.mean((res.meas[s, M_QD_TRUE] - vref(res.t_tick[s])) ** 2)))

    r = {k: rmse(v) for k, v in runs.items()}
    return {"reference": PAPER_C_REFERENCE, "velocity_rmse_rad_s": r,
            "qemu_over_float_rmse": r["c-fixed@qemu"] / r["float"], "sil_over_float_rmse": r["c-fixed@sil"] / r["float"],
            "sil_equals_qemu": bool(np.array_equal(runs["c-fixed@sil"].i_cmd, runs["c-fixed@qemu"].i_cmd)),
            "instructions_per_step": max(rec[5] for rec in pc.records)}


def _oracle_matches(ctrl) -> bool:
    """The device's (t_s, t_hat, i_cmd) on every tick equal the Python oracle fed the same samples."""
    from mract.fx.oracle import PaperAFx

    fx = PaperAFx(ctrl.params)
    return all(tuple(fx.step(code, r)) == tuple(outs) for code, r, *outs in ctrl.log)


def _float_diff(res, res_f) -> dict:
    """Largest closed-loop differences between the QEMU run and the float hall-pid run (same plant,
    reference and noise seed): measured torque (N m) and current command (A). Each controller closes
    its own loop, so no integrator drifts on the other's measurements."""
    return {"torque_Nm": float(np.max(np.abs(res.meas[:, 3] - res_f.meas[:, 3]))),
            "i_cmd_A": float(np.max(np.abs(res.i_cmd[:, 0] - res_f.i_cmd[:, 0])))}


# config_kind "none": the experiment is about the firmware, not an actuator; its closed-loop part runs
# on `dasa-hall` (or the config given), and it is far from a 5 s smoke run (builds, fuzzing, QEMU)
# quick: 50 rows per vector case (the QEMU round trips were its largest cost at 100) still reach
# every chain's largest step count (instructions_per_step 888 / 453 / 982, as at 100 rows)
@register("firmware", default_config="dasa-hall", paper="A", config_kind="none",
          quick_kwargs={"fuzz_s": 0.0, "max_vector_steps": 50, "duration_s": 1.0,
                        "references": {k: REFERENCES[k] for k in ("square", "sine-1hz")}},
          summary="STM32F407 firmware: size, fuzzed protocol, golden vectors and closed loop in QEMU",
          reference={"flash_bytes": "target <= 32 KiB", "ram_bytes": "target <= 8 KiB"})
def run(config_ref: str | Path | None, out: Path, duration_s: float = 1.5, fuzz_s: float = 15.0,
        references: dict | None = None, max_vector_steps: int | None = None) -> dict:
    from mract.control.c_fixed import firmware_metrics
    from mract.control.torque import run_tracking
    from mract.device.bench import open_device
    from mract.device.fil import run_tracking_on_device
    from mract.device.verify import run_vectors
    from mract.sim.signals import parse_reference
    from mract.sysid.bench import identify_bench

    act = config.load(config_ref or "dasa-hall")
    build = (out / "build").resolve()
    elves = build_targets(build)
    size = {name: elf_size(path) for name, path in elves.items()}
    fz = fuzz(build, fuzz_s, build / "fuzz-corpus") if fuzz_s > 0 else {"execs": None, "app_execs": None,
                                                                         "seconds": None}
    models = identify_bench(act)
    refs = references or REFERENCES
    lib = firmware_metrics()  # the C host build on every vector file; paper-a's estimate vs float

    vec = {}
    rmse: dict = {}
    insns: list[int] = []
    diffs: list[float] = []
    traces = {}
    with open_device(f"qemu:{elves['qemu']}") as dev:
        for path in sorted(VECTORS.glob("*.txt")):
            vec[path.stem] = run_vectors(dev, path, max_vector_steps)
        for i, (key, text) in enumerate(refs.items()):
            ref = parse_reference(text)
            res_f, m_f = run_tracking(act, models, "hall-pid", ref, duration_s, skip_s=SKIP_S)
            stats0 = dev.stats()
            inject = Injector(dev) if i == 0 else None
            res, m = run_tracking_on_device(act, models, ref, duration_s, dev, skip_s=SKIP_S, before_step=inject)
            stats1 = dev.stats()
            rmse[key] = {"hall-pid": m_f["rmse_Nm"], "c-fixed@qemu": m["rmse_Nm"]}
            insns.append(m["instructions_per_step"])
            diffs.append(_float_diff(res, res_f))
            traces[key] = (res.t_tick, ref(res.t_tick), res.meas[:, 3].copy(), res_f.meas[:, 3].copy(),
                           res.i_cmd[:, 0].copy())
            if inject is not None:
                injected = dict(inject.sent)
                counted = {k: stats1[k] - stats0[k] for k in F.REJECT_KINDS}
                oracle_ok = _oracle_matches(res.extra["controller"])
        fil_chains = {"mract": _mract_fil(act, models, dev, duration_s),
                      "paper-c": _paper_c_fil(dev, duration_s)}
        host_rejected = dev.rx.rejected
        dev.halt()
    from mract.experiments.firmware_faults import run_all as inject_faults

    _make(TARGETS, build, "hal-test")
    faults = inject_faults(elves["qemu"], build / "test_hal", act, models, PAPER_C_REFERENCE)  # issue 18 item 4
    from mract.fx.proofs import prove_all

    proofs = prove_all()  # z3 over the spec's integer semantics (docs/fixed-point.md "Proved properties")
    from mract.control.c_fixed import dv_step_max_diff

    mra = config.load("mra-150")  # issue 18 item 7: the lead on paper B's bench, C host build in the loop
    dv_steps = dv_step_max_diff(mra, identify_bench(mra, arx_current=(0.4, 0.3)))

    chains = {c: vec[c] for c in CHAIN_NAMES if c in vec}
    metrics = {
        "flash_bytes": size["stm32f4"]["flash_bytes"], "ram_bytes": size["stm32f4"]["ram_bytes"],
        "flash_target_bytes": FLASH_TARGET, "ram_target_bytes": RAM_TARGET,
        "size": size,
        # issue 18: the largest count over every vector row run and the closed loop (the closed-loop
        # figure alone: instructions_per_step_closed_loop)
        "instructions_per_step": {c: max(v for v in (n, chains.get(c, {}).get("max_step_insns")) if v is not None)
                                  if n is not None else None
                                  for c, n in _insns_per_step(chains, insns, fil_chains).items()},
        "instructions_per_step_closed_loop": _insns_per_step(chains, insns, fil_chains),
        "instructions_per_step_targets": INSN_TARGETS,
        "instructions_per_step_vectors_max": {c: v["max_step_insns"] for c, v in chains.items()},
        "max_abs_diff_vs_float": lib["max_abs_diff_vs_float"], "estimate_bound_Nm": lib["estimate_bound_Nm"],
        "closed_loop_diff_vs_float": {k: max(d[k] for d in diffs) for k in diffs[0]},
        "frames_injected": injected, "frames_rejected_by_kind": counted,
        "frames_rejected": sum(counted.values()), "outputs_match_oracle_under_injection": oracle_ok,
        "host_frames_rejected": host_rejected,
        "fuzz_execs": fz["execs"], "fuzz_seconds": fz["seconds"], "fuzz_app_execs": fz["app_execs"],
        "vectors_matched": lib["vectors_matched"], "vectors_total": lib["vectors_total"],
        "vectors_qemu": {"matched": sum(v["matched"] for v in vec.values()),
                         "total": sum(v["total"] for v in vec.values()),
                         "by_chain": {c: [v["matched"], v["total"]] for c, v in vec.items()}},
        "vector_mismatches": [m for v in vec.values() for m in v["mismatches"]][:10],
        "rmse_Nm": rmse,
        "qemu_over_float_rmse": {k: r["c-fixed@qemu"] / r["hall-pid"] for k, r in rmse.items()},
        "fil_chains": fil_chains,
        **faults,
        "properties_proved": [k for k, r in proofs.items() if r["proved"]],
        "dv_step_max_diff_A": dv_steps, "dv_step_target_A": DV_STEP_TARGET_A,
        "properties_not_proved": [k for k, r in proofs.items() if not r["proved"]],
        "duration_s": duration_s, "skip_s": SKIP_S,
    }
    _save(traces, out / "firmware_fil.parquet")
    _plot(traces, rmse, out / "firmware_fil.png")
    return write_metrics(out, metrics)


def _save(traces, path):
    import pandas as pd

    rows = [pd.DataFrame({"reference": key, "t_s": t, "ref_Nm": r, "torque_meas_qemu_Nm": yq,
                          "torque_meas_float_Nm": yf, "i_cmd_qemu_A": i})
            for key, (t, r, yq, yf, i) in traces.items()]
    pd.concat(rows).to_parquet(path, index=False)


def _plot(traces, rmse, path):
    fig, axes = figures.subplots(len(traces), 1, size=(9.0, 2.4 * len(traces)))
    for ax, (key, (t, r, yq, yf, _)) in zip(axes[:, 0], traces.items()):
        ax.plot(t, r, "k", lw=1.0, label="desired")
        ax.plot(t, yf, lw=0.8, label=f"hall-pid, float (RMSE {rmse[key]['hall-pid']:.4f})")
        ax.plot(t, yq, "--", lw=0.8, label=f"c-fixed on QEMU (RMSE {rmse[key]['c-fixed@qemu']:.4f})")
        ax.set_title(key)
        ax.set_ylabel("torque [N m]")
        ax.legend(loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    figures.save(fig, path)
