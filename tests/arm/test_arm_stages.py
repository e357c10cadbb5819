"""The staged arm kernel: its compiled rigid-body terms against Pinocchio, the old 49-argument kernel's
trajectories (tests/arm/data/arm_golden.npz, `make_golden.py`), and re-entrancy of the model/data split."""

import sys
from pathlib import Path

import numpy as np
import pytest

from mract.arm import kernel as K
from mract.arm import rigid
from mract.arm.control import JointTracker
from mract.arm.loop import plant_data, plant_model
from mract.arm.model import ArmModel, load_arm
from mract.experiments import cobot_tracking as ct

sys.path.insert(0, str(Path(__file__).parent))
import make_golden  # noqa: E402

GOLDEN = Path(__file__).parent / "data" / "arm_golden.npz"


@pytest.fixture(scope="module")
def model():
    return ArmModel(load_arm("cobot-5dof"))


def _chain(model):
    d = rigid.chain_arrays(model.model, model.tool)
    d["tool_joint"] = np.array([d["tool_joint"]])
    n = model.n
    work = rigid.ChainWork(np.zeros((n, 3, 3)), np.zeros((n, 3, 3)), np.zeros((n, 3)),
                           *[np.zeros((n, 3)) for _ in range(6)])
    return rigid.Chain(**d), work


@pytest.mark.parametrize("mass_error", [0.0, 0.3])
@pytest.mark.parametrize("plain", [True, False])
def test_rigid_terms_match_pinocchio(mass_error, plain):
    model = ArmModel(load_arm("cobot-5dof"), mass_error=mass_error)
    if not plain:  # rotated joint placements (the general path of `kinematics`), in Pinocchio's model too
        pin = model.pin
        for i, angle in ((2, 0.4), (4, -0.7)):
            place = model.model.jointPlacements[i]
            rot = pin.utils.rotate("x", angle) @ pin.utils.rotate("z", 0.5 * angle)
            model.model.jointPlacements[i] = pin.SE3(rot, place.translation.copy())
        model.data = model.model.createData()
    ch, wk = _chain(model)
    assert bool(ch.plain.all()) == plain
    n = model.n
    rng = np.random.default_rng(3)
    M, h, g, p, J = np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros(3), np.zeros((3, n))
    for _ in range(100):
        q, v = rng.uniform(-3, 3, n), rng.uniform(-4, 4, n)
        rigid.kinematics(ch, wk, q, n, True)
        rigid.tool_point(ch, wk, n, p, J)
        rigid.bias(ch, wk, v, n, True, h)
        rigid.bias(ch, wk, v, n, False, g)
        rigid.mass_matrix(ch, wk, n, M)
        p_ref, J_ref = model.tool_jacobian(q)
        np.testing.assert_allclose(M, model.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(h, model.bias(q, v), rtol=0, atol=1e-11)
        np.testing.assert_allclose(g, model.pin.computeGeneralizedGravity(model.model, model.data, q), rtol=0, atol=1e-11)
        np.testing.assert_allclose(p, p_ref, rtol=0, atol=1e-14)
        np.testing.assert_allclose(J, J_ref, rtol=0, atol=1e-14)
    # negative control: a mutated tree (link 3 a tenth heavier) is told apart
    ch.mass[2] *= 1.1
    rigid.mass_matrix(ch, wk, n, M)
    assert np.abs(M - model.mass_matrix(q)).max() > 1e-3


def test_free_inverse_matches_numpy():
    rng = np.random.default_rng(1)
    n = 5
    for _ in range(50):
        a = rng.normal(size=(n, n))
        M = a @ a.T + np.diag(rng.uniform(0.01, 1.0, n))
        jp = np.zeros((n, K.N_JP))
        jp[:, K.JP_MODE] = np.where(rng.random(n) < 0.3, K.J_LOCKED, K.J_FREE)
        mp = np.zeros(K.N_MP)
        mp[K.MP_J] = 5e-4
        minv = np.full((n + 1, n + 1), np.nan)
        K.free_inverse(M, jp, mp, n, minv, np.zeros(n, np.int64), np.zeros((n, n)), np.zeros(n))
        free = jp[:, K.JP_MODE] == K.J_FREE
        want = np.zeros((n + 1, n + 1))
        if free.any():
            want[np.ix_(free, free)] = np.linalg.inv(M[np.ix_(free, free)])
        want[n, n] = 1.0 / 5e-4
        np.testing.assert_allclose(minv, want, rtol=1e-9, atol=1e-12)


def test_staged_kernel_reproduces_the_old_kernel(model):
    golden = np.load(GOLDEN)
    for name, kw in make_golden.cases(model):
        duration, controller = kw.pop("duration_s"), kw.pop("controller")
        res = make_golden.simulate_arm(model, duration, controller, log_every=10, **kw)
        for col, got in res.log.items():
            want = golden[f"{name}/{col}"]
            assert got.shape == want.shape, (name, col)
            # M and h from the compiled RNEA/CRBA instead of Pinocchio's differ by rounding only
            np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9, err_msg=f"{name}/{col}")
        assert res.stats["lcp_solves"] == int(golden[f"{name}/stats/lcp_solves"])
        assert res.stats["contact_force_max_N"] == pytest.approx(float(golden[f"{name}/stats/contact_force_max_N"]),
                                                                 rel=1e-9)
    # negative control: the comparison sees a 1 % change of one joint's damping
    tweaked = ArmModel(load_arm("cobot-5dof"))
    tweaked.damping = tweaked.damping * np.array([1.0, 1.01, 1.0, 1.0, 1.0])
    name, kw = next(iter(make_golden.cases(tweaked)))
    res = make_golden.simulate_arm(tweaked, kw.pop("duration_s"), kw.pop("controller"), log_every=10, **kw)
    assert np.abs(res.log["j2_qd_rad_s"] - golden[f"{name}/j2_qd_rad_s"]).max() > 1e-6


def test_two_data_workspaces_on_one_model_are_independent(model):
    ctrl = JointTracker(model.cfg, ct.reference, ct.MOTOR_RPM)
    plant = plant_model(model, ctrl, log_every=10)
    frozen = plant.W.copy(), plant.I.copy()
    with pytest.raises(ValueError):
        plant.views().mp[0] = 1.0  # the model is read-only
    poses = (ct.POSE, ct.POSE + np.array([0.2, -0.1, 0.1, 0.0, 0.3]))

    def fresh():
        return [plant_data(model, plant, 0.2, ctrl, q0=q, motor_rpm0=ct.MOTOR_RPM) for q in poses]

    alone = fresh()
    ticks = len(alone[0].tick_t)
    for d in alone:
        K.advance(plant, d, ticks)
    mixed = fresh()
    for _ in range(ticks):  # tick by tick, one workspace then the other
        for d in mixed:
            K.advance(plant, d, 1)
    for a, b in zip(alone, mixed):
        assert np.array_equal(a.log, b.log) and np.array_equal(a.q_enc_log, b.q_enc_log)
        assert a.log[-1, 0] == pytest.approx(0.2)
    # the two runs differ (so the equality above is not trivial), and the model was not touched
    assert np.abs(alone[0].log - alone[1].log).max() > 0.1
    assert np.array_equal(plant.W, frozen[0]) and np.array_equal(plant.I, frozen[1])
