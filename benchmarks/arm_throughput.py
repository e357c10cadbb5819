"""Throughput of the 5-DOF arm simulation, and what refreshing the model once per tick costs in accuracy.

Scenario: `cobot-tracking`'s run (configs/cobot-5dof.toml: five joints free, gravity, ten clutches
through their coil/field/fluid chains, the motor body with its PI drive, 10 kHz plant, the compiled
1 kHz tracker with gravity compensation). Per controller tick Pinocchio evaluates M(q) and the bias
C(q, q') q' + g(q) once (and the tracker's g(q_enc), M(q_enc)), compiled in the kernel (`arm.rigid`'s
RNEA and CRBA on the tree read from the URDF's Pinocchio model); the kernel then runs the tick's ten plant
steps with them held, and the whole run is one kernel call. The reference refreshes the model at every plant step
instead; the benchmark reports the largest joint angle and speed differences between the two over
the same run. Pinned to one CPU core; JIT compilation is excluded by a warm-up run.

Prints a human summary, then JSON last.
The timed runs are repeated (`--repeat`, default 3): `realtime_factor` is the median by wall clock,
`realtime_factor_best` the best, `realtime_factor_cpu_time` the median by CPU time (less sensitive to
other load on the machine); likewise `per_step_refresh_realtime_factor` (median, wall),
`per_step_refresh_realtime_factor_best` and `per_step_refresh_realtime_factor_cpu_time`.
Targets (issue 20, item 7): realtime_factor >= 150, per_step_refresh_realtime_factor >= 50, on one core.
Usage: python benchmarks/arm_throughput.py [--duration 10] [--repeat 3] [--reference-duration 3]
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from mract.arm.control import JointTracker  # noqa: E402
from mract.arm.loop import simulate_arm  # noqa: E402
from mract.arm.model import ArmModel, load_arm  # noqa: E402
from mract.experiments import cobot_tracking as ct  # noqa: E402

DEG = 180.0 / math.pi


def run(model, duration, every_step=False):
    ctrl = JointTracker(model.cfg, ct.reference, ct.MOTOR_RPM)
    start, cpu = time.perf_counter(), time.process_time()
    res = simulate_arm(model, duration, ctrl, q0=ct.POSE, motor_rpm0=ct.MOTOR_RPM, refresh_every_step=every_step,
                       log_every=10)  # logged at 1 kHz, paper C's logging rate
    return res, time.perf_counter() - start, time.process_time() - cpu


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--reference-duration", type=float, default=3.0)
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    model = ArmModel(load_arm("cobot-5dof"))
    run(model, 0.05)
    run(model, 0.05, every_step=True)
    timed = [run(model, args.duration) for _ in range(max(1, args.repeat))]
    walls = sorted(t[1] for t in timed)
    cpus = sorted(t[2] for t in timed)
    wall, cpu = walls[len(walls) // 2], cpus[len(cpus) // 2]
    rtf = args.duration / wall
    short, _, _ = run(model, args.reference_duration)
    refs = [run(model, args.reference_duration, every_step=True) for _ in range(max(1, args.repeat))]
    ref = refs[0][0]
    walls_ref = sorted(t[1] for t in refs)
    cpus_ref = sorted(t[2] for t in refs)
    wall_ref, cpu_ref = walls_ref[len(walls_ref) // 2], cpus_ref[len(cpus_ref) // 2]
    dq = np.abs(short.joint("q_rad") - ref.joint("q_rad")) * DEG
    dqd = np.abs(short.joint("qd_rad_s") - ref.joint("qd_rad_s")) * DEG
    speed = np.abs(ref.joint("qd_rad_s")) * DEG
    out = {
        "scenario": "cobot-tracking, 5 joints free, 10 kHz plant, 1 kHz compiled tracker",
        "sim_s": args.duration,
        "wall_s": wall,
        "repeat": len(timed),
        "realtime_factor": rtf,
        "realtime_factor_best": args.duration / walls[0],
        "cpu_s": cpu,
        "realtime_factor_cpu_time": args.duration / cpu,  # the same run by CPU time (less sensitive to load)
        "per_step_refresh_realtime_factor": args.reference_duration / wall_ref,
        "per_step_refresh_realtime_factor_best": args.reference_duration / walls_ref[0],
        "per_step_refresh_realtime_factor_cpu_time": args.reference_duration / cpu_ref,
        "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
        "refresh_error_max_q_deg": float(dq.max()),
        "refresh_error_max_qd_deg_s": float(dqd.max()),
        "refresh_error_max_qd_relative": float(dqd.max() / speed.max()),
        "reference_duration_s": args.reference_duration,
        "cpu": platform.processor() or platform.machine(),
        "cores_used": 1,
    }
    print(f"arm: {args.duration:g} s simulated in {wall:.3f} s wall ({cpu:.3f} s CPU) -> {rtf:.1f}x real time "
          f"({args.duration / cpu:.1f}x by CPU time; model refreshed per tick)")
    print(f"per-step refresh: {out['per_step_refresh_realtime_factor']:.1f}x real time "
          f"({out['per_step_refresh_realtime_factor_cpu_time']:.1f}x by CPU time); per-tick refresh differs by "
          f"<= {out['refresh_error_max_q_deg']:.2e} deg, <= {out['refresh_error_max_qd_deg_s']:.2e} deg/s")
    print(f"targets: realtime_factor {rtf:.1f} (>= 150), per_step_refresh_realtime_factor "
          f"{out['per_step_refresh_realtime_factor']:.1f} (>= 50); load average {out['load_average_1min']}")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
