"""The arm kernel's own numerics: the allocation-free lambda_max and the layout check."""

import numpy as np
import pytest

from mract.arm import kernel as K


@pytest.mark.parametrize("seed", range(5))
def test_lambda_max_matches_lapack_on_free_blocks(seed):
    rng = np.random.default_rng(seed)
    n = 5
    for _ in range(40):
        a = rng.normal(size=(n, n)) * rng.uniform(0.01, 3.0)
        m = a @ a.T + np.diag(rng.uniform(1e-3, 2.0, n))
        jp = np.zeros((n, K.N_JP))
        jp[:, K.JP_MODE] = np.where(rng.random(n) < 0.3, K.J_LOCKED, K.J_FREE)
        free = jp[:, K.JP_MODE] == K.J_FREE
        got = K._lambda_max(m, jp, n, np.zeros((n, n)))
        if not free.any():
            assert got == 0.0
            continue
        want = np.linalg.eigvalsh(m[np.ix_(free, free)])[-1]
        assert got == pytest.approx(want, rel=1e-12)


def test_layouts_are_one_spec_read_twice():
    # the compiled reader and the numpy views walk the same spec to the same sizes
    for spec, i0 in ((K.MODEL_SPEC, K.N_I), (K.DATA_SPEC, 0)):
        src = K._layout_source("probe", spec, "Plant" if spec is K.MODEL_SPEC else "Data",
                               K._model_scalars if spec is K.MODEL_SPEC else (), str(i0))
        scope = dict(vars(K), Chain=K.rigid.Chain, ChainWork=K.rigid.ChainWork)
        exec(src, scope)
        _, size_w, size_i = K._plan(spec, 3, i0)
        I = np.zeros(size_i, np.int64)
        I[K.I_N] = 3
        _, o, oi = scope["probe"](np.zeros(size_w), I, 3)
        assert (o, oi) == (size_w, size_i)


def test_buffers_of_the_wrong_size_are_refused():
    from mract.arm.control import JointTracker
    from mract.arm.loop import plant_data, plant_model
    from mract.arm.model import ArmModel, load_arm
    from mract.experiments import cobot_tracking as ct

    model = ArmModel(load_arm("cobot-5dof"))
    ctrl = JointTracker(model.cfg, ct.reference, ct.MOTOR_RPM)
    plant = plant_model(model, ctrl)
    data = plant_data(model, plant, 0.01, ctrl)
    data.W = np.zeros(data.W.size + 1)
    with pytest.raises(ValueError, match="does not match its layout"):
        K.advance(plant, data, 1)
