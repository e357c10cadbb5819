"""An analytic 2-DOF case of the coupled clutch stuck sets, derived by hand (see the docstring).

Two coaxial joints about the vertical z axis (so M is constant and gravity and Coriolis vanish):
link 1 has inertia I1 = 0.5, link 2 I2 = 1.0 kg m^2 about the axis, so

    M = [[a, c], [c, b]] = [[I1 + I2, I2], [I2, I2]] = [[1.5, 1], [1, 1]].

Ideal clutches (k_b = 0), no bearing damping, the motor an ideal speed source with both clutch
inputs at V = beta w = 0.2 rad/s; T_m held at T1+ = 2, T1- = 0.5, T2+ = 10, T2- = 0.5 N m. Start:
q1' = V (clutch 1+ stuck), q2' = 0 (both joint-2 clutches slipping: +T2+ and -T2-).

Phase 1. If 1+ stayed stuck (q1'' = 0), joint 2 would accelerate at (T2+ - T2-)/b = 9.5 and, through
the coupling c, clutch 1+ would have to hold lam = c 9.5 + T1- = 10 > T1+: the Delassus problem
puts lam at T1+ with a positive slip acceleration, so 1+ breaks loose (forward). Both joints then
move with M [q1'', q2''] = [T1+ - T1-, T2+ - T2-] = [1.5, 9.5]: q1'' = -16, q2'' = 25.5.
Phase 2 starts at t1 = V / 25.5 when q2' reaches V and clutch 2+ sticks (q2'' = 0): joint 1 alone,
a q1'' = T1+ - T1- gives q1'' = 1, and 2+ holds lam2 = c q1'' + T2- = 1.5 (inside +-10: it stays).
Phase 3 starts at t2 = t1 + (V - q1'(t1)) when q1' is back at V: both stuck, lam = (T1-, T2-).
"""

import math

import numpy as np
import pytest

from mract import config
from mract.arm.control import OpenLoop
from mract.arm.loop import simulate_arm
from mract.arm.model import ArmModel, load_arm

URDF = """<?xml version="1.0"?>
<robot name="coaxial">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0 0 0"/><mass value="1.0"/>
    <inertia ixx="0.3" iyy="0.3" izz="0.5" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0 0 0"/><mass value="1.0"/>
    <inertia ixx="0.6" iyy="0.6" izz="1.0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="3"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="3"/></joint>
  <joint name="t" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="0.1 0 0"/></joint>
</robot>
"""

JOINT = """
[[joints]]
name = "{name}"
clutch_config = "{clutch}"
belt_ratio = 2.0
damping_Nm_s_per_rad = 0.0
"""

V = 0.2
T1P, T1N, T2P, T2N = 2.0, 0.5, 10.0, 0.5


def _analytic(t):
    """(q1, q2, q1', q2') of the three phases in the docstring, from q = 0."""
    a1, a2 = -16.0, 25.5
    t1 = V / a2
    v1_t1 = V + a1 * t1
    q1_t1, q2_t1 = V * t1 + 0.5 * a1 * t1**2, 0.5 * a2 * t1**2
    t2 = t1 + (V - v1_t1) / 1.0
    if t <= t1:
        return V * t + 0.5 * a1 * t**2, 0.5 * a2 * t**2, V + a1 * t, a2 * t
    if t <= t2:
        s = t - t1
        return q1_t1 + v1_t1 * s + 0.5 * s**2, q2_t1 + V * s, v1_t1 + s, V
    q1_t2 = q1_t1 + v1_t1 * (t2 - t1) + 0.5 * (t2 - t1) ** 2
    return q1_t2 + V * (t - t2), q2_t1 + V * (t - t1), V, V


@pytest.fixture(scope="module")
def coaxial(tmp_path_factory):
    d = tmp_path_factory.mktemp("coaxial")
    (d / "coaxial.urdf").write_text(URDF)
    ideal = config.load("antagonistic-joint").replace(**{"fluid.viscosity_Pa_s": 0.0})
    (d / "ideal-clutch.toml").write_text(config.dumps(ideal))
    clutch = str(d / "ideal-clutch.toml")
    text = ('name = "coaxial"\nurdf = "coaxial.urdf"\ntool_frame = "tool"\ntest_pose_rad = [0.0, 0.0]\n'
            "[motor]\ngear_ratio = 100.0\n" + JOINT.format(name="j1", clutch=clutch) + JOINT.format(name="j2", clutch=clutch))
    (d / "coaxial.toml").write_text(text)
    return ArmModel(load_arm(d / "coaxial.toml"))


def test_coaxial_model_is_the_derivation(coaxial):
    assert np.allclose(coaxial.mass_matrix([0.3, -1.0]), [[1.5, 1.0], [1.0, 1.0]], atol=1e-12)
    assert np.allclose(coaxial.bias([0.3, -1.0], [0.4, 0.2]), 0.0, atol=1e-12)
    assert coaxial.kb == pytest.approx([0.0, 0.0])


def test_two_dof_stuck_sets_match_the_analytic_solution(coaxial):
    w = V / coaxial.beta[0]
    ctrl = OpenLoop(2, np.zeros(4), w / (2 * math.pi / 60))
    res = simulate_arm(coaxial, 0.25, ctrl, q0=[0.0, 0.0], qd0=[V, 0.0], motor_source=True, motor_rpm0=w * 60 / (2 * math.pi),
                       clutch_tm_Nm=[T1P, T1N, T2P, T2N])
    t = res.log["t_s"]
    q, qd = res.joint("q_rad"), res.joint("qd_rad_s")
    exact = np.array([_analytic(x) for x in t])
    assert np.max(np.abs(q - exact[:, :2])) < 1e-9
    assert np.max(np.abs(qd - exact[:, 2:])) < 1e-9
    # clutch modes and stuck torques of each phase
    t1 = V / 25.5
    t2 = t1 + (V - (V - 16.0 * t1))
    mode1 = res.log["j1pos_mode"]
    torque2 = res.log["j2pos_t_c_Nm"]
    phase2 = (t > t1 + 1e-4) & (t < t2 - 1e-4)
    phase3 = t > t2 + 1e-4
    assert np.all(mode1[(t > 1e-4) & (t < t2 - 1e-4)] == 1.0)  # 1+ broke loose forward
    assert np.all(res.log["j2pos_mode"][phase2 | phase3] == 0.0)
    assert np.max(np.abs(torque2[phase2] - 1.5)) < 1e-9
    assert np.max(np.abs(res.log["j1pos_t_c_Nm"][phase3] - T1N)) < 1e-9
    assert np.max(np.abs(torque2[phase3] - T2N)) < 1e-9
    assert res.stats["complementarity_residual_max"] <= 1e-9
