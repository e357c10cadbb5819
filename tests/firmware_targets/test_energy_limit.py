"""The energy limit acted on (issue 18 item 1), firmware in the loop: paper C's chain in the QEMU image on
the antagonistic joint with a push past the clutch input speed (as the paper-c golden vectors' push case).
The plant runs on what the firmware reports applying (ACTUATORS): its motor speed is the firmware's eq. 15
set-point on every tick, far below the rated speed the host asks for; while E_k > lambda_max both clutches
get i_max (braking); and outside the push the kinetic energy stays within the limit. Negative control: the
host's chain without the reaction (paper C's own allocation) on the same scenario applies the allocated
currents while over, not i_max."""

import math
import shutil

import numpy as np
import pytest

pytestmark = pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None or shutil.which("qemu-system-arm") is None,
                                reason="needs the firmware toolchain")


def test_firmware_commands_the_motor_and_brakes_over_the_limit():
    from mract import config
    from mract.control.c_fixed import PaperCController
    from mract.control.controllers import antagonistic_velocity
    from mract.control.paper_c_chain import gains_from_velocity
    from mract.control.safety import EnergyLimit
    from mract.device.bench import open_device
    from mract.device.fil import DevicePaperC
    from mract.experiments import firmware
    from mract.physics.mechanics import kinetic_energy
    from mract.sim.loop import RPM, simulate

    act = config.as_antagonistic_pair(config.load("antagonistic-joint"))
    v = math.radians(3.5)
    vref = lambda t: np.where(np.floor(np.asarray(t) / 0.25) % 2 == 0, v, -v)  # noqa: E731
    push = lambda t: np.where((t > 0.3) & (t < 0.6), -17.0 * np.sin(math.pi * (t - 0.3) / 0.3), 0.0)  # noqa: E731
    lam = 0.010
    ctrl = antagonistic_velocity(rate_hz=act.control.rate_Hz, motor_rpm=EnergyLimit(lam).motor_rpm(act),
                                 reference=vref, i_max_a=0.2)
    gains = gains_from_velocity(ctrl, act=act, lambda_max_j=lam)
    elf = firmware.build_targets(firmware.ROOT / "build" / "targets")["qemu"]
    rated = act.motor.speed_limit_rpm * RPM
    with open_device(f"qemu:{elf}") as dev:
        pc = DevicePaperC(gains, vref, rated, device=dev)
        res = simulate(act, 0.75, controller=pc, t_ext=push, log_every=1)
    applied = np.array(pc.applied, dtype=float)
    motor_rpm = applied[:, 0] * 2.0 ** -16 / RPM
    assert np.array_equal(res.motor_rpm[:len(applied)], motor_rpm)  # the plant ran the firmware's set-point
    assert 0 < np.max(np.abs(motor_rpm)) < 0.05 * act.motor.speed_limit_rpm
    over = applied[:, 3] == 1
    i_max = pc.params.i_max
    assert over.sum() > 10 and np.all(applied[over, 1] == i_max) and np.all(applied[over, 2] == i_max)
    log = res.log
    outside = log["t_ext_Nm"] == 0.0
    energy = kinetic_energy(act.mechanics.inertia_kg_m2, log["qd_rad_s"])
    assert np.max(energy[outside]) <= lam * (1 + 1e-9)
    # negative control: paper C's allocation without the reaction applies other currents while over
    host = PaperCController(gains, vref, rated, backend="c")
    simulate(act, 0.75, controller=host, t_ext=push)
    cmds = [host.command(out) for _, out in host.log if out[8]]
    assert cmds and any(abs(i0 - i1) > 1e-9 for i0, i1, _ in cmds)
