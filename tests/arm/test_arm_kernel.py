"""The arm kernel's own numerics: the allocation-free lambda_max and the workspace layout check."""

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


def test_workspace_of_the_wrong_size_is_refused():
    W, I = K.workspace(3)
    assert len(K.workspace_views(W, I)) == 25
    with pytest.raises(ValueError, match="size does not match"):
        K.workspace_views(np.zeros(W.size - 1), I)
