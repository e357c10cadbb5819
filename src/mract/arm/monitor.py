"""Velocity bounds known before the run, and a run-time monitor that can fail.

A priori (`apriori_bounds`, from the config alone). Per-joint Prop. 1 with the other joints' coupling as
a disturbance has no a-priori fixed point for this arm (the light wrist's M^-1 and small damping make the
loop gain of "coupling -> speed -> Coriolis -> coupling" far above 1), so the bound is the whole arm's
energy, H = 1/2 q'^T M q' + U(q) (+ the contact spring and body-region mass, which are passive):

    dH/dt = sum_k phi_k(q'_k),   phi_k = (tau_pair,k + tau_ext,k - k_d,k q'_k) q'_k   (C's skew symmetry),

and per joint, with T_bar_k = T_m,k(i_max) + 2 k_b,k beta_k w_bar, T_min,k = T_m,k(i_min), |tau_ext,k| <= tau_bar_k:

    |q'_k| <= beta_k w_bar:  phi_k <= p_in,k = (T_bar_k + tau_bar_k) beta_k w_bar     (inside the active region);
    |q'_k| >  beta_k w_bar:  phi_k <= (tau_bar_k - 2 T_min,k) |q'_k| - k_d,k q'_k^2      (both clutches brake).

Let p_bar_k = max phi_k, S_k = sum_{j != k} p_bar_j, v*_k the speed beyond which the outside branch stays below
-S_k, v* = max_k max(beta_k w_bar, v*_k). Whenever KE > KE* = 1/2 n lambda_bar v*^2 some joint runs faster than
v* (KE <= 1/2 lambda_bar n max_k q'_k^2), so dH/dt < 0: H never rises above max(H(0), KE* + U_max), and

    KE(t) <= KE_bar = max(KE(0), KE*) + (U_max - U_min),   |q'_k(t)| <= b_k = sqrt(2 KE_bar max_q (M^-1)_kk),

w_bar = the motor command plus the speed loop's overshoot bound (`safety.speed_loop_overshoot_rad_s`),
lambda_bar, U and (M^-1)_kk over seeded workspace poses (times WORKSPACE_MARGIN). It is rigorous and loose.

Run time (`windowed_monitor`): from the logged signals only (joint angles and speeds, the motor speed, the
monitor's own belief of each clutch's T_m, the external torques it is told), with the monitor's own model
(Pinocchio M, h, and its beta): accelerations by finite differences of the logged speeds, never the
simulator's; and Prop. 1 restarted at the start of a sliding window of WINDOW_S,

    b_k(t) = max(|q'_k(t - T_w)| e^(-k0_k T_w / 2), max over [t - T_w, t] of max(q_in,k, 2 (|delta_k| - T_m,k) / D_k)),

(a windowed maximum, so an old excursion does not mask a new fault), plus two torque-consistency checks on
the pair torque the motion implies, tau_pair = M q'' + h + K_d q' - tau_ext: |tau_pair| within what the
pair can transmit, and, while the joint is outside its active region (by the monitor's own beta), a pair
that brakes with at least T_m+ + T_m- (both clutches slip against the motion).
"""

from __future__ import annotations

import math

import numpy as np

from mract.arm.model import RPM, ArmModel
from mract.arm.safety import speed_loop_overshoot_rad_s, workspace_poses

WORKSPACE_MARGIN = 1.1  # on maxima over sampled poses
WINDOW_S = 0.2  # s: long enough that a fault's slow drift exceeds the speed tolerance
SPEED_TOL_REL, SPEED_TOL_ABS = 0.05, 2e-3  # rad/s: finite-difference and sampling slack of the monitor
TORQUE_TOL_REL, TORQUE_TOL_ABS = 0.03, 0.3  # -, N m


def workspace_maxima(model: ArmModel, poses: np.ndarray | None = None) -> dict:
    """Over seeded workspace poses, times WORKSPACE_MARGIN: lambda_max(M), max (M^-1)_kk, the range of the
    potential energy U, max |g_k|."""
    poses = workspace_poses(model, 400, seed=5) if poses is None else poses
    pin = model.pin
    lam, minv, g_bar, u = 0.0, np.zeros(model.n), np.zeros(model.n), []
    for q in poses:
        M = model.mass_matrix(q)
        lam = max(lam, float(np.linalg.eigvalsh(M)[-1]))
        minv = np.maximum(minv, np.diag(np.linalg.inv(M)))
        g_bar = np.maximum(g_bar, np.abs(pin.computeGeneralizedGravity(model.model, model.data, q)))
        u.append(float(pin.computePotentialEnergy(model.model, model.data, q)))
    s = WORKSPACE_MARGIN
    return {"lambda": lam * s, "Minv_diag": minv * s, "U_range": (max(u) - min(u)) * s, "g": g_bar * s}


def apriori_bounds(model: ArmModel, tau_ext_budget_Nm, qd0_max_rad_s=None, motor_rpm_max: float | None = None,
                   maxima: dict | None = None, current_cap_a: float | None = None, current_min_a: float = 0.0) -> np.ndarray:
    """Per-joint speed bound (rad/s) from the config alone (module docstring), for any run whose external
    joint torques stay within `tau_ext_budget_Nm` (n values or one), whose initial speeds are within
    `qd0_max_rad_s`, whose motor is commanded at most `motor_rpm_max` (default its speed limit) under its PI
    drive, and whose clutch currents stay within [current_min_a, current_cap_a] (default the coil limit).
    inf where no bound exists (a joint without damping whose budget beats its braking torque)."""
    n = model.n
    cfg = model.cfg
    budget = np.broadcast_to(np.asarray(tau_ext_budget_Nm, float), (n,)).copy()
    qd0 = np.zeros(n) if qd0_max_rad_s is None else np.broadcast_to(np.asarray(qd0_max_rad_s, float), (n,)).copy()
    w_cmd = (cfg.motor.speed_limit_rpm if motor_rpm_max is None else motor_rpm_max) * RPM
    i_max = min(model.current_limit(k) for k in range(n)) if current_cap_a is None else float(current_cap_a)
    w_bar = w_cmd + speed_loop_overshoot_rad_s(model, range(n), i_max, w_cmd)
    mx = workspace_maxima(model) if maxima is None else maxima
    vin = model.beta * w_bar
    t_bar = np.array([float(model.clutch_torque(k, i_max)) for k in range(n)]) + 2.0 * model.kb * vin
    t_min = np.array([float(model.clutch_torque(k, current_min_a)) for k in range(n)])
    kd = model.damping
    a = budget - 2.0 * t_min  # outside branch: a v - kd v^2
    p_in = (t_bar + budget) * vin
    with np.errstate(divide="ignore", invalid="ignore"):
        v_peak = np.where(kd > 0, np.maximum(a, 0.0) / (2.0 * np.maximum(kd, 1e-300)), 0.0)
        out_max = np.where(kd > 0, np.maximum(a, 0.0) ** 2 / (4.0 * np.maximum(kd, 1e-300)), np.where(a > 0, np.inf, 0.0))
    p_bar = np.maximum(p_in, np.where(v_peak > vin, out_max, a * vin - kd * vin**2))
    if not np.all(np.isfinite(p_bar)):
        return np.full(n, np.inf)
    s_other = p_bar.sum() - p_bar
    # v*_k: the root of kd v^2 - a v - S_k = 0 (or S / -a without damping)
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.where(kd > 0, (a + np.sqrt(a * a + 4.0 * kd * s_other)) / (2.0 * np.maximum(kd, 1e-300)),
                        np.where(a < 0, s_other / np.maximum(-a, 1e-300), np.inf))
    v_star = float(np.max(np.maximum(vin, root)))
    if not math.isfinite(v_star):
        return np.full(n, np.inf)
    ke_star = 0.5 * n * mx["lambda"] * v_star**2
    ke0 = 0.5 * mx["lambda"] * float(np.sum(qd0**2))
    ke_bar = max(ke0, ke_star) + mx["U_range"]
    return np.sqrt(2.0 * ke_bar * mx["Minv_diag"])


def windowed_monitor(model: ArmModel, res, tau_ext, tm_belief, qd0, window_s: float = WINDOW_S,
                     beta=None, contact_force=None) -> dict:
    """The run-time monitor on a logged run (see the module docstring). tau_ext: (rows, n) external joint
    torques the monitor is told (contact forces included as J^T F); tm_belief: (rows, 2n) or (2n,) T_m the
    monitor believes (from its own model of the commanded currents); beta: the monitor's belt ratios / gear
    (default the model's); contact_force: (rows,) measured contact force, where the torque-consistency check
    pauses (a 1 kHz monitor cannot resolve a few-ms impact). Returns {"bounds" (rows, n),
    "speed_excess_rad_s", "torque_excess_Nm" (> 0: flagged), "flagged", "tightness"}."""
    from scipy.ndimage import maximum_filter1d

    n = model.n
    t = res.log["t_s"]
    rows = len(t)
    dt = float(t[1] - t[0]) if rows > 1 else model.dt
    q, qd = res.joint("q_rad"), res.joint("qd_rad_s")
    w = np.abs(res.log["motor_rad_s"])
    beta = model.beta if beta is None else np.asarray(beta, float)
    tm = np.broadcast_to(np.asarray(tm_belief, float), (rows, 2 * n))
    pair_tm = tm[:, 0::2] + tm[:, 1::2]
    tau_ext = np.broadcast_to(np.asarray(tau_ext, float), (rows, n))
    d = 2.0 * model.kb + model.damping
    acc = np.zeros((rows, n))
    acc[1:] = np.diff(qd, axis=0) / dt
    if rows > 1:
        acc[0] = acc[1]
    # the interval (r-1, r] (one 1 kHz tick): the average acceleration over it, the model terms at its start
    # state (the plant holds M and h over each tick too; a midpoint would disagree with it by the
    # velocity-product terms' change over the tick), damping at the mean speed
    prev = np.maximum(np.arange(rows) - 1, 0)
    vm = 0.5 * (qd + qd[prev])
    Ms = np.empty((rows, n, n))
    hs = np.empty((rows, n))
    for r in range(rows):
        Ms[r] = model.mass_matrix(q[prev[r]])
        hs[r] = model.bias(q[prev[r]], qd[prev[r]])
    diag = np.einsum("rkk->rk", Ms)
    m_acc = np.einsum("rkj,rj->rk", Ms, acc)
    coupling = m_acc - diag * acc
    delta = tau_ext - hs - coupling
    forced = 2.0 * (np.abs(delta) - np.minimum(pair_tm, pair_tm[prev])) / d
    w_int = np.maximum(w, w[prev])
    slip = beta[None, :] * w_int[:, None] + np.maximum(np.abs(qd), np.abs(qd[prev]))
    pair = m_acc + hs + model.damping * vm - tau_ext
    # T_m moves within an interval (the field chain's lag after a current step): the checks take the
    # interval's larger (capability) and smaller (braking) end
    tm_hi, tm_lo = np.maximum(pair_tm, pair_tm[prev]), np.minimum(pair_tm, pair_tm[prev])
    torque_excess = np.abs(pair) - (tm_hi + 2.0 * model.kb * slip) - (TORQUE_TOL_REL * tm_hi + TORQUE_TOL_ABS)
    # outside its (monitor's) active region a joint's pair must brake with at least T_m+ + T_m- (paper C:
    # both clutches slip against the motion); a stuck clutch or a wrong beta breaks this
    qin_m = beta[None, :] * w_int[:, None]
    edge = qin_m * (1.0 + SPEED_TOL_REL) + SPEED_TOL_ABS
    outside = (np.abs(qd) > edge) & (np.abs(qd[prev]) > edge) & (np.sign(qd) == np.sign(qd[prev]))
    # both slips then add up to 2 |q'| (the input speeds +-beta w cancel): viscous braking 2 k_b |q'| on top
    v_lo = np.minimum(np.abs(qd), np.abs(qd[prev]))
    brake_excess = np.sign(vm) * pair + tm_lo + 2.0 * model.kb * v_lo - (TORQUE_TOL_REL * tm_lo + TORQUE_TOL_ABS)
    torque_excess = np.maximum(torque_excess, np.where(outside, brake_excess, -np.inf))
    torque_excess[:2] = -np.inf
    if contact_force is not None:
        touching = np.asarray(contact_force) > 0.0
        near = maximum_filter1d(touching.astype(np.int8), size=5, mode="nearest") > 0
        torque_excess[near] = -np.inf
    drive = np.maximum(beta[None, :] * w_int[:, None], forced)
    k0 = d / diag.max(axis=0)
    win = max(1, int(round(window_s / dt)))
    # trailing window max over rows [r - win, r]
    wmax = maximum_filter1d(drive, size=win + 1, axis=0, origin=win // 2, mode="nearest")
    rr = np.arange(rows)
    start_row = rr - win
    early = start_row < 0
    start = np.where(early[:, None], np.abs(np.asarray(qd0, float))[None, :], np.abs(qd[np.maximum(start_row, 0)]))
    elapsed = np.where(early, t, t - t[np.maximum(start_row, 0)])
    cum = np.maximum.accumulate(drive, axis=0)
    window_max = np.where(early[:, None], cum, wmax)
    bounds = np.maximum(start * np.exp(-0.5 * k0[None, :] * elapsed[:, None]), window_max)
    speed = np.abs(qd)
    tol = SPEED_TOL_REL * bounds + SPEED_TOL_ABS
    speed_excess = float(np.max(speed - bounds - tol))
    torque_ex = float(np.max(torque_excess)) if rows > 2 else -1.0
    if not np.isfinite(torque_ex):
        torque_ex = -1.0
    return {"bounds": bounds, "speed_excess_rad_s": speed_excess, "torque_excess_Nm": torque_ex,
            "flagged": bool(speed_excess > 0.0 or torque_ex > 0.0),
            "speed_flagged": bool(speed_excess > 0.0), "torque_flagged": bool(torque_ex > 0.0),
            "tightness": float(np.max(speed / np.maximum(bounds, 1e-12)))}
