"""The arm loop: Pinocchio refresh and controller once per tick, the compiled plant steps in between.

Per controller tick: M(q) and the bias C(q, q') q' + g(q) (and, with a contact, the tool Jacobian)
are computed once from the state at the tick's start and held over its plant steps; the controller
reads only the sensors (17-bit encoders, the motor's speed) and returns clutch currents, the motor
speed command and (for the geared comparison) joint speed commands. `refresh_every_step=True`
re-evaluates the model at every plant step instead (the reference the benchmark measures the
per-tick refresh against).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from mract.arm import kernel as K
from mract.arm.control import TP_GRAVITY, TP_MOTOR, TP_SCALED, JointTracker
from mract.arm.model import RPM, ArmModel
from mract.errors import InputError
from mract.sim import layout as L

MODES = {"free": K.J_FREE, "locked": K.J_LOCKED, "prescribed": K.J_PRESCRIBED}


@dataclass
class Contact:
    """A body region as a free mass on a spring (ISO/TS 15066 Annex A transient-contact model),
    its surface a plane with unit normal `normal` at distance `offset_m` from the origin."""

    stiffness_N_per_m: float
    mass_kg: float
    normal: np.ndarray
    offset_m: float


@dataclass
class ArmResult:
    model: ArmModel
    dt: float
    log: dict[str, np.ndarray]
    tick_t: np.ndarray
    q_enc: np.ndarray
    stats: dict = field(default_factory=dict)

    def save(self, path, every: int = 1):
        """Write the log (every `every`-th row) to Parquet."""
        import pandas as pd

        pd.DataFrame({k: v[::every] for k, v in self.log.items()}).to_parquet(path, index=False)
        return path

    def joint(self, name: str) -> np.ndarray:
        """(rows, n) array of a per-joint column, e.g. joint("qd_rad_s")."""
        return np.column_stack([self.log[f"j{k + 1}_{name}"] for k in range(self.model.n)])


def log_columns(n: int) -> list[str]:
    cols = list(K.LOG_GLOBAL)
    for k in range(n):
        cols += [f"j{k + 1}_{c}" for c in K.LOG_JOINT]
    for k in range(n):
        for side in ("pos", "neg"):
            cols += [f"j{k + 1}{side}_{c}" for c in K.LOG_CLUTCH]
    return cols


def _vector(value, t, n, name):
    out = np.asarray(value(t) if callable(value) else value, dtype=float)
    if out.shape != (n,) or not np.all(np.isfinite(out)):
        raise InputError(name, out.tolist() if out.size < 20 else out.shape, f"{n} finite numbers")
    return out


def simulate_arm(model: ArmModel, duration_s: float, controller, *, q0=None, qd0=None, modes=None,
                 motion: Callable | None = None, tau_ext: Callable | None = None, motor_source: bool = False,
                 motor_rpm0: float = 0.0, contact: Contact | None = None, geared: bool = False,
                 log_every: int = 1, want_lambda: bool = False, refresh_every_step: bool = False,
                 clutch_tm_Nm=None) -> ArmResult:
    """Simulate the arm for `duration_s` under `controller`: a `JointTracker` (runs compiled in the
    kernel) or an object with ``tick(t, q_enc, motor_rad_s) -> (i_cmd[2n], motor_ref_rad_s, u_in[2n])``.

    modes: per joint "free", "locked" or "prescribed" (motion(t) -> (q[n], qd[n]) at plant rate).
    tau_ext(t) -> external joint torques [n], held over each tick. motor_source: the motor is an ideal
    speed source (its speed set each tick) instead of a body with a PI drive. geared: every joint is a
    stiff geared servo (torque limit `geared_torque_limit_Nm`, speed command u_in) and no clutch is used.
    clutch_tm_Nm: hold each clutch's T_m at these values [2n] instead of running the field chain.
    """
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise InputError("duration", duration_s, "a positive number of seconds")
    if log_every < 1:
        raise InputError("log_every", log_every, "an integer >= 1")
    n = model.n
    cfg = model.cfg
    modes = ["free"] * n if modes is None else list(modes)
    if len(modes) != n or any(m not in MODES for m in modes):
        raise InputError("modes", modes, f"{n} of " + ", ".join(MODES))
    if "prescribed" in modes and motion is None:
        raise InputError("motion", None, "an imposed motion f(t) -> (q, qd) for prescribed joints")
    steps = model.steps_per_tick
    dt = model.dt
    n_ticks = max(1, int(round(duration_s / (dt * steps))))
    n_steps = n_ticks * steps

    q_init = np.array(cfg.test_pose_rad if q0 is None else q0, dtype=float)
    v_init = np.zeros(n) if qd0 is None else np.array(qd0, dtype=float)
    if q_init.shape != (n,) or v_init.shape != (n,):
        raise InputError("q0/qd0", (q_init.shape, v_init.shape), f"{n} joint values each")
    W, ints = K.workspace(n)
    (q, v, st, mp, jp, cx, cp, cs, gpj, gsj, text, jac, p0, kp, u_in, i_cmd, w_ref, acc, lam_warm, _,
     tp, tpj, ts, q_enc, enc_res) = K.workspace_views(W, ints)
    g_c = np.zeros(n)
    Mc = np.zeros((n, n))
    q[:], v[:] = q_init, v_init
    st[K.ST_OMEGA] = motor_rpm0 * RPM
    mot = cfg.motor
    mp[K.MP_J] = mot.rotor_inertia_kg_m2
    mp[K.MP_B] = mot.damping_Nm_s_per_rad
    mp[K.MP_TLIM] = mot.torque_limit_Nm
    mp[K.MP_KP] = mot.speed_kp_Nm_s_per_rad
    mp[K.MP_KI] = mot.speed_ki_Nm_per_rad
    mp[K.MP_SOURCE] = 1.0 if motor_source else 0.0
    mp[K.MP_DT] = dt
    mp[K.MP_STEPS] = 1 if refresh_every_step else steps
    jp[:, K.JP_KD] = model.damping
    jp[:, K.JP_MODE] = [MODES[m] for m in modes]
    cp[:], cs[:] = model.clutch_arrays()
    for k in range(n):
        cx[2 * k] = (k, model.beta[k], -1.0)
        cx[2 * k + 1] = (k, -model.beta[k], -1.0)
    if clutch_tm_Nm is not None:
        tm = np.asarray(clutch_tm_Nm, dtype=float)
        if tm.shape != (2 * n,) or np.any(tm < 0) or not np.all(np.isfinite(tm)):
            raise InputError("clutch_tm_Nm", tm.tolist(), f"{2 * n} torques >= 0")
        cx[:, K.CX_TMFIX] = tm
    if geared:
        for k, j in enumerate(cfg.joints):
            cx[2 * k] = (k, 0.0, j.geared_torque_limit_Nm)
            cx[2 * k + 1] = (k, 0.0, 0.0)
            cp[2 * k, L.CP_KB] = cp[2 * k + 1, L.CP_KB] = 0.0
    gpj[:, L.GP_BACKLASH] = [j.backlash_rad for j in cfg.joints]
    for c in range(2 * n):
        s = cx[c, K.CX_BETA] * st[K.ST_OMEGA] - v[int(cx[c, K.CX_JOINT])]
        cs[c, L.CS_MODE] = float(np.sign(s))
    if contact is not None:
        kp[K.KP_ON] = 1.0
        kp[K.KP_K] = contact.stiffness_N_per_m
        kp[K.KP_MH] = contact.mass_kg
        kp[K.KP_N0:K.KP_N0 + 3] = contact.normal / np.linalg.norm(contact.normal)
        st[K.ST_XH] = contact.offset_m
    acc[:, K.ACC_EXCESS] = K.EXCESS_NONE
    n_rows = n_steps // log_every
    log = np.zeros((n_rows, len(log_columns(n))))
    enc_res[:] = 2.0 * math.pi / 2.0 ** np.array([a.sensors.encoder_bits for a in model.actuators], dtype=float)
    tick_t = np.arange(n_ticks) * dt * steps
    q_enc_log = np.zeros((n_ticks, n))
    q_enc[:] = np.floor(q / enc_res + 0.5) * enc_res
    t_plant = np.arange(steps) * dt
    imposed = np.zeros((2, steps, n))  # q, q' of prescribed joints at the tick's plant steps
    prescribed = [k for k, m in enumerate(modes) if m == "prescribed"]
    compiled = isinstance(controller, JointTracker)
    if compiled:
        refs = np.stack(controller.references(tick_t))
        tp[:], tpj[:], ts[:] = controller.tp, controller.tpj, controller.ts
        cm, cd = controller.model.model, controller.model.data
        w_ref[0] = tp[TP_MOTOR]
    else:
        refs = np.zeros((2, n_ticks, n))
    gravity_needed = compiled and tp[TP_GRAVITY] != 0.0
    scaled = compiled and tp[TP_SCALED] != 0.0
    pin, pm, pd = model.pin, model.model, model.data
    crba, nle, gravity = pin.crba, pin.nonLinearEffects, pin.computeGeneralizedGravity
    sub_ticks = steps if refresh_every_step else 1
    q_enc_log[0] = q_enc
    ints[K.I_LOG_EVERY], ints[K.I_LAMBDA], ints[K.I_CTRL], ints[K.I_SPT] = log_every, want_lambda, compiled, steps
    run_tick = K.run_tick
    for tick in range(n_ticks):
        if compiled:
            if gravity_needed:
                g_c = gravity(cm, cd, q_enc)
            if scaled:
                Mc = crba(cm, cd, q_enc)  # upper triangle, as the tracker reads it
        else:
            i_cmd[:], w_ref[0], u_in[:] = controller.tick(tick_t[tick], q_enc.copy(), st[K.ST_OMEGA])
        if tau_ext is not None:
            text[:] = _vector(tau_ext, tick_t[tick], n, "tau_ext")
        if prescribed:
            qm, vm = motion(tick_t[tick] + (t_plant + dt))
            imposed[0][:, prescribed] = np.asarray(qm)[:, prescribed]
            imposed[1][:, prescribed] = np.asarray(vm)[:, prescribed]
        for _ in range(sub_ticks):
            M = crba(pm, pd, q)  # upper triangle; the kernel mirrors it
            h = nle(pm, pd, q, v)
            if contact is not None:
                jac[:] = pin.computeFrameJacobian(pm, pd, q, model.tool, pin.LOCAL_WORLD_ALIGNED)[:3]
                pin.updateFramePlacements(pm, pd)
                p0[:] = pd.oMf[model.tool].translation
            run_tick(W, ints, M, h, g_c, Mc, log, imposed, refs, q_enc_log)
    if compiled:
        controller.ts[:] = ts
    row = ints[K.I_ROW]
    cols = log_columns(n)
    out = {name: log[:row, i] for i, name in enumerate(cols)}
    stats = {"complementarity_residual_max": float(st[K.ST_RES]), "lcp_solves": int(st[K.ST_SOLVES]),
             "event_budget_exhausted_steps": int(st[K.ST_EXHAUSTED]),
             "lcp_cap_hits": int(st[K.ST_CAPHITS]),
             "contact_force_max_N": float(st[K.ST_FMAX]),
             # ISO/TS 15066 A.3: the energy the body region absorbs at the peak force, F^2 / (2 k)
             "contact_energy_max_J": float(st[K.ST_FMAX] ** 2 / (2.0 * kp[K.KP_K])) if contact is not None else 0.0}
    return ArmResult(model, dt * log_every, out, tick_t, q_enc_log, stats)
