"""Hysteresis fits recover the physics module's own Bouc-Wen and Preisach models from their data."""

import numpy as np
import pytest

from mract.errors import InputError
from mract.physics.hysteresis import bouc_wen_response, preisach_grid, preisach_response
from mract.sysid.hysteresis_fit import _bw_loop, fit_bouc_wen, fit_hysteresis, fit_preisach, relay_states

NOISE = 0.01


def excitation(n=2000):
    """Decaying 1.5 Hz current, 3.5 A down to ~0.7 A: major and nested minor loops."""
    t = np.linspace(0.0, 4.0, n)
    return 3.5 * np.exp(-t / 2.5) * np.sin(2 * np.pi * 1.5 * t)


def test_compiled_loop_is_the_physics_response():
    x = excitation(500)
    assert np.array_equal(_bw_loop(x, 0.3, 1.0, 2.0, 0.5, 1.5, 0.0), bouc_wen_response(x, 0.3, 1.0, 2.0, 0.5, 1.5))


def test_relay_matrix_reproduces_preisach_response():
    x = excitation(500)
    _, _, w = preisach_grid(3.0, 12, 0.4)
    S = relay_states(x, 3.0, 12)
    assert set(np.unique(S)) <= {-1.0, 1.0}
    assert np.allclose(3.0 * S @ w, preisach_response(x, 3.0, 12, 0.4))


@pytest.mark.parametrize("true, noise, rel", [
    (dict(gain=1.8, alpha=0.3, beta=2.0, gamma=0.5, n=1.5), NOISE, 0.05),
    # the config defaults' loop shape: z saturates at 1/(beta+gamma) = 0.17, so the loop is only
    # 0.06 peak to peak in y and beta, gamma trade off strongly: it takes 1e-4 noise to pin gamma to 25 %
    (dict(gain=0.6, alpha=0.7, beta=5.0, gamma=1.0, n=1.0), 0.01 * NOISE, 0.25),
])
def test_bouc_wen_fit_recovers_parameters(true, noise, rel):
    rng = np.random.default_rng(0)
    x = excitation()
    clean = true["gain"] * bouc_wen_response(x, true["alpha"], 1.0, true["beta"], true["gamma"], true["n"])
    y = clean + noise * rng.standard_normal(x.size)
    fit = fit_bouc_wen(x, y)
    assert fit.model == "bouc-wen" and fit.params["A"] == 1.0
    # residual at the noise floor (least squares can only beat sigma by ~p/N)
    assert fit.rmse < 1.05 * noise
    assert np.sqrt(np.mean((fit.predict(x) - clean) ** 2)) < 0.5 * noise
    se = fit.extra["stderr"]
    for k, v in true.items():
        # within 4 linearized standard errors (or 1e-6 where a parameter sits on its bound, n = 1) ...
        assert abs(fit.params[k] - v) < 4 * se[k] + 1e-6, (k, fit.params[k], se[k])
        assert fit.params[k] == pytest.approx(v, rel=rel), k


def test_preisach_fit_recovers_span_width_gain():
    rng = np.random.default_rng(1)
    x = excitation()
    clean = 1.5 * preisach_response(x, 3.0, 16, 0.6)
    y = clean + NOISE * rng.standard_normal(x.size)
    fit = fit_preisach(x, y, cells=16)
    p = fit.params
    assert p["span"] == pytest.approx(3.0, rel=0.01)
    assert p["width"] == pytest.approx(0.6, rel=0.05)
    assert p["gain"] == pytest.approx(1.5, rel=0.02)
    w = np.asarray(p["weights"])
    assert w.size == 16 * 17 // 2 and np.all(w >= 0) and w.sum() == pytest.approx(1.0)
    # NNLS weights can only improve on the Gaussian ones, and both sit at the noise floor
    assert fit.rmse <= fit.extra["rmse_gaussian"] + 1e-12
    assert fit.extra["rmse_gaussian"] < 1.1 * NOISE
    assert np.sqrt(np.mean((fit.predict(x) - y) ** 2)) == pytest.approx(fit.rmse, rel=1e-9)


def test_preisach_nnls_fits_non_gaussian_weights():
    x = excitation(1200)
    _, _, w = preisach_grid(2.5, 8, 0.3)
    rng = np.random.default_rng(2)
    w_true = w * rng.uniform(0.2, 2.0, w.size)  # not a Gaussian of any width
    w_true /= w_true.sum()
    y = 2.0 * preisach_response(x, 2.5, 8, 0.3, w_true)
    fit = fit_preisach(x, y, cells=8, span_range=(2.0, 3.0))
    assert fit.rmse < 0.2 * fit.extra["rmse_gaussian"]
    assert fit.rmse < 1e-3 * np.std(y)


def test_errors():
    x = excitation(100)
    with pytest.raises(InputError, match="hysteresis.model"):
        fit_hysteresis("jiles-atherton", x, x)
    with pytest.raises(InputError, match="varies"):
        fit_bouc_wen(np.ones(100), x)
    with pytest.raises(InputError, match="equal length"):
        fit_preisach(x, x[:50])
    with pytest.raises(InputError, match="preisach.cells"):
        fit_preisach(x, x, cells=1)


def test_loop_sense_and_alpha_above_one():
    """With A, beta > 0 the physics Bouc-Wen loop has the magnetic sense (positive remanence after a
    positive excursion, ascending branch below); friction-sense data need alpha > 1."""
    up = np.linspace(0.0, 3.0, 301)
    x = np.r_[up, up[::-1][1:]]
    y = bouc_wen_response(x, 0.9, 1.0, 5.0, 1.0, 1.0)
    assert y[-1] == pytest.approx(0.1 / 6.0, rel=1e-3)  # back at x = 0 after +3: z = -1/(beta + gamma)
    assert y[150] < y[-151]  # ascending branch below the descending one at x = 1.5
    xs = excitation(1500)
    rng = np.random.default_rng(3)
    clean = 0.8 * bouc_wen_response(xs, 1.5, 1.0, 3.0, 0.5, 1.0)  # (1 - alpha) < 0: friction sense
    yd = clean + NOISE * rng.standard_normal(xs.size)
    boxed = fit_bouc_wen(xs, yd)  # alpha limited to the config's [0, 1]
    free = fit_bouc_wen(xs, yd, alpha_max=3.0)
    assert free.rmse < 1.05 * NOISE < 0.5 * boxed.rmse
    assert free.params["alpha"] == pytest.approx(1.5, rel=0.05)
