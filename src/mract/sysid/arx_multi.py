"""Multi-input ARX with an offset, and the estimators that stay unbiased under coloured noise.

Model (paper A eq. 6 with several inputs and a constant):

    y(t) = -a1 y(t-1) - ... - a_na y(t-na) + sum_j sum_k b_jk u_j(t - nk - k + 1) + d

* ``ols``: least squares on the regressors -- consistent only for white equation error (Ljung,
  System Identification, 2nd ed., 7.3).
* ``iv``: instrumental variables (Ljung 7.6, eq. 7.117 ff.): the lagged outputs in the regressors are
  replaced, as instruments, by the outputs of the OLS model simulated from the inputs alone, which
  are uncorrelated with any noise; repeated once with the IV model's own simulation (the second
  stage of Ljung's IV4 without its prefilter). Consistent for any noise independent of the input.
* ``armax``: ``A(q) y = B(q) u + d + C(q) e`` with ``C = 1 + c1 q^-1 + ... + c_nc q^-nc``, by the
  prediction-error method (Ljung 7.2, eq. 7.12): the innovations ``e = (A y - B u - d) / C`` (the
  equation error filtered by ``1/C``, ``scipy.signal.lfilter``) are minimized in the least-squares
  sense by ``scipy.optimize.least_squares`` from the IV estimate, with ``C`` kept minimum phase
  (roots reflected into the unit circle). statsmodels' ``SARIMAX`` with the ARX regressors as exog
  and MA(nc) errors is the same model and was tried first; on 6000 samples it took 17 s against
  0.3 s here, for the same coefficients to 1e-3, so the PEM is ours.

Regressors and the free run are `mract.sysid.arx`'s (one implementation for both models).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mract.errors import InputError
from mract.sysid.arx import free_run, lag, regressors
from mract.sysid.device_models import nrmse

METHODS = ("ols", "iv", "armax")


@dataclass(frozen=True)
class MultiArxModel:
    """``a`` (na), ``b`` (inputs x nb), delay ``nk``, offset ``d``, step ``dt``, noise ``c`` (ARMAX only)."""

    a: tuple
    b: tuple
    nk: int = 1
    d: float = 0.0
    dt: float = 1.0
    c: tuple = ()
    inputs: tuple = ()
    method: str = "ols"

    @property
    def na(self) -> int:
        return len(self.a)

    @property
    def nb(self) -> int:
        return len(self.b[0]) if self.b else 0

    @property
    def lag(self) -> int:
        return lag(self.na, self.nb, self.nk)

    def theta(self) -> np.ndarray:
        return np.r_[self.a, np.ravel(self.b), self.d]

    def simulate(self, U, y0=None) -> np.ndarray:
        """Free run from the inputs ``U`` (samples x inputs); the first ``na`` outputs from ``y0`` if given."""
        U = np.ascontiguousarray(_as_matrix(U))
        n = U.shape[0]
        y = np.zeros(n)
        start = 0
        if y0 is not None:
            start = min(self.na, n)
            y[:start] = np.asarray(y0, dtype=float)[:start]
        b = np.asarray(self.b, dtype=float).reshape(-1, self.nb)
        return free_run(np.asarray(self.a, dtype=float).reshape(-1), b, int(self.nk), U, y, start, float(self.d))

    def predict(self, U, y) -> np.ndarray:
        """One-step-ahead prediction (NaN for the first ``lag`` samples)."""
        phi, _ = regressors(U, y, self.na, self.nb, self.nk, offset=True)
        out = np.full(len(y), np.nan)
        out[self.lag:] = phi @ self.theta()
        return out

    def to_dict(self) -> dict:
        return {"na": self.na, "nb": self.nb, "nk": self.nk, "dt": self.dt, "a": list(self.a),
                "b": [list(r) for r in self.b], "offset": self.d, "c": list(self.c), "inputs": list(self.inputs),
                "method": self.method}

    @classmethod
    def from_dict(cls, d: dict) -> "MultiArxModel":
        return cls(tuple(d["a"]), tuple(tuple(r) for r in d["b"]), int(d["nk"]), float(d.get("offset", 0.0)),
                   float(d["dt"]), tuple(d.get("c", ())), tuple(d.get("inputs", ())), d.get("method", "ols"))


def _as_matrix(U) -> np.ndarray:
    U = np.asarray(U, dtype=float)
    return U[:, None] if U.ndim == 1 else U


def _split_theta(theta, na, nb, m):
    a = tuple(float(v) for v in theta[:na])
    b = tuple(tuple(float(v) for v in theta[na + j * nb: na + (j + 1) * nb]) for j in range(m))
    return a, b, float(theta[na + m * nb])


def fit(U, y, na: int = 2, nb: int = 2, nk: int = 1, dt: float = 1.0, offset: bool = False, method: str = "ols",
        nc: int = 1, inputs: tuple = ()) -> MultiArxModel:
    """Fit the multi-input ARX model by ``method`` (module doc); ``offset`` adds the constant ``d``."""
    meth = str(method).lower()
    if meth not in METHODS:
        raise InputError("--method", method, "one of " + ", ".join(METHODS))
    for name, val, low in (("--na", na, 0), ("--nb", nb, 1), ("--nk", nk, 0), ("--nc", nc, 1)):
        if int(val) != val or val < low:
            raise InputError(name, val, f"an integer >= {low}")
    U = _as_matrix(U)
    y = np.asarray(y, dtype=float)
    if U.shape[0] != y.size or not (np.all(np.isfinite(U)) and np.all(np.isfinite(y))):
        raise InputError("arx.data", f"U {U.shape}, y {y.shape}", "finite inputs and output of equal length")
    m = U.shape[1]
    p = na + m * nb + 1
    if y.size < 3 * p + max(na, nk + nb):
        raise InputError("arx.data", y.size, f"at least {3 * p + max(na, nk + nb)} samples for this order")
    phi, target = regressors(U, y, na, nb, nk, offset=offset)

    def full(theta):
        return np.r_[theta, 0.0] if not offset else theta

    theta, *_ = np.linalg.lstsq(phi, target, rcond=None)
    c: tuple = ()
    if meth in ("iv", "armax"):
        for _ in range(2):
            a, b, d = _split_theta(full(theta), na, nb, m)
            ysim = MultiArxModel(a, b, nk, d, dt).simulate(U)
            zeta, _ = regressors(U, ysim, na, nb, nk, offset=offset)
            theta = np.linalg.solve(zeta.T @ phi, zeta.T @ target)
    if meth == "armax":
        theta, c = _pem_armax(phi, target, theta, int(nc))
    a, b, d = _split_theta(full(theta), na, nb, m)
    return MultiArxModel(a, b, int(nk), d, float(dt), c, tuple(inputs), meth)


def _min_phase(c: np.ndarray) -> np.ndarray:
    """Reflect roots of ``1 + c1 z^-1 + ...`` outside the unit circle inside (same spectrum, stable 1/C)."""
    r = np.roots(np.r_[1.0, c])
    big = np.abs(r) > 1
    if not big.any():
        return c
    r[big] = 1.0 / np.conj(r[big])
    return np.real(np.poly(r))[1:]


def _pem_armax(phi: np.ndarray, target: np.ndarray, theta0: np.ndarray, nc: int):
    """Prediction-error ARMAX from ``theta0``: minimize the innovations ``(target - phi theta) / C``."""
    from scipy.optimize import least_squares
    from scipy.signal import lfilter

    def innov(p):
        return lfilter([1.0], np.r_[1.0, _min_phase(p[-nc:])], target - phi @ p[:-nc])

    p = least_squares(innov, np.r_[theta0, np.zeros(nc)], method="lm", x_scale="jac").x
    return p[:-nc], tuple(float(v) for v in _min_phase(p[-nc:]))


@dataclass(frozen=True)
class Scores:
    """One-step and free-run errors of a model on data."""

    nrmse_one_step: float
    nrmse_free_run: float
    rmse_free_run: float
    n: int
    residuals: np.ndarray = field(repr=False, default=None)

    @property
    def fit_percent(self) -> float:
        return 100.0 * (1.0 - self.nrmse_free_run)


def score(model: MultiArxModel, U, y) -> Scores:
    """Scores from the first full-regressor sample; the free run starts from the measured first outputs."""
    U = _as_matrix(U)
    y = np.asarray(y, dtype=float)
    s = model.lag
    one = model.predict(U, y)[s:]
    sim = model.simulate(U, y[: model.na])[s:]
    ys = y[s:]
    rm = float(np.sqrt(np.mean((ys - sim) ** 2)))
    resid = ys - one
    if model.c:  # ARMAX: the residuals to test are the innovations, the equation error filtered by 1/C
        from scipy.signal import lfilter

        resid = lfilter([1.0], np.r_[1.0, model.c], resid)
    return Scores(nrmse(ys, one), nrmse(ys, sim) if math.isfinite(rm) else math.inf, rm, int(ys.size), resid)


def select_order_with(method: str, u, y, max_order: int = 4, nk: int = 1, criterion: str = "bic", dt: float = 1.0,
                      split: float = 0.7, nc: int = 1, rel_tol: float = 0.01):
    """`arx.select_order` for IV and ARMAX: every candidate (na, nb) in 1..max_order is fitted by
    `method` itself and scored on its own one-step residuals (ARMAX: the innovations, `score`), so
    the order is chosen for the estimator that will be used (an OLS search picks the high orders that
    model coloured noise, where IV diverges). aic/bic: N ln(sigma^2) + {2, ln N} p with p = na + nb
    (+ nc for ARMAX); validation: the free-run RMSE on the last 1 - split (the smallest na + nb within
    1 + rel_tol of the best). Candidates whose fit fails or is not finite are skipped."""
    from mract.sysid.arx import CRITERIA, OrderSelection, fit_arx

    crit = str(criterion).lower()
    if crit not in CRITERIA:
        raise InputError("arx.select", criterion, "one of " + ", ".join(CRITERIA))
    if method not in METHODS:
        raise InputError("--method", method, "one of " + ", ".join(METHODS))
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    L = lag(max_order, max_order, nk)
    s = int(round(split * y.size))
    table = []
    for na in range(1, max_order + 1):
        for nb in range(1, max_order + 1):
            try:
                if crit == "validation":
                    m = fit(u[:s, None], y[:s], na, nb, nk, dt, False, method, nc)
                    seg0 = s - L
                    sim = m.simulate(u[seg0:, None], y[seg0:seg0 + na])[L:]
                    value = float(np.sqrt(np.mean((y[s:] - sim) ** 2)))
                else:
                    m = fit(u[:, None], y, na, nb, nk, dt, False, method, nc)
                    r = score(m, u[:, None], y).residuals[L - m.lag:]
                    n = r.size
                    p = na + nb + (nc if method == "armax" else 0)
                    sigma2 = float(np.mean(r ** 2))
                    value = n * math.log(max(sigma2, 1e-300)) + (2.0 * p if crit == "aic" else p * math.log(n))
            except (ValueError, np.linalg.LinAlgError, FloatingPointError):
                continue
            if math.isfinite(value):
                table.append({"na": na, "nb": nb, "score": value})
    if not table:
        raise InputError("--method", method, f"a method that fits some order up to --max-order {max_order} here")
    if crit == "validation":
        top = min(r["score"] for r in table)
        best = min((r for r in table if r["score"] <= top * (1.0 + rel_tol)), key=lambda r: (r["na"] + r["nb"], r["score"]))
    else:
        best = min(table, key=lambda r: (r["score"], r["na"] + r["nb"]))
    return OrderSelection(fit_arx(u, y, best["na"], best["nb"], nk, dt), crit, float(best["score"]), table)
