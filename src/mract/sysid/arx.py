"""ARX models: least-squares fit, free-run simulation, one-step prediction, order selection.

Paper A eq. 6 (``000_5da9eaf06bc4ebbb.txt``) estimates the clutch torque from the static torque with

    y(t) = -a1 y(t-1) - ... - a_na y(t-na) + b1 u(t-nk) + ... + b_nb u(t-nk-nb+1)

(paper A writes nk = 1: ``b1 T_s(t-1) + ... + bm T_s(t-m)``; nk is the input delay in samples).
In operator form ``A(q) y = B(q) q^-nk u + e`` with ``A = 1 + a1 q^-1 + ...`` and
``B = b1 + b2 q^-1 + ...``. Least squares on the regressors ``[-y(t-1..t-na), u(t-nk..t-nk-nb+1)]``
is the consistent estimator when the disturbance ``e`` is white *equation* error (the ARX noise
model, Ljung, System Identification, ch. 4 and 7); pure output noise biases it, as it does for any
equation-error method.

Paper A runs the identified model as an estimator fed only by the input, so the headline metric is
the *free-run* simulation error (``ArxModel.simulate``), beside the one-step prediction error
(``ArxModel.predict``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable

import numpy as np
from numba import njit

from mract.errors import InputError

CRITERIA = ("aic", "bic", "validation")


@njit(cache=True)
def free_run(a: np.ndarray, b: np.ndarray, nk: int, U: np.ndarray, y: np.ndarray, start: int,
             d: float = 0.0) -> np.ndarray:
    """y[t] = d - sum_i a_i y[t-i] + sum_k sum_j b[j, k] u_j[t-nk-k] for t >= start, in place; y[:start]
    given; y = u = 0 before sample 0. b: (inputs, nb); U: (samples, inputs). Both ARX models run on it."""
    na = a.shape[0]
    nb = b.shape[1]
    for t in range(start, U.shape[0]):
        acc = d
        for i in range(na):
            if t - 1 - i >= 0:
                acc -= a[i] * y[t - 1 - i]
        for k in range(nb):
            s = t - nk - k
            if s >= 0:
                dot = 0.0
                for j in range(U.shape[1]):
                    dot += b[j, k] * U[s, j]
                acc += dot
        y[t] = acc
    return y


def lag(na: int, nb: int, nk: int) -> int:
    """First sample index whose regressors all lie inside the data."""
    return max(na, nk + nb - 1, 0)


def regressors(U: np.ndarray, y: np.ndarray, na: int, nb: int, nk: int = 1, start: int | None = None,
               offset: bool = False):
    """Regressor matrix ``Phi`` and target ``y[start:]`` of eq. 6 with inputs U (samples x inputs):
    rows ``[-y(t-1..t-na), u_1(t-nk..t-nk-nb+1), ..., u_m(..)]``, and a column of ones with ``offset``."""
    U = np.asarray(U, dtype=float)
    U = U[:, None] if U.ndim == 1 else U
    y = np.asarray(y, dtype=float)
    s = lag(na, nb, nk) if start is None else start
    n = y.size
    cols = [-y[s - i:n - i] for i in range(1, na + 1)]
    for j in range(U.shape[1]):
        cols += [U[s - nk - k:n - nk - k, j] for k in range(nb)]
    if offset:
        cols.append(np.ones(n - s))
    phi = np.column_stack(cols) if cols else np.empty((n - s, 0))
    return phi, y[s:]


@dataclass(frozen=True)
class ArxMetrics:
    """Errors of a model on data (evaluated from the first sample with full regressors on)."""

    rmse_one_step: float
    rmse_free_run: float
    fit_percent_free_run: float  # 100 (1 - |y - y_sim| / |y - mean y|), the NRMSE "fit"
    n_samples: int

    def to_dict(self) -> dict:
        return {"rmse_one_step": self.rmse_one_step, "rmse_free_run": self.rmse_free_run,
                "fit_percent_free_run": self.fit_percent_free_run, "n_samples": self.n_samples}


@dataclass(frozen=True)
class ArxModel:
    """ARX model of paper A eq. 6: coefficients ``a`` (a1..a_na), ``b`` (b1..b_nb), delay ``nk``, step ``dt``."""

    a: tuple
    b: tuple
    nk: int = 1
    dt: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "a", tuple(float(v) for v in self.a))
        object.__setattr__(self, "b", tuple(float(v) for v in self.b))

    @property
    def na(self) -> int:
        return len(self.a)

    @property
    def nb(self) -> int:
        return len(self.b)

    @property
    def lag(self) -> int:
        return lag(self.na, self.nb, self.nk)

    @property
    def dc_gain(self) -> float:
        """Steady-state gain ``B(1) / A(1) = sum b / (1 + sum a)``."""
        den = 1.0 + sum(self.a)
        return math.inf if den == 0.0 else sum(self.b) / den

    def poles(self) -> np.ndarray:
        """Roots of ``z^na + a1 z^(na-1) + ... + a_na`` (stable when all lie inside the unit circle)."""
        return np.roots(np.r_[1.0, self.a]) if self.na else np.empty(0)

    def simulate(self, u, y0=None) -> np.ndarray:
        """Free-run simulation (the estimator as paper A runs it): the output feeds back, not data.

        Without ``y0`` the system is at rest before ``u[0]`` (``y = u = 0`` for ``t < 0``) and every
        sample is simulated. With ``y0`` (the first ``na`` outputs, e.g. measured ones) those are
        kept and the simulation starts at sample ``na``; the input before ``u[0]`` is taken as zero.
        """
        u = np.ascontiguousarray(u, dtype=float)
        y = np.zeros(u.size)
        start = 0
        if y0 is not None:
            y0 = np.asarray(y0, dtype=float).ravel()
            if y0.size != self.na:
                raise InputError("arx.y0", y0.size, f"{self.na} initial outputs (na)")
            start = min(self.na, u.size)
            y[:start] = y0[:start]
        return free_run(np.asarray(self.a, dtype=float), np.asarray(self.b, dtype=float)[None, :], int(self.nk),
                        u[:, None], y, start)

    def predict(self, u, y) -> np.ndarray:
        """One-step-ahead prediction from measured ``y`` and ``u``; NaN for the first ``lag`` samples."""
        u = np.asarray(u, dtype=float)
        y = np.asarray(y, dtype=float)
        out = np.full(y.size, np.nan)
        if y.size > self.lag:
            phi, _ = regressors(u, y, self.na, self.nb, self.nk)
            out[self.lag:] = phi @ np.r_[self.a, self.b]
        return out

    def metrics(self, u, y) -> ArxMetrics:
        """One-step and free-run RMSE (free run started from the measured first ``na`` outputs)."""
        u = np.asarray(u, dtype=float)
        y = np.asarray(y, dtype=float)
        s = self.lag
        one = self.predict(u, y)[s:]
        sim = self.simulate(u, y[: self.na])[s:]
        ys = y[s:]
        rmse1 = float(np.sqrt(np.mean((ys - one) ** 2)))
        rmse_fr = float(np.sqrt(np.mean((ys - sim) ** 2)))
        den = float(np.linalg.norm(ys - ys.mean()))
        fit = float(100.0 * (1.0 - np.linalg.norm(ys - sim) / den)) if den > 0 else float("nan")
        return ArxMetrics(rmse1, rmse_fr, fit, int(ys.size))

    def to_dict(self) -> dict:
        return {"na": self.na, "nb": self.nb, "nk": self.nk, "dt": self.dt, "a": list(self.a), "b": list(self.b)}


def _check_orders(na: int, nb: int, nk: int) -> None:
    if int(na) != na or na < 0:
        raise InputError("arx.na", na, "an integer >= 0")
    if int(nb) != nb or nb < 1:
        raise InputError("arx.nb", nb, "an integer >= 1")
    if int(nk) != nk or nk < 0:
        raise InputError("arx.nk", nk, "an integer >= 0")


def _check_data(u: np.ndarray, y: np.ndarray, needed: int) -> None:
    if u.ndim != 1 or y.ndim != 1 or u.size != y.size:
        raise InputError("arx.data", f"u {u.shape}, y {y.shape}", "two 1-D arrays of equal length")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise InputError("arx.data", "non-finite values", "finite numbers")
    if u.size < needed:
        raise InputError("arx.data", u.size, f"at least {needed} samples for this order")


def fit_arx(u, y, na: int = 2, nb: int = 2, nk: int = 1, dt: float = 1.0, start: int | None = None) -> ArxModel:
    """Least-squares ARX fit of paper A eq. 6 (minimizes the one-step equation error).

    ``start``: first sample used as a target (default: the first with full regressors); a common
    start lets models of different order be compared on the same samples.
    """
    _check_orders(na, nb, nk)
    na, nb, nk = int(na), int(nb), int(nk)
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    s = lag(na, nb, nk) if start is None else int(start)
    _check_data(u, y, s + na + nb + 1)
    phi, target = regressors(u, y, na, nb, nk, s)
    theta, *_ = np.linalg.lstsq(phi, target, rcond=None)
    return ArxModel(tuple(theta[:na]), tuple(theta[na:]), nk, float(dt))


@dataclass(frozen=True)
class OrderSelection:
    """Result of ``select_order``: the chosen ``model`` (refit on all data) and every candidate's score."""

    model: ArxModel
    criterion: str
    score: float
    table: list = field(default_factory=list)  # dicts: na, nb, score (+ rmse_validation / sigma2)

    def to_dict(self) -> dict:
        return {"criterion": self.criterion, "na": self.model.na, "nb": self.model.nb, "score": self.score,
                "candidates": self.table}


def select_order(u, y, na_range: Iterable[int] = range(1, 5), nb_range: Iterable[int] = range(1, 5), nk: int = 1,
                 criterion: str = "bic", dt: float = 1.0, split: float = 0.7, rel_tol: float = 0.01) -> OrderSelection:
    """Choose (na, nb) over the given ranges.

    * ``aic``: ``N ln(sigma^2) + 2 p``; ``bic``: ``N ln(sigma^2) + p ln N`` (Akaike 1974; Schwarz 1978),
      with ``sigma^2`` the mean squared one-step residual of the fit on all data, every candidate fitted
      and scored on the same samples, ``p = na + nb``.
    * ``validation``: fit on the first ``split`` of the data, free-run simulate the rest (started from
      the measured outputs just before it) and score its RMSE; the smallest ``na + nb`` whose RMSE is
      within ``(1 + rel_tol)`` of the best wins (parsimony: higher orders barely differ on noise).

    The chosen order is then refit on all data.
    """
    crit = str(criterion).lower()
    if crit not in CRITERIA:
        raise InputError("arx.select", criterion, "one of " + ", ".join(CRITERIA))
    nas, nbs = sorted(set(int(v) for v in na_range)), sorted(set(int(v) for v in nb_range))
    if not nas or not nbs:
        raise InputError("arx.orders", (nas, nbs), "non-empty ranges of na and nb")
    for na in nas:
        for nb in nbs:
            _check_orders(na, nb, nk)
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    L = max(lag(na, nb, nk) for na in nas for nb in nbs)
    pmax = max(nas) + max(nbs)
    _check_data(u, y, L + pmax + 2)
    table = []
    if crit in ("aic", "bic"):
        n = y.size - L
        for na in nas:
            for nb in nbs:
                m = fit_arx(u, y, na, nb, nk, dt, start=L)
                phi, target = regressors(u, y, na, nb, nk, L)
                sigma2 = float(np.mean((target - phi @ np.r_[m.a, m.b]) ** 2))
                p = na + nb
                pen = 2.0 * p if crit == "aic" else p * math.log(n)
                score = n * math.log(max(sigma2, 1e-300)) + pen
                table.append({"na": na, "nb": nb, "score": score, "sigma2": sigma2})
        best = min(table, key=lambda r: (r["score"], r["na"] + r["nb"]))
    else:
        if not 0.1 <= split <= 0.95:
            raise InputError("arx.split", split, "a fraction in [0.1, 0.95]")
        s = int(round(split * y.size))
        if s < L + pmax + 2 or y.size - s < 2 * L + 2:
            raise InputError("arx.data", y.size, "enough samples for both the estimation and validation parts")
        for na in nas:
            for nb in nbs:
                m = fit_arx(u[:s], y[:s], na, nb, nk, dt, start=L)
                seg0 = s - L
                sim = m.simulate(u[seg0:], y[seg0:seg0 + na])[L:]
                rmse = float(np.sqrt(np.mean((y[s:] - sim) ** 2)))
                if not math.isfinite(rmse):
                    rmse = math.inf
                table.append({"na": na, "nb": nb, "score": rmse, "rmse_validation": rmse})
        top = min(r["score"] for r in table)
        near = [r for r in table if r["score"] <= top * (1.0 + rel_tol)]
        best = min(near, key=lambda r: (r["na"] + r["nb"], r["score"]))
    model = fit_arx(u, y, best["na"], best["nb"], nk, dt)
    return OrderSelection(model, crit, float(best["score"]), table)
