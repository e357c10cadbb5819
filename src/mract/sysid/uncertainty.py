"""Parameter standard errors of a least-squares fit from its Jacobian, and the identifiability flag.

For residuals r(q) (n samples, p parameters) at the optimum, the Gauss-Newton covariance is

    cov(q) = s^2 (J^T J)^-1,   s^2 = |r|^2 / (n - p)

(Seber and Wild, *Nonlinear Regression*, ch. 2; the inverse taken through the eigenvalues of J^T J,
each floored at 1e-14 of the largest, so a direction the data do not constrain shows as a huge
variance instead of failing or vanishing), and for parameters p = f(q) the delta
method gives cov(p) = F cov(q) F^T with F = df/dq (central differences). For a linear fit
y = Phi theta + e it is the same formula with J = Phi.

A parameter is flagged *not identifiable* when it ends on a bound of the fit or its relative
standard error |SE / value| exceeds `REL_SE_MAX` (50 %): the data then do not pin it down, whatever
value the fit printed.
"""

from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

REL_SE_MAX = 0.5


def covariance(jac: np.ndarray, resid: np.ndarray) -> np.ndarray:
    """s^2 (J^T J)^+ for a Jacobian (n, p) and the residuals (n,) at the optimum."""
    jac = np.asarray(jac, float)
    r = np.asarray(resid, float)
    n, p = jac.shape
    s2 = float(r @ r) / max(n - p, 1)
    w, v = np.linalg.eigh(jac.T @ jac)
    # a direction the data do not constrain: its eigenvalue floored at 1e-14 of the largest, so its
    # variance comes out huge (and its parameters flagged) instead of dropped as a pseudo-inverse would
    w = np.maximum(w, max(float(w.max()), 1e-300) * 1e-14)
    return s2 * (v / w) @ v.T


def delta_method(f: Callable[[np.ndarray], Sequence[float]], q: np.ndarray, cov_q: np.ndarray,
                 rel_step: float = 1e-6) -> np.ndarray:
    """cov of f(q) from cov(q), F = df/dq by central differences."""
    q = np.asarray(q, float)
    f0 = np.asarray(f(q), float)
    jf = np.zeros((f0.size, q.size))
    for j in range(q.size):
        h = rel_step * max(abs(q[j]), 1.0)
        up, dn = q.copy(), q.copy()
        up[j] += h
        dn[j] -= h
        jf[:, j] = (np.asarray(f(up), float) - np.asarray(f(dn), float)) / (2 * h)
    return jf @ cov_q @ jf.T


def summary(names: Sequence[str], values: Sequence[float], cov: np.ndarray, on_bound: Sequence[str] = ()) -> dict:
    """{"standard_errors": {name: SE}, "relative_standard_errors": {name: |SE/value|},
    "not_identifiable": [names on a bound or with relative SE > REL_SE_MAX]}."""
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    out_se, out_rel, flagged = {}, {}, []
    for name, v, e in zip(names, values, se):
        rel = abs(e / v) if v != 0 else math.inf
        out_se[name] = float(e)
        out_rel[name] = float(rel) if math.isfinite(rel) else None
        if name in on_bound or not (rel <= REL_SE_MAX):
            flagged.append(name)
    return {"standard_errors": out_se, "relative_standard_errors": out_rel, "not_identifiable": flagged}
