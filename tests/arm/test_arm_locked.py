"""The arm with joints 1, 3, 4, 5 locked: joint 2 reproduces the 1-DOF paper C results."""

import json
import math

import pytest

from mract.experiments import registry

RPM = 2 * math.pi / 60


@pytest.fixture(scope="module")
def locked(tmp_path_factory):
    out = tmp_path_factory.mktemp("cobot-locked")
    # one push (the first of safe-energy's three) in a short run keeps the test fast
    metrics = registry.get("cobot-locked").run(None, out, duration_s=6.0, pushes=((2.0, 1.6, -17.77),))
    assert json.loads((out / "metrics.json").read_text()).keys() == metrics.keys()
    assert list(out.glob("*.png")) and list(out.glob("*.gif")) and list(out.glob("*.parquet"))
    return metrics


def test_torque_velocity_switch_and_torques(locked):
    assert locked["torque_velocity.input_velocity_deg_s"] == pytest.approx(6.0, abs=1e-6)
    assert locked["torque_velocity.switch_velocity_deg_s"] == pytest.approx(6.0, abs=0.1)
    assert locked["torque_velocity.torque_active_Nm"] == pytest.approx(15.0, rel=0.01)
    assert locked["torque_velocity.torque_braking_Nm"] == pytest.approx(-15.0, rel=0.01)
    assert locked["torque_velocity.peak_joint_velocity_deg_s"] == pytest.approx(40.0, rel=1e-6)


def test_safe_energy_motor_limit_and_braking(locked):
    assert locked["safe_energy.motor_limit_rpm"] == pytest.approx(50.0, rel=1e-3)
    # the 1-DOF safe-energy run reaches -24.03 deg/s under this push
    assert locked["safe_energy.peak_velocities_deg_s"][0] == pytest.approx(-24.0, abs=0.5)
    # after the push the braking clutch brings the joint back to the input speed (a few 0.1 % above
    # it while the drive's speed loop recovers from the braking clutch's reaction torque)
    assert locked["safe_energy.max_speed_outside_disturbance_deg_s"] < 6.0 * 1.01


def test_energy_limit_with_margin_for_the_speed_loop(locked):
    se = {k[len("safe_energy."):]: v for k, v in locked.items() if k.startswith("safe_energy.")}
    # eq. 15 less the bound on the drive's overshoot: the energy never leaves the limit outside the pushes
    assert se["energy_above_limit_s"] == 0.0
    assert se["max_energy_outside_disturbance_mJ"] <= 10.0 * (1 + 1e-9)
    assert se["motor_command_rpm"] == pytest.approx(se["motor_limit_rpm"] - se["speed_loop_overshoot_bound_rpm"])
    assert se["motor_rpm_max_outside_disturbance"] <= se["motor_limit_rpm"]
    # negative control: the loop does overshoot its command (torque-velocity: clutch 2+ at 0.2 A flips between
    # +T_m and -T_m at 50 rpm, a load swing of 2 beta T_m), by up to the bound for that swing and most of it:
    # a command at the eq. 15 limit itself would cross the limit
    from mract.arm.model import ArmModel, load_arm
    from mract.arm.safety import speed_loop_gain

    model = ArmModel(load_arm("cobot-5dof"))
    swing = 2.0 * model.beta[1] * (float(model.clutch_torque(1, 0.2)) + model.kb[1] * 2 * model.beta[1] * 50 * RPM)
    bound_tv = speed_loop_gain(model) * swing / RPM
    tv_over = locked["torque_velocity.motor_rpm_max"] - 50.0
    print(tv_over, bound_tv, se["speed_loop_overshoot_bound_rpm"], se["motor_rpm_max_outside_disturbance"])
    assert 0.5 * bound_tv < tv_over <= bound_tv
