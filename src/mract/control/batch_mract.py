"""mract's controller (`control.torque.MractController`) for a whole batch of runs in one compiled call
per tick, instead of one Python method call per run: `MractController.batch_stepper`, which
`sim.batch_loop` uses when every run of a batch has an `MractController`.

Once the closed-loop runs of a batch share one kernel call per tick (`sim.batch_loop`), the Python
controllers are what is left: some twenty microseconds per run and tick. `_step` runs the
controllers of every run of a batch, each with its own identified maps, gains and reference, as
the scalar code of `MractController.step`, `PID.step` and `MonotoneMap.inverse` (a bisection),
operation for operation. It is compiled without fastmath: then the compiler neither reorders nor
fuses floating-point operations, and IEEE arithmetic gives the Python floats' results bit for bit
(`tests/sim/test_batch_loop.py`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# per-run parameters p[b, P_*]
(P_DT, P_T_LO, P_T_HI, P_HYST, P_TAU_E, P_TAU_D, P_F, P_DECAY_C, P_A_F, P_A_H, P_I_MAX, P_KP, P_KI, P_PID_DT,
 P_PID_A, P_PID_B, P_U_MIN, P_U_MAX) = range(18)
N_P = 18
# per-run state s[b, S_*]
S_V_PREV, S_DV, S_RISING, S_X_S, S_V_EXP, S_V_EXP_F, S_V_MEAS_F, S_INTEGRAL, S_D, S_Y_PREV, S_CLAMPED = range(11)
N_S = 11
MAP_T_OF_HALL, MAP_UP, MAP_DOWN = 0, 1, 2


@njit(cache=True, error_model="numpy")
def _inverse(xs, ys, n, w):
    """`MonotoneMap.inverse`: segment by bisect_right over the first n points, clamped to the ends."""
    lo, hi = 0, n
    while lo < hi:
        mid = (lo + hi) // 2
        if w < ys[mid]:
            hi = mid
        else:
            lo = mid + 1
    k = lo - 1
    k = 0 if k < 0 else (n - 2 if k > n - 2 else k)
    y0, y1 = ys[k], ys[k + 1]
    return xs[k] + (xs[k + 1] - xs[k]) * (w - y0) / (y1 - y0)


@njit(cache=True, error_model="numpy")
def _step(p, s, mx, my, mn, refs, tick, hall, active, out):
    """Commands of runs 0 .. active - 1 at `tick` into out[b] (the clutch-0 current)."""
    for b in range(active):
        r = refs[b, tick]
        if r < p[b, P_T_LO] or r > p[b, P_T_HI]:  # `_Base.reference`: clamp, and count it
            s[b, S_CLAMPED] += 1.0
            r = p[b, P_T_LO] if r < p[b, P_T_LO] else p[b, P_T_HI]
        v_ref = _inverse(mx[b, MAP_T_OF_HALL], my[b, MAP_T_OF_HALL], mn[b, MAP_T_OF_HALL], r)
        v_hall = hall[b]
        if tick == 0:
            s[b, S_V_PREV] = v_ref
            s[b, S_V_EXP] = v_ref
            s[b, S_V_EXP_F] = v_ref
            s[b, S_V_MEAS_F] = v_hall
        dt = p[b, P_DT]
        tau_d = p[b, P_TAU_D]
        a = tau_d / (tau_d + dt)
        dv = a * s[b, S_DV] + (1.0 - a) * (v_ref - s[b, S_V_PREV]) / dt
        s[b, S_DV] = dv
        s[b, S_V_PREV] = v_ref
        v_s = v_ref + p[b, P_TAU_E] * dv
        m = MAP_UP
        if p[b, P_HYST] != 0.0:
            if dv > 1e-6:
                s[b, S_RISING] = 1.0
            elif dv < -1e-6:
                s[b, S_RISING] = 0.0
            if s[b, S_RISING] == 0.0:
                m = MAP_DOWN
        i_ff = _inverse(mx[b, m], my[b, m], mn[b, m], v_s)
        f = p[b, P_F]
        if f > 0.0:
            i_ff = (i_ff - f * s[b, S_X_S]) / (1.0 - f)
        i_max = p[b, P_I_MAX]
        i_ff = min(max(i_ff, -i_max), i_max)
        v_exp = v_ref + (s[b, S_V_EXP] - v_ref) * p[b, P_A_H]
        v_exp_f = v_exp + (s[b, S_V_EXP_F] - v_exp) * p[b, P_A_F]
        v_meas_f = v_hall + (s[b, S_V_MEAS_F] - v_hall) * p[b, P_A_F]
        s[b, S_V_EXP] = v_exp
        s[b, S_V_EXP_F] = v_exp_f
        s[b, S_V_MEAS_F] = v_meas_f
        # PID.step(v_exp_f, v_meas_f, u_ff=i_ff)
        e = v_exp_f - v_meas_f
        if tick == 0:
            s[b, S_Y_PREV] = v_meas_f
        s[b, S_D] = p[b, P_PID_A] * s[b, S_D] - p[b, P_PID_B] * (v_meas_f - s[b, S_Y_PREV])
        s[b, S_Y_PREV] = v_meas_f
        pp = p[b, P_KP] * e
        integral = s[b, S_INTEGRAL] + p[b, P_KI] * p[b, P_PID_DT] * e
        u = i_ff + pp + integral + s[b, S_D]
        lo, hi = p[b, P_U_MIN], p[b, P_U_MAX]
        if u > hi:
            if e < 0.0:
                s[b, S_INTEGRAL] = integral
            u = hi
        elif u < lo:
            if e > 0.0:
                s[b, S_INTEGRAL] = integral
            u = lo
        else:
            s[b, S_INTEGRAL] = integral
        if s[b, S_INTEGRAL] > hi - i_ff:
            s[b, S_INTEGRAL] = hi - i_ff
        elif s[b, S_INTEGRAL] < lo - i_ff:
            s[b, S_INTEGRAL] = lo - i_ff
        if f > 0.0:
            s[b, S_X_S] = u + (s[b, S_X_S] - u) * p[b, P_DECAY_C]
        out[b] = u


class MractBatch:
    """The MractControllers of a batch (after their reset), stepped together; see the module docstring."""

    def __init__(self, ctrls: list, t_tick: np.ndarray, ticks: np.ndarray):
        n = len(ctrls)
        self.ctrls, self.ticks = ctrls, ticks
        self.p = np.zeros((n, N_P))
        self.s = np.zeros((n, N_S))
        self.s[:, S_RISING] = 1.0
        size = max(max(m._n for m in (c.models.torque_of_hall, c.models.hall_of_current_up,
                                      c.models.hall_of_current_down)) for c in ctrls)
        self.mx, self.my = np.zeros((n, 3, size)), np.zeros((n, 3, size))
        self.mn = np.zeros((n, 3), dtype=np.int64)
        # the reference as each run's RefTable gives it at each tick (its own blocks, so its own numbers)
        self.refs = np.zeros((n, t_tick.size))
        for b, c in enumerate(ctrls):
            q = c.pid
            self.p[b] = (c.dt, c.t_lo, c.t_hi, float(c.hyst), c.tau_e, c.tau_d, c.f, c.decay_c, c.a_f, c.a_h,
                         c.i_max, q.kp, q.ki, q.dt, q._a, q._b, q.u_min, q.u_max)
            down = c.models.hall_of_current_down if c.hyst else c.models.hall_of_current_up
            for j, mp in enumerate((c.models.torque_of_hall, c.models.hall_of_current_up, down)):
                self.mx[b, j, :mp._n], self.my[b, j, :mp._n], self.mn[b, j] = mp._xl, mp._yl, mp._n
            ks = np.rint(t_tick[:ticks[b]] / c.dt).astype(np.int64)  # int(round(t / dt)), halves to even
            c.ref(float(ks.max()) * c.dt)
            self.refs[b, :ticks[b]] = np.asarray(c.ref.values)[ks]
        self.motor_rpm = np.array([c.motor_rpm for c in ctrls])
        self.out = np.zeros(n)

    def step(self, tick: int, v_hall: np.ndarray, active: int) -> np.ndarray:
        """Clutch-0 current of runs 0 .. active - 1 at this tick from their Hall readings (clutch 1: 0 A)."""
        _step(self.p, self.s, self.mx, self.my, self.mn, self.refs, tick, v_hall, active, self.out)
        return self.out

    def finish(self) -> None:
        """Hand each controller its reference counters (`reference_clamped_fraction`)."""
        for b, c in enumerate(self.ctrls):
            c.ticks, c.clamped = int(self.ticks[b]), int(self.s[b, S_CLAMPED])
