"""Multi-disk MR clutch: Bingham torque and the slip law with its three modes.

The slip law follows paper C eq. 1-2 and Modelica's Forward/Stuck/Backward friction machine:
a clutch slips in the direction of its relative velocity and transmits T_m sgn(slip) + k_b slip;
at zero slip it is stuck and transmits whatever torque keeps it stuck, up to +-T_m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FORWARD = 1  # input faster than output: "active" state of paper C
STUCK = 0  # equal speeds: "transition" state, torque anywhere in [-T_m, T_m]
BACKWARD = -1  # output faster than input: "braking" state


def yield_torque_coefficient(faces: int, r_inner_m: float, r_outer_m: float) -> float:
    """Geometry factor K with T_yield = K tau_y: K = (2/3) pi N (r_o^3 - r_i^3).

    Paper B eq. 5, first term, with N shearing faces; paper A eq. 3-5 writes the same with
    k = 4 c N pi (R2^3 - R1^3) / 3 for N disks of two faces each.
    """
    return 2.0 / 3.0 * math.pi * faces * (r_outer_m**3 - r_inner_m**3)


def viscous_coefficient(eta_pa_s: float, faces: int, r_inner_m: float, r_outer_m: float, gap_m: float) -> float:
    """Viscous torque per slip speed k_b = pi eta N (r_o^4 - r_i^4) / (2 h), in N m s/rad (paper B eq. 5)."""
    return math.pi * eta_pa_s * faces * (r_outer_m**4 - r_inner_m**4) / (2.0 * gap_m)


def bingham_torque(tau_y_pa, eta_pa_s, slip_rad_s, faces, r_inner_m, r_outer_m, gap_m):
    """Slipping clutch torque (paper B eq. 1-5, paper C eq. 2):

    T = sgn(slip) (2/3) pi N tau_y (r_o^3 - r_i^3) + pi eta N slip (r_o^4 - r_i^4) / (2 h).
    """
    k = yield_torque_coefficient(faces, r_inner_m, r_outer_m)
    kb = viscous_coefficient(eta_pa_s, faces, r_inner_m, r_outer_m, gap_m)
    return np.sign(slip_rad_s) * k * tau_y_pa + kb * slip_rad_s


def yield_torque_profile(tau_of_b, b_of_r, faces: int, r_inner_m: float, r_outer_m: float, points: int = 32) -> float:
    """Yield torque with a radial field profile: T = 2 pi N int_{r_i}^{r_o} tau_y(B(r)) r^2 dr (paper B eq. 4).

    `b_of_r` maps radius (m, array) to field (T); `tau_of_b` maps field to yield stress (Pa).
    Gauss-Legendre quadrature; 32 points integrate any polynomial profile of degree < 60 exactly.
    """
    x, w = np.polynomial.legendre.leggauss(points)
    half = 0.5 * (r_outer_m - r_inner_m)
    r = r_inner_m + half * (x + 1.0)
    return float(2.0 * math.pi * faces * half * np.sum(w * tau_of_b(b_of_r(r)) * r**2))


@dataclass(frozen=True)
class SlipResult:
    torque: float
    mode: int


def clutch_torque(t_m: float, k_b: float, slip: float, torque_to_stay_stuck: float) -> SlipResult:
    """Readable reference of the three-mode slip law (paper C eq. 1-2, Modelica Stuck/Forward/Backward).

    slip = q_in - q_out. If slip != 0 the clutch slips: T = T_m sgn(slip) + k_b slip.
    If slip == 0 it stays stuck when the torque that keeps it stuck fits in [-T_m, T_m]; otherwise it
    breaks loose transmitting +-T_m in the direction of that demand.
    """
    if slip > 0.0:
        return SlipResult(t_m + k_b * slip, FORWARD)
    if slip < 0.0:
        return SlipResult(-t_m + k_b * slip, BACKWARD)
    if abs(torque_to_stay_stuck) <= t_m:
        return SlipResult(torque_to_stay_stuck, STUCK)
    return SlipResult(math.copysign(t_m, torque_to_stay_stuck), FORWARD if torque_to_stay_stuck > 0 else BACKWARD)


def smooth_clutch_torque(t_m: float, k_b: float, slip, eps_rad_s: float = 1e-3):
    """Optional smoothed law T = T_m tanh(slip/eps) + k_b slip, for gradient-based tools only.

    It has no stuck state (a stuck clutch creeps at slip ~ eps), so the simulator never uses it by default.
    """
    return t_m * np.tanh(np.asarray(slip) / eps_rad_s) + k_b * np.asarray(slip)
