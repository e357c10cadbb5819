"""Whole-arm safety from one motor speed: the n-DOF extension of paper C eq. 15 and ISO/TS 15066.

Inside every joint's active region (|q'_k| <= beta_k |q'_mot|, the n-DOF Prop. 1 of docs/physics.md)

    E_k = 1/2 q'^T M(q) q' <= 1/2 lambda_max(M(q)) |q'|^2 <= 1/2 lambda_max(M(q)) sum_k beta_k^2 q'_mot^2,

so q'_mot <= sqrt(2 lambda / (lambda_bar sum beta_k^2)), lambda_bar = max over the workspace of
lambda_max(M), bounds the arm's kinetic energy by lambda: eq. 15 with J -> lambda_bar and
beta^2 -> sum beta_k^2 (`mract.physics.mechanics.motor_speed_limit` evaluates it).

ISO/TS 15066 Annex A (transient contact, eq. A.5-A.6): a body region of effective mass m_H and
spring constant k hit at relative speed v by a robot of effective mass m_R takes the energy
E = 1/2 mu v^2, mu = (1/m_H + 1/m_R)^-1, and the peak force F = sqrt(2 k E) = v sqrt(mu k). Since
mu <= m_H and 1/2 m_R v^2 <= E_k (the effective mass's kinetic energy never exceeds the arm's),
E <= min(1/2 m_H v_max^2, E_k bound): the worst case over the workspace gives the largest motor
speed whose collision stays within the region's permissible transient force and pressure.
"""

from __future__ import annotations

import math

import numpy as np

from mract.arm.model import RPM, ArmModel, BodyRegion
from mract.errors import InputError
from mract.physics.mechanics import motor_speed_limit

POSE_SAMPLES = 400


def workspace_poses(model: ArmModel, count: int = POSE_SAMPLES, seed: int = 0) -> np.ndarray:
    """Seeded poses within the URDF joint limits (plus the test pose) for the worst-case searches."""
    rng = np.random.default_rng(seed)
    lo, hi = model.model.lowerPositionLimit, model.model.upperPositionLimit
    poses = rng.uniform(lo, hi, (count, model.n))
    return np.vstack([np.asarray(model.cfg.test_pose_rad), poses])


def lambda_bar(model: ArmModel, poses: np.ndarray, free=None) -> float:
    """max over poses of lambda_max(M(q)) of the free joints' block."""
    return max(model.lambda_max(q, free) for q in poses)


def energy_limited_motor_rpm(model: ArmModel, lambda_max_J: float, poses: np.ndarray, free=None) -> float:
    """Largest motor speed (rpm) with E_k <= lambda_max_J along every active-region trajectory."""
    if not lambda_max_J > 0:
        raise InputError("lambda_max_J", lambda_max_J, "> 0")
    idx = np.arange(model.n) if free is None else np.asarray(free)
    beta_rms = math.sqrt(float(np.sum(model.beta[idx] ** 2)))
    rpm = motor_speed_limit(lambda_max_J, lambda_bar(model, poses, free), beta_rms) / RPM
    return min(rpm, model.cfg.motor.speed_limit_rpm)


def speed_loop_gain(model: ArmModel) -> float:
    """Peak speed error per N m of load-torque step of the motor's PI speed loop, s/(kg m^2) = rad/s per N m.

    J e' = -(k_p + b) e - I + d, I' = k_i e: the error's transfer function from the load d is
    s / (J s^2 + (k_p + b) s + k_i). Its DC gain is 0 (the integrator), so for any load that stays within a
    range of width D, |e(t)| <= ||h||_1 D / 2 from an equilibrium, h the impulse response; h changes sign
    once for the real poles of these gains, so ||h||_1 = 2 max_t s(t), s the step response, and
    |e| <= max_t s(t) D. For an underdamped loop ||h||_1 is summed numerically."""
    m = model.cfg.motor
    J, c, ki = m.rotor_inertia_kg_m2, m.speed_kp_Nm_s_per_rad + m.damping_Nm_s_per_rad, m.speed_ki_Nm_per_rad
    disc = c * c - 4.0 * J * ki
    if ki == 0.0:
        return 1.0 / c  # first order: the step response rises monotonically to 1 / c (||h||_1 / 2 would halve it)
    if disc > 0:
        r = math.sqrt(disc)
        p1, p2 = (-c + r) / (2 * J), (-c - r) / (2 * J)
        t = math.log(p2 / p1) / (p1 - p2)
        return (math.exp(p1 * t) - math.exp(p2 * t)) / (J * (p1 - p2))
    t = np.linspace(0.0, 40.0 * J / c + 40.0 / math.sqrt(ki / J), 200001)
    wr, wi = -c / (2 * J), math.sqrt(-disc) / (2 * J)
    h = np.exp(wr * t) * (np.cos(wi * t) + wr / wi * np.sin(wi * t)) / J
    return 0.5 * float(np.sum(np.abs(h)) * (t[1] - t[0]))


def speed_loop_overshoot_rad_s(model: ArmModel, joints, current_a: float, motor_rad_s: float) -> float:
    """Bound on the motor's speed above its command: `speed_loop_gain` x the range of the load torque that
    the clutches of `joints` can put on the motor (each clutch c: b_c T_c with |T_c| <= T_m(i) + k_b 2 beta w,
    a range of 2 beta (T_m + k_b 2 beta w)); clutches of other joints are taken as constant loads. Needs the
    drive unsaturated (its torque limit above the load plus the PI action)."""
    rng = 0.0
    for k in joints:
        t = float(model.clutch_torque(k, current_a)) + model.kb[k] * 2.0 * model.beta[k] * abs(motor_rad_s)
        rng += 2.0 * 2.0 * model.beta[k] * t  # two clutches per joint
    return speed_loop_gain(model) * rng


def tool_speed_per_motor_speed(model: ArmModel, q) -> float:
    """Bound on the tool point's speed per unit motor speed: sum_k |J_k(q)| beta_k (triangle inequality)."""
    _, jac = model.tool_jacobian(q)
    return float(np.sum(np.linalg.norm(jac, axis=0) * model.beta))


def worst_transfer_energy(model: ArmModel, region: BodyRegion, motor_rad_s: float, poses: np.ndarray) -> float:
    """max over poses of min(1/2 m_H v_max^2, 1/2 lambda_max(M) sum beta^2 w^2), J."""
    e_arm_coeff = 0.5 * float(np.sum(model.beta**2)) * motor_rad_s**2
    worst = 0.0
    for q in poses:
        v = tool_speed_per_motor_speed(model, q) * motor_rad_s
        worst = max(worst, min(0.5 * region.effective_mass_kg * v * v, model.lambda_max(q) * e_arm_coeff))
    return worst


def region_energy_limit(region: BodyRegion, contact_area_cm2: float) -> float:
    """Transfer energy at which the peak force or the peak pressure reaches its transient limit."""
    force = min(region.force_limit_N, region.pressure_limit_N_per_cm2 * contact_area_cm2)
    return force**2 / (2.0 * region.stiffness_N_per_m)


def safe_motor_rpm(model: ArmModel, region_name: str, poses: np.ndarray | None = None, normals=None,
                   current_a: float | None = None) -> float:
    """Largest motor speed (rpm) whose worst contact with the region, kinetic energy plus the clutches'
    push through the contact (`region_check`), stays within its ISO/TS 15066 transient and quasi-static
    limits at every pose and normal given, the clutch currents capped at `current_a` (default: the coil
    limit). 0 when the clamp alone breaks a limit."""
    return region_check(model, region_name, poses, normals, current_a)["motor_speed_rpm"]


def collaborative_poses(model: ArmModel, count: int = POSE_SAMPLES, seed: int = 0) -> np.ndarray:
    """Seeded poses within the joint limits whose tool point is at least `contact.min_tool_radius_m` from
    the base axis (closer in, the base joint's lever arm goes to zero and any clutch torque clamps with an
    unbounded force: that zone is guarded, not collaborative)."""
    rng = np.random.default_rng(seed)
    lo, hi = model.model.lowerPositionLimit, model.model.upperPositionLimit
    r_min = model.cfg.min_tool_radius_m
    out = []
    while len(out) < count:
        for q in rng.uniform(lo, hi, (4 * count, model.n)):
            p, _ = model.tool_jacobian(q)
            if math.hypot(p[0], p[1]) >= r_min:
                out.append(q)
                if len(out) == count:
                    break
    return np.array(out)


def kinetic_only_safe_motor_rpm(model: ArmModel, region_name: str, poses: np.ndarray | None = None) -> float:
    """The former check (kept as the reference that misses the clutch's push): E <= min(1/2 m_H v^2,
    1/2 lambda_max sum beta^2 w^2), F = sqrt(2 k E) against the transient limits. The worst-case energy
    scales with the motor speed squared, so it is solved in closed form from one evaluation."""
    regions = model.cfg.regions
    if region_name not in regions:
        raise InputError("--region", region_name, "one of " + ", ".join(sorted(regions)))
    region = regions[region_name]
    poses = workspace_poses(model) if poses is None else poses
    w_ref = 1.0
    e_ref = worst_transfer_energy(model, region, w_ref, poses)
    w = w_ref * math.sqrt(region_energy_limit(region, model.cfg.contact_area_cm2) / e_ref)
    return min(w / RPM, model.cfg.motor.speed_limit_rpm)


# --- what reaches a person: the kinetic energy plus the clutches' push through the contact ---------------
#
# The region check above (`worst_transfer_energy`, kept as the kinetic-only reference) takes the energy
# a body region absorbs to be at most the arm's kinetic energy before the contact. A clutch that stays
# stuck (or slips forward) keeps pushing with up to T_m through the whole contact travel, and gravity
# pushes too, so the region takes that work as well. Along the contact normal n (unit, into the body)
# the arm's tool point obeys, projected on n (Khatib's operational-space dynamics),
#
#     m_n x'' = m_n J_n M^-1 (tau - g) - F + (velocity-product terms),  m_n = 1 / (J_n M^-1 J_n^T),
#
# with J_n = n^T J the tool Jacobian along n and tau the pair torques, each |tau_k| <= T_k(i) + k_b,k
# 2 beta_k w (T_m of the pushing clutch at the current cap i, plus its viscous torque at a slip of at most
# 2 beta_k w inside the active region), and the velocity-product torques |C(q, q') q'|_k <= sum_ij |Q_k,ij|
# beta_i beta_j w^2 (Q from Pinocchio by polarization) add to either sign. The largest push along n is
#
#     P_dyn = max(0, m_n sum_k (|(J_n M^-1)_k| T_k - (J_n M^-1)_k g_k))     (a rigid contact's force),
#     P_qs  = min over k with J_nk != 0 of max(0, T_k - sgn(J_nk) g_k) / |J_nk|
#
# P_qs is the quasi-static clamping force: T_m through the lever arm J_nk of every joint that the contact
# loads; the weakest joint gives way first. With P = max(P_dyn, P_qs) held over the contact and E0 the
# kinetic energy available to the contact, the spring of the body region (ISO/TS 15066 Annex A, stiffness
# k, free effective mass m_H or clamped) reaches at most the deflection d with 1/2 k d^2 = E0 + P d (the
# clutch work P d through the contact travel d), i.e.
#
#     F <= F_hat = P + sqrt(P^2 + 2 k E0),   E = F^2 / (2 k) <= E_hat = F_hat^2 / (2 k),
#     E0 = min(1/2 m_H v_n^2, 1/2 lambda_max(M) sum_k beta_k^2 w^2),  v_n = sum_k |J_nk| beta_k w,
#
# (with P = 0 this is the kinetic-only check). The region's limits: F_hat <= F_T (the transient force,
# transient_factor x the quasi-static one, and the transient pressure times the contact area) and
# P_qs <= F_QS (the quasi-static force and pressure x area: a clamp holds P_qs for as long as the clutch
# does). Solving F_hat = F_T for the speed: E0_max = F_T (F_T - 2 P) / (2 k), feasible only for 2 P < F_T.
# E0 needs every joint inside its active region (|q'_k| <= beta_k w, paper C Prop. 1), so the capped
# clutches must hold the arm's weight at the pose (T_k >= |g_k|): where they cannot, the arm falls and
# the pose is infeasible at that cap.


def contact_normals(count: int = 64) -> np.ndarray:
    """`count` unit vectors spread evenly over the sphere (Fibonacci lattice): the contact directions of
    the region check when the task does not fix them."""
    i = np.arange(count) + 0.5
    phi = np.arccos(1.0 - 2.0 * i / count)
    theta = math.pi * (1.0 + 5.0**0.5) * i
    return np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])


def coriolis_forms(model: ArmModel, q) -> np.ndarray:
    """Q (n, n, n) with the velocity-product torques (C(q, v) v)_k = v^T Q_k v, by polarization of
    Pinocchio's bias forces less gravity (RNEA)."""
    pin = model.pin
    n = model.n
    g = pin.computeGeneralizedGravity(model.model, model.data, q).copy()

    def c(v):
        return pin.nonLinearEffects(model.model, model.data, q, v) - g

    eye = np.eye(n)
    diag = [c(eye[i]) for i in range(n)]
    Q = np.zeros((n, n, n))
    for i in range(n):
        Q[:, i, i] = diag[i]
        for j in range(i + 1, n):
            Q[:, i, j] = Q[:, j, i] = 0.5 * (c(eye[i] + eye[j]) - diag[i] - diag[j])
    return Q


def pose_terms(model: ArmModel, q) -> dict:
    """What the region check needs at pose q: tool Jacobian J (3 x n), M^-1, gravity g, lambda_max(M), and
    |Q| (the velocity-product torques' forms, for their bound inside the active region)."""
    q = np.asarray(q, float)
    pos, jac = model.tool_jacobian(q)
    M = model.mass_matrix(q)
    g = model.pin.computeGeneralizedGravity(model.model, model.data, q).copy()
    return {"q": q, "p": pos, "J": jac, "Minv": np.linalg.inv(M), "g": g, "lambda": float(np.linalg.eigvalsh(M)[-1]),
            "Qabs": np.abs(coriolis_forms(model, q)), "beta": model.beta}


def velocity_torques(terms: dict, motor_rad_s: float) -> np.ndarray:
    """|C(q, q') q'|_k <= sum_ij |Q_k,ij| beta_i beta_j w^2 inside every active region (|q'_i| <= beta_i w)."""
    b = terms["beta"] * abs(motor_rad_s)
    return np.einsum("kij,i,j->k", terms["Qabs"], b, b)


def push_torques(model: ArmModel, current_a: float, motor_rad_s: float) -> np.ndarray:
    """T_k: the torque one clutch of each pair pushes with at the current cap, its viscous part included
    at a slip of 2 beta_k w (N m)."""
    tm = np.array([float(model.clutch_torque(k, current_a)) for k in range(model.n)])
    return tm + model.kb * 2.0 * model.beta * abs(motor_rad_s)


LEVER_TOL_M = 1e-9  # |J_nk| below this: joint k does not move the tool along n (m per rad)
# The push is held at its value at the first touch, while the pose (so J_n, m_n, g) moves over the contact
# travel and the joints the contact force drives out of their active regions change the velocity terms:
# PUSH_MARGIN covers that. Without it 1 of 1,600 simulated contacts (clamped upper arm, 0.59 A, 289 rpm)
# exceeded the bound by 0.5 % in force (`tests/arm/test_arm_contact_bound.py` samples 800 of them).
PUSH_MARGIN = 1.05


def push_forces(terms: dict, normals: np.ndarray, torques: np.ndarray,
                torques_neg: np.ndarray | None = None, motor_rad_s: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(P_qs, P_dyn) along each normal, N (see the block comment above). torques: what each pair pushes
    with in the positive direction (its CCW clutch); torques_neg: in the negative one (its CW clutch),
    default the same (an antagonistic pair can cap its two directions differently). The velocity-product
    torques at joint speeds inside the active regions of `motor_rad_s` push too (either sign)."""
    jn = normals @ terms["J"]
    g = terms["g"]
    cv = velocity_torques(terms, motor_rad_s) if "Qabs" in terms else np.zeros_like(g)
    t_neg = torques if torques_neg is None else np.asarray(torques_neg, float)
    t_dir = np.where(jn >= 0.0, torques[None, :], t_neg[None, :]) + cv[None, :]
    tb = np.maximum(t_dir - np.sign(jn) * g[None, :], 0.0)
    lever = np.abs(jn)
    ratio = np.where(lever > LEVER_TOL_M, tb / np.maximum(lever, LEVER_TOL_M), np.finfo(float).max)
    p_qs = ratio.min(axis=1)
    p_qs = np.where(np.all(lever <= LEVER_TOL_M, axis=1), 0.0, p_qs)
    jm = jn @ terms["Minv"]
    inv_mn = np.einsum("dk,dk->d", jm, jn)
    m_n = np.where(inv_mn > 0, 1.0 / np.maximum(inv_mn, 1e-300), 0.0)
    t_dyn = np.where(jm >= 0.0, torques[None, :], t_neg[None, :]) + cv[None, :]
    p_dyn = np.maximum(m_n * (np.einsum("dk,dk->d", np.abs(jm), t_dyn) - jm @ g), 0.0)
    return PUSH_MARGIN * p_qs, PUSH_MARGIN * p_dyn


def kinetic_coefficient(model: ArmModel, terms: dict, normals: np.ndarray, region: BodyRegion,
                        clamped: bool = False) -> np.ndarray:
    """c(n) with E0 = c w^2: min(1/2 m_H (sum_k |J_nk| beta_k)^2, 1/2 lambda_max(M) sum_k beta_k^2); a clamped
    body region cannot recoil (m_H -> infinity), so only the arm's kinetic energy bound remains."""
    arm = 0.5 * terms["lambda"] * float(np.sum(model.beta**2))
    if clamped:
        return np.full(len(normals), arm)
    s_n = np.abs(normals @ terms["J"]) @ model.beta
    return np.minimum(0.5 * region.effective_mass_kg * s_n**2, arm)


def region_limits(region: BodyRegion, contact_area_cm2: float) -> tuple[float, float]:
    """(transient F_T, quasi-static F_QS) force limits, N: each the smaller of the force and pressure x area."""
    f_t = min(region.force_limit_N, region.pressure_limit_N_per_cm2 * contact_area_cm2)
    f_qs = min(region.quasi_static_force_N, region.quasi_static_pressure_N_per_cm2 * contact_area_cm2)
    return f_t, f_qs


def force_bound(region: BodyRegion, push_N, e0_J):
    """F_hat = P + sqrt(P^2 + 2 k E0) (N) and E_hat = F_hat^2 / (2 k) (J)."""
    k = region.stiffness_N_per_m
    f = push_N + np.sqrt(push_N**2 + 2.0 * k * e0_J)
    return f, f * f / (2.0 * k)


def contact_bound(model: ArmModel, region: BodyRegion, terms: dict, normals, current_a: float, motor_rad_s: float,
                  clamped: bool = False):
    """(F_hat N, E_hat J, P_qs N) along each normal at pose `terms`, clutch current cap and motor speed."""
    p_qs, p_dyn = push_forces(terms, np.atleast_2d(normals), push_torques(model, current_a, motor_rad_s),
                              motor_rad_s=motor_rad_s)
    e0 = kinetic_coefficient(model, terms, np.atleast_2d(normals), region, clamped) * motor_rad_s**2
    f, e = force_bound(region, np.maximum(p_qs, p_dyn), e0)
    return f, e, p_qs


def region_check(model: ArmModel, region_name: str, poses: np.ndarray | None = None, normals: np.ndarray | None = None,
                 current_a: float | None = None, clamped: bool = False) -> dict:
    """Largest motor speed (rpm) at which, at every pose and contact normal given, the clutch-capped arm's
    contact with the region stays within its ISO/TS 15066 transient and quasi-static limits (the bound in
    the block comment above). Returns {"motor_speed_rpm", "current_a", "binding_pose", "binding_normal",
    "clamp_force_max_N", "feasible", ...}; infeasible (the clamp alone breaks a limit somewhere): speed 0.
    clamped: the body region cannot recoil (m_H -> infinity), and the whole contact is held to the
    quasi-static limit (the standard's factor for transient contact needs a free body region)."""
    regions = model.cfg.regions
    if region_name not in regions:
        raise InputError("--region", region_name, "one of " + ", ".join(sorted(regions)))
    region = regions[region_name]
    i_max = min(model.current_limit(k) for k in range(model.n))
    current = i_max if current_a is None else float(current_a)
    if not (math.isfinite(current) and 0.0 <= current <= i_max):
        raise InputError("--current", current_a, f"a clutch current cap in [0, {i_max:g}] A")
    poses = workspace_poses(model) if poses is None else np.atleast_2d(poses)
    normals = contact_normals() if normals is None else np.atleast_2d(np.asarray(normals, float))
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    f_t, f_qs = region_limits(region, model.cfg.contact_area_cm2)
    if clamped:
        f_t = f_qs
    k = region.stiffness_N_per_m
    w_cap = model.cfg.motor.speed_limit_rpm * RPM
    torques = push_torques(model, current, w_cap)  # viscous part at full speed: conservative
    best = {"w": w_cap, "pose": None, "normal": None, "push": 0.0}
    clamp_max = 0.0
    for q in poses:
        terms = pose_terms(model, q)
        p_qs, p_dyn = push_forces(terms, normals, torques, motor_rad_s=w_cap)  # velocity terms at full speed
        push = np.maximum(p_qs, p_dyn)
        clamp_max = max(clamp_max, float(p_qs.max()))
        c = kinetic_coefficient(model, terms, normals, region, clamped)
        e0_max = f_t * (f_t - 2.0 * push) / (2.0 * k)
        holds = bool(np.all(torques >= np.abs(terms["g"])))  # the capped clutches hold the arm's weight
        ok = (2.0 * push < f_t) & (p_qs <= f_qs) & holds
        w = np.where(ok, np.sqrt(np.maximum(e0_max, 0.0) / np.maximum(c, 1e-300)), 0.0)
        j = int(np.argmin(w))
        if w[j] < best["w"] or best["pose"] is None:
            why = ("the capped clutches cannot hold the arm's weight" if not holds else
                   f"quasi-static clamp {p_qs[j]:.4g} N > {f_qs:.4g} N" if p_qs[j] > f_qs else
                   f"push {push[j]:.4g} N >= half the transient limit {f_t:.4g} N" if 2.0 * push[j] >= f_t else
                   "transient force at the speed")
            best = {"w": float(min(w[j], w_cap)), "pose": q.tolist(), "normal": normals[j].tolist(),
                    "push": float(push[j]), "why": why}
            if best["w"] == 0.0:
                break
    return {"motor_speed_rpm": best["w"] / RPM, "current_a": current, "feasible": best["w"] > 0.0,
            "binding_pose": best["pose"], "binding_normal": best["normal"], "binding_push_N": best["push"],
            "binding_reason": best["why"], "clamp_force_max_N": clamp_max, "transient_limit_N": f_t,
            "quasi_static_limit_N": f_qs, "poses": len(poses), "normals": len(normals)}
