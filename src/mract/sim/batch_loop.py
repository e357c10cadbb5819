"""Closed-loop runs of Python controllers, many plants advanced together tick by tick.

`simulate` with a Python controller calls the kernel once per control tick per run: each call
checks and unboxes some twenty arguments, which costs more than the tick's ten plant steps. Here
the runs of a batch (each with its own config, controller, seed and duration) are stacked along a
batch axis, one parameter and state row per run, and one compiled call per tick steps every run
still going (`_step_tick`: `kernels.run_ticks` on run r's rows, then the next tick's sensor
reading), while the Python controllers, one object per run, are stepped between the calls, or, where
their class declares a `batch_stepper` (mract's controller: `control.batch_mract`), all in one compiled call.

Each run goes through the same compiled `run_ticks` and `measure` as the one-run path, with every
argument a run-time value, so its log, measurements and commands are bit for bit those of
`simulate(act, duration_s, controller=..., seed=..., log_every=...)` (`tests/sim/test_batch_loop.py`).
Runs whose config tracks heating (a [thermal] table) go through `simulate` itself: the thermal
network is advanced between kernel chunks there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from mract.config import Actuator
from mract.errors import InputError, check_memory
from mract.sim import kernels as K
from mract.sim import layout as L
from mract.sim.loop import RPM, SimResult, draw_noise, simulate
from mract.sim.plant import build, set_initial

PYTHON_CONTROLLER = 2  # run_ticks' ctrl_kind for "the caller measured and filled in the commands"


@dataclass
class ClosedLoopRun:
    """One run: what `simulate(act, duration_s, controller=controller, seed=seed, log_every=log_every)` gets."""

    act: Actuator
    duration_s: float
    controller: object
    seed: int | None = None
    log_every: int | None = None


@njit(cache=True, fastmath=True, error_model="numpy")
def _measure_all(n_active, gp, gs, cp, cs, noise, meas, tick):
    for r in range(n_active):
        K.measure(gp[r], gs[r], cp[r], cs[r], noise[r], meas[r], tick)


@njit(cache=True, fastmath=True, error_model="numpy")
def _step_tick(n_active, gp, gs, cp, cs, preisach, bouc_wen, i_cmd, motor_cmd, t_ext, q_imp, v_imp, noise, meas,
               tick, one, log, log_every, kind, dummy, n_ticks):
    """Plant steps of tick `tick` for runs 0 .. n_active - 1, then their sensors at tick + 1.

    Every integer comes in as an argument (none is a compile-time constant in the callee): with
    constants the compiler fuses the plant step's arithmetic differently and the last bit changes.
    """
    for r in range(n_active):
        # the hysteresis model is chosen by the argument types, as in run_ticks (None or an array)
        if preisach is None:
            if bouc_wen is None:
                K.run_ticks(gp[r], gs[r], cp[r], cs[r], None, None, i_cmd[r], motor_cmd[r], t_ext, q_imp, v_imp,
                            noise[r], meas[r], tick, one, log[r], log_every[r], kind, dummy, dummy, dummy)
            else:
                K.run_ticks(gp[r], gs[r], cp[r], cs[r], None, bouc_wen[r], i_cmd[r], motor_cmd[r], t_ext, q_imp,
                            v_imp, noise[r], meas[r], tick, one, log[r], log_every[r], kind, dummy, dummy, dummy)
        else:
            K.run_ticks(gp[r], gs[r], cp[r], cs[r], preisach[r], None, i_cmd[r], motor_cmd[r], t_ext, q_imp, v_imp,
                        noise[r], meas[r], tick, one, log[r], log_every[r], kind, dummy, dummy, dummy)
        if tick + 1 < n_ticks[r]:
            K.measure(gp[r], gs[r], cp[r], cs[r], noise[r], meas[r], tick + 1)


def _batch_stepper(ctrls):
    """The batched implementation that the controllers' class itself declares (`batch_stepper`:
    constructed from the controllers, their tick times and per-run tick counts, stepping them all in
    one compiled call per tick), when every run has a controller of exactly that class; else None
    (a subclass may change `step`, so it does not inherit the batched one)."""
    cls = type(ctrls[0])
    stepper = cls.__dict__.get("batch_stepper")
    return stepper if stepper is not None and all(type(c) is cls for c in ctrls) else None


def _signature(plant, act: Actuator) -> tuple:
    """Runs with equal signatures share one batch: same array types and shapes, same rates."""
    pre = None if plant.preisach is None else plant.preisach.shape
    return (pre, plant.bouc_wen is None, act.sim.plant_rate_Hz, int(plant.gp[L.GP_STEPS_PER_TICK]))


def _check(run: ClosedLoopRun) -> None:
    if not (run.duration_s > 0 and math.isfinite(run.duration_s)):
        raise InputError("duration", run.duration_s, "a positive number of seconds")
    if run.act.mechanics.mode == "prescribed":
        raise InputError("mechanics.mode", "prescribed", "free or locked (imposed motion runs through simulate)")
    if run.log_every is not None and int(run.log_every) < 1:
        raise InputError("log_every", run.log_every, "an integer >= 1")
    if abs(run.act.motor.speed_rpm) > run.act.motor.speed_limit_rpm * (1 + 1e-12):
        raise InputError("motor_rpm", abs(run.act.motor.speed_rpm),
                         f"|speed| <= motor.speed_limit_rpm = {run.act.motor.speed_limit_rpm:g}")


def simulate_closed_loop(runs: list[ClosedLoopRun]) -> list[SimResult]:
    """Every run's `SimResult`, in the order given, identical to `simulate` on that run alone."""
    for run in runs:
        _check(run)
    results: list[SimResult | None] = [None] * len(runs)
    groups: dict[tuple, list[tuple[int, object]]] = {}
    for j, run in enumerate(runs):
        if "thermal" in run.act.extra:
            results[j] = simulate(run.act, run.duration_s, controller=run.controller, seed=run.seed,
                                  log_every=run.log_every)
            continue
        plant = build(run.act)
        groups.setdefault(_signature(plant, run.act), []).append((j, plant))
    for members in groups.values():
        for j, res in zip([j for j, _ in members], _run_group([runs[j] for j, _ in members], [p for _, p in members])):
            results[j] = res
    return results


def _run_group(runs: list[ClosedLoopRun], plants: list) -> list[SimResult]:
    dt = plants[0].gp[L.GP_DT]
    m = int(plants[0].gp[L.GP_STEPS_PER_TICK])
    ticks = np.array([max(1, int(round(r.duration_s / (dt * m)))) for r in runs], dtype=np.int64)
    every = np.array([m if r.log_every is None else int(r.log_every) for r in runs], dtype=np.int64)
    rows = (ticks * m + every - 1) // every
    # longest first: the runs still going at any tick are a prefix of the batch
    order = np.argsort(-ticks, kind="stable")
    n, n_max, rows_max = len(runs), int(ticks.max()), int(rows.max())
    check_memory("duration", max(r.duration_s for r in runs),
                 8.0 * n * (rows_max * L.N_LOG + n_max * (L.N_M + L.N_NOISE + 3)) + 8.0 * n_max * m)
    gp = np.stack([plants[k].gp for k in order])
    cp = np.stack([plants[k].cp for k in order])
    w0 = [float(np.float64(runs[k].act.motor.speed_rpm) * RPM) for k in order]
    for k, w in zip(order, w0):
        set_initial(plants[k], 0.0, 0.0, w)
    gs = np.stack([plants[k].gs for k in order])
    cs = np.stack([plants[k].cs for k in order])
    preisach = None if plants[0].preisach is None else np.stack([plants[k].preisach for k in order])
    bouc_wen = None if plants[0].bouc_wen is None else np.stack([plants[k].bouc_wen for k in order])
    noise = np.zeros((n, n_max, L.N_NOISE))
    for b, k in enumerate(order):
        noise[b, :ticks[k]] = draw_noise(runs[k].act, int(ticks[k]), runs[k].seed)
    meas = np.zeros((n, n_max, L.N_M))
    log = np.zeros((n, rows_max, L.N_LOG))
    i_cmd = np.zeros((n, n_max, 2))
    motor_cmd = np.zeros((n, n_max))
    for b, w in enumerate(w0):
        motor_cmd[b] = w
    t_ext = np.zeros(n_max * m)  # no external torque: shared by every run
    unused = np.zeros(1)  # imposed motion (rejected above) and the compiled controller's arrays
    tick_of = ticks[order]
    every_of = every[order]
    ctrls = [runs[k].controller for k in order]
    limits = [runs[k].act.motor.speed_limit_rpm * (1 + 1e-12) for k in order]
    for c in ctrls:
        if hasattr(c, "reset"):
            c.reset()
    t_tick = np.arange(n_max) * dt * m
    stepper = _batch_stepper(ctrls)
    vec = stepper(ctrls, t_tick, tick_of) if stepper is not None else None
    if vec is not None:
        over = np.abs(vec.motor_rpm) > np.array(limits)
        if over.any():
            raise InputError("controller motor_rpm", float(vec.motor_rpm[over][0]), "|speed| <= motor.speed_limit_rpm")
    _measure_all(n, gp, gs, cp, cs, noise, meas, 0)
    active = n
    for tick in range(n_max):
        while tick_of[active - 1] <= tick:
            active -= 1
        if vec is not None:  # every run's controller at once
            i_cmd[:, tick, 0] = vec.step(tick, meas[:, tick, L.M_HALL0], active)
            motor_cmd[:, tick] = vec.motor_rpm * RPM
        else:
            t = float(t_tick[tick])
            for b in range(active):
                i0, i1, w_rpm = ctrls[b].step(t, meas[b, tick])
                if abs(w_rpm) > limits[b]:
                    raise InputError("controller motor_rpm", w_rpm,
                                     f"|speed| <= {runs[order[b]].act.motor.speed_limit_rpm:g}")
                i_cmd[b, tick, 0], i_cmd[b, tick, 1], motor_cmd[b, tick] = i0, i1, w_rpm * RPM
        _step_tick(active, gp, gs, cp, cs, preisach, bouc_wen, i_cmd, motor_cmd, t_ext, unused, unused, noise, meas,
                   tick, 1, log, every_of, PYTHON_CONTROLLER, unused, tick_of)
    if vec is not None:
        vec.finish()
    out: list[SimResult | None] = [None] * n
    names = L.log_columns()
    for b, k in enumerate(order):
        nt, nr = int(ticks[k]), int(rows[k])
        cols = {name: log[b, :nr, j] for j, name in enumerate(names)}
        out[k] = SimResult(runs[k].act, dt, dt * m, int(every[k]), cols, np.arange(nt) * dt * m, meas[b, :nt],
                           i_cmd[b, :nt], motor_cmd[b, :nt] / RPM, {})
    return out
