"""Identified models of a bench: what the bench procedures (`mract.sysid.bench`) produce from what a rig
records, and what every controller may know about that bench.

* `MonotoneMap` -- identified monotone static maps (current -> torque, current -> Hall, Hall -> torque)
  with inverses;
* `StaticHallEstimator` -- paper A eq. 3-5: T_s = k B with tau_y = c B (Bingham, linear in B). The
  Hall reading is tared at zero current (V0) and k (geometry, c and the sensor's sensitivity in one
  constant) is fitted by least squares to the torque sensor on an identification record;
* `BinghamHallEstimator` -- the same static map with the fluid's full MRF-132DG yield curve;
* `BenchModels` -- all of the above for one bench, plus the amplifier's datasheet ratings.

The estimators that run inside a controller tick on these models (`ArxEstimator`,
`CurrentModelEstimator`) live in `mract.control.estimators`, one layer up.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from mract.errors import InputError
from mract.sysid.arx import ArxModel


class MonotoneMap:
    """Piecewise-linear increasing map y(x) through identified points, linear beyond the ends.

    Points are sorted by x and made strictly increasing in y (a running maximum plus a tiny step),
    so `inverse` is a function too.
    """

    def __init__(self, x, y):
        x = np.asarray(x, dtype=float).ravel()
        y = np.asarray(y, dtype=float).ravel()
        if x.size != y.size or x.size < 2:
            raise InputError("map.points", f"{x.size} x, {y.size} y", "two equal arrays of >= 2 points")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise InputError("map.points", "non-finite values", "finite numbers")
        order = np.argsort(x)
        x, y = x[order], y[order]
        keep = np.r_[True, np.diff(x) > 1e-12 * max(1.0, float(np.ptp(x)))]
        x, y = x[keep], y[keep]
        eps = 1e-9 * max(1.0, float(np.ptp(y)))
        for k in range(1, y.size):
            if y[k] <= y[k - 1]:
                y[k] = y[k - 1] + eps
        self.x, self.y = x, y
        self._xl, self._yl = x.tolist(), y.tolist()
        self._n = x.size

    def _segment(self, keys: list, v: float) -> int:
        """Index of the segment of sorted `keys` holding v (the end segments extrapolate)."""
        k = bisect.bisect_right(keys, v) - 1
        return 0 if k < 0 else (self._n - 2 if k > self._n - 2 else k)

    def __call__(self, v: float) -> float:
        xl, yl = self._xl, self._yl
        k = self._segment(xl, v)
        x0, x1 = xl[k], xl[k + 1]
        return yl[k] + (yl[k + 1] - yl[k]) * (v - x0) / (x1 - x0)

    def inverse(self, w: float) -> float:
        xl, yl = self._xl, self._yl
        k = self._segment(yl, w)
        y0, y1 = yl[k], yl[k + 1]
        return xl[k] + (xl[k + 1] - xl[k]) * (w - y0) / (y1 - y0)

    def slope(self, v: float) -> float:
        """dy/dx of the segment holding v."""
        xl, yl = self._xl, self._yl
        k = self._segment(xl, v)
        return (yl[k + 1] - yl[k]) / (xl[k + 1] - xl[k])

    def evaluate(self, v) -> np.ndarray:
        """Vectorized __call__."""
        v = np.asarray(v, dtype=float)
        out = np.interp(v, self.x, self.y)
        lo, hi = v < self.x[0], v > self.x[-1]
        s0 = (self.y[1] - self.y[0]) / (self.x[1] - self.x[0])
        s1 = (self.y[-1] - self.y[-2]) / (self.x[-1] - self.x[-2])
        out = np.where(lo, self.y[0] + s0 * (v - self.x[0]), out)
        return np.where(hi, self.y[-1] + s1 * (v - self.x[-1]), out)

    def inverse_evaluate(self, w) -> np.ndarray:
        """Vectorized inverse."""
        w = np.asarray(w, dtype=float)
        out = np.interp(w, self.y, self.x)
        lo, hi = w < self.y[0], w > self.y[-1]
        s0 = (self.x[1] - self.x[0]) / (self.y[1] - self.y[0])
        s1 = (self.x[-1] - self.x[-2]) / (self.y[-1] - self.y[-2])
        out = np.where(lo, self.x[0] + s0 * (w - self.y[0]), out)
        return np.where(hi, self.x[-1] + s1 * (w - self.y[-1]), out)

    def to_dict(self) -> dict:
        return {"x": self.x.tolist(), "y": self.y.tolist()}


@dataclass
class StaticHallEstimator:
    """Paper A eq. 3-5: T_s = k (V - V0), the Bingham torque of a yield stress linear in B."""

    k_Nm_per_V: float
    v0_V: float

    def __call__(self, hall_V: float) -> float:
        return self.k_Nm_per_V * (hall_V - self.v0_V)

    @classmethod
    def fit(cls, hall_V, torque_Nm, v0_V: float) -> "StaticHallEstimator":
        """Least squares through the origin of torque on (V - V0)."""
        x = np.asarray(hall_V, dtype=float) - v0_V
        y = np.asarray(torque_Nm, dtype=float)
        den = float(x @ x)
        if not den > 0:
            raise InputError("hall data", "no field excursion", "a record with nonzero Hall signal")
        return cls(float(x @ y) / den, float(v0_V))


def _tau_mrf132dg_kpa(b: float) -> float:
    """MRF-132DG yield stress fit (REFERENCE.md, kPa; |B| clipped at the fit's peak), scalar and fast."""
    b = abs(b)
    if b > 1.1643388566:
        b = 1.1643388566
    return (((52.962 * b - 176.51) * b + 158.79) * b + 13.708) * b + 0.1442


@dataclass
class BinghamHallEstimator:
    """Static Bingham torque from the Hall field with the fluid's nominal yield curve:
    T_s = k tau_y(s (V - V0)) + T0 (paper B eq. 5 / paper A eq. 3 with MRF-132DG's tau_y(B) in place
    of paper A's straight line; tau_y is the fluid's datasheet fit, k, s and T0 are identified).
    """

    k_Nm_per_kPa: float
    s_T_per_V: float
    t0_Nm: float
    v0_V: float

    def __call__(self, hall_V: float) -> float:
        return self.k_Nm_per_kPa * _tau_mrf132dg_kpa(self.s_T_per_V * (hall_V - self.v0_V)) + self.t0_Nm

    @classmethod
    def fit(cls, hall_V, torque_Nm, v0_V: float) -> "BinghamHallEstimator":
        """Least squares over s (1-D search, k and T0 linear for each s)."""
        x = np.asarray(hall_V, dtype=float) - v0_V
        y = np.asarray(torque_Nm, dtype=float)
        if not np.ptp(x) > 0:
            raise InputError("hall data", "no field excursion", "a record with nonzero Hall signal")
        b = np.clip(np.abs(x), 0, None)

        def solve(sv):
            bb = np.minimum(b * sv, 1.1643388566)
            tau = (((52.962 * bb - 176.51) * bb + 158.79) * bb + 13.708) * bb + 0.1442
            phi = np.c_[tau, np.ones_like(tau)]
            coef, *_ = np.linalg.lstsq(phi, y, rcond=None)
            return float(np.sum((phi @ coef - y) ** 2)), coef

        # s maps the reading's span onto 0..1.16 T at most; search it on a log grid, then refine
        smax = 1.1643388566 / float(np.max(b))
        grid = smax * np.logspace(-2, 0, 61)
        errs = [solve(v)[0] for v in grid]
        j = int(np.argmin(errs))
        lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
        for _ in range(40):  # golden-section refinement
            m1, m2 = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
            if solve(m1)[0] < solve(m2)[0]:
                hi = m2
            else:
                lo = m1
        sv = 0.5 * (lo + hi)
        coef = solve(sv)[1]
        return cls(float(coef[0]), float(sv), float(coef[1]), float(v0_V))


@dataclass
class BenchModels:
    """Everything the torque controllers may know about one bench, identified from its sensors
    (`mract.sysid.bench.identify_bench`) plus the amplifier's datasheet ratings."""

    dt: float
    current_limit_A: float  # the amplifier's rating (a datasheet value, not hidden plant physics)
    supply_voltage_V: float
    sweep: "SweepData"  # mract.sysid.bench.SweepData, the staircase record
    torque_of_current: MonotoneMap  # ascending branch, from the torque sensor
    coil_tau_s: float  # L/R from the current monitor on the amplifier's rail
    creep_fraction: float = 0.0  # slow part f of the field, from a long current step (identify_creep)
    creep_tau_s: float = 0.0  # its time constant tau_c (0: none found)
    coil_resistance_ohm: float = 0.0
    current_lag_s: float = 0.0  # the current loop's first-order lag (small unsaturated step)
    eddy_lag_s: float = 0.0  # the field's eddy-current lag (seen on the torque sensor and the Hall)
    torque_noise_Nm: float = 0.0  # torque sensor noise, std at rest
    torque_floor_Nm: float = 0.0  # the zero-field torque (drag + zero-field yield): the least it can give
    torque_ceiling_Nm: float = math.inf  # the torque at the rated current: the most it can give
    has_hall: bool = False
    hall_v0_V: float = 0.0
    hall_noise_V: float = 0.0  # Hall reading noise, std at rest
    hall_of_current_up: MonotoneMap | None = None
    hall_of_current_down: MonotoneMap | None = None
    torque_of_hall: MonotoneMap | None = None
    hall_sensor_lag_s: float = 0.0  # the Hall sensor's own first-order lag (its bandwidth)
    torque_lag_s: float = 0.0  # first-order lag from current to the torque sensor
    static_hall: "BinghamHallEstimator | StaticHallEstimator | None" = None
    arx: ArxModel | None = None
    extra: dict = field(default_factory=dict)

    @property
    def coil_inductance_H(self) -> float:
        return self.coil_tau_s * self.coil_resistance_ohm

    def gain_at(self, torque_Nm: float) -> float:
        """Identified small-signal dT/di at a torque level, N m/A."""
        return self.torque_of_current.slope(self.torque_of_current.inverse(torque_Nm))
