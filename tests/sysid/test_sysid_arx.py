"""ARX (paper A eq. 6): recovery of a known system, simulation semantics, order selection."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mract.errors import InputError
from mract.sysid.arx import ArxModel, fit_arx, select_order

A_TRUE = (-1.5, 0.7)  # poles 0.75 +- 0.37j, |p| = sqrt(0.7) = 0.84: stable, lightly damped
B_TRUE = (1.0, 0.5)


def simulate_reference(a, b, u, e, nk=1):
    """Direct transcription of eq. 6 plus white equation error e(t) (the ARX noise model)."""
    y = np.zeros(u.size)
    for t in range(u.size):
        acc = e[t]
        for i, ai in enumerate(a, start=1):
            if t - i >= 0:
                acc -= ai * y[t - i]
        for j, bj in enumerate(b):
            if t - nk - j >= 0:
                acc += bj * u[t - nk - j]
        y[t] = acc
    return y


def make_data(seed, n=2000, sigma=0.1, nk=1):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    e = sigma * rng.standard_normal(n)
    return u, simulate_reference(A_TRUE, B_TRUE, u, e, nk)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_recovers_known_arx22_within_four_standard_errors(seed):
    u, y = make_data(seed)
    m = fit_arx(u, y, na=2, nb=2, dt=0.002)
    # tolerance from least-squares theory: cov(theta) = sigma^2 (Phi' Phi)^-1, built here independently
    phi = np.column_stack([-y[1:-1], -y[:-2], u[1:-1], u[:-2]])
    target = y[2:]
    theta = np.r_[m.a, m.b]
    sigma2 = np.sum((target - phi @ theta) ** 2) / (target.size - 4)
    se = np.sqrt(np.diag(sigma2 * np.linalg.inv(phi.T @ phi)))
    err = np.abs(theta - np.r_[A_TRUE, B_TRUE])
    assert np.all(err < 4 * se), (err, se)
    assert np.all(se < 0.01)  # and the bound itself is tight at this noise level
    assert m.nk == 1 and m.dt == 0.002 and (m.na, m.nb) == (2, 2)
    met = m.metrics(u, y)
    assert met.rmse_one_step == pytest.approx(0.1, rel=0.08)  # one-step error is the white noise
    # free-run error is the noise filtered by 1/A(q): its std is sigma * sqrt(sum h_k^2)
    h = simulate_reference(A_TRUE, (), np.zeros(400), np.r_[1.0, np.zeros(399)])
    assert met.rmse_free_run == pytest.approx(0.1 * np.sqrt(np.sum(h ** 2)), rel=0.15)
    assert met.fit_percent_free_run > 85


def test_input_delay_nk():
    rng = np.random.default_rng(5)
    u = rng.standard_normal(1500)
    y = simulate_reference(A_TRUE, B_TRUE, u, 0.05 * rng.standard_normal(1500), nk=3)
    m = fit_arx(u, y, 2, 2, nk=3)
    assert np.allclose(m.a, A_TRUE, atol=0.02) and np.allclose(m.b, B_TRUE, atol=0.02)


def test_simulate_and_predict_match_the_equation():
    rng = np.random.default_rng(1)
    u = rng.standard_normal(300)
    m = ArxModel(A_TRUE, B_TRUE, nk=1, dt=0.01)
    y = simulate_reference(A_TRUE, B_TRUE, u, np.zeros(300))
    assert np.allclose(m.simulate(u), y, atol=1e-12)
    # free run from nonzero initial outputs, zero input before u[0]
    y0 = np.array([0.3, -0.2])
    sim = m.simulate(u, y0)
    ref = np.zeros(300)
    ref[:2] = y0
    for t in range(2, 300):
        ref[t] = 1.5 * ref[t - 1] - 0.7 * ref[t - 2] + u[t - 1] + 0.5 * u[t - 2]
    assert np.allclose(sim, ref, atol=1e-12)
    # one-step prediction uses measured outputs, so noise in y enters
    ym = y + 0.1 * rng.standard_normal(300)
    pred = m.predict(u, ym)
    assert np.isnan(pred[:2]).all()
    assert np.allclose(pred[2:], 1.5 * ym[1:-1] - 0.7 * ym[:-2] + u[1:-1] + 0.5 * u[:-2])
    assert m.dc_gain == pytest.approx(1.5 / 0.2)
    assert np.all(np.abs(m.poles()) < 1)
    with pytest.raises(InputError):
        m.simulate(u, [1.0])


@settings(max_examples=25, deadline=None)
@given(r=st.floats(0.1, 0.9), ang=st.floats(0.0, 3.0), b=st.lists(st.floats(-2, 2), min_size=1, max_size=3),
       seed=st.integers(0, 2 ** 16))
def test_noise_free_data_are_fitted_exactly(r, ang, b, seed):
    a = (-2 * r * np.cos(ang), r * r)  # poles r e^{+-j ang}: stable by construction
    if max(abs(v) for v in b) < 0.1:
        b = [1.0] + list(b[1:])
    u = np.random.default_rng(seed).standard_normal(200)
    y = ArxModel(a, b).simulate(u)
    m = fit_arx(u, y, 2, len(b))
    assert np.allclose(m.a, a, atol=1e-6) and np.allclose(m.b, b, atol=1e-6)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_order_selection_picks_2_2(seed):
    u, y = make_data(seed)
    for crit in ("bic", "validation"):
        sel = select_order(u, y, range(1, 5), range(1, 5), criterion=crit, dt=0.002)
        assert (sel.model.na, sel.model.nb) == (2, 2), (crit, sel.table)
        assert len(sel.table) == 16
    # AIC's penalty is known to let higher orders through sometimes; it must never under-fit
    sel = select_order(u, y, range(1, 5), range(1, 5), criterion="aic")
    assert sel.model.na >= 2 and sel.model.nb >= 2
    assert np.allclose(sel.model.a[:2], A_TRUE, atol=0.1)


def test_errors():
    u, y = make_data(0, n=100)
    with pytest.raises(InputError, match="arx.select"):
        select_order(u, y, criterion="fpe")
    with pytest.raises(InputError, match="arx.nb"):
        fit_arx(u, y, 2, 0)
    with pytest.raises(InputError, match="at least"):
        fit_arx(u[:5], y[:5], 2, 2)
    with pytest.raises(InputError, match="equal length"):
        fit_arx(u, y[:50], 2, 2)
