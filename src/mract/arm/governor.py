"""An online safe-speed governor for n-DOF motion (paper C's future work): the motor speed and the clutch
current cap scheduled along the trajectory so that a contact of any link with any body region stays within
its ISO/TS 15066 limits at every pose.

At each controller tick the governor looks at the reference pose q_ref(t) and, for every contact point of
CONTACT_POINTS (the clutch pack on link 2, the elbow, the wrist, the tool), the likely contact direction:
the point's direction of motion n = J_p q'_ref / |J_p q'_ref| (a link hits what is in its way). Each
pair's clutch that holds the joint against gravity is capped at CAP_FACTOR x its holding current (the
tracker needs torque beyond gravity), the one that would push with gravity at CAP_MIN_A: the antagonistic
pair limits its two directions apart, which a geared joint cannot. Then the safe motor speed is the largest with
F_hat = P + sqrt(P^2 + 2 k E0) <= F_T and P_qs <= F_QS (`safety.region_check`'s bound) for every point,
direction and region. The motor command is the minimum of that speed over the next LOOKAHEAD_S of the
path (so the motor has slowed before a stricter pose arrives), less the speed loop's overshoot bound;
where it is below what the path's joint speeds need, the path is followed more slowly (time scaling).

`GovernedTracker` is the arm tracker (the compiled `tracker_tick`: gravity compensation and M(q)-scaled PD
from the controller's own model, paper C's allocation) with that schedule: a Python controller for
`simulate_arm`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from mract.arm import safety
from mract.arm.control import TP_MOTOR, JointTracker, tracker_tick
from mract.arm.model import RPM, ArmModel

CONTACT_POINTS = ("link2_clutch_pack", "link3", "link4", "tool")
CAP_FACTOR, CAP_MIN_A = 1.15, 0.05
LOOKAHEAD_S = 0.3
SCHEDULE_HZ = 50.0  # the path is checked at 50 Hz; each tick takes its two neighbours' smaller speed
NEED_MARGIN = 1.25  # the motor speed the path needs: its joint speeds over beta, with this margin
MIN_POINT_SPEED = 1e-3  # m/s: below this a point is not moving into anything (no likely direction)


class TorqueTable:
    """Each joint's clutch T_m(i) on a grid (the static map), for fast inversion."""

    def __init__(self, model: ArmModel, points: int = 2001):
        self.i_coil = min(model.current_limit(k) for k in range(model.n))
        self.grid = np.linspace(0.0, self.i_coil, points)
        self.table = np.array([np.asarray(model.clutch_torque(k, self.grid), float) for k in range(model.n)])

    def current_for(self, torques) -> np.ndarray:
        """Smallest current per joint with T_m >= torque (the coil limit where none)."""
        return np.array([float(np.interp(t, tab, self.grid, right=self.i_coil)) for t, tab in zip(torques, self.table)])

    def torque_at(self, currents) -> np.ndarray:
        return np.array([float(np.interp(c, self.grid, tab)) for c, tab in zip(currents, self.table)])


def _point_jacobian(model: ArmModel, q, frame: int) -> np.ndarray:
    pin = model.pin
    return pin.computeFrameJacobian(model.model, model.data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3].copy()


def clutch_caps(model: ArmModel, g: np.ndarray, table: TorqueTable) -> np.ndarray:
    """Per-clutch current caps [2n] at a pose with gravity torque g: the clutch that holds joint k against
    gravity (CCW, clutch 2k, for g_k > 0; CW for g_k < 0) gets CAP_FACTOR x the holding current, the one that
    would push with gravity only CAP_MIN_A (antagonistic pairs can cap their two directions apart)."""
    hold = np.minimum(table.i_coil, np.maximum(CAP_MIN_A, CAP_FACTOR * table.current_for(np.abs(g))))
    caps = np.full(2 * model.n, min(CAP_MIN_A, table.i_coil))
    for k in range(model.n):
        caps[2 * k if g[k] >= 0 else 2 * k + 1] = hold[k]
    return caps


def pose_schedule(model: ArmModel, q, qd_ref, table: TorqueTable, regions=None,
                  motor_max_rad_s: float | None = None) -> tuple[float, np.ndarray]:
    """(safe motor speed rad/s, per-clutch current caps A) at reference pose q moving at qd_ref. The
    velocity-product torques grow with the speed itself, so the speed is the largest w (bisection, at most
    `motor_max_rad_s`) whose bound, with those torques taken at w, still allows w."""
    names = list(model.cfg.regions) if regions is None else list(regions)
    terms = safety.pose_terms(model, q)
    caps = clutch_caps(model, terms["g"], table)
    w_cap = model.cfg.motor.speed_limit_rpm * RPM
    w_top = w_cap if motor_max_rad_s is None else min(w_cap, motor_max_rad_s)
    visc = model.kb * 2.0 * model.beta * w_cap
    t_pos, t_neg = table.torque_at(caps[0::2]) + visc, table.torque_at(caps[1::2]) + visc
    if np.any(np.where(terms["g"] >= 0, t_pos, t_neg) < np.abs(terms["g"])):
        return 0.0, caps
    moving = []
    for name in CONTACT_POINTS:
        jac = _point_jacobian(model, q, model.model.getFrameId(name))
        v = jac @ qd_ref
        speed = float(np.linalg.norm(v))
        if speed >= MIN_POINT_SPEED:
            moving.append((dict(terms, J=jac), (v / speed)[None, :]))

    def allowed(w_vel: float) -> float:
        w = w_cap
        for pt, normal in moving:
            p_qs, p_dyn = safety.push_forces(pt, normal, t_pos, t_neg, motor_rad_s=w_vel)
            push = max(float(p_qs[0]), float(p_dyn[0]))
            for rn in names:
                region = model.cfg.regions[rn]
                f_t, f_qs = safety.region_limits(region, model.cfg.contact_area_cm2)
                if 2.0 * push >= f_t or p_qs[0] > f_qs:
                    return 0.0
                c = float(safety.kinetic_coefficient(model, pt, normal, region)[0])
                if c > 0:
                    w = min(w, math.sqrt(f_t * (f_t - 2.0 * push) / (2.0 * region.stiffness_N_per_m) / c))
        return w

    lo = allowed(w_top)  # velocity terms at the top speed: safe at any speed up to it
    if lo >= w_top:
        return w_top, caps
    hi = w_top
    for _ in range(10):
        mid = 0.5 * (lo + hi)
        if allowed(mid) >= mid:
            lo = mid
        else:
            hi = mid
    return lo, caps


class GovernedTracker:
    """The arm tracker under the governor (module docstring), with path time scaling: the reference is a
    path q_ref(s) followed at ds/dt = r <= 1, r = min(1, w_gov / w_need), w_need the motor speed whose
    input speeds cover the path's joint speeds (x NEED_MARGIN). `governed=False`: the unlimited run (the
    motor at motor_rpm_max, r = 1, the coil's current limit)."""

    def __init__(self, model: ArmModel, reference: Callable, duration_s: float, motor_rpm_max: float,
                 regions=None, model_error: float = 0.0, governed: bool = True, pace: float = 1.0):
        """pace: the ungoverned run's ds/dt (> 1: the path faster than written, for negative controls)."""
        self.pace = float(pace)
        self.inner = JointTracker(model.cfg, reference, motor_rpm_max, model_error=model_error)
        self.model = model
        self.reference = reference
        self.rate = model.cfg.control.rate_Hz
        self.governed = governed
        self.w_max = motor_rpm_max * RPM
        self.table = TorqueTable(model)
        n_s = int(round((duration_s * max(1.0, self.pace) + LOOKAHEAD_S) * SCHEDULE_HZ)) + 2
        self.s_grid = np.arange(n_s) / SCHEDULE_HZ
        q_ref, qd_ref = self.inner.references(self.s_grid)
        self.w_need = np.max(np.abs(qd_ref) / model.beta[None, :], axis=1) * NEED_MARGIN
        if governed:
            from scipy.ndimage import minimum_filter1d

            w_s = np.array([pose_schedule(model, q_ref[i], qd_ref[i], self.table, regions, self.w_max)[0] for i in range(n_s)])
            w_s = np.minimum(w_s, np.concatenate([w_s[1:], w_s[-1:]]))  # the two neighbours' smaller
            look = max(1, int(round(LOOKAHEAD_S * SCHEDULE_HZ)))
            ahead = minimum_filter1d(w_s, size=look + 1, origin=-(look // 2), mode="nearest")
            i_coil = self.table.i_coil
            over = safety.speed_loop_overshoot_rad_s(model, range(model.n), i_coil, self.w_max)
            self.w_path = np.clip(np.minimum(ahead, self.w_max) - over, 0.0, None)
        else:
            self.w_path = np.full(n_s, self.w_max)
        self.cm, self.cd = self.inner.model.model, self.inner.model.data
        self.work = np.zeros((3, model.n))
        self.i_cmd = np.zeros(2 * model.n)
        self.u = np.zeros(2 * model.n)
        self.s = 0.0
        self.log = []  # (t, s, ratio, motor command rad/s) per tick

    def fresh(self) -> GovernedTracker:
        """A copy with the same schedule and a fresh controller state (for reruns of the same motion)."""
        import copy

        twin = copy.copy(self)
        twin.inner = copy.copy(self.inner)
        twin.inner.ts = np.zeros_like(self.inner.ts)
        twin.work, twin.i_cmd, twin.u = np.zeros_like(self.work), np.zeros_like(self.i_cmd), np.zeros_like(self.u)
        twin.s, twin.log = 0.0, []
        return twin

    def tick(self, t, q_enc, motor_rad_s):
        j = min(int(self.s * SCHEDULE_HZ), len(self.s_grid) - 2)
        w_cmd = float(min(self.w_path[j], self.w_path[j + 1]))
        need = float(max(self.w_need[j], self.w_need[j + 1]))
        ratio = self.pace if not self.governed else (min(1.0, w_cmd / need) if need > 0 else 1.0)
        q_ref, qd_ref = self.reference(self.s)
        qd_ref = np.asarray(qd_ref, float) * ratio
        pin = self.inner.model.pin
        g = pin.computeGeneralizedGravity(self.cm, self.cd, q_enc).copy()
        Mc = pin.crba(self.cm, self.cd, q_enc).copy()
        inner = self.inner
        inner.tp[TP_MOTOR] = w_cmd
        tracker_tick(inner.tp, inner.tpj, inner.ts, q_enc, np.asarray(q_ref, float), qd_ref, g, Mc, self.i_cmd,
                     self.work)
        i_cmd = self.i_cmd
        if self.governed:  # the caps at the measured pose: hold the weight, push gently with gravity
            i_cmd = np.minimum(i_cmd, clutch_caps(self.model, g, self.table))
        self.log.append((t, self.s, ratio, w_cmd))
        self.s += ratio / self.rate
        return i_cmd.copy(), w_cmd, self.u
