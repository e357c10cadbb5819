"""cobot-collision on one region, `mract safe-speed`, and the arm config's input errors."""

import json
import subprocess
import sys

import pytest

from mract.arm.model import load_arm
from mract.errors import InputError
from mract.experiments import registry

MRACT = [sys.executable, "-m", "mract.cli"]


def test_collision_hand(tmp_path):
    out = tmp_path / "cc"
    m = registry.get("cobot-collision").run(None, out, regions=["hand"], validation_poses=10)
    assert set(m["peak_force_N"]) == {"mr-limited", "mr-full-speed", "geared", "geared-same-speed", "geared-pfl"}
    assert m["within_limit"]["mr-limited"]["hand"] is True
    assert m["peak_force_N"]["mr-limited"]["hand"] <= m["mr_limited_force_bound_N"]["hand"] <= m["force_limit_N"]["hand"]
    # at full motor speed, and with stiff geared joints, the same move exceeds the hand's limit
    assert m["within_limit"]["mr-full-speed"]["hand"] is False
    assert m["peak_force_N"]["geared"]["hand"] > m["peak_force_N"]["mr-full-speed"]["hand"]
    # the fair comparisons: geared at MR's speed, and power-and-force limited, stay within the hand's limit too
    assert m["base_joint_speed_rad_s"]["geared-same-speed"]["hand"] == m["base_joint_speed_rad_s"]["mr-limited"]["hand"]
    assert m["within_limit"]["geared-same-speed"]["hand"] and m["within_limit"]["geared-pfl"]["hand"]
    margin = m["mr_over_geared_margin"]["hand"]
    assert set(margin) == {"geared", "geared-same-speed", "geared-pfl"}
    assert margin["geared"] > margin["geared-same-speed"]
    assert m["transferred_energy_over_bound_max"] <= 1.0 and m["contact_samples"] == 10
    f = m["peak_force_N"]["mr-limited"]["hand"]
    assert m["transferred_energy_J"]["mr-limited"]["hand"] == pytest.approx(f * f / (2 * 75e3))
    assert (out / "cobot_collision_contact_force.png").exists()
    assert list(out.glob("*.png")) and list(out.glob("*.gif")) and list(out.glob("*.parquet"))


def test_safe_speed_cli(tmp_path):
    from typer.testing import CliRunner

    from mract.arm.model import ArmModel
    from mract.arm.safety import region_check
    from mract.cli import app

    task = ["--pose=-0.3,0.8,0.6,0.3,0", "--normal", "0,1,0", "--current", "0.5"]
    r = CliRunner().invoke(app, ["safe-speed", "cobot-5dof", "--region", "hand", "--json", *task])
    assert r.exit_code == 0, r.output
    rpm = json.loads(r.output)["motor_speed_rpm"]
    r2 = CliRunner().invoke(app, ["safe-speed", "cobot-5dof", "--region", "hand", *task])
    assert float(r2.output.strip().splitlines()[-1]) == pytest.approx(rpm, rel=1e-5)
    model = ArmModel(load_arm("cobot-5dof"))
    assert rpm == pytest.approx(region_check(model, "hand", [[-0.3, 0.8, 0.6, 0.3, 0]], [[0, 1, 0]], 0.5)
                                ["motor_speed_rpm"])
    assert 20.0 < rpm < 1000.0
    # over the whole collaborative workspace no fixed current cap both holds the arm and clamps gently
    r3 = CliRunner().invoke(app, ["safe-speed", "cobot-5dof", "--region", "hand"])
    assert r3.exit_code == 0 and float(r3.output.strip().splitlines()[-1]) == 0.0 and "no safe speed" in r3.output
    bad = subprocess.run([*MRACT, "safe-speed", "cobot-5dof", "--region", "foot"], capture_output=True, text=True,
                         cwd=tmp_path, timeout=300)
    assert bad.returncode == 2 and "--region" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.parametrize("edit,field", [
    (("belt_ratio = 2.5 ", "belt_ratio = -1.0 "), "joints[3].belt_ratio"),
    (('urdf = "cobot-5dof.urdf"', 'urdf = "missing.urdf"'), "urdf"),
    (("spring_N_per_mm = 75.0", "spring_N_per_mm = 0.0"), "contact.regions.hand.spring_N_per_mm"),
    (('clutch_config = "antagonistic-joint"', 'clutch_config = "no-such-clutch"'), "joints[0].clutch_config"),
    (("speed_rpm = 50.0", "speed_rpm = 5000.0"), "motor.speed_rpm"),
    (("[motor]", "bogus = 1\n[motor]"), "bogus"),
])
def test_bad_arm_config_is_an_input_error(tmp_path, edit, field):
    from mract.config import CONFIG_DIR

    text = (CONFIG_DIR / "cobot-5dof.toml").read_text()
    assert edit[0] in text
    (tmp_path / "cobot-5dof.urdf").write_text((CONFIG_DIR / "cobot-5dof.urdf").read_text())
    path = tmp_path / "arm.toml"
    path.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(InputError) as err:
        load_arm(path)
    assert err.value.field == field


def test_joint_names_must_follow_the_urdf(tmp_path):
    from mract.arm.model import ArmModel
    from mract.config import CONFIG_DIR

    text = (CONFIG_DIR / "cobot-5dof.toml").read_text().replace('name = "j3"', 'name = "elbow"')
    (tmp_path / "cobot-5dof.urdf").write_text((CONFIG_DIR / "cobot-5dof.urdf").read_text())
    (tmp_path / "arm.toml").write_text(text)
    with pytest.raises(InputError) as err:
        ArmModel(load_arm(tmp_path / "arm.toml"))
    assert err.value.field == "joints[2].name"


def test_an_actuator_config_is_not_an_arm_config():
    with pytest.raises(InputError) as err:
        load_arm("antagonistic-joint")
    assert err.value.field == "config" and "arm config" in err.value.allowed
