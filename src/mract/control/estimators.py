"""Torque estimators and the bench identification that builds them.

Controllers see only sensors and what these estimators were identified from (bench runs read from
the sensors and the amplifier's monitors), never the plant's config:

* `StaticHallEstimator` -- paper A eq. 3-5: T_s = k B with tau_y = c B (Bingham, linear in B). The
  Hall reading is tared at zero current (V0) and k (geometry, c and the sensor's sensitivity in one
  constant) is fitted by least squares to the torque sensor on an identification record.
* `ArxEstimator` -- paper A eq. 6: T^(t) = -a1 T^(t-1) ... + b1 T_s(t-1) ..., run online in free run.
* `CurrentModelEstimator` -- paper B's current-driven model (Fig. 5): a static Bingham map T(i),
  identified from a static current sweep on the torque sensor, driven through a first-order lag
  tau_m (the coil's L/R, identified from the amplifier's voltage and current monitors) -- the
  field build-up the designers model; the eddy-current lag of the iron is what it lacks. A fraction
  f of the field follows the current only with a slow time constant tau_c (the "torque creep" of
  paper B section 4, "magnetic flux relaxation"), identified from a long current step read on the
  torque sensor (`identify_creep`).
* `MonotoneMap` -- identified monotone static maps (current -> Hall, Hall -> torque) with inverses,
  used by mract's controller.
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


class ArxEstimator:
    """Paper A eq. 6 run online: T^(t) = -sum a_j T^(t-j) + sum b_j T_s(t-nk-j+1), in free run.

    `step(ts)` takes the static estimate T_s of this tick and returns T^ for this tick; the state is
    the past estimates and inputs (zero before the first call, or `reset(y0)` to a steady value).
    """

    def __init__(self, model: ArxModel, static=None):
        self.model = model
        self.static = static
        self.a = list(model.a)
        self.b = list(model.b)
        self.nk = int(model.nk)
        self.reset()

    def reset(self, y0: float = 0.0, u0: float | None = None) -> None:
        na, nb = len(self.a), len(self.b)
        if u0 is None:
            u0 = y0 / self.model.dc_gain if self.model.dc_gain not in (0.0, math.inf) else 0.0
        self.y = [float(y0)] * max(na, 1)  # y[0] = T^(t-1)
        self.u = [float(u0)] * (nb + self.nk)  # u[0] = T_s(t), u[1] = T_s(t-1), ...

    def step(self, ts: float) -> float:
        u = self.u
        u.insert(0, ts)
        u.pop()
        acc = 0.0
        for j, aj in enumerate(self.a):
            acc -= aj * self.y[j]
        for j, bj in enumerate(self.b):
            acc += bj * u[self.nk + j]
        if self.a:
            self.y.insert(0, acc)
            self.y.pop()
        return acc

    def from_hall(self, hall_V: float) -> float:
        return self.step(self.static(hall_V))


class CurrentModelEstimator:
    """Paper B's current-driven torque model, with the slow field part when one was identified.

    In equivalent-current units (x: the current whose static field equals the present field),
    exact ZOH steps of

        x_f' = (i - x_f) / tau_m          the field build-up (coil L/R)
        x_s' = (i - x_s) / tau_c          the slow after-effect ("torque creep", paper B sec. 4)
        x    = (1 - f) x_f + f x_s,       T^ = T_s(x)

    T_s is the static map identified from a current sweep on the torque sensor (paper B eq. 5's
    role: the Bingham torque of the magnetic circuit's field); f = 0 gives the plain lag model.
    """

    def __init__(self, static_map: MonotoneMap, tau_s: float, dt: float, creep_fraction: float = 0.0,
                 creep_tau_s: float = 0.0):
        if not tau_s >= 0:
            raise InputError("model.tau_s", tau_s, ">= 0 s")
        if not 0.0 <= creep_fraction < 1.0:
            raise InputError("model.creep_fraction", creep_fraction, "0 <= f < 1")
        if not creep_tau_s >= 0:
            raise InputError("model.creep_tau_s", creep_tau_s, ">= 0 s")
        self.map = static_map
        self.tau_s = float(tau_s)
        self.decay = math.exp(-dt / tau_s) if tau_s > 0 else 0.0
        self.f = float(creep_fraction) if creep_tau_s > 0 else 0.0
        self.creep_tau_s = float(creep_tau_s)
        self.decay_c = math.exp(-dt / creep_tau_s) if creep_tau_s > 0 else 0.0
        self.reset()

    def reset(self, i0: float = 0.0) -> None:
        self.x_f = float(i0)
        self.x_s = float(i0)
        self.x = float(i0)

    def step(self, i_A: float) -> float:
        """Advance one tick with the current held at i_A; returns the torque at the tick's end."""
        self.x_f = i_A + (self.x_f - i_A) * self.decay
        if self.f > 0.0:
            self.x_s = i_A + (self.x_s - i_A) * self.decay_c
            self.x = (1.0 - self.f) * self.x_f + self.f * self.x_s
        else:
            self.x = self.x_f
        return self.map(self.x)

    def torque(self) -> float:
        return self.map(self.x)


# --------------------------------------------------------------------------------------------------
# bench identification (open-loop runs read from the sensors and monitors only)


@dataclass
class SweepData:
    """A static staircase: per level the commanded current and the settled sensor means."""

    i_cmd_A: np.ndarray
    i_meas_A: np.ndarray
    hall_V: np.ndarray
    torque_Nm: np.ndarray
    rising: np.ndarray  # True on the ascending half
    # per control tick: the measured current, the level index and the "settled" averaging mask
    i_tick_A: np.ndarray | None = None
    level: np.ndarray | None = None
    settled: np.ndarray | None = None
    dt: float = 0.0

    def equivalent_current(self, creep_fraction: float, creep_tau_s: float) -> np.ndarray:
        """Per level, the model's field state x = (1 - f) i + f x_s averaged like the sensors.

        x_s' = (i - x_s)/tau_c is run over the measured current of the whole staircase (exact ZOH
        steps), so a level's torque is paired with the field the slow part had really reached
        (the fast part, tau_m ~ ms, has settled within each hold). f = 0 gives i_meas_A itself.
        """
        if not creep_fraction > 0 or not creep_tau_s > 0 or self.i_tick_A is None:
            return self.i_meas_A.copy()
        i = self.i_tick_A
        a = math.exp(-self.dt / creep_tau_s)
        # x_s[k] after tick k with i[k] held: the exact first-order recursion, as a linear filter
        from scipy.signal import lfilter

        xs = lfilter([1.0 - a], [1.0, -a], i)
        x = (1.0 - creep_fraction) * i + creep_fraction * xs
        n = self.i_meas_A.size
        return np.array([x[(self.level == j) & self.settled].mean() for j in range(n)])


@dataclass
class BenchModels:
    """Everything the torque controllers may know about one bench, identified from its sensors."""

    dt: float
    current_limit_A: float  # the amplifier's rating (a datasheet value, not hidden plant physics)
    supply_voltage_V: float
    sweep: SweepData
    torque_of_current: MonotoneMap  # ascending branch, from the torque sensor
    coil_tau_s: float  # L/R from the voltage and current monitors
    creep_fraction: float = 0.0  # slow part f of the field, from a long current step (identify_creep)
    creep_tau_s: float = 0.0  # its time constant tau_c (0: none found)
    has_hall: bool = False
    hall_v0_V: float = 0.0
    hall_of_current_up: MonotoneMap | None = None
    hall_of_current_down: MonotoneMap | None = None
    torque_of_hall: MonotoneMap | None = None
    hall_lag_s: float = 0.0  # first-order lag from current to the Hall reading
    torque_lag_s: float = 0.0  # first-order lag from current to the torque sensor
    static_hall: "BinghamHallEstimator | StaticHallEstimator | None" = None
    arx: ArxModel | None = None
    extra: dict = field(default_factory=dict)

    def gain_at(self, torque_Nm: float) -> float:
        """Identified small-signal dT/di at a torque level, N m/A."""
        return self.torque_of_current.slope(self.torque_of_current.inverse(torque_Nm))


def static_sweep(act, i_max_A: float | None = None, levels: int = 31, hold_s: float = 0.6,
                 seed: int | None = None) -> SweepData:
    """Staircase 0 -> i_max -> 0 (each level held hold_s), averaged over each hold's last 40 %.

    Levels i_max (k/(levels-1))^1.5: denser at low current, where the torque curves most.
    """
    from mract.sim.loop import simulate
    from mract.sim.layout import M_HALL0, M_I0, M_TORQUE

    i_max = 0.9 * act.coil.current_limit_A if i_max_A is None else float(i_max_A)
    up = i_max * np.linspace(0.0, 1.0, levels) ** 1.5
    stairs = np.r_[up, up[-2::-1]]
    n = stairs.size
    res = simulate(act, n * hold_s, currents=lambda t: np.c_[stairs[np.minimum((t / hold_s).astype(int), n - 1)],
                                                             np.zeros_like(t)], seed=seed)
    k = np.minimum((res.t_tick / hold_s).astype(int), n - 1)
    frac = res.t_tick / hold_s - np.floor(res.t_tick / hold_s)
    settled = frac >= 0.6
    mean = lambda col: np.array([res.meas[(k == j) & settled, col].mean() for j in range(n)])
    rising = np.r_[np.ones(levels, bool), np.zeros(n - levels, bool)]
    return SweepData(stairs, mean(M_I0), mean(M_HALL0), mean(M_TORQUE), rising,
                     res.meas[:, M_I0].copy(), k, settled, float(res.dt_ctrl))


def fit_first_order_step(t, y) -> float:
    """Time constant of y(t) = y_inf + (y0 - y_inf) e^(-t/tau), by least squares on log|y - y_inf|.

    y_inf and y0 from the record's last and first 5 %; uses the part between 10 % and 90 % of the step.
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    m = max(3, y.size // 20)
    y0, yinf = float(np.mean(y[:m])), float(np.mean(y[-m:]))
    r = (y - yinf) / (y0 - yinf)
    use = (r > 0.1) & (r < 0.9)
    if np.count_nonzero(use) < 3:
        raise InputError("step data", int(np.count_nonzero(use)), "a step record with >= 3 samples in its 10-90 % rise")
    slope = np.polyfit(t[use], np.log(r[use]), 1)[0]
    return float(-1.0 / slope)


def identify_coil(act, i_step_A: float = 0.5, duration_s: float = 0.3, seed: int | None = None) -> float:
    """Coil L/R from the amplifier's voltage and current monitors: i_{k+1} = a i_k + b v_k, a = e^(-dt R/L).

    A current step excites the coil; least squares on the logged (v, i) gives a, and tau = -dt/ln a.
    """
    from mract.sim.loop import simulate

    res = simulate(act, duration_s, currents=lambda t: np.c_[np.where(t >= 0.05, i_step_A, 0.0), np.zeros_like(t)],
                   log_every=1, seed=seed)
    i, v = res.log["c0_i_A"], res.log["c0_v_coil_V"]
    # v[k] is the voltage held over the step that produced i[k] from i[k-1]
    phi = np.c_[i[:-1], v[1:]]
    (a, b), *_ = np.linalg.lstsq(phi, i[1:], rcond=None)
    if not 0.0 < a < 1.0:
        raise InputError("coil data", a, "a decaying coil response")
    return float(-res.dt / math.log(a))


def identify_hall_lag(act, i0_A: float, i1_A: float, duration_s: float = 0.6, seed: int | None = None,
                      column: int | None = None) -> float:
    """First-order lag from the current command to the Hall reading (or another `meas` column, e.g.
    the torque sensor), from a current step i0 -> i1."""
    from mract.sim.loop import simulate
    from mract.sim.layout import M_HALL0

    col = M_HALL0 if column is None else column
    t_step = 0.3
    res = simulate(act, t_step + duration_s, currents=lambda t: np.c_[np.where(t >= t_step, i1_A, i0_A), np.zeros_like(t)],
                   seed=seed)
    after = res.t_tick >= t_step
    return fit_first_order_step(res.t_tick[after] - t_step, res.meas[after, col])


def fit_creep_tail(t, x, tau_min_s: float, tau_max_s: float) -> tuple[float, float, float, float]:
    """Least squares x(t) = x_inf - A e^(-t/tau_c) over tau_c in [tau_min, tau_max].

    For each tau_c the model is linear in (x_inf, A); tau_c is searched on a log grid and refined by
    golden section. Returns (x_inf, A, tau_c, rms residual).
    """
    t = np.asarray(t, float)
    x = np.asarray(x, float)

    def solve(tau):
        phi = np.c_[np.ones_like(t), -np.exp(-t / tau)]
        coef, *_ = np.linalg.lstsq(phi, x, rcond=None)
        return float(np.sum((phi @ coef - x) ** 2)), coef

    grid = np.logspace(math.log10(tau_min_s), math.log10(tau_max_s), 61)
    errs = [solve(v)[0] for v in grid]
    j = int(np.argmin(errs))
    lo, hi = math.log(grid[max(j - 1, 0)]), math.log(grid[min(j + 1, grid.size - 1)])
    for _ in range(40):  # golden section on log tau
        m1, m2 = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
        if solve(math.exp(m1))[0] < solve(math.exp(m2))[0]:
            hi = m2
        else:
            lo = m1
    tau = math.exp(0.5 * (lo + hi))
    sse, (x_inf, amp) = solve(tau)
    return float(x_inf), float(amp), float(tau), float(math.sqrt(sse / t.size))


@dataclass
class CreepIdentification:
    """The long-step record and the slow field part fitted to it (`identify_creep`)."""

    fraction: float
    tau_s: float
    i_step_A: float
    t_s: np.ndarray  # block times after the step
    torque_Nm: np.ndarray  # block means of the torque sensor
    x_equiv_A: np.ndarray  # the same, as equivalent current through the static map
    x_inf_A: float
    rms_residual_A: float
    iterations: int
    torque_of_current: MonotoneMap  # the sweep's ascending map, paired with the model's field


def identify_creep(act, sweep: SweepData, i_step_A: float, *, duration_s: float = 120.0, skip_s: float = 0.5,
                   block_s: float = 0.05, iterations: int = 6, min_fraction: float = 0.005,
                   seed: int | None = None) -> CreepIdentification:
    """The slow part of the field from a long current step 0 -> i_step read on the torque sensor.

    Paper B's designers see it as the torque creeping up at a constant current. The torque record
    (block means over `block_s`, from `skip_s` after the step, when the fast lags have settled) is
    turned into the equivalent current x(t) = T_s^-1(T(t)) through the sweep's static map, and
    x(t) = x_inf - A e^(-t/tau_c) is fitted (`fit_creep_tail`): with the model of
    `CurrentModelEstimator` started from rest, x = i_step (1 - f e^(-t/tau_c)) there, so f = A/x_inf.
    The staircase itself is slow enough for the creep to bias it, so the map is rebuilt from
    `SweepData.equivalent_current(f, tau_c)` and the fit repeated until (f, tau_c) settle (a fixed
    point, a few iterations). A fraction below `min_fraction` is reported as no creep (f = 0).
    """
    from mract.sim.layout import M_TORQUE
    from mract.sim.loop import simulate

    t0 = 0.2
    res = simulate(act, t0 + duration_s, currents=lambda t: np.c_[np.where(t >= t0, i_step_A, 0.0), np.zeros_like(t)],
                   seed=seed)
    tt = res.t_tick - t0
    nb = max(1, int(round(block_s / res.dt_ctrl)))
    use = tt >= skip_s
    n = (np.count_nonzero(use) // nb) * nb
    tb = tt[use][:n].reshape(-1, nb).mean(axis=1)
    yb = res.meas[use, M_TORQUE][:n].reshape(-1, nb).mean(axis=1)
    up = sweep.rising
    f, tau = 0.0, 0.0
    k = 0
    for k in range(1, iterations + 1):
        t_of_x = MonotoneMap(sweep.equivalent_current(f, tau)[up], sweep.torque_Nm[up])
        xb = t_of_x.inverse_evaluate(yb)
        x_inf, amp, tau_new, rms = fit_creep_tail(tb, xb, 2.0 * skip_s, 2.0 * duration_s)
        f_new = amp / x_inf if x_inf > 0 else 0.0
        if not f_new >= min_fraction:
            f_new, tau_new = 0.0, 0.0
        done = abs(f_new - f) < 1e-4 and abs(tau_new - tau) <= 1e-3 * max(tau, 1e-9)
        f, tau = min(f_new, 0.5), tau_new
        if done or f == 0.0:
            break
    t_of_x = MonotoneMap(sweep.equivalent_current(f, tau)[up], sweep.torque_Nm[up])
    xb = t_of_x.inverse_evaluate(yb)
    return CreepIdentification(f, tau, float(i_step_A), tb, yb, xb, float(x_inf), float(rms), k, t_of_x)


@dataclass
class ArxIdentification:
    """Paper A's identification record and its fit (static k B estimator + ARX of eq. 6)."""

    static: StaticHallEstimator
    model: ArxModel
    reference: str
    bingham: "BinghamHallEstimator"
    bingham_model: ArxModel
    hall_V: np.ndarray
    torque_Nm: np.ndarray


def identify_hall_arx(act, v0_V: float, *, sweep: SweepData | None = None, offset_A: float | None = None, amp_A: float | None = None,
                      duration_s: float = 10.0, na: int = 2, nb: int = 2, seed: int = 1,
                      noise_seed: int = 5) -> ArxIdentification:
    """Paper A section IV: drive a multi-sine current (footnote 1: 10 sinusoids, 2-5 Hz), fit the static
    estimator T_s = k (V - V0) and then the ARX model T(t) from T_s (eq. 6, nk = 1) by least squares.
    """
    from mract.sim.layout import M_HALL0, M_TORQUE
    from mract.sim.loop import simulate
    from mract.sysid.arx import fit_arx
    from mract.sysid.signals import parse_reference

    lim = act.coil.current_limit_A
    off = 0.5 * lim if offset_A is None else float(offset_A)
    amp = 0.5 * lim if amp_A is None else float(amp_A)
    text = f"multisine:amp={amp:g},offset={off:g},seed={seed}"
    ref = parse_reference(text)
    res = simulate(act, duration_s, currents=lambda t: np.c_[ref(t), np.zeros_like(t)], seed=noise_seed)
    v, torque = res.meas[:, M_HALL0], res.meas[:, M_TORQUE]
    static = StaticHallEstimator.fit(v, torque, v0_V)
    dt = 1.0 / act.control.rate_Hz
    model = fit_arx(static.k_Nm_per_V * (v - v0_V), torque, na, nb, 1, dt)
    # the static Bingham map from settled sweep points when given (a static relation), else the record
    bingham = BinghamHallEstimator.fit(sweep.hall_V, sweep.torque_Nm, v0_V) if sweep is not None else \
        BinghamHallEstimator.fit(v, torque, v0_V)
    ts = np.array([bingham(x) for x in v])
    bingham_model = fit_arx(ts, torque, na, nb, 1, dt)
    return ArxIdentification(static, model, text, bingham, bingham_model, v, torque)


def identify_bench(act, *, seed: int = 11, hall: bool | None = None, arx_current: tuple | None = None) -> BenchModels:
    """Run the bench identifications on `act` (open loop, sensors only) and return the models.

    Runs: the static staircase (torque sensor, Hall, current monitor), a current step on the torque
    sensor (its first-order lag), a 120 s current step for the slow field part (`identify_creep`; the
    static maps pair each staircase level with the model's field x, see `SweepData.equivalent_current`),
    the coil's L/R from the amplifier's monitors and, with a Hall sensor, its maps, lag and paper A's ARX.

    hall: identify the Hall maps and paper A's ARX (default: when the config has a Hall sensor).
    arx_current: (offset, amplitude) in A of the ARX identification multi-sine (default half the
    rated current each).
    """
    from mract.sim.layout import M_HALL0
    from mract.sim.loop import simulate

    from mract.sim.layout import M_TORQUE

    dt = 1.0 / act.control.rate_Hz
    sweep = static_sweep(act, seed=seed)
    up = sweep.rising
    raw = MonotoneMap(sweep.i_meas_A[up], sweep.torque_Nm[up])
    i_mid = float(raw.inverse(0.3 * float(np.max(sweep.torque_Nm))))
    torque_lag = identify_hall_lag(act, 0.6 * i_mid, 1.4 * i_mid, seed=seed + 4, column=M_TORQUE)
    # the slow field part from a long step; the static maps then pair each level with the field reached
    creep = identify_creep(act, sweep, i_mid, skip_s=max(0.5, 10.0 * torque_lag), seed=seed + 5)
    x_lvl = sweep.equivalent_current(creep.fraction, creep.tau_s)
    models = BenchModels(dt=dt, current_limit_A=act.coil.current_limit_A, supply_voltage_V=act.coil.supply_voltage_V,
                         sweep=sweep, torque_of_current=creep.torque_of_current,
                         coil_tau_s=identify_coil(act, seed=seed + 1),
                         creep_fraction=creep.fraction, creep_tau_s=creep.tau_s)
    models.torque_lag_s = torque_lag
    models.extra["creep_identification"] = creep
    has_hall = act.sensors.hall_gain_V_per_T > 0 if hall is None else hall
    if has_hall:
        rest = simulate(act, 0.2, currents=(0.0, 0.0), seed=seed + 2)
        v0 = float(np.mean(rest.meas[:, M_HALL0]))
        down = ~up
        models.has_hall = True
        models.hall_v0_V = v0
        models.hall_of_current_up = MonotoneMap(x_lvl[up], sweep.hall_V[up])
        models.hall_of_current_down = MonotoneMap(np.r_[x_lvl[down], x_lvl[up][-1]],
                                                  np.r_[sweep.hall_V[down], sweep.hall_V[up][-1]])
        models.torque_of_hall = MonotoneMap(sweep.hall_V, sweep.torque_Nm)
        models.hall_lag_s = identify_hall_lag(act, 0.6 * i_mid, 1.4 * i_mid, seed=seed + 3)
        off, amp = arx_current if arx_current is not None else (None, None)
        ident = identify_hall_arx(act, v0, sweep=sweep, offset_A=off, amp_A=amp)
        models.static_hall = ident.bingham
        models.arx = ident.bingham_model
        models.extra["paper_a_linear"] = (ident.static, ident.model)
        models.extra["arx_identification"] = ident.reference
    return models
