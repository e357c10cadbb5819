"""Bench procedures: drive a Bench with open-loop current commands and fit what it records.

A **Bench** is anything that takes current commands and returns a `SensorLog`: per control tick
the commands and the sensor channels a rig records (`RIG_CHANNELS`: encoder, Hall
ADC readings, torque sensor, current monitor), with their noise and quantization, plus the
amplifier's datasheet ratings (supply voltage, rated current) and the control rate. `VirtualBench`
is the simulator behind its sensor models; the plant's internal state and log never leave it.

Every fit here takes a `SensorLog` and rejects anything else (`require_log`), so nothing upstream of
the sensors can reach an identified model. The procedures:

* `static_sweep` -- a current staircase 0 -> i_max -> 0, settled means of every channel per level;
* `identify_coil` -- R and L/R from the current monitor while the amplifier sits on its supply rail
  (a large current step): there L di/dt = +-V_s - R i exactly, so per tick
  i_{k+1} = a i_k + c s_k with a = e^(-dt R/L), c = (1 - a)/R, s_k = +-V_s (the rail);
* `identify_current_lag` -- the current loop's lag from small, unsaturated steps, averaged over many;
* `identify_lags` -- the eddy lag of the iron and the Hall sensor's own lag from a current step,
  fitted as two first-order lags in series driven by the *measured* current;
* `identify_creep` -- the slow part of the field from a long step on the torque sensor;
* `identify_hall_arx` -- paper A's static k B + ARX estimator;
* `identify_bench` -- all of the above, into the `BenchModels` the controllers get; the current
  monitors are tared first (`TaredBench`: their zero-current reading at rest taken off every record).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from scipy.signal import lfilter

from mract.errors import InputError
from mract.sim.layout import M_HALL0, M_I0, M_QD_TRUE, M_TORQUE, MEAS_NAMES

# what a rig records: the kernel's sensor vector up to (not including) the true joint speed, which
# only a simulator knows; M_Q .. M_I1 index it as they index the kernel's vector
RIG_CHANNELS = MEAS_NAMES[:M_QD_TRUE]
from mract.sysid.arx import ArxModel
from mract.sysid.models import BenchModels, BinghamHallEstimator, MonotoneMap, StaticHallEstimator

# --------------------------------------------------------------------------------------------------
# what a rig records, and the bench that records it


@dataclass(frozen=True)
class SensorLog:
    """One bench record at the control rate: tick times, commanded currents (n, 2), and the channels a
    rig records (n, len(RIG_CHANNELS)): encoder, Hall sensors, torque sensor, current monitors -- not
    the simulator's true joint speed."""

    t_s: np.ndarray
    i_cmd_A: np.ndarray
    meas: np.ndarray
    dt: float

    def channel(self, name: str) -> np.ndarray:
        if name not in RIG_CHANNELS:
            raise InputError("sensor channel", name, "one of " + ", ".join(RIG_CHANNELS))
        return self.meas[:, RIG_CHANNELS.index(name)]


def require_log(log, what: str) -> SensorLog:
    """The guard every fit runs first: only a recorded `SensorLog` may be identified from."""
    if not isinstance(log, SensorLog):
        raise InputError(f"{what} data", type(log).__name__, "a SensorLog recorded by a Bench (sensor channels only)")
    if log.meas.ndim != 2 or log.meas.shape[0] != log.t_s.size or log.meas.shape[1] != len(RIG_CHANNELS):
        raise InputError(f"{what} data", f"meas shape {log.meas.shape}", f"({log.t_s.size}, {len(RIG_CHANNELS)})")
    return log


class Bench(Protocol):
    dt: float
    supply_voltage_V: float  # amplifier ratings: datasheet values, not hidden plant physics
    current_limit_A: float
    has_hall: bool

    def run(self, duration_s: float, currents, seed: int | None = None) -> SensorLog: ...


class VirtualBench:
    """The simulator as a bench: `run` returns only what the sensors record."""

    def __init__(self, act):
        self._act = act
        self.dt = 1.0 / act.control.rate_Hz
        self.supply_voltage_V = float(act.coil.supply_voltage_V)
        self.current_limit_A = float(act.coil.current_limit_A)
        self.has_hall = act.sensors.hall_gain_V_per_T > 0

    def run(self, duration_s: float, currents, seed: int | None = None) -> SensorLog:
        from mract.sim.loop import simulate

        if callable(currents):
            cmd = currents
        else:
            i0 = float(currents)
            cmd = lambda t: np.c_[np.full_like(t, i0), np.zeros_like(t)]  # noqa: E731
        res = simulate(self._act, duration_s, currents=cmd, seed=seed)
        meas = res.meas[:, :len(RIG_CHANNELS)].copy()
        # the rig's current monitor (physics.sensors.current_monitor; ideal by default)
        from mract.physics.sensors import apply_current_monitor

        s = self._act.sim.seed if seed is None else seed
        meas[:, M_I0:M_I0 + 2] = apply_current_monitor(self._act.sensors, meas[:, M_I0:M_I0 + 2], s)
        return SensorLog(res.t_tick.copy(), res.i_cmd.copy(), meas, float(res.dt_ctrl))


class TaredBench:
    """A bench whose current monitors are tared: the zero-current reading `offset_A` (per clutch, read at
    rest with zero command, as the Hall tare V0 is) taken off their channels in every record, so that
    a monitor's offset does not bias R (the rail fit), the maps or the lags."""

    def __init__(self, bench, offset_A):
        self._bench = bench
        self.offset_A = np.asarray(offset_A, float).reshape(2)
        self.dt, self.supply_voltage_V = bench.dt, bench.supply_voltage_V
        self.current_limit_A, self.has_hall = bench.current_limit_A, bench.has_hall

    def run(self, duration_s: float, currents, seed: int | None = None) -> SensorLog:
        log = require_log(self._bench.run(duration_s, currents, seed=seed), "bench")
        meas = log.meas.copy()
        meas[:, M_I0:M_I0 + 2] -= self.offset_A
        return SensorLog(log.t_s, log.i_cmd_A, meas, log.dt)


def as_bench(bench_or_config) -> Bench:
    """A Bench as it is, or an actuator config wrapped in a VirtualBench."""
    return bench_or_config if hasattr(bench_or_config, "run") and hasattr(bench_or_config, "dt") \
        else VirtualBench(bench_or_config)


def _steps(levels, t_edges):
    """Current command f(t) -> (n, 2): levels[j] from t_edges[j] on (clutch 1 at zero)."""
    levels = np.asarray(levels, float)
    edges = np.asarray(t_edges, float)

    def f(t):
        k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, levels.size - 1)
        return np.c_[levels[k], np.zeros_like(t)]

    return f


# --------------------------------------------------------------------------------------------------
# static staircase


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
        xs = lfilter([1.0 - a], [1.0, -a], i)  # x_s after each tick with i[k] held: exact first order
        x = (1.0 - creep_fraction) * i + creep_fraction * xs
        n = self.i_meas_A.size
        return np.array([x[(self.level == j) & self.settled].mean() for j in range(n)])


def static_sweep(bench, i_max_A: float | None = None, levels: int = 31, hold_s: float = 0.6,
                 seed: int | None = None) -> SweepData:
    """Staircase 0 -> i_max -> 0 (each level held hold_s), averaged over each hold's last 40 %.

    Levels i_max (k/(levels-1))^1.5: denser at low current, where the torque curves most.
    """
    bench = as_bench(bench)
    i_max = 0.9 * bench.current_limit_A if i_max_A is None else float(i_max_A)
    up = i_max * np.linspace(0.0, 1.0, levels) ** 1.5
    stairs = np.r_[up, up[-2::-1]]
    n = stairs.size
    log = require_log(bench.run(n * hold_s, _steps(stairs, hold_s * np.arange(n)), seed=seed), "staircase")
    k = np.minimum((log.t_s / hold_s + 1e-9).astype(int), n - 1)
    frac = log.t_s / hold_s - k
    settled = frac >= 0.6
    mean = lambda col: np.array([log.meas[(k == j) & settled, col].mean() for j in range(n)])  # noqa: E731
    rising = np.r_[np.ones(levels, bool), np.zeros(n - levels, bool)]
    return SweepData(stairs, mean(M_I0), mean(M_HALL0), mean(M_TORQUE), rising,
                     log.meas[:, M_I0].copy(), k, settled, float(log.dt))


# --------------------------------------------------------------------------------------------------
# coil, current loop, eddy and Hall lags


@dataclass(frozen=True)
class CoilIdentification:
    resistance_ohm: float
    tau_s: float  # L/R
    cov: np.ndarray | None = None  # covariance of (R, L/R) from the rail fit's regressors (delta method)

    @property
    def inductance_H(self) -> float:
        return self.tau_s * self.resistance_ohm


def fit_coil(log: SensorLog, supply_voltage_V: float, *, min_error_fraction: float = 0.3) -> CoilIdentification:
    """R and L/R from current-monitor ticks where the amplifier is on its rail (module docstring).

    A tick counts as railed when the current is still more than `min_error_fraction` of the whole step
    away from its command (the amplifier's proportional action alone then exceeds the supply); the sign
    of the error says which rail.
    """
    log = require_log(log, "coil")
    i = log.meas[:, M_I0]
    cmd = log.i_cmd_A[:, 0]
    err = cmd[:-1] - i[:-1]
    span = float(np.ptp(cmd))
    use = np.abs(err) > min_error_fraction * span
    if span <= 0 or np.count_nonzero(use) < 4:
        raise InputError("coil data", int(np.count_nonzero(use)), ">= 4 ticks with the amplifier on its rail (a large current step)")
    phi = np.c_[i[:-1][use], np.sign(err[use]) * supply_voltage_V]
    (a, c), *_ = np.linalg.lstsq(phi, i[1:][use], rcond=None)
    if not (0.0 < a < 1.0 and c > 0):
        raise InputError("coil data", f"a = {a:.4g}, c = {c:.4g}", "a decaying coil response (0 < a < 1, c > 0)")
    from mract.sysid import uncertainty

    y = i[1:][use]
    cov_ac = uncertainty.covariance(phi, y - phi @ np.array([a, c]))
    to_si = lambda q: ((1.0 - q[0]) / q[1], -log.dt / math.log(q[0]))  # noqa: E731
    return CoilIdentification(float((1.0 - a) / c), float(-log.dt / math.log(a)),
                              uncertainty.delta_method(to_si, np.array([a, c]), cov_ac))


def identify_coil(bench, seed: int | None = None, hold_s: float = 0.5) -> CoilIdentification:
    """Steps 0 -> +i_max -> -i_max -> 0 (each held hold_s): the rails in both directions."""
    bench = as_bench(bench)
    lim = bench.current_limit_A
    log = bench.run(4 * hold_s, _steps([0.0, lim, -lim, 0.0], hold_s * np.arange(4)), seed=seed)
    return fit_coil(log, bench.supply_voltage_V)


def fit_current_lag(log: SensorLog, t_step_s: float) -> float:
    """First-order lag of the current loop from the error left one tick after a small command step:
    e_1/e_0 = e^(-dt/tau_a) (0 when the current is there within a tick)."""
    log = require_log(log, "current step")
    i, cmd = log.meas[:, M_I0], log.i_cmd_A[:, 0]
    k = int(np.searchsorted(log.t_s, t_step_s - 1e-12))
    e0 = cmd[k] - i[k]
    if k + 1 >= i.size or e0 == 0:
        raise InputError("current step data", t_step_s, "a record with a command step inside it")
    r = (cmd[k] - i[k + 1]) / e0
    return float(-log.dt / math.log(r)) if 0.0 < r < 1.0 else 0.0


def fit_current_lag_edges(log: SensorLog, edges: np.ndarray, noise_A: float) -> tuple[float, float]:
    """The current loop's lag from many small steps: the error one tick after each edge over the error
    at it, both averaged over the edges (sign-corrected), r = <e_1>/<e_0> = e^(-dt/tau_a). A monitor's
    noise and ADC steps would swamp one edge's e_1; averaged over N edges they shrink by sqrt(N).
    Returns (tau_a, its standard error from <e_1>'s, noise_A / sqrt(N), by the delta method); tau_a = 0
    (on the bound) when <e_1> <= 0, the current there within the tick as far as the record shows."""
    log = require_log(log, "current steps")
    i, cmd = log.meas[:, M_I0], log.i_cmd_A[:, 0]
    k = np.searchsorted(log.t_s, np.asarray(edges, float) - 1e-12)
    k = k[(k >= 1) & (k + 1 < i.size)]
    if k.size == 0:
        raise InputError("current step data", np.size(edges), "a record with command steps inside it")
    sign = np.sign(cmd[k] - cmd[k - 1])
    e0 = float(np.mean(sign * (cmd[k] - i[k])))
    e1 = float(np.mean(sign * (cmd[k] - i[k + 1])))
    r = e1 / e0 if e0 > 0 else 0.0
    if not 0.0 < r < 1.0:
        return 0.0, 0.0
    tau = -log.dt / math.log(r)
    # d tau / d e1 = dt / (r ln(r)^2 e0)
    return float(tau), float(log.dt / (r * math.log(r) ** 2 * e0) * noise_A / math.sqrt(k.size))


def identify_current_lag(bench, seed: int | None = None, noise_A: float = 0.0,
                         edges: int = 128) -> tuple[float, float]:
    """Steps of 1 % of the rated current from 30 % and back, `edges` of them, each held 20 ticks (at
    least 20 ms): small enough for the amplifier to stay off its rail; `noise_A` the current monitor's
    noise at rest. (tau_a, its standard error) by `fit_current_lag_edges`."""
    bench = as_bench(bench)
    i0 = 0.3 * bench.current_limit_A
    hold = max(20 * bench.dt, 0.02)
    t_edges = 0.1 + hold * np.arange(edges)
    levels = np.r_[i0, np.where(np.arange(edges) % 2 == 0, i0 + 0.01 * bench.current_limit_A, i0)]
    log = bench.run(float(t_edges[-1] + hold), _steps(levels, np.r_[0.0, t_edges]), seed=seed)
    return fit_current_lag_edges(log, t_edges, noise_A)


@dataclass(frozen=True)
class LagFit:
    """Two first-order lags in series from the measured current to a sensor channel."""

    tau_slow_s: float
    tau_fast_s: float
    rms_residual: float
    cov: np.ndarray | None = None  # covariance of (tau_slow, tau_fast) from the fit's Jacobian
    on_bound: tuple = ()  # which of "slow", "fast" ended on an end of its search range


def _lag_filter(x, tau: float, dt: float):
    """Exact first-order lag of a ZOH input sampled per tick; tau = 0 passes x through."""
    if tau <= 0:
        return x
    a = math.exp(-dt / tau)
    return lfilter([1.0 - a], [1.0, -a], x, zi=[a * x[0]])[0]


def fit_two_lags(log: SensorLog, column: int, t_step_s: float, static: MonotoneMap | None = None,
                 tau_max_s: float = 1.0) -> LagFit:
    """Fit x = g lag(lag(i_meas, tau_1), tau_2) + x0 + d t to a step record (after t_step_s - 0.05 s).

    The input is the measured current (so the amplifier's own saturation and lag are accounted for);
    x is the channel turned back into equivalent current through its identified static map
    `static` (current -> channel), so the curvature of the map does not bend the fitted lags; the
    drift term d t absorbs a slow creep of the field over the record. (tau_1, tau_2) on a log grid
    (tau_2 from 0), refined around the best point; for each the model is linear in (g, y0, d).
    """
    log = require_log(log, "lag")
    use = log.t_s >= t_step_s - 0.05
    t, y = log.t_s[use], log.meas[use, column]
    i_all = log.meas[:, M_I0]
    # the current over the tick that ends at sample k: the mean of its end samples (the monitor reads
    # the current at the ticks, and it moves between them)
    i = 0.5 * (i_all + np.r_[i_all[0], i_all[:-1]])[use]
    if static is not None:
        y = static.inverse_evaluate(y)
    dt = log.dt
    # The offset and drift columns are the same for every (tau_1, tau_2): project them out once
    # (orthonormal basis q), so each candidate's least squares is one column against y_perp.
    q, _ = np.linalg.qr(np.c_[np.ones_like(t), t - t[0]])
    y_perp = y - q @ (q.T @ y)
    first: dict = {}

    def sse(t1, t2):
        if t1 not in first:
            first[t1] = _lag_filter(i, t1, dt)
        x = _lag_filter(first[t1], t2, dt)
        x_perp = x - q @ (q.T @ x)
        xx = float(x_perp @ x_perp)
        r = y_perp - (float(x_perp @ y_perp) / xx) * x_perp if xx > 0.0 else y_perp
        return float(r @ r)

    slow = np.logspace(math.log10(dt), math.log10(tau_max_s), 40)
    fast = np.r_[0.0, np.logspace(math.log10(0.05 * dt), math.log10(0.2), 30)]
    best = min((sse(a, b), a, b) for a in slow for b in fast if b <= a)
    _, a, b = best
    for _ in range(3):  # local refinement on a finer grid around the best pair
        ga = a * np.logspace(-0.08, 0.08, 9)
        gb = np.r_[0.0, b * np.logspace(-0.15, 0.15, 9)] if b > 0 else np.r_[0.0, np.logspace(math.log10(0.02 * dt), math.log10(0.1 * dt), 5)]
        best = min((sse(x, z), x, z) for x in ga for z in gb if z <= x)
        _, a, b = best
    cov, bound = _lag_covariance(i, y, t, dt, a, b, slow, fast)
    return LagFit(float(a), float(b), float(math.sqrt(best[0] / t.size)), cov, bound)


def _lag_covariance(i, y, t, dt: float, a: float, b: float, slow, fast):
    """Covariance of the two lags (`uncertainty.covariance`): the Jacobian of the residual
    y - g lag(lag(i, a), b) - y0 - d t in (a, b, g, y0, d), the lags' columns by central differences;
    and which lag sits on an end of its search grid (b = 0 included: no second lag found)."""
    from mract.sysid import uncertainty

    def x_of(t1, t2):
        return _lag_filter(_lag_filter(i, t1, dt), t2, dt)

    x = x_of(a, b)
    base = np.c_[x, np.ones_like(t), t - t[0]]
    coef, *_ = np.linalg.lstsq(base, y, rcond=None)
    resid = y - base @ coef
    cols = []
    for j, v in enumerate((a, b)):
        h = 1e-3 * max(v, dt)
        lo_v = max(v - h, 0.0)
        up = x_of(v + h, b) if j == 0 else x_of(a, v + h)
        dn = x_of(lo_v, b) if j == 0 else x_of(a, lo_v)
        cols.append(-coef[0] * (up - dn) / (v + h - lo_v))
    jac = np.c_[np.column_stack(cols), -base]
    cov = uncertainty.covariance(jac, resid)[:2, :2]
    bound = tuple(name for name, v, grid in (("slow", a, slow), ("fast", b, fast))
                  if v <= 1.001 * grid[0] or v >= 0.999 * grid[-1])
    return cov, bound


def identify_lags(bench, i0_A: float, i1_A: float, sweep: SweepData, *, has_hall: bool, duration_s: float = 0.6,
                  seed: int | None = None) -> dict:
    """Eddy lag, Hall sensor lag and torque-sensor lag from one current step i0 -> i1.

    The torque channel sees the eddy lag (plus the fluid's and the torque sensor's own, much faster),
    the Hall channel the eddy lag and the Hall sensor's lag. Of the Hall fit's two time constants the
    eddy lag is the one the torque channel shows too (the nearer one to the torque fit's slow lag);
    the other is the Hall sensor's.
    """
    bench = as_bench(bench)
    t_step = 0.3
    log = bench.run(t_step + duration_s, _steps([i0_A, i1_A], [0.0, t_step]), seed=seed)
    up = sweep.rising
    torque = fit_two_lags(log, M_TORQUE, t_step, MonotoneMap(sweep.i_meas_A[up], sweep.torque_Nm[up]))
    out = {"torque_lag_s": torque.tau_slow_s + torque.tau_fast_s, "torque_fit": torque}
    if has_hall:
        hall = fit_two_lags(log, M_HALL0, t_step, MonotoneMap(sweep.i_meas_A[up], sweep.hall_V[up]))
        pair = (hall.tau_slow_s, hall.tau_fast_s)
        eddy = min(pair, key=lambda v: abs(v - torque.tau_slow_s))
        out.update(eddy_lag_s=eddy, hall_sensor_lag_s=pair[1] if eddy == pair[0] else pair[0], hall_fit=hall)
    else:
        out.update(eddy_lag_s=torque.tau_slow_s, hall_sensor_lag_s=0.0)
    return out


# --------------------------------------------------------------------------------------------------
# slow field part (creep)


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
    cov: np.ndarray | None = None  # covariance of (fraction, tau_s) from the tail fit's Jacobian
    on_bound: bool = False  # tau_c on an end of its search range, or no creep found (f = 0)


def identify_creep(bench, sweep: SweepData, i_step_A: float, *, duration_s: float = 120.0, skip_s: float = 0.5,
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
    bench = as_bench(bench)
    t0 = 0.2
    log = require_log(bench.run(t0 + duration_s, _steps([0.0, i_step_A], [0.0, t0]), seed=seed), "creep")
    tt = log.t_s - t0
    nb = max(1, int(round(block_s / log.dt)))
    use = tt >= skip_s
    n = (np.count_nonzero(use) // nb) * nb
    tb = tt[use][:n].reshape(-1, nb).mean(axis=1)
    yb = log.meas[use, M_TORQUE][:n].reshape(-1, nb).mean(axis=1)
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
    cov, on_bound = None, True
    if f > 0:  # x = x_inf - A e^(-t/tau): Jacobian in (x_inf, A, tau), then f = A/x_inf by the delta method
        from mract.sysid import uncertainty

        amp = f * x_inf
        e = np.exp(-tb / tau)
        jac = np.c_[np.ones_like(tb), -e, -amp * tb / tau**2 * e]
        cov_q = uncertainty.covariance(jac, xb - (x_inf - amp * e))
        cov = uncertainty.delta_method(lambda q: (q[1] / q[0], q[2]), np.array([x_inf, amp, tau]), cov_q)
        on_bound = not (1.001 * 2.0 * skip_s < tau < 0.999 * 2.0 * duration_s)
    return CreepIdentification(f, tau, float(i_step_A), tb, yb, xb, float(x_inf), float(rms), k, t_of_x, cov,
                               on_bound)


# --------------------------------------------------------------------------------------------------
# paper A's estimator


@dataclass
class ArxIdentification:
    """Paper A's identification record and its fit (static k B estimator + ARX of eq. 6)."""

    static: StaticHallEstimator
    model: ArxModel
    reference: str
    bingham: BinghamHallEstimator
    bingham_model: ArxModel
    hall_V: np.ndarray
    torque_Nm: np.ndarray


def identify_hall_arx(bench, v0_V: float, *, sweep: SweepData | None = None, offset_A: float | None = None,
                      amp_A: float | None = None, duration_s: float = 10.0, na: int = 2, nb: int = 2, seed: int = 1,
                      noise_seed: int = 5) -> ArxIdentification:
    """Paper A section IV: drive a multi-sine current (footnote 1: 10 sinusoids, 2-5 Hz), fit the static
    estimator T_s = k (V - V0) and then the ARX model T(t) from T_s (eq. 6, nk = 1) by least squares.
    """
    from mract.sim.signals import parse_reference
    from mract.sysid.arx import fit_arx

    bench = as_bench(bench)
    lim = bench.current_limit_A
    off = 0.5 * lim if offset_A is None else float(offset_A)
    amp = 0.5 * lim if amp_A is None else float(amp_A)
    text = f"multisine:amp={amp:g},offset={off:g},seed={seed}"
    ref = parse_reference(text)
    log = require_log(bench.run(duration_s, lambda t: np.c_[ref(t), np.zeros_like(t)], seed=noise_seed), "ARX")
    v, torque = log.meas[:, M_HALL0], log.meas[:, M_TORQUE]
    static = StaticHallEstimator.fit(v, torque, v0_V)
    model = fit_arx(static.k_Nm_per_V * (v - v0_V), torque, na, nb, 1, log.dt)
    # the static Bingham map from settled sweep points when given (a static relation), else the record
    bingham = BinghamHallEstimator.fit(sweep.hall_V, sweep.torque_Nm, v0_V) if sweep is not None else \
        BinghamHallEstimator.fit(v, torque, v0_V)
    ts = np.array([bingham(x) for x in v])
    bingham_model = fit_arx(ts, torque, na, nb, 1, log.dt)
    return ArxIdentification(static, model, text, bingham, bingham_model, v, torque)


# --------------------------------------------------------------------------------------------------
# everything a controller may know


def identify_bench(bench, *, seed: int = 11, hall: bool | None = None, arx: bool = True,
                   arx_current: tuple | None = None) -> BenchModels:
    """Run the bench identifications (open loop, sensors only) and return the models.

    `bench`: a Bench, or an actuator config (run on a `VirtualBench`). Runs: a rest record (the
    Hall tare V0, the sensors' noise, the zero-field torque floor), the static staircase, a current
    step for the eddy, Hall and torque-sensor lags, a 120 s step for the slow field part, the coil's R
    and L/R from the current monitor on the amplifier's rail, the current loop's lag, and with a Hall
    sensor its maps and (arx=True) paper A's ARX.

    hall: identify the Hall maps (default: when the bench has a Hall sensor).
    arx_current: (offset, amplitude) in A of the ARX identification multi-sine (default half the
    rated current each).
    """
    bench = as_bench(bench)
    rest = require_log(bench.run(0.4, 0.0, seed=seed + 2), "rest")
    settled = rest.t_s >= 0.1  # the sensors' own filters start from zero
    # the current monitors' zero-current offset, read at rest: every later record is tared by it
    current_offset = rest.meas[settled, M_I0:M_I0 + 2].mean(axis=0)
    bench = TaredBench(bench, current_offset)
    sweep = static_sweep(bench, seed=seed)
    up = sweep.rising
    raw = MonotoneMap(sweep.i_meas_A[up], sweep.torque_Nm[up])
    i_mid = float(raw.inverse(0.3 * float(np.max(sweep.torque_Nm))))
    has_hall = bench.has_hall if hall is None else hall
    lags = identify_lags(bench, 0.6 * i_mid, 1.4 * i_mid, sweep, has_hall=has_hall, seed=seed + 4)
    torque_lag = lags["torque_lag_s"]
    creep = identify_creep(bench, sweep, i_mid, skip_s=max(0.5, 10.0 * torque_lag), seed=seed + 5)
    x_lvl = sweep.equivalent_current(creep.fraction, creep.tau_s)
    coil = identify_coil(bench, seed=seed + 1)
    torque_rest = rest.meas[settled, M_TORQUE]
    t_of_x = creep.torque_of_current
    models = BenchModels(dt=bench.dt, current_limit_A=bench.current_limit_A, supply_voltage_V=bench.supply_voltage_V,
                         sweep=sweep, torque_of_current=t_of_x, coil_tau_s=coil.tau_s,
                         creep_fraction=creep.fraction, creep_tau_s=creep.tau_s)
    models.coil_resistance_ohm = coil.resistance_ohm
    models.current_lag_s, current_lag_se = identify_current_lag(bench, seed=seed + 6,
                                                                noise_A=float(np.std(rest.meas[settled, M_I0])))
    models.extra["current_lag_se_s"] = current_lag_se
    models.torque_lag_s = torque_lag
    models.eddy_lag_s = lags["eddy_lag_s"]
    models.torque_noise_Nm = float(np.std(torque_rest))
    # the demagnetized bench at rest: zero field, so drag plus the fluid's zero-field yield
    models.torque_floor_Nm = float(np.mean(torque_rest))
    models.torque_ceiling_Nm = float(t_of_x(bench.current_limit_A))
    models.extra["creep_identification"] = creep
    models.extra["current_offset_A"] = float(current_offset[0])
    models.extra["lag_fits"] = lags
    if has_hall:
        v0 = float(np.mean(rest.meas[settled, M_HALL0]))
        down = ~up
        models.has_hall = True
        models.hall_v0_V = v0
        models.hall_noise_V = float(np.std(rest.meas[settled, M_HALL0]))
        models.hall_of_current_up = MonotoneMap(x_lvl[up], sweep.hall_V[up])
        models.hall_of_current_down = MonotoneMap(np.r_[x_lvl[down], x_lvl[up][-1]],
                                                  np.r_[sweep.hall_V[down], sweep.hall_V[up][-1]])
        models.torque_of_hall = MonotoneMap(sweep.hall_V, sweep.torque_Nm)
        models.hall_sensor_lag_s = lags["hall_sensor_lag_s"]
        if arx:
            off, amp = arx_current if arx_current is not None else (None, None)
            ident = identify_hall_arx(bench, v0, sweep=sweep, offset_A=off, amp_A=amp)
            models.static_hall = ident.bingham
            models.arx = ident.bingham_model
            models.extra["paper_a_linear"] = (ident.static, ident.model)
            models.extra["arx_identification"] = ident.reference
    models.extra["uncertainty"] = bench_uncertainty(models, coil, lags, creep)
    return models


def bench_uncertainty(models: BenchModels, coil: CoilIdentification, lags: dict, creep: CreepIdentification) -> dict:
    """Standard errors of the identified loop parameters (`mract.sysid.uncertainty.summary`: from each
    fit's Jacobian; the current loop's lag from its averaged ratio's noise) and the names that are not
    identifiable: on an end of their fit's range, or a relative standard error above 50 %."""
    from mract.sysid import uncertainty

    names, values, var, bound = [], [], [], []

    def add(name, value, variance, on_bound=False):
        names.append(name)
        values.append(float(value))
        var.append(float(variance) if variance is not None else 0.0)
        if on_bound:
            bound.append(name)

    if coil.cov is not None:
        add("coil_resistance_ohm", coil.resistance_ohm, coil.cov[0, 0])
        add("coil_tau_s", coil.tau_s, coil.cov[1, 1])
    add("current_lag_s", models.current_lag_s, models.extra.get("current_lag_se_s", 0.0) ** 2,
        models.current_lag_s == 0.0)
    torque_fit = lags["torque_fit"]
    if torque_fit.cov is not None:
        v = torque_fit.cov[0, 0] + torque_fit.cov[1, 1] + 2 * torque_fit.cov[0, 1]
        add("torque_lag_s", models.torque_lag_s, v, "slow" in torque_fit.on_bound)
    if "hall_fit" in lags and lags["hall_fit"].cov is not None:
        hall = lags["hall_fit"]
        eddy_is_slow = lags["eddy_lag_s"] == hall.tau_slow_s
        ke, kh = (0, 1) if eddy_is_slow else (1, 0)
        which = ("slow", "fast")
        add("eddy_lag_s", models.eddy_lag_s, hall.cov[ke, ke], which[ke] in hall.on_bound)
        add("hall_sensor_lag_s", models.hall_sensor_lag_s, hall.cov[kh, kh], which[kh] in hall.on_bound)
    elif torque_fit.cov is not None:
        add("eddy_lag_s", models.eddy_lag_s, torque_fit.cov[0, 0], "slow" in torque_fit.on_bound)
    if creep.cov is not None:
        add("creep_fraction", creep.fraction, creep.cov[0, 0], creep.on_bound)
        add("creep_tau_s", creep.tau_s, creep.cov[1, 1], creep.on_bound)
    out = uncertainty.summary(names, values, np.diag(var), bound)
    return {**out, "on_bound": bound}
