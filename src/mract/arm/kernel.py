"""The compiled arm step: n joints, 2n clutches, one motor body, one optional contact.

Generalized velocities x = (q'_1 .. q'_n, w_mot). Clutch c of joint k with signed ratio b_c (+beta_k
for the CCW clutch, -beta_k for the CW one; beta_k = belt ratio / gear ratio, paper C eq. 13) slips at
s_c = b_c w_mot + u_c - q'_k (u_c: an extra input speed, zero for MR clutches; the stiff geared
comparison drives its joints by u_c) and transmits, slipping, T_c = T_m sgn(s_c) + k_b s_c (paper C
eq. 2) to the joint and -b_c T_c to the motor: every clutch's reaction loads the one motor.

Dynamics (M, bias h = C q' + g from `arm.rigid`'s CRBA and RNEA, refreshed once per controller tick):
    M q'' + h + K_d q' = sum_c T_c + tau_ext + J^T F_contact,
    J_m w' = tau_drive - b_m w - sum_c b_c T_c,
tau_drive from the drive's PI speed loop, clamped to its torque limit (conditional integration).

Within a plant step the forces are held at their values at the start of each sub-interval, so
accelerations are constant and every slip is affine in time: a slip crossing is found exactly
(the 1-DOF kernel's event splitting, `mract.sim.kernels.joint_step`, generalized) and the step is
split there; the crossing clutch becomes stuck and the stuck set is re-solved as a box LCP
(`arm.lcp`). Locked and prescribed joints take the 1-DOF kinematic clutch law, backlash included
(`mract.sim.kernels.kinematic_clutch_torque`).

Design (Pinocchio's split): an immutable model `PlantModel` (named views `Plant`), a data workspace
`PlantData` (named views `Data`), and the algorithms as free functions over them, one per stage of a tick:
`control_stage` (the compiled tracker), `dynamics_stage` (M, h, contact kinematics, M^-1), and per plant
step `plant_step`: `motor_stage` (fields and drive), `imposed_stage`, `slip_modes`, then per event
interval `forces_stage`, `stuck_set_stage` (box LCP), `first_crossing`, `disturbance_stage`,
`integrate_stage`; then `log_stage` and `encoder_stage`. `run_ticks` is the one entry point; the model is
only read, so any number of data workspaces can run on one model, interleaved or not.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from mract.arm import rigid
from mract.arm.control import N_TP, N_TPJ, N_TS, TP_GRAVITY, TP_MOTOR, TP_SCALED, tracker_tick
from mract.arm.lcp import solve_box_lcp
from mract.sim.kernels import field_chain_settles, kinematic_clutch_torque
from mract.sim.layout import CS_I, CS_MODE, CS_TM, CS_TORQUE, GS_QIN, N_CP, N_CS, N_GP, N_GS

# arm state st[*]
ST_T, ST_OMEGA, ST_INTEG, ST_TAU, ST_XH, ST_VH, ST_RES, ST_EXHAUSTED, ST_SOLVES, ST_FC = range(10)
ST_FMAX = 10  # running max of the contact force, N (every plant step, whatever is logged)
ST_CAPHITS = 11  # box-LCP solves that ran out of pivots (`lcp.MAX_PIVOTS`) before an exact stuck set
N_ST = 12
# motor parameters mp[*]
MP_J, MP_B, MP_TLIM, MP_KP, MP_KI, MP_SOURCE, MP_DT = range(7)
N_MP = 7
# joint parameters jp[k, *]; modes as the 1-DOF kernel
JP_KD, JP_MODE = 0, 1
N_JP = 2
J_FREE, J_LOCKED, J_PRESCRIBED = 0, 1, 2
# clutch extras cx[c, *]: joint index, signed ratio b_c, fixed T_m (< 0: from the field chain)
CX_JOINT, CX_BETA, CX_TMFIX = 0, 1, 2
N_CX = 3
# contact kp[*]: on/off, stiffness N/m, body-region mass kg, unit normal (3)
KP_ON, KP_K, KP_MH, KP_N0 = 0, 1, 2, 3
N_KP = 6
# accumulators acc[k, *] since the last log row: max input speed, max(|delta| - T_m+ - T_m-)
ACC_VIN, ACC_EXCESS = 0, 1
# "no disturbance evaluated yet" for the running max of |delta| - T_m: a finite sentinel, since the
# kernels are compiled with fastmath (which assumes no infinities: a comparison with -inf is undefined)
EXCESS_NONE = -1.0e30

MAX_EVENTS = 16
JACOBI_SWEEPS = 30  # cyclic Jacobi converges quadratically: 5 x 5 blocks take 4-6 sweeps
BREAK_TOL = 1e-9  # rad/s^2: a stuck clutch at its bound breaks loose only on a real slip acceleration


@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
def free_inverse(M, jp, mp, n, minv, idx, low, col):
    """M^-1 of the generalized coordinates: inverse of the free-joint block of M, zero rows for
    locked/prescribed joints (infinite inertia), 1/J_m for the motor (0 for an ideal speed source).
    idx (n ints), low (n x n), col (n, unused): work arrays."""
    nf = 0
    for k in range(n):
        if jp[k, JP_MODE] == J_FREE:
            idx[nf] = k
            nf += 1
    for i in range(n + 1):
        for j in range(n + 1):
            minv[i, j] = 0.0
    # Cholesky M_FF = L L^T (M is symmetric positive definite), L inverted in place, M_FF^-1 = L^-T L^-1:
    # about n^3 / 2 multiplications (for these small blocks several times cheaper than a LAPACK call)
    for i in range(nf):
        for j in range(i + 1):
            acc = M[idx[i], idx[j]]
            for r in range(j):
                acc -= low[i, r] * low[j, r]
            low[i, j] = np.sqrt(acc) if i == j else acc / low[j, j]
    for j in range(nf):  # column j of L^-1, top down: row i reads L's row i and L^-1's column j above it
        for i in range(j + 1, nf):
            acc = low[i, j] / low[j, j]
            for r in range(j + 1, i):
                acc += low[i, r] * low[r, j]
            low[i, j] = -acc / low[i, i]
        low[j, j] = 1.0 / low[j, j]
    for i in range(nf):
        for j in range(i, nf):
            acc = 0.0
            for r in range(j, nf):
                acc += low[r, i] * low[r, j]
            minv[idx[i], idx[j]] = acc
            minv[idx[j], idx[i]] = acc
    minv[n, n] = 0.0 if mp[MP_SOURCE] != 0.0 else 1.0 / mp[MP_J]


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _contact_force(q, q0, p0, jac, kp, st, n):
    """Spring force k max(0, penetration) along the normal, tool point linearized about the tick."""
    if kp[KP_ON] == 0.0:
        return 0.0
    pen = -st[ST_XH]
    for r in range(3):
        p = p0[r]
        for k in range(n):
            p += jac[r, k] * (q[k] - q0[k])
        pen += kp[KP_N0 + r] * p
    return kp[KP_K] * pen if pen > 0.0 else 0.0


# log columns: globals, then per joint, then per clutch
LOG_GLOBAL = ("t_s", "motor_rad_s", "motor_torque_Nm", "contact_force_N", "kinetic_energy_J", "lambda_max_kg_m2")
LOG_JOINT = ("q_rad", "qd_rad_s", "qin_rad_s", "excess_Nm", "pair_torque_Nm", "m_kk_kg_m2")
LOG_CLUTCH = ("i_A", "t_m_Nm", "t_c_Nm", "mode")


@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
def _log_row(n, q, v, st, cs, M, acc, lam_max, log, row):
    g = len(LOG_GLOBAL)
    nj = len(LOG_JOINT)
    base_c = g + nj * n
    log[row, 0] = st[ST_T]
    log[row, 1] = st[ST_OMEGA]
    log[row, 2] = st[ST_TAU]
    log[row, 3] = st[ST_FC]
    ke = 0.0
    for i in range(n):
        for j in range(n):
            ke += 0.5 * v[i] * M[i, j] * v[j]
    log[row, 4] = ke
    log[row, 5] = lam_max
    for k in range(n):
        col = g + nj * k
        log[row, col] = q[k]
        log[row, col + 1] = v[k]
        log[row, col + 2] = acc[k, ACC_VIN]
        log[row, col + 3] = acc[k, ACC_EXCESS]
        log[row, col + 4] = cs[2 * k, CS_TORQUE] + cs[2 * k + 1, CS_TORQUE]
        log[row, col + 5] = M[k, k]
        acc[k, ACC_VIN] = 0.0
        acc[k, ACC_EXCESS] = EXCESS_NONE
    for c in range(2 * n):
        col = base_c + 4 * c
        log[row, col] = cs[c, CS_I]
        log[row, col + 1] = cs[c, CS_TM]
        log[row, col + 2] = cs[c, CS_TORQUE]
        log[row, col + 3] = cs[c, CS_MODE]


@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
def _lambda_max(M, jp, n, work):
    """Largest eigenvalue of the free-joint block of M (eq. 15's lambda_max(M)), by cyclic Jacobi
    rotations in the n x n work array (no allocation, so it runs inside the reference-count-free tick;
    agrees with LAPACK's eigvalsh to rounding, tests/arm/test_arm_kernel.py)."""
    nf = 0
    for i in range(n):
        if jp[i, JP_MODE] != J_FREE:
            continue
        jj = 0
        for j in range(n):
            if jp[j, JP_MODE] != J_FREE:
                continue
            work[nf, jj] = M[i, j]
            jj += 1
        nf += 1
    if nf == 0:
        return 0.0
    for _ in range(JACOBI_SWEEPS):
        off = 0.0
        diag = 0.0
        for p in range(nf):
            diag += work[p, p] * work[p, p]
            for r in range(p + 1, nf):
                off += work[p, r] * work[p, r]
        if off <= 1e-32 * diag:
            break
        for p in range(nf - 1):
            for r in range(p + 1, nf):
                apr = work[p, r]
                if apr == 0.0:
                    continue
                theta = (work[r, r] - work[p, p]) / (2.0 * apr)
                t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                c = 1.0 / np.sqrt(t * t + 1.0)
                sn = t * c
                for k in range(nf):
                    if k != p and k != r:
                        akp = work[k, p]
                        akr = work[k, r]
                        work[k, p] = work[p, k] = c * akp - sn * akr
                        work[k, r] = work[r, k] = sn * akp + c * akr
                work[p, p] -= t * apr
                work[r, r] += t * apr
                work[p, r] = work[r, p] = 0.0
    lam = work[0, 0]
    for p in range(1, nf):
        lam = max(lam, work[p, p])
    return lam




# --- the named layouts -------------------------------------------------------------------------------
# A run is a model and a data workspace (Pinocchio's split). The model (`PlantModel`) is everything fixed
# for the run: the arm's rigid-body tree and the controller's own one, clutch, motor, joint-mode, contact
# and tracker parameters; it is read-only (its buffers are not writeable, so a stage that tried to write it
# would not compile) and any number of data workspaces may run on it. The data (`PlantData`) is the state
# and every work array of one run. Each lives in one float64 buffer and one int64 buffer, because numba's
# dispatcher type-checks every argument (about 120 ns per array): the entry point takes the four buffers
# and builds the named views (`Plant`, `Data`) inside the compiled code, where they cost nothing.

# Each layout is one spec, (field, buffer "f" (float64) or "i" (int64), shape in n and nc = 2 n), read by
# two interpreters: `_layout_source` writes the compiled reader (`_model_layout`, `_data_layout`, run once
# per kernel call) and `_numpy_views` builds the same views in Python (filling a model, reading a run).
# A field "chain:NAME" / "cw:NAME" is a nested `rigid.Chain` / `rigid.ChainWork` of that layout.
CHAIN_SPEC = (("parent", "i", "n"), ("axis", "f", "n, 3"), ("rot", "f", "n, 3, 3"), ("trans", "f", "n, 3"),
              ("mass", "f", "n"), ("hcom", "f", "n, 3"), ("inertia", "f", "n, 3, 3"), ("armature", "f", "n"),
              ("gravity", "f", "3"), ("tool_rot", "f", "3, 3"), ("tool_trans", "f", "3"), ("tool_joint", "i", "1"),
              ("plain", "i", "n"))
CHAIN_WORK_SPEC = (("rl", "f", "n, 3, 3"), ("orot", "f", "n, 3, 3"), ("opos", "f", "n, 3"), ("w", "f", "n, 3"),
                   ("v", "f", "n, 3"), ("aw", "f", "n, 3"), ("av", "f", "n, 3"), ("fn", "f", "n, 3"),
                   ("ff", "f", "n, 3"))
# model ints I[*] ahead of the spec's int fields: joints, log every, log lambda_max, compiled tracker on,
# plant steps per tick, refresh every plant step
I_N, I_LOG_EVERY, I_LAMBDA, I_CTRL, I_SPT, I_EVERY_STEP = range(6)
N_I = 6
MODEL_SPEC = (
    ("mp", "f", "N_MP"), ("jp", "f", "n, N_JP"), ("cx", "f", "nc, N_CX"), ("cp", "f", "nc, N_CP"),
    ("gpj", "f", "n, N_GP"), ("kp", "f", "N_KP"), ("enc_res", "f", "n"),
    # what holds over the run as 1-D arrays (cheaper to index than the 2-D tables): each clutch's joint,
    # signed ratio, k_b, fixed T_m (< 0: its field chain); each joint's damping and free flag
    ("jk", "i", "nc"), ("beta", "f", "nc"), ("kb", "f", "nc"), ("tmfix", "f", "nc"), ("kd", "f", "n"),
    ("free", "i", "n"),
    ("chain:chain", "", ""), ("chain:cchain", "", ""),  # the plant's tree and the controller's own
    ("tp", "f", "N_TP"), ("tpj", "f", "n, N_TPJ"))
# data ints hdr[*]: next log row, next plant step
D_ROW, D_STEP0 = 0, 1
N_D = 2
ST_LAMBDA = N_ST  # lambda_max(M) of the last refresh (logged)
N_STD = N_ST + 1
DATA_SPEC = (
    ("hdr", "i", "N_D"),
    # state
    ("q", "f", "n"), ("v", "f", "n"), ("st", "f", "N_STD"), ("cs", "f", "nc, N_CS"), ("gsj", "f", "n, N_GS"),
    ("acc", "f", "n, 2"), ("lam_warm", "f", "nc"), ("ts", "f", "N_TS, n"), ("q_enc", "f", "n"),
    # per clutch: its field chain reached a fixed point under the command i_last (steps skipped until it changes)
    ("settled", "i", "nc"), ("i_last", "f", "nc"),
    # the controller's outputs and the external torque, held over a tick
    ("tau_ext", "f", "n"), ("u_in", "f", "nc"), ("i_cmd", "f", "nc"), ("w_ref", "f", "1"),
    # the model terms of the last refresh: plant M, h, M^-1, tool point and Jacobian at q0; controller g, M
    ("M", "f", "n, n"), ("h", "f", "n"), ("minv", "f", "n + 1, n + 1"), ("jac", "f", "3, n"), ("p0", "f", "3"),
    ("q0", "f", "n"), ("g_c", "f", "n"), ("Mc", "f", "n, n"),
    # work
    ("f", "f", "n + 1"), ("a", "f", "n + 1"), ("A", "f", "nc, nc"), ("b", "f", "nc"), ("lo", "f", "nc"),
    ("hi", "f", "nc"), ("lam", "f", "nc"), ("mw", "f", "n + 1, nc"), ("low", "f", "n, n"), ("col", "f", "n"),
    ("tw", "f", "3, n"), ("lcp_f", "f", "nc + 3, nc"), ("stuck", "i", "nc"), ("idx", "i", "n"),
    ("lcp_i", "i", "4, nc"), ("cw:cw", "", ""))
_SPEC_SIZES = (N_CP, N_CS, N_GP, N_GS, N_TP, N_TPJ, N_TS)  # imported for the specs' shapes (read by name)
PLANT_SCALARS = ("n", "log_every", "want_lambda", "ctrl", "spt", "every_step")
_NESTED = {"chain": (rigid.Chain, CHAIN_SPEC), "cw": (rigid.ChainWork, CHAIN_WORK_SPEC)}


def _flat(spec):
    """(name, buffer, shape) of every array of a spec, nested layouts expanded in place."""
    for name, buf, shape in spec:
        if ":" in name:
            kind, _ = name.split(":")
            yield from _flat(_NESTED[kind][1])
        else:
            yield name, buf, shape


def _names(spec):
    return [name.split(":")[-1] for name, _, _ in spec]


Plant = namedtuple("Plant", PLANT_SCALARS + tuple(_names(MODEL_SPEC)))
Data = namedtuple("Data", _names(DATA_SPEC))


def _layout_source(fname, spec, tuple_name, scalars, i0):
    """Source of the compiled reader of `spec`: returns (named views, floats used, ints used)."""
    lines = [f"def {fname}(W, I, n):", "    nc = 2 * n", "    o = 0", f"    oi = {i0}"]
    count = [0]

    def emit(spec):
        names = []
        for name, buf, shape in spec:
            if ":" in name:
                cls, sub = _NESTED[name.split(":")[0]]
                args = emit(sub)
                var = f"_v{count[0]}"
                count[0] += 1
                lines.append(f"    {var} = {cls.__name__}({', '.join(args)})")
                names.append(var)
                continue
            var = f"_v{count[0]}"
            count[0] += 1
            size = " * ".join(f"({d.strip()})" for d in shape.split(","))
            src, off = ("W", "o") if buf == "f" else ("I", "oi")
            lines.append(f"    {var} = {src}[{off}:{off} + {size}].reshape(({shape},))")
            lines.append(f"    {off} += {size}")
            names.append(var)
        return names

    args = list(scalars) + emit(spec)
    lines.append(f"    return {tuple_name}({', '.join(args)}), o, oi")
    return "\n".join(lines)


_model_scalars = ("n", "I[I_LOG_EVERY]", "I[I_LAMBDA] != 0", "I[I_CTRL] != 0", "I[I_SPT]", "I[I_EVERY_STEP] != 0")
_scope = dict(globals(), Chain=rigid.Chain, ChainWork=rigid.ChainWork)
exec(_layout_source("_model_layout", MODEL_SPEC, "Plant", _model_scalars, "N_I"), _scope)  # noqa: S102 - our spec
exec(_layout_source("_data_layout", DATA_SPEC, "Data", (), "0"), _scope)  # noqa: S102 - our spec
_model_layout = njit(cache=False, inline="always")(_scope["_model_layout"])
_data_layout = njit(cache=False, inline="always")(_scope["_data_layout"])


_PLANS: dict = {}


def _plan(spec, n, i0):
    """The spec laid out for n joints: a nested list of (buffer, start, stop, dims) and (class, sub-plan), the
    float and int sizes (cached: the shapes are evaluated once per spec and n)."""
    key = (id(spec), n, i0)
    if key not in _PLANS:
        env = dict(globals(), n=n, nc=2 * n)
        o, oi = 0, i0

        def lay(spec):
            nonlocal o, oi
            out = []
            for name, buf, shape in spec:
                if ":" in name:
                    cls, sub = _NESTED[name.split(":")[0]]
                    out.append((cls, lay(sub)))
                    continue
                dims = tuple(int(eval(d, env)) for d in shape.split(","))  # the specs above, not input
                size = int(np.prod(dims))
                if buf == "f":
                    out.append(("f", o, o + size, dims))
                    o += size
                else:
                    out.append(("i", oi, oi + size, dims))
                    oi += size
            return out

        plan = lay(spec)
        _PLANS[key] = (plan, o, oi)
    return _PLANS[key]


def _numpy_views(spec, W, I, n, i0):
    """The views of `spec` on W and I in Python (the layout `_layout_source` compiles)."""
    plan, o, oi = _plan(spec, n, i0)

    def take(plan):
        out = []
        for entry in plan:
            if not isinstance(entry[0], str):
                out.append(entry[0](*take(entry[1])))
                continue
            buf, start, stop, dims = entry
            out.append((W if buf == "f" else I)[start:stop].reshape(dims))
        return out

    return take(plan), o, oi


class PlantModel:
    """The immutable model of one arm setup (see the layout note above): n joints, a log row every
    `log_every` plant steps, lambda_max(M) logged or not, the compiled tracker on or not, `spt` plant steps
    per tick, the model terms refreshed at every plant step or once per tick. fill(views) is called once on
    writeable named views (`Plant`); then the buffers are frozen."""

    def __init__(self, n: int, fill, *, log_every: int, want_lambda: bool, ctrl: bool, spt: int, every_step: bool):
        _, size_w, size_i = _plan(MODEL_SPEC, n, N_I)
        self.n = n
        self.W = np.zeros(size_w)
        self.I = np.zeros(size_i, np.int64)
        self.I[:N_I] = n, log_every, want_lambda, ctrl, spt, every_step
        fill(self.views())
        self.W.flags.writeable = False
        self.I.flags.writeable = False

    def views(self) -> Plant:
        """Named views of the model (read-only once it is built)."""
        views, _, _ = _numpy_views(MODEL_SPEC, self.W, self.I, self.n, N_I)
        I = self.I
        return Plant(self.n, int(I[I_LOG_EVERY]), bool(I[I_LAMBDA]), bool(I[I_CTRL]), int(I[I_SPT]),
                     bool(I[I_EVERY_STEP]), *views)


class PlantData:
    """One run's state and work (`Data`), its log and tick buffers, for a model of n joints.
    log: (rows, columns) plant log; refs (2, ticks, n): the compiled tracker's references (q, q');
    imposed (2, steps per tick, n): the tick's prescribed motion (q, q'); q_enc_log (ticks, n)."""

    def __init__(self, model: PlantModel, log, refs, q_enc_log):
        n = model.n
        _, size_w, size_i = _plan(DATA_SPEC, n, 0)
        self.n = n
        self.W = np.zeros(size_w)
        self.I = np.zeros(size_i, np.int64)
        self.log = log
        self.refs = refs
        self.q_enc_log = q_enc_log
        self.imposed = np.zeros((2, int(model.I[I_SPT]), n))

    def views(self) -> Data:
        return Data(*_numpy_views(DATA_SPEC, self.W, self.I, self.n, 0)[0])


# --- the stages of a tick ------------------------------------------------------------------------------

@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def control_stage(P, D, q_ref, qd_ref):
    """The compiled tracker (`control.tracker_tick`) on the encoders, with g(q_enc) and M(q_enc) from the
    controller's own tree (`rigid`); writes the clutch commands and the motor speed command."""
    n = P.n
    gravity = P.tp[TP_GRAVITY] != 0.0
    scaled = P.tp[TP_SCALED] != 0.0
    if gravity or scaled:
        rigid.kinematics(P.cchain, D.cw, D.q_enc, n, False)
        if gravity:
            rigid.bias(P.cchain, D.cw, D.q_enc, n, False, D.g_c)
        if scaled:
            rigid.mass_matrix(P.cchain, D.cw, n, D.Mc)
    tracker_tick(P.tp, P.tpj, D.ts, D.q_enc, q_ref, qd_ref, D.g_c, D.Mc, D.i_cmd, D.tw)
    D.w_ref[0] = P.tp[TP_MOTOR]


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def dynamics_stage(P, D):
    """The model terms held until the next refresh: M(q) and the bias h = C q' + g (`rigid`, RNEA and
    CRBA), the tool point and its Jacobian for the contact, M^-1 of the free joints, lambda_max(M)."""
    n = P.n
    contact_on = P.kp[KP_ON] != 0.0
    rigid.kinematics(P.chain, D.cw, D.q, n, contact_on)
    if contact_on:
        rigid.tool_point(P.chain, D.cw, n, D.p0, D.jac)
    rigid.bias(P.chain, D.cw, D.v, n, True, D.h)
    rigid.mass_matrix(P.chain, D.cw, n, D.M)
    free_inverse(D.M, P.jp, P.mp, n, D.minv, D.idx, D.low, D.col)
    D.st[ST_LAMBDA] = _lambda_max(D.M, P.jp, n, D.low) if P.want_lambda else 0.0  # low: free after free_inverse
    for k in range(n):
        D.q0[k] = D.q[k]
    if P.mp[MP_SOURCE] != 0.0:
        D.st[ST_OMEGA] = D.w_ref[0]


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def motor_stage(P, D, omega, dt):
    """T_m of every clutch (its coil/field/fluid chain, `sim.kernels.field_chain_step`, or held fixed) and
    the drive: PI speed loop clamped to the torque limit, conditional integration (anti-windup)."""
    nc = 2 * P.n
    for c in range(nc):
        if P.tmfix[c] >= 0.0:
            D.cs[c, CS_TM] = P.tmfix[c]
        elif D.settled[c] == 0 or D.i_cmd[c] != D.i_last[c]:
            # a step that left the chain's state unchanged would write the same numbers again at the same
            # command (`sim.kernels.field_chain_settles`): skipped until the command changes, bit for bit
            D.settled[c] = field_chain_settles(P.cp, D.cs, c, D.i_cmd[c], dt, None, None)
            D.i_last[c] = D.i_cmd[c]
    st = D.st
    if P.mp[MP_SOURCE] == 0.0:
        err = D.w_ref[0] - omega
        tau = P.mp[MP_KP] * err + st[ST_INTEG]
        lim = P.mp[MP_TLIM]
        if tau > lim:
            tau = lim
        elif tau < -lim:
            tau = -lim
        else:
            st[ST_INTEG] += P.mp[MP_KI] * err * dt
        st[ST_TAU] = tau
    else:
        st[ST_TAU] = 0.0


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def imposed_stage(P, D, q_imp, v_imp, omega, dt):
    """Locked and prescribed joints: the imposed motion and the kinematic clutch law (backlash included,
    `sim.kernels.kinematic_clutch_torque`); the reaction still loads the motor."""
    for k in range(P.n):
        if P.free[k] != 0:
            continue
        if P.jp[k, JP_MODE] == J_PRESCRIBED:
            D.q[k] = q_imp[k]
            D.v[k] = v_imp[k]
        else:
            D.v[k] = 0.0
        for c in (2 * k, 2 * k + 1):
            D.gsj[k, GS_QIN] = abs(P.beta[c]) * omega + D.u_in[c]
            kinematic_clutch_torque(P.gpj[k], D.gsj[k], P.cp, D.cs, c, D.v[k], dt)


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def slip_modes(P, D, omega):
    """Held input speeds may have jumped at the tick: modes follow the slip's sign; at exactly zero slip
    the clutch is a candidate for the stuck set and the LCP decides."""
    for c in range(2 * P.n):
        k = P.jk[c]
        if P.free[k] == 0:
            continue
        s = P.beta[c] * omega + D.u_in[c] - D.v[k]
        D.cs[c, CS_MODE] = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def forces_stage(P, D, omega, contact_on):
    """Generalized forces f of everything but the stuck clutches (slipping clutches' T_c, the contact
    spring, damping, bias, drive) and the unconstrained accelerations a = M^-1 f; returns (the stuck
    count m in D.stuck[:m], the contact force)."""
    n = P.n
    kp = P.kp
    fc = _contact_force(D.q, D.q0, D.p0, D.jac, kp, D.st, n) if contact_on else 0.0
    D.st[ST_FC] = fc
    f = D.f
    for k in range(n):
        f[k] = D.tau_ext[k] - D.h[k] - P.kd[k] * D.v[k]
        if contact_on:
            for r in range(3):
                f[k] -= D.jac[r, k] * kp[KP_N0 + r] * fc
    f[n] = D.st[ST_TAU] - P.mp[MP_B] * omega
    m = np.int64(0)  # not Literal[int](0): typing would also compile solve_box_lcp for the literal
    for c in range(2 * n):
        k = P.jk[c]
        if P.free[k] == 0:
            f[n] -= P.beta[c] * D.cs[c, CS_TORQUE]
            continue
        if D.cs[c, CS_MODE] == 0.0:
            D.stuck[m] = c
            m += 1
            continue
        s = P.beta[c] * omega + D.u_in[c] - D.v[k]
        torque = D.cs[c, CS_MODE] * D.cs[c, CS_TM] + P.kb[c] * s
        D.cs[c, CS_TORQUE] = torque
        f[k] += torque
        f[n] -= P.beta[c] * torque
    nx = n + 1
    for i in range(nx):
        acc_i = 0.0
        for j in range(nx):
            acc_i += D.minv[i, j] * f[j]
        D.a[i] = acc_i
    return m, fc


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def stuck_set_stage(P, D, m):
    """The stuck clutches' torques lam from the box LCP on the Delassus matrix (`lcp`), a -= M^-1 W lam,
    and the clutches at a bound whose slip then accelerates away break loose."""
    n = P.n
    nx = n + 1
    minv, mw, a, st, cs = D.minv, D.mw, D.a, D.st, D.cs
    for i in range(m):
        c = D.stuck[i]
        k = P.jk[c]
        for r in range(nx):  # M^-1 w_c, w_c = -e_k + b_c e_mot
            mw[r, i] = -minv[r, k] + P.beta[c] * minv[r, n]
    for i in range(m):
        ci = D.stuck[i]
        ki = P.jk[ci]
        D.b[i] = -a[ki] + P.beta[ci] * a[n]
        for j in range(m):
            D.A[i, j] = -mw[ki, j] + P.beta[ci] * mw[n, j]
        D.lo[i] = -cs[ci, CS_TM]
        D.hi[i] = cs[ci, CS_TM]
        D.lam[i] = min(max(D.lam_warm[ci], D.lo[i]), D.hi[i])
    res, capped = solve_box_lcp(D.A, D.b, D.lo, D.hi, D.lam, m, D.lcp_f, D.lcp_i)
    st[ST_SOLVES] += 1.0
    if capped:
        st[ST_CAPHITS] += 1.0
    if res > st[ST_RES]:
        st[ST_RES] = res
    for i in range(m):
        for r in range(nx):
            a[r] -= mw[r, i] * D.lam[i]
    for i in range(m):
        c = D.stuck[i]
        D.lam_warm[c] = D.lam[i]
        cs[c, CS_TORQUE] = D.lam[i]
        sdd = -a[P.jk[c]] + P.beta[c] * a[n]
        if D.lam[i] >= D.hi[i] and sdd > BREAK_TOL:
            cs[c, CS_MODE] = 1.0
        elif D.lam[i] <= D.lo[i] and sdd < -BREAK_TOL:
            cs[c, CS_MODE] = -1.0


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def first_crossing(P, D, omega, remaining):
    """(time, clutch) of the first slip crossing among the slipping clutches of free joints within
    `remaining` (clutch -1: none): the accelerations are constant, so each slip is affine in time."""
    t_hit = remaining
    c_hit = -1
    for c in range(2 * P.n):
        k = P.jk[c]
        if P.free[k] == 0 or D.cs[c, CS_MODE] == 0.0:
            continue
        s = P.beta[c] * omega + D.u_in[c] - D.v[k]
        sdd = -D.a[k] + P.beta[c] * D.a[P.n]
        if s * sdd < 0.0:
            t = -s / sdd
            if t < t_hit:
                t_hit = t
                c_hit = c
    return t_hit, c_hit


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def disturbance_stage(P, D, fc, contact_on):
    """Each free joint's disturbance as Prop. 1 sees it (everything but its own inertia, damping and
    pair), its excess over the pair's T_m+ + T_m- kept as the maximum since the last log row."""
    n = P.n
    for k in range(n):
        if P.free[k] == 0:
            continue
        delta = D.tau_ext[k] - D.h[k]
        if contact_on:
            for r in range(3):
                delta -= D.jac[r, k] * P.kp[KP_N0 + r] * fc
        for j in range(n):
            if j != k:
                delta -= D.M[k, j] * D.a[j]
        ex = abs(delta) - D.cs[2 * k, CS_TM] - D.cs[2 * k + 1, CS_TM]
        if ex > D.acc[k, ACC_EXCESS]:
            D.acc[k, ACC_EXCESS] = ex


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def integrate_stage(P, D, omega, t, fc, contact_on):
    """Exact integration over t under the constant accelerations (free joints, motor, the body region's
    mass on its spring); keeps the input speeds' maximum. Returns the motor speed."""
    n = P.n
    w0 = abs(omega)
    for k in range(n):
        if P.free[k] != 0:
            D.q[k] += D.v[k] * t + 0.5 * D.a[k] * t * t
            D.v[k] += D.a[k] * t
    omega += D.a[n] * t
    w1 = abs(omega)
    for k in range(n):
        vin = max(w0, w1) * abs(P.beta[2 * k]) + max(abs(D.u_in[2 * k]), abs(D.u_in[2 * k + 1]))
        if vin > D.acc[k, ACC_VIN]:
            D.acc[k, ACC_VIN] = vin
    if contact_on:
        ah = fc / P.kp[KP_MH]
        D.st[ST_XH] += D.st[ST_VH] * t + 0.5 * ah * t * t
        D.st[ST_VH] += ah * t
    return omega


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def plant_step(P, D, q_imp, v_imp, all_free, contact_on):
    """One plant step of mp[MP_DT]: motor and fields, imposed joints, then event-split intervals
    (forces, stuck set, first crossing, disturbance, integration) until the step is covered."""
    n = P.n
    dt = P.mp[MP_DT]
    st = D.st
    omega = st[ST_OMEGA]
    motor_stage(P, D, omega, dt)
    if not all_free:
        imposed_stage(P, D, q_imp, v_imp, omega, dt)
    slip_modes(P, D, omega)
    remaining = dt
    events = 0
    while remaining > 0.0:
        m, fc = forces_stage(P, D, omega, contact_on)
        if m > 0:
            stuck_set_stage(P, D, m)
        t_hit, c_hit = first_crossing(P, D, omega, remaining)
        disturbance_stage(P, D, fc, contact_on)
        omega = integrate_stage(P, D, omega, t_hit, fc, contact_on)
        remaining -= t_hit
        if c_hit >= 0:
            D.cs[c_hit, CS_MODE] = 0.0
            D.v[P.jk[c_hit]] = P.beta[c_hit] * omega + D.u_in[c_hit]  # exactly at the crossing
            events += 1
            if events >= MAX_EVENTS and remaining > 0.0:
                # event budget spent (chattering at zero net torque): finish with the current accelerations
                for kk in range(n):
                    if P.free[kk] != 0:
                        D.q[kk] += D.v[kk] * remaining + 0.5 * D.a[kk] * remaining * remaining
                        D.v[kk] += D.a[kk] * remaining
                omega += D.a[n] * remaining
                st[ST_EXHAUSTED] += 1.0
                remaining = 0.0
    # stuck clutches stay exactly at zero slip (removes rounding drift); then, with the joint's speed so
    # set, the slipping ones' torque at the end (joint k's clutches are 2k and 2k + 1)
    for k in range(n):
        if P.free[k] == 0:
            continue
        for c in (2 * k, 2 * k + 1):
            if D.cs[c, CS_MODE] == 0.0:
                D.v[k] = P.beta[c] * omega + D.u_in[c]
        for c in (2 * k, 2 * k + 1):
            if D.cs[c, CS_MODE] != 0.0:
                D.cs[c, CS_TORQUE] = D.cs[c, CS_MODE] * D.cs[c, CS_TM] + P.kb[c] * (P.beta[c] * omega + D.u_in[c]
                                                                                    - D.v[k])
    st[ST_OMEGA] = omega
    st[ST_T] += dt
    if contact_on:
        fc = _contact_force(D.q, D.q0, D.p0, D.jac, P.kp, st, n)
        st[ST_FMAX] = max(st[ST_FMAX], fc)
        st[ST_FC] = fc


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def log_stage(P, D, log):
    """A log row every log_every-th plant step (while rows are left)."""
    row = D.hdr[D_ROW]
    if D.hdr[D_STEP0] % P.log_every == 0 and row < log.shape[0]:
        _log_row(P.n, D.q, D.v, D.st, D.cs, D.M, D.acc, D.st[ST_LAMBDA], log, row)
        D.hdr[D_ROW] = row + 1


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def encoder_stage(P, D, tick, q_enc_log):
    for k in range(P.n):
        D.q_enc[k] = np.floor(D.q[k] / P.enc_res[k] + 0.5) * P.enc_res[k]
        if tick + 1 < q_enc_log.shape[0]:
            q_enc_log[tick + 1, k] = D.q_enc[k]


# no reference counting in the ticks (_nrt=False): the atomic increments and decrements on every view of
# the inlined stages cost more than the arithmetic; nothing here allocates
@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
def run_ticks(Wm, Im, Wd, Id, ticks, log, refs, imposed, q_enc_log):
    """`ticks` controller ticks of the model (Wm, Im) on the data (Wd, Id) from its plant step hdr[D_STEP0]
    on: per tick the compiled tracker (if the model has one; a Python controller writes i_cmd, w_ref and
    u_in between calls), the dynamics (once per tick, or at every plant step for `every_step`), the plant
    steps with their log rows, the encoders. imposed (2, steps per tick, n): this tick's prescribed motion
    (so a run with prescribed joints advances one tick per call)."""
    P, o, oi = _model_layout(Wm, Im, Im[I_N])
    D, od, oid = _data_layout(Wd, Id, P.n)
    if o != Wm.shape[0] or oi != Im.shape[0] or od != Wd.shape[0] or oid != Id.shape[0]:
        raise ValueError("arm kernel: a buffer's size does not match its layout")
    n = P.n
    spt = P.spt
    contact_on = P.kp[KP_ON] != 0.0
    all_free = True
    for k in range(n):
        all_free = all_free and P.free[k] != 0
    for _ in range(ticks):
        tick = D.hdr[D_STEP0] // spt
        if P.ctrl:
            control_stage(P, D, refs[0, tick], refs[1, tick])
        for step in range(spt):
            if step == 0 or P.every_step:
                dynamics_stage(P, D)
            plant_step(P, D, imposed[0, step], imposed[1, step], all_free, contact_on)
            D.hdr[D_STEP0] += 1
            log_stage(P, D, log)
        encoder_stage(P, D, tick, q_enc_log)


def advance(model: PlantModel, data: PlantData, ticks: int) -> None:
    """Run `ticks` controller ticks of `model` on `data` (re-entrant: the model is only read)."""
    run_ticks(model.W, model.I, data.W, data.I, ticks, data.log, data.refs, data.imposed, data.q_enc_log)
