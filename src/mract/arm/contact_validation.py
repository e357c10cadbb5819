"""The contact bound of `mract.arm.safety` against simulation: random poses, normals, currents, speeds.

Each sample: a collaborative pose (`safety.collaborative_poses`), a random contact normal n along which
the tool can move, a clutch current cap i (drawn between the current that holds the arm's weight at the
pose, the bound's premise, and the coil limit) and a motor speed w (drawn), a body region (ISO/TS 15066
Annex A: spring k and free effective mass m_H, or clamped: m_H -> 1e6 kg). The arm starts at the
region's surface with every joint that moves the tool along n at its input speed sgn(J_nk) beta_k w,
its pushing clutch stuck at T_m(i) and the opposing one at T_m of the bias current (the worst the
allocation can do: both T_m held fixed), gravity on, the motor an ideal speed source at w (the
bound assumes the motor at w; `cobot-locked` measures the drive's overshoot). The simulated peak force
and transferred energy F^2 / (2 k) (Annex A.3) are compared with F_hat and E_hat of `safety.contact_bound`
and with the kinetic-only bound of the former check (the negative control: it must be exceeded).
"""

from __future__ import annotations

import numpy as np

from mract.arm.control import OpenLoop
from mract.arm.loop import Contact, simulate_arm
from mract.arm.model import RPM, ArmModel
from mract.arm.safety import collaborative_poses, contact_bound, kinetic_coefficient, pose_terms

DURATION_S = 0.25  # longer than the slowest contact's rise to its peak at the lowest speed drawn
CLAMPED_MASS_KG = 1e6
SPEED_RPM = (20.0, 300.0)
CURRENT_A = (0.02, 1.0)


def holding_current(model: ArmModel, g: np.ndarray) -> float:
    """Smallest clutch current whose T_m holds every joint's gravity torque |g_k| (bisection on the
    monotone static map; the bound's premise: the arm does not fall)."""
    lo, hi = 0.0, min(model.current_limit(k) for k in range(model.n))
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if all(model.clutch_torque(k, mid) >= abs(g[k]) for k in range(model.n)):
            hi = mid
        else:
            lo = mid
    return hi


def sample_contacts(model: ArmModel, regions=None, poses_per_region: int = 200, seed: int = 0) -> list[dict]:
    """One row per (region, pose): the bound, the kinetic-only bound and the simulated peak."""
    rng = np.random.default_rng(seed)
    names = list(model.cfg.regions) if regions is None else list(regions)
    n = model.n
    bias = model.cfg.control.bias_A
    rows = []
    for r_i, name in enumerate(names):
        region = model.cfg.regions[name]
        poses = collaborative_poses(model, poses_per_region, seed=seed + 101 * (r_i + 1))
        for q in poses:
            terms = pose_terms(model, q)
            while True:
                normal = rng.normal(size=3)
                normal /= np.linalg.norm(normal)
                jn = normal @ terms["J"]
                if np.abs(jn) @ model.beta > 0.2 * np.linalg.norm(terms["J"], axis=0) @ model.beta:
                    break  # the tool does move along n
            current = rng.uniform(max(CURRENT_A[0], holding_current(model, terms["g"])), CURRENT_A[1])
            rpm = rng.uniform(*SPEED_RPM)
            w = rpm * RPM
            clamped = bool(rng.random() < 0.5)
            f_hat, e_hat, p_qs = (float(x[0]) for x in contact_bound(model, region, terms, normal, current, w, clamped))
            e_kin = float(kinetic_coefficient(model, terms, normal[None, :], region, clamped)[0]) * w * w
            sign = np.where(np.abs(jn) > 1e-9, np.sign(jn), 0.0)
            tm = np.zeros(2 * n)
            for k in range(n):
                push, hold = model.clutch_torque(k, current), model.clutch_torque(k, bias)
                tm[2 * k], tm[2 * k + 1] = (push, hold) if sign[k] >= 0 else (hold, push)
            contact = Contact(region.stiffness_N_per_m, CLAMPED_MASS_KG if clamped else region.effective_mass_kg,
                              normal, float(normal @ terms["p"]))
            res = simulate_arm(model, DURATION_S, OpenLoop(n, np.zeros(2 * n), rpm), q0=q, qd0=sign * model.beta * w,
                               motor_source=True, motor_rpm0=rpm, contact=contact, clutch_tm_Nm=tm, log_every=50)
            f_sim = res.stats["contact_force_max_N"]
            e_sim = res.stats["contact_energy_max_J"]
            rows.append({"region": name, "clamped": clamped, "current_A": current, "motor_rpm": rpm,
                         "peak_force_N": f_sim, "force_bound_N": f_hat, "energy_J": e_sim, "energy_bound_J": e_hat,
                         "kinetic_only_bound_J": e_kin, "clamp_force_N": p_qs,
                         "energy_over_bound": e_sim / e_hat, "force_over_bound": f_sim / f_hat,
                         "energy_over_kinetic_only": e_sim / e_kin if e_kin > 0 else float("inf"),
                         "lcp_cap_hits": res.stats["lcp_cap_hits"]})
    return rows


def summary(rows: list[dict]) -> dict:
    e = np.array([r["energy_over_bound"] for r in rows])
    f = np.array([r["force_over_bound"] for r in rows])
    kin = np.array([r["energy_over_kinetic_only"] for r in rows])
    return {"contact_samples": len(rows),
            "transferred_energy_over_bound_max": float(e.max()),
            "bound_tightness_median": float(np.median(e)),
            "peak_force_over_bound_max": float(f.max()),
            "kinetic_only_bound_exceeded_fraction": float(np.mean(kin > 1.0)),
            "transferred_energy_over_kinetic_only_bound_max": float(kin.max())}
