"""The arm loop: a kernel model and data workspace per run (`arm.kernel`), the controller once per tick.

Per controller tick: M(q) and the bias C(q, q') q' + g(q) (and, with a contact, the tool Jacobian)
are computed once from the state at the tick's start, in the kernel (`arm.rigid`, on the tree read from
the Pinocchio model), and held over its plant steps. A `JointTracker` runs compiled in the kernel, so a
run without Python callbacks is one kernel call; any other controller is called from here per tick. The controller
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
from mract.arm import rigid
from mract.arm.control import TP_MOTOR, JointTracker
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


def plant_model(model: ArmModel, controller=None, *, modes=None, motor_source: bool = False,
                contact: Contact | None = None, geared: bool = False, log_every: int = 1, want_lambda: bool = False,
                refresh_every_step: bool = False, clutch_tm_Nm=None) -> K.PlantModel:
    """The immutable kernel model of one setup (see `simulate_arm` for the options): the arm's tree from
    its Pinocchio model, the controller's own tree and gains if `controller` is a `JointTracker`."""
    if log_every < 1:
        raise InputError("log_every", log_every, "an integer >= 1")
    n = model.n
    cfg = model.cfg
    modes = ["free"] * n if modes is None else list(modes)
    if len(modes) != n or any(m not in MODES for m in modes):
        raise InputError("modes", modes, f"{n} of " + ", ".join(MODES))
    if clutch_tm_Nm is not None:
        tm = np.asarray(clutch_tm_Nm, dtype=float)
        if tm.shape != (2 * n,) or np.any(tm < 0) or not np.all(np.isfinite(tm)):
            raise InputError("clutch_tm_Nm", tm.tolist(), f"{2 * n} torques >= 0")
    compiled = isinstance(controller, JointTracker)
    clutch_cp = model.clutch_arrays()[0]
    plant_chain = rigid.chain_arrays(model.model, model.tool)
    ctrl_chain = rigid.chain_arrays(controller.model.model, controller.model.tool) if compiled else plant_chain

    def fill(P):
        mot = cfg.motor
        mp = P.mp
        mp[K.MP_J] = mot.rotor_inertia_kg_m2
        mp[K.MP_B] = mot.damping_Nm_s_per_rad
        mp[K.MP_TLIM] = mot.torque_limit_Nm
        mp[K.MP_KP] = mot.speed_kp_Nm_s_per_rad
        mp[K.MP_KI] = mot.speed_ki_Nm_per_rad
        mp[K.MP_SOURCE] = 1.0 if motor_source else 0.0
        mp[K.MP_DT] = model.dt
        P.jp[:, K.JP_KD] = model.damping
        P.jp[:, K.JP_MODE] = [MODES[m] for m in modes]
        P.cp[:] = clutch_cp
        cx = P.cx
        for k in range(n):
            cx[2 * k] = (k, model.beta[k], -1.0)
            cx[2 * k + 1] = (k, -model.beta[k], -1.0)
        if clutch_tm_Nm is not None:
            cx[:, K.CX_TMFIX] = tm
        if geared:
            for k, j in enumerate(cfg.joints):
                cx[2 * k] = (k, 0.0, j.geared_torque_limit_Nm)
                cx[2 * k + 1] = (k, 0.0, 0.0)
                P.cp[2 * k, L.CP_KB] = P.cp[2 * k + 1, L.CP_KB] = 0.0
        P.gpj[:, L.GP_BACKLASH] = [j.backlash_rad for j in cfg.joints]
        if contact is not None:
            P.kp[K.KP_ON] = 1.0
            P.kp[K.KP_K] = contact.stiffness_N_per_m
            P.kp[K.KP_MH] = contact.mass_kg
            P.kp[K.KP_N0:K.KP_N0 + 3] = contact.normal / np.linalg.norm(contact.normal)
        P.enc_res[:] = 2.0 * math.pi / 2.0 ** np.array([a.sensors.encoder_bits for a in model.actuators], dtype=float)
        # what holds over the run, as 1-D arrays: cheaper to index than the 2-D tables
        P.jk[:] = cx[:, K.CX_JOINT].astype(np.int64)
        P.beta[:] = cx[:, K.CX_BETA]
        P.kb[:] = P.cp[:, L.CP_KB]
        P.tmfix[:] = cx[:, K.CX_TMFIX]
        P.kd[:] = P.jp[:, K.JP_KD]
        P.free[:] = P.jp[:, K.JP_MODE] == K.J_FREE
        for ch, arrays in ((P.chain, plant_chain), (P.cchain, ctrl_chain)):
            for name, value in arrays.items():
                getattr(ch, name)[...] = value
        if compiled:
            P.tp[:], P.tpj[:] = controller.tp, controller.tpj

    return K.PlantModel(n, fill, log_every=log_every, want_lambda=want_lambda, ctrl=compiled,
                        spt=model.steps_per_tick, every_step=refresh_every_step)


def plant_data(model: ArmModel, plant: K.PlantModel, duration_s: float, controller=None, *, q0=None, qd0=None,
               motor_rpm0: float = 0.0, contact: Contact | None = None) -> K.PlantData:
    """A fresh data workspace for `plant`: the initial state, the log, the tracker's references."""
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise InputError("duration", duration_s, "a positive number of seconds")
    n = model.n
    steps = model.steps_per_tick
    n_ticks = max(1, int(round(duration_s / (model.dt * steps))))
    q_init = np.array(model.cfg.test_pose_rad if q0 is None else q0, dtype=float)
    v_init = np.zeros(n) if qd0 is None else np.array(qd0, dtype=float)
    if q_init.shape != (n,) or v_init.shape != (n,):
        raise InputError("q0/qd0", (q_init.shape, v_init.shape), f"{n} joint values each")
    log_every = int(plant.I[K.I_LOG_EVERY])
    log = np.zeros(((n_ticks * steps) // log_every, len(log_columns(n))))
    tick_t = np.arange(n_ticks) * model.dt * steps
    compiled = isinstance(controller, JointTracker)
    refs = np.stack(controller.references(tick_t)) if compiled else np.zeros((2, 1, n))
    data = K.PlantData(plant, log, refs, np.zeros((n_ticks, n)))
    data.tick_t = tick_t
    P, D = plant.views(), data.views()
    D.q[:], D.v[:] = q_init, v_init
    D.st[K.ST_OMEGA] = motor_rpm0 * RPM
    D.cs[:] = model.clutch_arrays()[1]
    for c in range(2 * n):
        s = P.cx[c, K.CX_BETA] * D.st[K.ST_OMEGA] - D.v[int(P.cx[c, K.CX_JOINT])]
        D.cs[c, L.CS_MODE] = float(np.sign(s))
    if contact is not None:
        D.st[K.ST_XH] = contact.offset_m
    D.acc[:, K.ACC_EXCESS] = K.EXCESS_NONE
    D.q_enc[:] = np.floor(D.q / P.enc_res + 0.5) * P.enc_res
    data.q_enc_log[0] = D.q_enc
    if compiled:
        D.ts[:] = controller.ts
        D.w_ref[0] = P.tp[TP_MOTOR]
    return data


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
    refresh_every_step: re-evaluate M, h and the contact kinematics at every plant step instead of once
    per tick (the reference the benchmark measures the per-tick refresh against).
    """
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise InputError("duration", duration_s, "a positive number of seconds")
    n = model.n
    if modes is not None and "prescribed" in list(modes) and motion is None:
        raise InputError("motion", None, "an imposed motion f(t) -> (q, qd) for prescribed joints")
    plant = plant_model(model, controller, modes=modes, motor_source=motor_source, contact=contact, geared=geared,
                        log_every=log_every, want_lambda=want_lambda, refresh_every_step=refresh_every_step,
                        clutch_tm_Nm=clutch_tm_Nm)
    data = plant_data(model, plant, duration_s, controller, q0=q0, qd0=qd0, motor_rpm0=motor_rpm0, contact=contact)
    D = data.views()
    steps = model.steps_per_tick
    dt = model.dt
    tick_t = data.tick_t
    n_ticks = len(tick_t)
    t_plant = np.arange(steps) * dt
    prescribed = [k for k, m in enumerate(modes or []) if m == "prescribed"]
    compiled = isinstance(controller, JointTracker)
    if compiled and tau_ext is None and not prescribed:
        K.advance(plant, data, n_ticks)  # nothing to ask Python for: the whole run in one call
    else:
        for tick in range(n_ticks):
            if not compiled:
                D.i_cmd[:], D.w_ref[0], D.u_in[:] = controller.tick(tick_t[tick], D.q_enc.copy(), D.st[K.ST_OMEGA])
            if tau_ext is not None:
                D.tau_ext[:] = _vector(tau_ext, tick_t[tick], n, "tau_ext")
            if prescribed:
                qm, vm = motion(tick_t[tick] + (t_plant + dt))
                data.imposed[0][:, prescribed] = np.asarray(qm)[:, prescribed]
                data.imposed[1][:, prescribed] = np.asarray(vm)[:, prescribed]
            K.advance(plant, data, 1)
    if compiled:
        controller.ts[:] = D.ts
    st = D.st
    row = int(data.I[K.D_ROW])
    out = {name: data.log[:row, i] for i, name in enumerate(log_columns(n))}
    stats = {"complementarity_residual_max": float(st[K.ST_RES]), "lcp_solves": int(st[K.ST_SOLVES]),
             "event_budget_exhausted_steps": int(st[K.ST_EXHAUSTED]),
             "lcp_cap_hits": int(st[K.ST_CAPHITS]),
             "contact_force_max_N": float(st[K.ST_FMAX]),
             # ISO/TS 15066 A.3: the energy the body region absorbs at the peak force, F^2 / (2 k)
             "contact_energy_max_J": float(st[K.ST_FMAX] ** 2 / (2.0 * contact.stiffness_N_per_m)) if contact is not None else 0.0}
    return ArmResult(model, dt * log_every, out, tick_t, data.q_enc_log, stats)
