"""Batched Monte Carlo: one kernel call steps many independent open-loop runs of a free joint.

Each run has its own piecewise-constant schedules (clutch currents by controller tick, external
torque by plant step: `Schedule`) and initial speed, on the plant of one config. The runs advance
through the same field-chain and mechanics steps as `mract.sim.loop.simulate`
(`kernels._plant_step_settling`: a clutch whose chain has settled to a fixed point under its held
command is not stepped again until the command changes, and a stuck joint's hold is not recomputed
while its inputs repeat, `repeats_hold`; neither changes a number), so a batch gives
bit for bit the trajectories of the one-run path (`tests/sim/test_batch.py`;
`benchmarks/monte_carlo.py` checks it on every batch it times). Instead of a log, each run keeps the statistics of paper C Prop. 1 that
`velocity-bound` needs, updated step by step (`monitor_step`); `monitor_log` computes the same
statistics from a one-run log, with the same code.

Statistics per run (stats[r, ST_*]):
* ST_VIOLATION: max_t |q'(t)| - bound(t), bound of eq. 6 from the T_m the plant produced;
* ST_EXCESS: max_t |delta| - T_m+ - T_m- (<= 0: the run is in the invariant class);
* ST_SPEED: max_t |q'|; ST_TIGHTNESS: max |q'| / bound over the steps with |q'| > q_in (0 if none);
* ST_BREAK_ERRORS: steps where a stuck clutch stayed stuck although the demand exceeded its
  transmissible torque, broke loose although it fitted, or held a torque other than the demand;
  ST_STUCK_STEPS, ST_BREAKAWAYS: how many stuck steps and break-loose events were checked;
* ST_Q, ST_QD: the final state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from mract.config import Actuator
from mract.errors import InputError
from mract.sim import kernels as K
from mract.sim import layout as L
from mract.sim.loop import RPM
from mract.sim.plant import build, set_initial, viscous_coefficient

ST_VIOLATION, ST_EXCESS, ST_SPEED, ST_TIGHTNESS, ST_BREAK_ERRORS, ST_STUCK_STEPS, ST_BREAKAWAYS = range(7)
ST_Q, ST_QD = 7, 8
N_ST = 9
STAT_NAMES = ("max_bound_violation_rad_s", "max_delta_minus_tm_Nm", "max_speed_rad_s", "tightness",
              "breakaway_errors", "stuck_steps", "breakaways", "q_end_rad", "qd_end_rad_s")
# monitor parameters mon[*]
MO_QIN, MO_K0, MO_DEN, MO_TOL_V, MO_TOL_T = range(5)
N_MO = 5
TOLERANCE_RAD_S = 1e-9  # the joint is integrated exactly for held inputs: only rounding remains
TOLERANCE_NM = 1e-9


@dataclass
class Schedule:
    """Piecewise-constant inputs of a batch: value j holds from edges[r, j] until edges[r, j + 1].

    edges: (runs, segments) int64, first column 0, increasing; pad unused segments with an edge past
    the end. levels: (runs, segments) or (runs, segments, width).
    """

    edges: np.ndarray
    levels: np.ndarray

    def expand(self, r: int, n: int) -> np.ndarray:
        """Run r's values at samples 0 .. n-1 (what the one-run path is given)."""
        seg = np.searchsorted(self.edges[r], np.arange(n), side="right") - 1
        return self.levels[r][seg]


def _check_schedule(name: str, sch: Schedule, runs: int, width: int) -> None:
    shape = (runs, sch.edges.shape[1]) + ((width,) if width > 1 else ())
    if sch.edges.ndim != 2 or sch.edges.shape[0] != runs or sch.levels.shape != shape:
        raise InputError(name, f"edges {sch.edges.shape}, levels {sch.levels.shape}", f"levels of shape {shape}")
    if np.any(sch.edges[:, 0] != 0) or np.any(np.diff(sch.edges, axis=1) <= 0):
        raise InputError(name + ".edges", "not starting at 0 or not increasing", "0 = e_0 < e_1 < ...")
    if not np.all(np.isfinite(sch.levels)):
        raise InputError(name + ".levels", "non-finite values", "finite numbers")


def motor_speed(act: Actuator) -> float:
    """The config's motor speed in rad/s, formed as `simulate` forms its motor command."""
    return float(np.float64(act.motor.speed_rpm) * RPM)


def input_speed(act: Actuator) -> float:
    """q_in = beta q_mot, bit for bit the kernel's (so a run can start exactly stuck at it)."""
    return act.motor.beta * motor_speed(act)


def monitor_params(act: Actuator) -> np.ndarray:
    mon = np.zeros(N_MO)
    den = 2.0 * viscous_coefficient(act) + act.mechanics.damping_Nm_s_per_rad
    mon[MO_QIN] = input_speed(act)
    mon[MO_K0] = den / act.mechanics.inertia_kg_m2
    mon[MO_DEN] = den
    mon[MO_TOL_V] = TOLERANCE_RAD_S
    mon[MO_TOL_T] = TOLERANCE_NM
    return mon


@njit(cache=True, error_model="numpy", inline="always")
def monitor_step(st, mon, qd0, t, q_prev, v_prev, m0_prev, m1_prev, v, t_ext, tm0, tm1, m0, m1, tc0, tc1,
                 kb, kd, grav):
    """Update one run's statistics with a plant step: before (q_prev, v_prev, modes m*_prev), after
    (v, modes m*, torques tc*) and the step's T_m values and disturbance (paper C Prop. 1, eq. 6).

    Written on its own (no kernel state): the joint's stuck/break-loose decision is re-derived here
    from the slip law (paper C eq. 2) rather than read back, so a kernel that got it wrong is caught.
    """
    qin = mon[MO_QIN]
    excess = abs(t_ext) - tm0 - tm1
    if excess > st[ST_EXCESS]:
        st[ST_EXCESS] = excess
    speed = abs(v)
    if speed > st[ST_SPEED]:
        st[ST_SPEED] = speed
    floor = max(qin, 2.0 * st[ST_EXCESS] / mon[MO_DEN])
    above = speed > qin + mon[MO_TOL_V]
    # the decaying term only raises the bound, so its exp is needed only where it could matter
    if speed - floor > st[ST_VIOLATION] or (above and speed / floor > st[ST_TIGHTNESS]):
        bound = max(abs(qd0) * math.exp(-0.5 * mon[MO_K0] * t), floor)
        st[ST_VIOLATION] = max(st[ST_VIOLATION], speed - bound)
        if above:
            st[ST_TIGHTNESS] = max(st[ST_TIGHTNESS], speed / bound)

    # breakaway: a clutch stuck at the start of the step (slip exactly 0) holds the demand while it
    # fits in +-T_m and breaks loose as soon as it does not
    stuck0 = m0_prev == 0.0 and v_prev == qin
    stuck1 = m1_prev == 0.0 and v_prev == -qin
    if stuck0 or stuck1:
        demand = kd * v_prev + (grav * math.sin(q_prev) if grav != 0.0 else 0.0) - t_ext  # balanced: no sine
        cap = 0.0
        held = 0.0
        still = True
        for k in range(2):
            stuck = stuck0 if k == 0 else stuck1
            tm = tm0 if k == 0 else tm1
            if stuck:
                cap += tm
                held += tc0 if k == 0 else tc1
                still = still and (m0 if k == 0 else m1) == 0.0
            else:
                slip = (qin if k == 0 else -qin) - v_prev
                demand -= math.copysign(tm, slip) + kb * slip
        tol = mon[MO_TOL_T]
        if still and v == v_prev:
            st[ST_STUCK_STEPS] += 1.0
            if abs(demand) > cap + tol or abs(held - demand) > tol:
                st[ST_BREAK_ERRORS] += 1.0
        elif not still:
            st[ST_BREAKAWAYS] += 1.0
            if abs(demand) < cap - tol:
                st[ST_BREAK_ERRORS] += 1.0


@njit(cache=True, error_model="numpy", inline="always")
def _init_stats(st):
    st[:] = 0.0
    st[ST_VIOLATION] = -1e300
    st[ST_EXCESS] = -1e300


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def repeats_hold(held, settled0, settled1, t_ext, t_held):
    """True when this plant step is the last one's hold again: the last joint step was a hold from its
    start (`kernels.joint_step`, no gravity) under the disturbance t_held, both field chains are settled
    (so T_m is the same) and the disturbance is still t_held. The joint's inputs are then those of
    the last step, and so are its speed, modes and torques; only q (q += q' dt) and the clock move."""
    return held and settled0 and settled1 and t_ext == t_held


@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
def run_batch(gp, cp, gs0, cs0, gs, cs, preisach0, preisach, bouc_wen, n_ticks, motor_speed, i_edges, i_levels,
              d_edges, d_levels, qd0, mon, stats):
    """Step every run r = 0 .. len(qd0) - 1 for n_ticks controller ticks (open loop, free joint, two
    clutches); stats[r] gets its statistics. Each run starts from gs0, cs0 (working copies: gs, cs)
    and the relay states of preisach0 (working copy: preisach; both None without that model).
    Compiled without reference counting, as `kernels.run_ticks` is (so it allocates nothing)."""
    m = int(gp[L.GP_STEPS_PER_TICK])
    kb = cp[0, L.CP_KB]
    kd = gp[L.GP_KD]
    grav = gp[L.GP_GRAV]
    # read from gp as run_ticks does (constants here would let the compiler fuse the arithmetic
    # differently, and the last bit of q would differ from the one-run path)
    n_clutch = int(gp[L.GP_NCLUTCH])
    mode = gp[L.GP_MODE]
    dt = gp[L.GP_DT]
    tsens_decay = gp[L.GP_TSENS_DECAY]
    for r in range(qd0.size):
        # element loops, not slice copies: a slice copy may allocate, which needs reference counting
        for i in range(gs0.size):
            gs[i] = gs0[i]
        for k in range(cs0.shape[0]):
            for i in range(cs0.shape[1]):
                cs[k, i] = cs0[k, i]
        if preisach is not None:
            for k in range(preisach0.shape[0]):
                for i in range(preisach0.shape[1]):
                    preisach[k, i] = preisach0[k, i]
        gs[L.GS_QD] = qd0[r]
        for k in range(2):  # slip modes from the initial slip signs, as set_initial does
            slip = gs[L.GS_QIN] * cp[k, L.CP_DIR] - qd0[r]
            cs[k, L.CS_MODE] = 1.0 if slip > 0.0 else (-1.0 if slip < 0.0 else 0.0)
        st = stats[r]
        _init_stats(st)
        i_seg = 0
        d_seg = 0
        # the field chains are stepped until they settle under the current command (exact: see
        # kernels.field_chain_settles); no NaN sentinel, which fastmath may assume away
        seg_loaded = -1
        c0 = c1 = 0.0
        settled0 = settled1 = False
        # held: the last joint step was a hold from its start under t_held; a step with the same inputs
        # is that hold again (`repeats_hold`): only q, the torque sensor and the clock are stepped, with
        # the operations of the full step (the same numbers: tests/sim/test_batch.py)
        held = False
        t_held = 0.0
        for tick in range(n_ticks):
            while i_seg + 1 < i_edges.shape[1] and tick >= i_edges[r, i_seg + 1]:
                i_seg += 1
            if i_seg != seg_loaded:  # a new command: both chains step again until they settle
                seg_loaded = i_seg
                c0 = i_levels[r, i_seg, 0]
                c1 = i_levels[r, i_seg, 1]
                settled0 = settled1 = False
            for sub in range(m):
                step = tick * m + sub
                while d_seg + 1 < d_edges.shape[1] and step >= d_edges[r, d_seg + 1]:
                    d_seg += 1
                t_ext = d_levels[r, d_seg]
                q_prev = gs[L.GS_Q]
                v_prev = gs[L.GS_QD]
                m0_prev = cs[0, L.CS_MODE]
                m1_prev = cs[1, L.CS_MODE]
                if repeats_hold(held, settled0, settled1, t_ext, t_held):
                    gs[L.GS_Q] += gs[L.GS_QD] * dt
                    total = cs[0, L.CS_TORQUE] + cs[1, L.CS_TORQUE]
                    gs[L.GS_TSENS] = total + (gs[L.GS_TSENS] - total) * tsens_decay
                    gs[L.GS_T] += dt
                else:
                    _, settled0, settled1, held = K._plant_step_settling(
                        gp, gs, cp, cs, c0, c1, motor_speed, t_ext, 0.0, 0.0, preisach, bouc_wen, n_clutch, mode,
                        settled0, settled1)
                    held = held and grav == 0.0
                    t_held = t_ext
                monitor_step(st, mon, qd0[r], gs[L.GS_T], q_prev, v_prev, m0_prev, m1_prev, gs[L.GS_QD], t_ext,
                             cs[0, L.CS_TM], cs[1, L.CS_TM], cs[0, L.CS_MODE], cs[1, L.CS_MODE],
                             cs[0, L.CS_TORQUE], cs[1, L.CS_TORQUE], kb, kd, grav)
        st[ST_Q] = gs[L.GS_Q]
        st[ST_QD] = gs[L.GS_QD]


@njit(cache=True, fastmath=True, error_model="numpy")  # the flags of run_batch: the same arithmetic
def _monitor_rows(t, q, qd, t_ext, tm0, tm1, m0, m1, tc0, tc1, q0, qd0, m0_init, m1_init, mon, kb, kd, grav, st):
    _init_stats(st)
    q_prev, v_prev, a_prev, b_prev = q0, qd0, m0_init, m1_init
    for i in range(t.size):
        monitor_step(st, mon, qd0, t[i], q_prev, v_prev, a_prev, b_prev, qd[i], t_ext[i], tm0[i], tm1[i],
                     m0[i], m1[i], tc0[i], tc1[i], kb, kd, grav)
        q_prev, v_prev, a_prev, b_prev = q[i], qd[i], m0[i], m1[i]
    st[ST_Q] = q[-1]
    st[ST_QD] = qd[-1]


def monitor_log(act: Actuator, res, qd0: float) -> np.ndarray:
    """The statistics of `run_batch` from a one-run `simulate(..., qd0=qd0, log_every=1)` result."""
    if res.log_every != 1:
        raise InputError("log_every", res.log_every, "1 (the monitor needs every plant step)")
    plant = build(act)
    set_initial(plant, 0.0, qd0, motor_speed(act))
    lg = res.log
    st = np.zeros(N_ST)
    _monitor_rows(lg["t_s"], lg["q_rad"], lg["qd_rad_s"], lg["t_ext_Nm"], lg["c0_t_m_Nm"], lg["c1_t_m_Nm"],
                  lg["c0_mode"], lg["c1_mode"], lg["c0_t_c_Nm"], lg["c1_t_c_Nm"], 0.0, qd0,
                  plant.cs[0, L.CS_MODE], plant.cs[1, L.CS_MODE], monitor_params(act),
                  plant.cp[0, L.CP_KB], act.mechanics.damping_Nm_s_per_rad, act.mechanics.gravity_torque_Nm, st)
    return st


def check_batch_plant(act: Actuator) -> None:
    """The batch kernel covers the velocity-bound plant: a free joint with two clutches, open loop
    (any hysteresis model; no thermal tracking: a config with a [thermal] table is refused, since
    its heating would be silently left out)."""
    if act.clutch.count != 2 or act.mechanics.mode != "free":
        raise InputError("config", act.name, "a free joint with two clutches (see config.as_antagonistic_pair)")
    if "thermal" in act.extra:  # refused, never ignored: the batch kernel does not advance a thermal network
        raise InputError("thermal", f"[thermal] table in {act.name}",
                         "a config without [thermal] for the batch kernel (`simulate` tracks heating)")


def simulate_batch(act: Actuator, duration_s: float, currents: Schedule, t_ext: Schedule,
                   qd0: np.ndarray) -> np.ndarray:
    """Run len(qd0) open-loop runs of `duration_s` at the config's motor speed; returns stats (runs, N_ST).

    currents: by controller tick, levels (runs, S, 2) in A; t_ext: by plant step, levels (runs, S) in N m.
    """
    check_batch_plant(act)
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise InputError("duration", duration_s, "a positive number of seconds")
    qd0 = np.ascontiguousarray(qd0, dtype=float)
    runs = qd0.size
    _check_schedule("currents", currents, runs, 2)
    _check_schedule("t_ext", t_ext, runs, 1)
    plant = build(act)
    n_ticks = n_ticks_for(act, duration_s)
    w = motor_speed(act)
    set_initial(plant, 0.0, 0.0, w)
    stats = np.zeros((runs, N_ST))
    work = None if plant.preisach is None else plant.preisach.copy()
    run_batch(plant.gp, plant.cp, plant.gs, plant.cs, np.empty_like(plant.gs), np.empty_like(plant.cs),
              plant.preisach, work, plant.bouc_wen, n_ticks, w,
              np.ascontiguousarray(currents.edges, dtype=np.int64),
              np.ascontiguousarray(currents.levels, dtype=float), np.ascontiguousarray(t_ext.edges, dtype=np.int64),
              np.ascontiguousarray(t_ext.levels, dtype=float), qd0, monitor_params(act), stats)
    return stats


def n_ticks_for(act: Actuator, duration_s: float) -> int:
    """Controller ticks of a run, as `simulate` counts them."""
    dt = 1.0 / act.sim.plant_rate_Hz
    m = round(act.sim.plant_rate_Hz / act.control.rate_Hz)
    return max(1, int(round(duration_s / (dt * m))))
