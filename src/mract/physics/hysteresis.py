"""Ferromagnetic hysteresis of the clutch's magnetic circuit, seen from the coil current.

Two models, both as numba-compiled steps that the simulator kernel calls and Python can call too:

* Bouc-Wen (Bouc 1967, Wen 1976): dz = A dx - beta |dx| |z|^(n-1) z - gamma dx |z|^n, output
  y = x - (1 - alpha) z. With x the coil current in A, y is the "effective" current that the
  saturating B(i) curve sees. z is the bounded, *leading* (elastic, friction-sense) variable: it flips
  to +-z_max soon after each reversal, so x - z is the lagging (plastic) part, and subtracting it
  gives the magnetic sense: after a positive excursion z = -z_max at x = 0, so y = (1 - alpha) z_max
  > 0 is remanence, and the ascending branch lies below the descending one. alpha = 1: no loop.
* Discrete Preisach (Mayergoyz 1991): a triangular grid of relays with up/down switching currents
  a >= b on [-span, span]; each relay is +1 above a, -1 below b, else keeps its state; output is the
  weighted sum, scaled so the saturated output is +-span. Gaussian weights around the diagonal
  (width w) give a narrow loop with rounded corners.

Both are rate-independent; rate dependence comes from the eddy-current lag placed after them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def bouc_wen_step(z: float, dx: float, a: float, beta: float, gamma: float, n: float) -> float:
    """One explicit step of the Bouc-Wen internal variable for an input increment dx.

    Sub-steps keep the explicit update stable when dx is large compared to the loop width 1/beta.
    """
    steps = 1 + int(abs(dx) * (beta + abs(gamma)) * 4.0)
    h = dx / steps
    for _ in range(steps):
        az = abs(z)
        zn1 = az ** (n - 1.0) if n != 1.0 else 1.0
        z += a * h - beta * abs(h) * zn1 * z - gamma * h * zn1 * az
    return z


def preisach_grid(span: float, cells: int, width: float):
    """Relay thresholds (up a, down b, a >= b) and normalized weights of a discrete Preisach model."""
    levels = np.linspace(-span, span, cells)
    ups, downs, weights = [], [], []
    for i, a in enumerate(levels):
        for b in levels[: i + 1]:
            ups.append(a)
            downs.append(b)
            weights.append(math.exp(-(((a - b) / width) ** 2)))
    w = np.asarray(weights)
    return np.asarray(ups), np.asarray(downs), w / w.sum()


@njit(cache=True)
def preisach_step(state: np.ndarray, x: float, ups: np.ndarray, downs: np.ndarray, weights: np.ndarray,
                  span: float) -> float:
    """Update relay states in place for input x and return the output in the input's units."""
    out = 0.0
    for k in range(state.shape[0]):
        if x >= ups[k]:
            state[k] = 1.0
        elif x <= downs[k]:
            state[k] = -1.0
        out += weights[k] * state[k]
    return out * span


def bouc_wen_response(x: np.ndarray, alpha: float, a: float, beta: float, gamma: float, n: float,
                      z0: float = 0.0) -> np.ndarray:
    """Bouc-Wen output y = x - (1 - alpha) z along an input sequence (for fitting and plots)."""
    z = z0
    y = np.empty_like(np.asarray(x, dtype=float))
    prev = float(x[0])
    for k, xk in enumerate(np.asarray(x, dtype=float)):
        z = bouc_wen_step(z, xk - prev, a, beta, gamma, n)
        prev = xk
        y[k] = xk - (1.0 - alpha) * z
    return y


def preisach_response(x: np.ndarray, span: float, cells: int, width: float,
                      weights: np.ndarray | None = None) -> np.ndarray:
    """Preisach output along an input sequence, starting from the demagnetized (alternating) state."""
    ups, downs, w = preisach_grid(span, cells, width)
    if weights is not None:
        w = np.asarray(weights, dtype=float)
    state = np.where(np.arange(ups.size) % 2 == 0, 1.0, -1.0)
    return np.array([preisach_step(state, float(xk), ups, downs, w, span) for xk in np.asarray(x, dtype=float)])
