"""Regenerate tests/arm/data/arm_golden.npz: short arm trajectories of the kernel this file names, for
test_arm_stages.py's check that the staged kernel reproduces them. The committed file was written by the
49-argument `arm_steps` kernel (commit 044ea24, Pinocchio's CRBA/RNEA refreshed from Python per tick)
before it was replaced: `PYTHONPATH=src python tests/arm/make_golden.py OUT.npz` at that commit."""

import sys

import numpy as np

from mract.arm.control import JointTracker, OpenLoop
from mract.arm.loop import Contact, simulate_arm
from mract.arm.model import ArmModel, load_arm
from mract.experiments import cobot_tracking as ct


def cases(model):
    n = model.n
    yield "tracking", dict(duration_s=0.3, controller=JointTracker(model.cfg, ct.reference, ct.MOTOR_RPM),
                           q0=ct.POSE, motor_rpm0=ct.MOTOR_RPM)
    yield "tracking_every_step", dict(duration_s=0.1, controller=JointTracker(model.cfg, ct.reference, ct.MOTOR_RPM),
                                      q0=ct.POSE, motor_rpm0=ct.MOTOR_RPM, refresh_every_step=True)
    i = np.full(2 * n, 0.05)
    i[2] = 0.4
    yield "contact_open_loop", dict(duration_s=0.25, controller=OpenLoop(n, i, 300.0), q0=ct.POSE,
                                    motor_rpm0=300.0, want_lambda=True,
                                    contact=Contact(25e3, 4.0, np.array([1.0, 0.0, 0.0]), 0.62))
    yield "locked", dict(duration_s=0.3, controller=OpenLoop(n, np.full(2 * n, 0.2), 50.0), motor_rpm0=50.0,
                         modes=["locked", "free", "locked", "locked", "locked"], want_lambda=True,
                         tau_ext=lambda t: np.array([0.0, -17.77 if t > 0.1 else 0.0, 0, 0, 0]))


def main(path):
    model = ArmModel(load_arm("cobot-5dof"))
    out = {}
    for name, kw in cases(model):
        d = kw.pop("duration_s")
        c = kw.pop("controller")
        res = simulate_arm(model, d, c, log_every=10, **kw)
        for col, v in res.log.items():
            out[f"{name}/{col}"] = v
        for key, v in res.stats.items():
            out[f"{name}/stats/{key}"] = np.asarray(v)
        print(name, res.stats)
    np.savez_compressed(path, **out)


if __name__ == "__main__":
    main(sys.argv[1])
