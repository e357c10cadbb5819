"""Joint mechanics of MR clutch actuators (paper C eq. 3-6, 11-15; paper B eq. 8).

Joint: J q'' + k_d q' + g(q) = T_a + T_ext, with g(q) = G sin q (paper C eq. 4).
Antagonistic pair: T_a = T_c+ + T_c-, inputs q_in+ = beta q_mot and q_in- = -beta q_mot from one
motor (paper C eq. 3). Locked bench: q' = 0 and the torque sensor reads the clutch torque (paper B).
Between slip events the joint is linear, J v' = F - D v, and is solved in closed form.
"""

from __future__ import annotations

import math

import numpy as np


def linear_solution(q: float, v: float, f: float, d: float, j: float, h: float) -> tuple[float, float]:
    """Exact (q, v) after time h of J v' = F - D v (D >= 0), with q' = v."""
    if d > 0.0:
        v_inf = f / d
        e = math.exp(-d * h / j)
        return q + v_inf * h + (v - v_inf) * (j / d) * (1.0 - e), v_inf + (v - v_inf) * e
    a = f / j
    return q + v * h + 0.5 * a * h * h, v + a * h


def time_to_reach(v: float, f: float, d: float, j: float, target: float) -> float:
    """Time > 0 at which the solution of J v' = F - D v reaches `target`; inf if it never does."""
    if d > 0.0:
        v_inf = f / d
        if v == v_inf:
            return math.inf
        ratio = (target - v_inf) / (v - v_inf)
        if not 0.0 < ratio < 1.0:
            return math.inf
        return -(j / d) * math.log(ratio)
    if f == 0.0:
        return math.inf
    t = (target - v) * j / f
    return t if t > 0.0 else math.inf


def antagonistic_torque(t_m_pos, t_m_neg, k_b, qd_in, qd):
    """Paper C eq. 3 with the ideal sign law: T_a = T_m+ sgn(q_in - q') + T_m- sgn(-q_in - q') + k_b(...)."""
    return (t_m_pos * np.sign(qd_in - qd) + t_m_neg * np.sign(-qd_in - qd)
            + k_b * (qd_in - qd) + k_b * (-qd_in - qd))


def velocity_bound(qd0: float, t: np.ndarray, qd_in: float, k_b: float, k_d: float, j: float,
                   delta_minus_tm: np.ndarray) -> np.ndarray:
    """Paper C Prop. 1, eq. 6: the bound on |q'(t)| of the antagonistic joint.

    max{ |q'(t0)| exp(-k0 (t - t0) / 2), q_in, sup_{tau <= t} 2 (|delta| - T_m+ - T_m-) / (2 k_b + k_d) },
    k0 = (2 k_b + k_d) / J. `delta_minus_tm` is |delta(t)| - T_m+(t) - T_m-(t) sampled on t.
    """
    den = 2.0 * k_b + k_d
    k0 = den / j
    decay = abs(qd0) * np.exp(-0.5 * k0 * (t - t[0]))
    forced = np.maximum.accumulate(2.0 * np.asarray(delta_minus_tm) / den)
    return np.maximum(np.maximum(decay, qd_in), forced)


def kinetic_energy(j: float, qd):
    """E_k = J q'^2 / 2 (paper C eq. 11)."""
    return 0.5 * j * np.asarray(qd) ** 2


def motor_speed_limit(lambda_max_j: float, j: float, beta: float) -> float:
    """Paper C eq. 15: E_k <= lambda_max holds inside the active region if q_mot <= sqrt(2 lambda / (J beta^2)), rad/s."""
    return math.sqrt(2.0 * lambda_max_j / (j * beta**2))
