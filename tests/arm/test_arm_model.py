"""The arm's physical model: inertias checked at load, link 2's clutch pack, the LCP's pivot cap, no
infinities in the fastmath kernels, and a controller model with mismatched masses."""

import math
import subprocess
import sys

import numpy as np
import pytest

from mract.arm import kernel as K
from mract.arm.control import JointTracker, OpenLoop
from mract.arm.lcp import solve_box_lcp
from mract.arm.loop import simulate_arm
from mract.arm.model import ArmModel, load_arm
from mract.config import CONFIG_DIR
from mract.errors import InputError

LINK2 = '<inertia ixx="0.0212" iyy="0.0212" izz="0.0024" ixy="0" ixz="0" iyz="0"/>'


@pytest.fixture(scope="module")
def arm():
    return ArmModel(load_arm("cobot-5dof"))


def _copy(tmp_path, urdf_edit=None):
    urdf = (CONFIG_DIR / "cobot-5dof.urdf").read_text()
    if urdf_edit is not None:
        assert urdf_edit[0] in urdf
        urdf = urdf.replace(urdf_edit[0], urdf_edit[1], 1)
    (tmp_path / "cobot-5dof.urdf").write_text(urdf)
    (tmp_path / "arm.toml").write_text((CONFIG_DIR / "cobot-5dof.toml").read_text())
    return tmp_path / "arm.toml"


def test_joint2_inertia_is_paper_c_with_physical_bodies(arm):
    # paper C: 1.824 kg m^2 about joint 2 in the upright test pose, now from the tube plus the clutch pack
    assert arm.mass_matrix(arm.cfg.test_pose_rad)[1, 1] == pytest.approx(1.824, abs=1e-6)
    for i in range(1, arm.model.njoints):  # every merged body is physical too
        p = np.linalg.eigvalsh(arm.model.inertias[i].inertia)
        assert p[0] > 0 and p[2] <= p[0] + p[1] + 1e-12


@pytest.mark.parametrize("inertia,why", [
    # the old link 2 (0.012, 0.06, 0.270): reached M22 by breaking the triangle inequality
    ('<inertia ixx="0.06" iyy="0.27021" izz="0.012" ixy="0" ixz="0" iyz="0"/>', "triangle inequality"),
    ('<inertia ixx="0.0212" iyy="-0.0212" izz="0.0024" ixy="0" ixz="0" iyz="0"/>', "positive definite"),
    ('<inertia ixx="0.0212" iyy="0.0212" izz="0.0024" ixy="0.03" ixz="0" iyz="0"/>', "positive definite"),
])
def test_impossible_inertia_is_refused_at_load(tmp_path, inertia, why):
    path = _copy(tmp_path, (LINK2, inertia))
    with pytest.raises(InputError) as err:
        load_arm(path)
    assert err.value.field == "urdf link link2.inertia" and why in err.value.allowed
    assert "\n" not in str(err.value)


def test_impossible_inertia_cli_exit_2(tmp_path):
    path = _copy(tmp_path, (LINK2, '<inertia ixx="0.06" iyy="0.27021" izz="0.012" ixy="0" ixz="0" iyz="0"/>'))
    r = subprocess.run([sys.executable, "-m", "mract.cli", "safe-speed", str(path), "--region", "hand"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "link2.inertia" in lines[0] and "triangle" in lines[0]


def test_lcp_pivot_cap_is_flagged():
    rng = np.random.default_rng(3)
    m = 6
    hit = 0
    for _ in range(50):
        g = rng.normal(size=(m, m))
        A = g @ g.T + 1e-3 * np.eye(m)
        b = rng.normal(size=m) * 5.0
        hi = rng.uniform(0.1, 1.0, m)
        fw, iw = np.zeros((m + 3, m)), np.zeros((4, m), np.int64)
        lam = np.zeros(m)
        res, capped = solve_box_lcp(A, b, -hi, hi, lam, m, fw, iw)
        assert not capped and res < 1e-9
        lam = np.zeros(m)
        res0, capped0 = solve_box_lcp(A, b, -hi, hi, lam, m, fw, iw, 0)  # no pivoting allowed
        assert capped0 == (res0 > 1e-9) or capped0  # unsolved problems are always flagged
        hit += capped0
    assert hit > 0  # the mutant (a cap of 0) is caught


def test_kernel_counts_cap_hits_and_logs_no_infinity(arm):
    n = arm.n
    w = 100.0 * 2 * math.pi / 60
    res = simulate_arm(arm, 0.05, OpenLoop(n, np.full(2 * n, 0.1), 100.0), modes=["locked"] + ["free"] * (n - 1),
                       motor_rpm0=100.0, qd0=arm.beta * w)  # every free joint at its input speed: stuck clutches
    assert res.stats["lcp_cap_hits"] == 0 and res.stats["lcp_solves"] > 0
    for k in range(n):
        assert np.all(np.isfinite(res.log[f"j{k + 1}_excess_Nm"]))
    assert K.EXCESS_NONE > -np.inf and math.isfinite(K.EXCESS_NONE)


def test_tracker_model_with_mismatched_masses(arm):
    ref = lambda t: (np.asarray(arm.cfg.test_pose_rad), np.zeros(arm.n))
    exact = JointTracker(arm.cfg, ref, 100.0)
    heavy = JointTracker(arm.cfg, ref, 100.0, model_error=0.2)
    q = np.array([0.2, 0.5, 0.4, 0.1, 0.0])
    arm_armature = np.diag(np.array([j.output_inertia_kg_m2 for j in arm.cfg.joints]))
    assert np.allclose(heavy.model.mass_matrix(q) - arm_armature, 1.2 * (exact.model.mass_matrix(q) - arm_armature))
    assert np.allclose(heavy.model.bias(q, np.zeros(5)), 1.2 * arm.bias(q, np.zeros(5)))
    with pytest.raises(InputError) as err:
        JointTracker(arm.cfg, ref, 100.0, model_error=-2.0)
    assert err.value.field == "--model-error"
