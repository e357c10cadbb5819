"""The multi-rate simulation loop: plant at sim.plant_rate_Hz, controller at control.rate_Hz (ZOH).

`simulate` is the one entry point. Open-loop runs and the compiled controllers run entirely inside
the kernel; a Python controller (any object with ``step(t, meas) -> (i0, i1, motor_rpm)``) is
called once per tick between kernel calls. Noise is drawn up front from the seed, so a run is a
pure function of (config, inputs, seed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from mract.config import Actuator
from mract.errors import InputError, check_memory
from mract.sim import kernels
from mract.sim import layout as L
from mract.sim.plant import build, set_initial
from mract.sim.thermal_tracking import UPDATE_S as THERMAL_UPDATE_S
from mract.sim.thermal_tracking import ThermalTracker

RPM = 2.0 * math.pi / 60.0  # rad/s per rpm


@dataclass
class CompiledController:
    """A controller that runs inside the kernel: kind code, parameter/state arrays, per-tick reference."""

    kind: int
    params: np.ndarray
    state: np.ndarray
    reference: Callable[[np.ndarray], np.ndarray]


@dataclass
class SimResult:
    actuator: Actuator
    dt: float
    dt_ctrl: float
    log_every: int
    log: dict[str, np.ndarray]
    t_tick: np.ndarray
    meas: np.ndarray
    i_cmd: np.ndarray
    motor_rpm: np.ndarray
    extra: dict = field(default_factory=dict)

    def columns(self) -> dict[str, np.ndarray]:
        """Every logged signal at the log rate, plus the tick-rate signals sampled onto it."""
        cols = dict(self.log)
        if self.actuator.clutch.count == 1:
            cols = {k: v for k, v in cols.items() if not k.startswith("c1_")}
        idx = np.minimum((np.arange(len(cols["t_s"])) * self.log_every) // round(self.dt_ctrl / self.dt),
                         len(self.t_tick) - 1)
        for j, name in enumerate(L.MEAS_NAMES):
            cols["meas_" + name] = self.meas[idx, j]
        cols["motor_rpm"] = self.motor_rpm[idx]
        return cols

    def save(self, path: Path) -> Path:
        """Write all signals to Parquet (or CSV when the suffix says so)."""
        import pandas as pd

        frame = pd.DataFrame(self.columns())
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix == ".csv":
            frame.to_csv(path, index=False)
        else:
            frame.to_parquet(path, index=False)
        return path


def _per_tick(value, t_tick, width, name):
    if value is None:
        return None
    arr = np.asarray(value(t_tick) if callable(value) else value, dtype=float)
    if arr.ndim == 0:
        arr = np.full((t_tick.size,) if width == 1 else (t_tick.size, width), float(arr))
    elif width > 1 and arr.ndim == 1 and arr.size == width:
        arr = np.tile(arr, (t_tick.size, 1))
    expected = (t_tick.size,) if width == 1 else (t_tick.size, width)
    if arr.shape != expected:
        raise InputError(name, f"shape {arr.shape}", f"shape {expected}")
    # min and max propagate NaN, so both finite <=> every sample finite (no boolean temporary)
    if arr.size and not (math.isfinite(arr.min()) and math.isfinite(arr.max())):
        raise InputError(name, "non-finite values", "finite numbers")
    return arr


def draw_noise(act: Actuator, n_ticks: int, seed: int | None = None) -> np.ndarray:
    """The run's sensor noise, (n_ticks, N_NOISE), drawn from the seed (default the config's sim.seed)."""
    # One standard-normal draw of 3 n_ticks values is the stream of three consecutive draws of
    # n_ticks (Hall 0, Hall 1, torque: the order the columns were once drawn in), and normal(0, 1)
    # is standard_normal, so this is the same noise bit for bit in one pass, scaled straight into
    # the C-ordered array the kernel reads (tests/sim/test_loop_overhead.py).
    # (column by column: a strided multiply per column is ~5x faster than one through a transpose)
    rng = np.random.default_rng(act.sim.seed if seed is None else seed)
    z = rng.standard_normal(L.N_NOISE * n_ticks)
    noise = np.empty((n_ticks, L.N_NOISE))
    for j, (col, scale) in enumerate(((L.N_HALL0, act.sensors.hall_noise_V), (L.N_HALL1, act.sensors.hall_noise_V),
                                      (L.N_TORQUE, act.sensors.torque_noise_Nm))):
        np.multiply(z[j * n_ticks:(j + 1) * n_ticks], scale, out=noise[:, col])
    return noise


def simulate(act: Actuator, duration_s: float, *, currents=None, motor_rpm=None, t_ext=None, motion=None,
             controller=None, q0: float = 0.0, qd0: float = 0.0, log_every: int | None = None,
             seed: int | None = None, thermal: bool | None = None,
             progress: Callable[[int, int], None] | None = None, thermal_kernel: bool = True) -> SimResult:
    """Simulate the actuator for `duration_s`.

    currents: clutch current commands in A, (i0, i1) constants or f(t_tick) -> (n, 2); open loop only.
    motor_rpm: motor speed, constant or f(t_tick); default the config's motor.speed_rpm.
    t_ext: external joint torque in N m, f(t_plant) -> (n,).
    motion: imposed joint motion for mechanics.mode = "prescribed", f(t_plant) -> (q, qd).
    controller: a CompiledController, or a Python object with step(t, meas) -> (i0, i1, motor_rpm).
    log_every: log one plant step in this many (default: one row per controller tick).
    thermal: track coil heating and fluid derating (`sim.thermal_tracking`); default on when the
      config has a [thermal] table (as `mract design` writes), and then result.extra["thermal"] has
      the node temperatures every 0.1 s.
    thermal_kernel: the thermal update runs compiled inside the kernel (`kernels.run_ticks_thermal`);
      False steps it in Python between kernel calls (`ThermalTracker.update`, the reference it is
      tested against).
    """
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise InputError("duration", duration_s, "a positive number of seconds")
    plant = build(act)
    dt = plant.gp[L.GP_DT]
    m = int(plant.gp[L.GP_STEPS_PER_TICK])
    n_ticks = max(1, int(round(duration_s / (dt * m))))
    n_steps = n_ticks * m
    check_memory("duration", duration_s, 8.0 * (n_steps * (4 + L.N_LOG / max(1, log_every or m)) + n_ticks * (L.N_M + L.N_NOISE + 6)))
    # in place: the same values as np.arange(n) * dt (* m), one array each instead of two or three
    t_tick = np.arange(n_ticks, dtype=float)
    t_tick *= dt
    t_tick *= m
    log_every = m if log_every is None else int(log_every)
    if log_every < 1:
        raise InputError("log_every", log_every, "an integer >= 1")

    default_rpm = act.motor.speed_rpm
    rpm = _per_tick(default_rpm if motor_rpm is None else motor_rpm, t_tick, 1, "motor_rpm")
    rpm_peak = max(abs(float(rpm.max())), abs(float(rpm.min())))
    if rpm_peak > act.motor.speed_limit_rpm * (1 + 1e-12):
        raise InputError("motor_rpm", rpm_peak, f"|speed| <= motor.speed_limit_rpm = {act.motor.speed_limit_rpm:g}")
    motor_cmd = rpm * RPM
    i_cmd = _per_tick(currents, t_tick, 2, "currents")
    if i_cmd is None:
        i_cmd = np.zeros((n_ticks, 2))
    t_plant = None  # built only for an input that is a function of the plant-step time
    if t_ext is not None or act.mechanics.mode == "prescribed":
        t_plant = np.arange(n_steps, dtype=float)
        t_plant *= dt
    text = np.zeros(n_steps) if t_ext is None else _per_tick(t_ext, t_plant, 1, "t_ext")
    if act.mechanics.mode == "prescribed":
        if motion is None:
            raise InputError("motion", None, "an imposed motion f(t) -> (q, qd) for mechanics.mode = 'prescribed'")
        q_imp, v_imp = (np.asarray(a, dtype=float) for a in motion(t_plant))
        for name, arr in (("motion q", q_imp), ("motion qd", v_imp)):
            if arr.shape != (n_steps,) or not np.all(np.isfinite(arr)):
                raise InputError(name, f"shape {arr.shape}", f"{n_steps} finite samples, one per plant step")
    else:
        q_imp = v_imp = np.zeros(1)  # unused: the kernel reads them only for imposed motion

    noise = draw_noise(act, n_ticks, seed)
    meas = np.zeros((n_ticks, L.N_M))
    log = np.zeros(((n_steps + log_every - 1) // log_every, L.N_LOG))
    set_initial(plant, q0, qd0, float(motor_cmd[0]))
    if act.mechanics.mode == "prescribed":
        plant.gs[L.GS_Q], plant.gs[L.GS_QD] = q_imp[0], v_imp[0]

    if thermal is None:
        thermal = "thermal" in act.extra
    if thermal and "thermal" not in act.extra:
        raise InputError("thermal", True, "a config with a [thermal] table (written by `mract design`)")
    tracker = ThermalTracker(act, plant, log, log_every) if thermal else None
    update_ticks = max(1, int(round(THERMAL_UPDATE_S / (dt * m))))

    def after(tick_end: int, n: int) -> None:
        """Between kernel chunks: advance the thermal network over the chunk just run."""
        if tracker is not None:
            samples = meas[tick_end - n:tick_end, L.M_I0:L.M_I0 + act.clutch.count]
            tracker.update(plant, samples, tick_end * dt * m, n * dt * m)

    args = (plant.gp, plant.gs, plant.cp, plant.cs, plant.preisach, plant.bouc_wen,
            i_cmd, motor_cmd, text, q_imp, v_imp, noise, meas)
    dummy = np.zeros(1)
    dummy_ref = np.zeros(n_ticks)
    in_kernel = tracker is not None and thermal_kernel
    if in_kernel:
        python_ctrl = not (controller is None or isinstance(controller, CompiledController))
        th = tracker.kernel_arrays(n_ticks, update_ticks, m, -1 if python_ctrl else n_ticks)
        kernel = lambda *a: kernels.run_ticks_thermal(*a, *th)  # noqa: E731
        after = lambda tick_end, n: None  # noqa: E731
        chunk = 20000
    else:
        kernel = kernels.run_ticks
        chunk = update_ticks if tracker else 20000
    if isinstance(controller, CompiledController):
        ref = _per_tick(controller.reference, t_tick, 1, "reference")
        _run_chunked(kernel, args, n_ticks, log, log_every, controller.kind, controller.params, controller.state,
                     ref, progress, after, chunk)
    elif controller is None:
        _run_chunked(kernel, args, n_ticks, log, log_every, 0, dummy, dummy, dummy_ref, progress, after, chunk)
    else:
        if hasattr(controller, "reset"):
            controller.reset()
        for tick in range(n_ticks):
            kernels.measure(plant.gp, plant.gs, plant.cp, plant.cs, noise, meas, tick)
            i0, i1, w_rpm = controller.step(float(t_tick[tick]), meas[tick])
            if abs(w_rpm) > act.motor.speed_limit_rpm * (1 + 1e-12):
                raise InputError("controller motor_rpm", w_rpm, f"|speed| <= {act.motor.speed_limit_rpm:g}")
            i_cmd[tick, 0], i_cmd[tick, 1], motor_cmd[tick] = i0, i1, w_rpm * RPM
            rpm[tick] = w_rpm
            kernel(*args, tick, 1, log, log_every, 2, dummy, dummy, dummy_ref)
            if tracker is not None and not in_kernel and (tick + 1) % update_ticks == 0:
                after(tick + 1, update_ticks)
            if progress is not None and tick % 1000 == 0:
                progress(tick, n_ticks)
    if in_kernel:
        tracker.take_rows(th[1], th[4])
    rpm = motor_cmd / RPM
    cols = {name: log[:, j] for j, name in enumerate(L.log_columns())}
    extra = {"thermal": tracker.table()} if tracker is not None else {}
    return SimResult(act, dt, dt * m, log_every, cols, t_tick, meas, i_cmd, rpm, extra)


def _run_chunked(kernel, args, n_ticks, log, log_every, kind, p, s, ref, progress, after, chunk):
    for start in range(0, n_ticks, chunk):
        n = min(chunk, n_ticks - start)
        kernel(*args, start, n, log, log_every, kind, p, s, ref)
        after(start + n, n)
        if progress is not None:
            progress(start + n, n_ticks)
