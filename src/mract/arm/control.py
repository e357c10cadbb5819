"""Arm controllers: they read only the sensors (joint encoders, motor speed) and their own model.

`JointTracker` is the joint-space trajectory tracker of the MR arm: PD on the encoder angles plus
gravity compensation g(q_enc) from the controller's own Pinocchio model (built from the URDF, not
the plant), each joint's signed torque split over its pair by paper C's active/braking allocation
(`mract.sim.allocation.allocate_antagonistic`), the motor at the speed the safety layer allows.
`GearedTracker` drives the stiff geared comparison arm: each joint's servo gets a speed command.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from numba import njit

from mract.arm.model import RPM, ArmConfig, ArmModel
from mract.sim.allocation import allocate_antagonistic


@njit(cache=True, _nrt=False)
def allocate_pairs(tau, kt, bias, deadband, i_max, i_cmd):
    """Each joint's signed torque over its pair (CCW clutch 2k, CW clutch 2k+1), paper C eq. 3."""
    for k in range(tau.shape[0]):
        i_cmd[2 * k], i_cmd[2 * k + 1] = allocate_antagonistic(tau[k], kt[k], bias, deadband, i_max[k])


class OpenLoop:
    """Clutch currents currents(t) -> [2n] (or constants) and a constant motor speed."""

    def __init__(self, n: int, currents, motor_rpm: float):
        self.n = n
        self.currents = currents
        self.w = motor_rpm * RPM
        self.u = np.zeros(2 * n)

    def tick(self, t, q_enc, motor_rad_s):
        i = self.currents(t) if callable(self.currents) else self.currents
        return np.asarray(i, dtype=float), self.w, self.u


# tracker parameters tp[*] and per-joint parameters tpj[k, *]; state ts[*, k]
TP_DT, TP_FILTER, TP_KI, TP_ILIM, TP_BIAS, TP_DEADBAND, TP_SCALED, TP_GRAVITY, TP_MOTOR = range(9)
N_TP = 9
TPJ_KP, TPJ_KD, TPJ_KT, TPJ_IMAX = range(4)
N_TPJ = 4
TS_QPREV, TS_VEL, TS_INT, TS_STARTED = range(4)
N_TS = 4


@njit(cache=True, _nrt=False)
def tracker_tick(tp, tpj, ts, q_enc, q_ref, qd_ref, g, Mc, i_cmd, work):
    """One tick of `JointTracker` (compiled, called by the arm kernel): returns nothing, fills i_cmd.
    work: a (3, n) work array."""
    n = q_enc.shape[0]
    dt = tp[TP_DT]
    if ts[TS_STARTED, 0] == 0.0:
        for k in range(n):
            ts[TS_QPREV, k] = q_enc[k]
        ts[TS_STARTED, 0] = 1.0
    a = dt / (tp[TP_FILTER] + dt)
    pd = work[0]
    e_v = work[1]
    for k in range(n):
        ts[TS_VEL, k] += a * ((q_enc[k] - ts[TS_QPREV, k]) / dt - ts[TS_VEL, k])
        ts[TS_QPREV, k] = q_enc[k]
        e_v[k] = qd_ref[k] - ts[TS_VEL, k]
        pd[k] = tpj[k, TPJ_KP] * (q_ref[k] - q_enc[k]) + tpj[k, TPJ_KD] * e_v[k]
    tau = work[2]
    for k in range(n):
        acc = pd[k]
        if tp[TP_SCALED] != 0.0:  # M(q_enc) (w^2 e + 2 zeta w e'); Mc holds CRBA's upper triangle
            acc = 0.0
            for j in range(n):
                acc += (Mc[k, j] if j >= k else Mc[j, k]) * pd[j]
        if tp[TP_KI] > 0.0:
            ts[TS_INT, k] = min(max(ts[TS_INT, k] + tp[TP_KI] * e_v[k] * dt, -tp[TP_ILIM]), tp[TP_ILIM])
            acc += ts[TS_INT, k]
        if tp[TP_GRAVITY] != 0.0:
            acc += g[k]
        tau[k] = acc
    allocate_pairs(tau, tpj[:, TPJ_KT], tp[TP_BIAS], tp[TP_DEADBAND], tpj[:, TPJ_IMAX], i_cmd)


class JointTracker:
    """tau = g(q_enc) + M(q_enc) (w^2 e + 2 zeta w e') from the controller's own model (w = 2 pi bandwidth_Hz,
    zeta = damping_ratio of the config's [control]; e = q_ref - q_enc, e' = q'_ref - q'_est), allocated per
    pair. With explicit gains kp, kd (N m/rad, N m s/rad) it is the plain PD K_p e + K_d e' instead, plus
    clip(K_i int e' dt, +-lim): with K_p = 0 the PI velocity loop of the 1-DOF experiments
    (`mract.control.controllers.antagonistic_velocity`).

    It runs compiled inside the arm kernel (`tracker_tick`); per tick the kernel hands it g(q_enc) and
    M(q_enc) from its model's tree (`arm.rigid` on the tree read from its Pinocchio model, so with its
    `model_error`) and the reference sampled at the tick.
    """

    def __init__(self, cfg: ArmConfig, reference: Callable, motor_rpm: float, *, i_max_a=None,
                 gravity_compensation: bool = True, velocity_filter_s: float = 0.005,
                 kp=None, kd=None, ki: float = 0.0, integral_limit_Nm: float = 0.0, torque_per_a=None,
                 bias_a=None, model_error: float = 0.0):
        # the controller's own model of the arm: model_error scales its link masses and inertias by
        # (1 + model_error) against the plant's (controller-plant mismatch)
        self.model = ArmModel(cfg, mass_error=model_error)
        n = self.model.n
        self.n = n
        self.reference = reference
        w = 2.0 * np.pi * cfg.control.bandwidth_Hz
        self.tp = np.zeros(N_TP)
        self.tp[TP_DT] = 1.0 / cfg.control.rate_Hz
        self.tp[TP_FILTER] = velocity_filter_s
        self.tp[TP_KI] = ki
        self.tp[TP_ILIM] = integral_limit_Nm
        self.tp[TP_BIAS] = cfg.control.bias_A if bias_a is None else bias_a
        self.tp[TP_DEADBAND] = cfg.control.deadband_Nm
        self.tp[TP_SCALED] = 1.0 if kp is None else 0.0
        self.tp[TP_GRAVITY] = 1.0 if gravity_compensation else 0.0
        self.tp[TP_MOTOR] = motor_rpm * RPM
        self.tpj = np.zeros((n, N_TPJ))
        self.tpj[:, TPJ_KP] = w * w if kp is None else np.asarray(kp, float)
        self.tpj[:, TPJ_KD] = 2.0 * cfg.control.damping_ratio * w if kd is None else np.asarray(kd, float)
        self.tpj[:, TPJ_KT] = ([self.model.torque_per_amp(k) for k in range(n)] if torque_per_a is None
                               else float(torque_per_a))
        self.tpj[:, TPJ_IMAX] = [self.model.current_limit(k) if i_max_a is None else i_max_a for k in range(n)]
        self.ts = np.zeros((N_TS, n))

    def references(self, tick_t: np.ndarray):
        """The reference (q_ref, q'_ref) at every tick, (ticks, n) each. A reference that broadcasts over
        a column of times is evaluated once; any other is called tick by tick."""
        want = (len(tick_t), self.n)
        try:
            q, qd = self.reference(tick_t[:, None])
            q, qd = np.broadcast_to(q, want).astype(float), np.broadcast_to(qd, want).astype(float)
        except (ValueError, TypeError):
            rows = [self.reference(t) for t in tick_t]
            q, qd = np.array([r[0] for r in rows], dtype=float), np.array([r[1] for r in rows], dtype=float)
        return q, qd


class GearedTracker:
    """Speed command of each stiff geared servo: q'_ref + k (q_ref - q_enc) (position loop, 1/s)."""

    def __init__(self, n: int, reference: Callable, position_gain_per_s: float = 50.0):
        self.n = n
        self.reference = reference
        self.k = position_gain_per_s
        self.i = np.zeros(2 * n)

    def tick(self, t, q_enc, motor_rad_s):
        q_ref, qd_ref = self.reference(t)
        u = np.zeros(2 * self.n)
        u[0::2] = qd_ref + self.k * (q_ref - q_enc)
        return self.i, 0.0, u
