"""The compiled arm step: n joints, 2n clutches, one motor body, one optional contact.

Generalized velocities x = (q'_1 .. q'_n, w_mot). Clutch c of joint k with signed ratio b_c (+beta_k
for the CCW clutch, -beta_k for the CW one; beta_k = belt ratio / gear ratio, paper C eq. 13) slips at
s_c = b_c w_mot + u_c - q'_k (u_c: an extra input speed, zero for MR clutches; the stiff geared
comparison drives its joints by u_c) and transmits, slipping, T_c = T_m sgn(s_c) + k_b s_c (paper C
eq. 2) to the joint and -b_c T_c to the motor: every clutch's reaction loads the one motor.

Dynamics (M, bias h = C q' + g from Pinocchio, refreshed once per controller tick):
    M q'' + h + K_d q' = sum_c T_c + tau_ext + J^T F_contact,
    J_m w' = tau_drive - b_m w - sum_c b_c T_c,
tau_drive from the drive's PI speed loop, clamped to its torque limit (conditional integration).

Within a plant step the forces are held at their values at the start of each sub-interval, so
accelerations are constant and every slip is affine in time: a slip crossing is found exactly
(the 1-DOF kernel's event splitting, `mract.sim.kernels.joint_step`, generalized) and the step is
split there; the crossing clutch becomes stuck and the stuck set is re-solved as a box LCP
(`arm.lcp`). Locked and prescribed joints take the 1-DOF kinematic clutch law, backlash included
(`mract.sim.kernels.kinematic_clutch_torque`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from mract.arm.control import N_TP, N_TPJ, N_TS, TP_MOTOR, tracker_tick
from mract.arm.lcp import solve_box_lcp
from mract.sim.kernels import field_chain_step, kinematic_clutch_torque
from mract.sim.layout import CP_KB, CS_I, CS_MODE, CS_TM, CS_TORQUE, GS_QIN, N_CP, N_CS, N_GP, N_GS

# arm state st[*]
ST_T, ST_OMEGA, ST_INTEG, ST_TAU, ST_XH, ST_VH, ST_RES, ST_EXHAUSTED, ST_SOLVES, ST_FC = range(10)
ST_FMAX = 10  # running max of the contact force, N (every plant step, whatever is logged)
ST_CAPHITS = 11  # box-LCP solves that ran out of pivots (`lcp.MAX_PIVOTS`) before an exact stuck set
N_ST = 12
# motor parameters mp[*]
MP_J, MP_B, MP_TLIM, MP_KP, MP_KI, MP_SOURCE, MP_DT, MP_STEPS = range(8)
N_MP = 8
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


@njit(cache=True, fastmath=True, error_model="numpy")
def free_inverse(M, jp, mp, n, minv, idx, low, col):
    """M^-1 of the generalized coordinates: inverse of the free-joint block of M, zero rows for
    locked/prescribed joints (infinite inertia), 1/J_m for the motor (0 for an ideal speed source).
    idx (n ints), low (n x n), col (n): work arrays."""
    nf = 0
    for k in range(n):
        if jp[k, JP_MODE] == J_FREE:
            idx[nf] = k
            nf += 1
    minv[:, :] = 0.0
    if nf > 0:
        # Cholesky M_FF = L L^T (M is symmetric positive definite), then M_FF^-1 column by column;
        # for these small blocks this is several times cheaper than a LAPACK call
        for i in range(nf):
            for j in range(i + 1):
                acc = M[idx[i], idx[j]]
                for r in range(j):
                    acc -= low[i, r] * low[j, r]
                low[i, j] = np.sqrt(acc) if i == j else acc / low[j, j]
        for c in range(nf):
            for i in range(nf):  # forward: L y = e_c
                acc = 1.0 if i == c else 0.0
                for r in range(i):
                    acc -= low[i, r] * col[r]
                col[i] = acc / low[i, i]
            for i in range(nf - 1, -1, -1):  # backward: L^T x = y
                acc = col[i]
                for r in range(i + 1, nf):
                    acc -= low[r, i] * col[r]
                col[i] = acc / low[i, i]
            for i in range(nf):
                minv[idx[i], idx[c]] = col[i]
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


@njit(cache=True, fastmath=True, error_model="numpy")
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
def arm_steps(n, q, v, st, mp, jp, cx, cp, cs, gpj, gsj, minv, M, h, tau_ext, jac, p0, q0, kp,
              u_in, i_cmd, w_ref, q_imp, v_imp, acc, lam_warm, f, a, stuck, A, b, lo, hi, lam, mw,
              jk, beta, kb, tmfix, free, kd, lcp_f, lcp_i, steps, log, row, log_every, step0, lam_max):
    """Advance the arm by `steps` plant steps of mp[MP_DT] (see the module docstring), logging every
    `log_every`-th; f .. kd are work arrays. One call per tick: no per-step call overhead. Returns the row."""
    dt = mp[MP_DT]
    nc = 2 * n
    nx = n + 1
    # what holds over the tick, read once into 1-D work arrays: cheaper to index than the 2-D tables
    for c in range(nc):
        jk[c] = int(cx[c, CX_JOINT])
        beta[c] = cx[c, CX_BETA]
        kb[c] = cp[c, CP_KB]
        tmfix[c] = cx[c, CX_TMFIX]
    all_free = True
    for k in range(n):
        free[k] = 1 if jp[k, JP_MODE] == J_FREE else 0
        all_free = all_free and free[k] != 0
        kd[k] = jp[k, JP_KD]
    contact_on = kp[KP_ON] != 0.0
    motor_pi = mp[MP_SOURCE] == 0.0
    for step in range(steps):
        for c in range(nc):
            if tmfix[c] >= 0.0:
                cs[c, CS_TM] = tmfix[c]
            else:
                field_chain_step(cp, cs, c, i_cmd[c], dt, None, None)
        omega = st[ST_OMEGA]
        if motor_pi:
            err = w_ref - omega
            tau = mp[MP_KP] * err + st[ST_INTEG]
            lim = mp[MP_TLIM]
            if tau > lim:
                tau = lim
            elif tau < -lim:
                tau = -lim
            else:
                st[ST_INTEG] += mp[MP_KI] * err * dt
            st[ST_TAU] = tau
        else:
            st[ST_TAU] = 0.0
        if not all_free:
            # locked / prescribed joints: imposed motion and the kinematic clutch law (reaction still loads the motor)
            q_imp_s = q_imp[step]
            v_imp_s = v_imp[step]
            for k in range(n):
                if free[k] != 0:
                    continue
                if jp[k, JP_MODE] == J_PRESCRIBED:
                    q[k] = q_imp_s[k]
                    v[k] = v_imp_s[k]
                else:
                    v[k] = 0.0
                for c in (2 * k, 2 * k + 1):
                    gsj[k, GS_QIN] = abs(beta[c]) * omega + u_in[c]
                    kinematic_clutch_torque(gpj[k], gsj[k], cp, cs, c, v[k], dt)
        # held input speeds may have jumped at the tick: modes follow the slip's sign; at exactly zero
        # slip the clutch is a candidate for the stuck set and the LCP decides
        for c in range(nc):
            if free[jk[c]] == 0:
                continue
            s = beta[c] * omega + u_in[c] - v[jk[c]]
            cs[c, CS_MODE] = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)

        remaining = dt
        events = 0
        while remaining > 0.0:
            fc = _contact_force(q, q0, p0, jac, kp, st, n) if contact_on else 0.0
            st[ST_FC] = fc
            for k in range(n):
                f[k] = tau_ext[k] - h[k] - kd[k] * v[k]
                if contact_on:
                    for r in range(3):
                        f[k] -= jac[r, k] * kp[KP_N0 + r] * fc
            f[n] = st[ST_TAU] - mp[MP_B] * omega
            m = 0
            for c in range(nc):
                k = jk[c]
                if free[k] == 0:
                    f[n] -= beta[c] * cs[c, CS_TORQUE]
                    continue
                if cs[c, CS_MODE] == 0.0:
                    stuck[m] = c
                    m += 1
                    continue
                s = beta[c] * omega + u_in[c] - v[k]
                torque = cs[c, CS_MODE] * cs[c, CS_TM] + kb[c] * s
                cs[c, CS_TORQUE] = torque
                f[k] += torque
                f[n] -= beta[c] * torque
            # a = M^-1 (f - W lam) with lam from the box LCP of the stuck set
            for i in range(nx):
                acc_i = 0.0
                for j in range(nx):
                    acc_i += minv[i, j] * f[j]
                a[i] = acc_i
            if m > 0:
                for i in range(m):
                    c = stuck[i]
                    k = jk[c]
                    for r in range(nx):  # M^-1 w_c, w_c = -e_k + b_c e_mot
                        mw[r, i] = -minv[r, k] + beta[c] * minv[r, n]
                for i in range(m):
                    ci = stuck[i]
                    ki = jk[ci]
                    b[i] = -a[ki] + beta[ci] * a[n]
                    for j in range(m):
                        A[i, j] = -mw[ki, j] + beta[ci] * mw[n, j]
                    lo[i] = -cs[ci, CS_TM]
                    hi[i] = cs[ci, CS_TM]
                    lam[i] = min(max(lam_warm[ci], lo[i]), hi[i])
                res, capped = solve_box_lcp(A, b, lo, hi, lam, m, lcp_f, lcp_i)
                st[ST_SOLVES] += 1.0
                if capped:
                    st[ST_CAPHITS] += 1.0
                if res > st[ST_RES]:
                    st[ST_RES] = res
                for i in range(m):
                    for r in range(nx):
                        a[r] -= mw[r, i] * lam[i]
                for i in range(m):
                    c = stuck[i]
                    lam_warm[c] = lam[i]
                    cs[c, CS_TORQUE] = lam[i]
                    sdd = -a[jk[c]] + beta[c] * a[n]
                    if lam[i] >= hi[i] and sdd > BREAK_TOL:
                        cs[c, CS_MODE] = 1.0
                    elif lam[i] <= lo[i] and sdd < -BREAK_TOL:
                        cs[c, CS_MODE] = -1.0
            # first slip crossing among the slipping clutches of free joints
            t_hit = remaining
            c_hit = -1
            for c in range(nc):
                k = jk[c]
                if free[k] == 0 or cs[c, CS_MODE] == 0.0:
                    continue
                s = beta[c] * omega + u_in[c] - v[k]
                sdd = -a[k] + beta[c] * a[n]
                if s * sdd < 0.0:
                    t = -s / sdd
                    if t < t_hit:
                        t_hit = t
                        c_hit = c
            # disturbance of each joint as Prop. 1 sees it: everything but its own inertia, damping and pair
            for k in range(n):
                if free[k] == 0:
                    continue
                delta = tau_ext[k] - h[k]
                if contact_on:
                    for r in range(3):
                        delta -= jac[r, k] * kp[KP_N0 + r] * fc
                for j in range(n):
                    if j != k:
                        delta -= M[k, j] * a[j]
                ex = abs(delta) - cs[2 * k, CS_TM] - cs[2 * k + 1, CS_TM]
                if ex > acc[k, ACC_EXCESS]:
                    acc[k, ACC_EXCESS] = ex
            w0 = abs(omega)
            for k in range(n):
                if free[k] != 0:
                    q[k] += v[k] * t_hit + 0.5 * a[k] * t_hit * t_hit
                    v[k] += a[k] * t_hit
            omega += a[n] * t_hit
            w1 = abs(omega)
            for k in range(n):
                vin = max(w0, w1) * abs(beta[2 * k]) + max(abs(u_in[2 * k]), abs(u_in[2 * k + 1]))
                if vin > acc[k, ACC_VIN]:
                    acc[k, ACC_VIN] = vin
            if contact_on:
                ah = fc / kp[KP_MH]
                st[ST_XH] += st[ST_VH] * t_hit + 0.5 * ah * t_hit * t_hit
                st[ST_VH] += ah * t_hit
            remaining -= t_hit
            if c_hit >= 0:
                cs[c_hit, CS_MODE] = 0.0
                k = jk[c_hit]
                v[k] = beta[c_hit] * omega + u_in[c_hit]  # exactly at the crossing
                events += 1
                if events >= MAX_EVENTS and remaining > 0.0:
                    # event budget spent (chattering at zero net torque): finish with the current accelerations
                    for kk in range(n):
                        if free[kk] != 0:
                            q[kk] += v[kk] * remaining + 0.5 * a[kk] * remaining * remaining
                            v[kk] += a[kk] * remaining
                    omega += a[n] * remaining
                    st[ST_EXHAUSTED] += 1.0
                    remaining = 0.0
        # stuck clutches stay exactly at zero slip (removes rounding drift); slipping ones' torque at the end
        for c in range(nc):
            k = jk[c]
            if free[k] != 0 and cs[c, CS_MODE] == 0.0:
                v[k] = beta[c] * omega + u_in[c]
        for c in range(nc):
            k = jk[c]
            if free[k] != 0 and cs[c, CS_MODE] != 0.0:
                cs[c, CS_TORQUE] = cs[c, CS_MODE] * cs[c, CS_TM] + kb[c] * (beta[c] * omega + u_in[c] - v[k])
        st[ST_OMEGA] = omega
        st[ST_T] += dt
        if contact_on:
            fc = _contact_force(q, q0, p0, jac, kp, st, n)
            st[ST_FMAX] = max(st[ST_FMAX], fc)
            st[ST_FC] = fc
        if (step0 + step + 1) % log_every == 0 and row < log.shape[0]:
            _log_row(n, q, v, st, cs, M, acc, lam_max, log, row)
            row += 1
    return row


# One tick's arrays live in one float64 workspace W and one int64 array I: numba's dispatcher
# type-checks every argument, about 120 ns per array, and ~40 arguments cost a fifth of a tick; the
# work arrays live there too, because each allocation in the kernel costs about as much.
# `_layout` is the one definition of both layouts; the loop holds the same state views from Python.
# I[*]: joints, next log row, log every, next plant step, want lambda_max, compiled tracker on, steps per tick
I_N, I_ROW, I_LOG_EVERY, I_STEP0, I_LAMBDA, I_CTRL, I_SPT = range(7)
N_I = 7


@njit(cache=True, inline="always")
def _take(W, o, size):
    return W[o:o + size], o + size


@njit(cache=True, inline="always")
def _layout(W, I, n):
    """(state views of W, work views of W and I); raises if W or I does not have the layout's size."""
    nc = 2 * n
    o = 0
    q, o = _take(W, o, n)
    v, o = _take(W, o, n)
    st, o = _take(W, o, N_ST)
    mp, o = _take(W, o, N_MP)
    jp, o = _take(W, o, n * N_JP)
    cx, o = _take(W, o, nc * N_CX)
    cp, o = _take(W, o, nc * N_CP)
    cs, o = _take(W, o, nc * N_CS)
    gpj, o = _take(W, o, n * N_GP)
    gsj, o = _take(W, o, n * N_GS)
    tau_ext, o = _take(W, o, n)
    jac, o = _take(W, o, 3 * n)
    p0, o = _take(W, o, 3)
    kp, o = _take(W, o, N_KP)
    u_in, o = _take(W, o, nc)
    i_cmd, o = _take(W, o, nc)
    w_ref, o = _take(W, o, 1)
    acc, o = _take(W, o, 2 * n)
    lam_warm, o = _take(W, o, nc)
    minv, o = _take(W, o, (n + 1) * (n + 1))
    tp, o = _take(W, o, N_TP)
    tpj, o = _take(W, o, n * N_TPJ)
    ts, o = _take(W, o, N_TS * n)
    q_enc, o = _take(W, o, n)
    enc_res, o = _take(W, o, n)
    # work arrays
    q0, o = _take(W, o, n)
    f, o = _take(W, o, n + 1)
    a, o = _take(W, o, n + 1)
    A, o = _take(W, o, nc * nc)
    b, o = _take(W, o, nc)
    lo, o = _take(W, o, nc)
    hi, o = _take(W, o, nc)
    lam, o = _take(W, o, nc)
    mw, o = _take(W, o, (n + 1) * nc)
    beta, o = _take(W, o, nc)
    kb, o = _take(W, o, nc)
    tmfix, o = _take(W, o, nc)
    kd, o = _take(W, o, n)
    low, o = _take(W, o, n * n)
    col, o = _take(W, o, n)
    tw, o = _take(W, o, 3 * n)
    lcp_f, o = _take(W, o, (nc + 3) * nc)
    oi = N_I
    stuck, oi = _take(I, oi, nc)
    jk, oi = _take(I, oi, nc)
    idx, oi = _take(I, oi, n)
    free, oi = _take(I, oi, n)
    lcp_i, oi = _take(I, oi, 4 * nc)
    if o != W.shape[0] or oi != I.shape[0]:
        raise ValueError("arm workspace: size does not match the layout")
    state = (q, v, st, mp, jp.reshape((n, N_JP)), cx.reshape((nc, N_CX)), cp.reshape((nc, N_CP)),
             cs.reshape((nc, N_CS)), gpj.reshape((n, N_GP)), gsj.reshape((n, N_GS)), tau_ext, jac.reshape((3, n)),
             p0, kp, u_in, i_cmd, w_ref, acc.reshape((n, 2)), lam_warm, minv.reshape((n + 1, n + 1)), tp,
             tpj.reshape((n, N_TPJ)), ts.reshape((N_TS, n)), q_enc, enc_res)
    work = (q0, f, a, A.reshape((nc, nc)), b, lo, hi, lam, mw.reshape((n + 1, nc)), beta, kb, tmfix, kd,
            low.reshape((n, n)), col, tw.reshape((3, n)), stuck, jk, idx, free, lcp_f.reshape((nc + 3, nc)),
            lcp_i.reshape((4, nc)))
    return state, work


def workspace(n: int):
    """Zeroed W and I for an arm of n joints (I[I_N] = n)."""
    nc = 2 * n
    size_w = (n * (5 + N_JP + N_GP + N_GS + 3 + 2 + N_TPJ + N_TS) + nc * (N_CX + N_CP + N_CS + 3)
              + N_ST + N_MP + 3 + N_KP + 1 + (n + 1) ** 2 + N_TP
              + n * (8 + n) + nc * (nc + n + 8) + 2 + (nc + 3) * nc)  # the work arrays
    W = np.zeros(size_w)
    I = np.zeros(N_I + 2 * nc + 2 * n + 4 * nc, np.int64)
    I[I_N] = n
    return W, I


def workspace_views(W, I):
    """The state views of W: q, v, st, mp, jp, cx, cp, cs, gpj, gsj, tau_ext, jac, p0, kp, u_in, i_cmd,
    w_ref (1), acc, lam_warm, minv, tp, tpj, ts, q_enc, enc_res."""
    return _layout(W, I, int(I[I_N]))[0]


@njit(cache=True, fastmath=True, error_model="numpy")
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


# no reference counting in the tick (_nrt=False): the atomic increments and decrements on every view
# and array argument of the inlined helpers cost more than the arithmetic; nothing here allocates
@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
def run_tick(W, I, M, h, g_c, Mc, log, imposed, refs, q_enc_log):
    """mp[MP_STEPS] plant steps on the workspace W, I (`_layout`) from plant step I[I_STEP0] on, with
    the model terms from Pinocchio (M and bias h at q for the plant, g_c and Mc at q_enc for the
    tracker; passed as they come rather than copied into W, which would cost more than their dispatch).

    At a tick's first plant step the compiled tracker runs (if I[I_CTRL]: it reads the tick's row of
    the references refs (2, ticks, n: q, q') and writes i_cmd); then M^-1 once, the steps (logging every
    I[I_LOG_EVERY]-th from row I[I_ROW]), the encoders into q_enc and q_enc_log[tick + 1]; I[I_ROW] and
    I[I_STEP0] move on. imposed: (2, steps per tick, n) motion (q, q') of prescribed joints.
    """
    n = I[I_N]
    spt = I[I_SPT]
    tick = I[I_STEP0] // spt
    sub_step = I[I_STEP0] % spt
    state, work = _layout(W, I, n)
    (q, v, st, mp, jp, cx, cp, cs, gpj, gsj, tau_ext, jac, p0, kp, u_in, i_cmd, w_ref_slot, acc, lam_warm, minv,
     tp, tpj, ts, q_enc, enc_res) = state
    q0, f, a, A, b, lo, hi, lam, mw, beta, kb, tmfix, kd, low, col, tw, stuck, jk, idx, free, lcp_f, lcp_i = work
    if I[I_CTRL] != 0 and sub_step == 0:
        tracker_tick(tp, tpj, ts, q_enc, refs[0, tick], refs[1, tick], g_c, Mc, i_cmd, tw)
        w_ref_slot[0] = tp[TP_MOTOR]
    w_ref = w_ref_slot[0]
    for i in range(n):  # Pinocchio's CRBA fills the upper triangle only
        for j in range(i):
            M[i, j] = M[j, i]
    free_inverse(M, jp, mp, n, minv, idx, low, col)
    lam_max = _lambda_max(M, jp, n, low) if I[I_LAMBDA] != 0 else 0.0  # low: free after free_inverse
    for k in range(n):
        q0[k] = q[k]
    if mp[MP_SOURCE] != 0.0:
        st[ST_OMEGA] = w_ref
    steps = int(mp[MP_STEPS])
    I[I_ROW] = arm_steps(n, q, v, st, mp, jp, cx, cp, cs, gpj, gsj, minv, M, h, tau_ext, jac, p0, q0, kp,
                         u_in, i_cmd, w_ref, imposed[0, sub_step:], imposed[1, sub_step:], acc, lam_warm, f, a, stuck, A,
                         b, lo, hi, lam, mw, jk, beta, kb, tmfix, free, kd, lcp_f, lcp_i, steps, log, I[I_ROW],
                         I[I_LOG_EVERY], I[I_STEP0], lam_max)
    I[I_STEP0] += steps
    for k in range(n):
        q_enc[k] = np.floor(q[k] / enc_res[k] + 0.5) * enc_res[k]
        if tick + 1 < q_enc_log.shape[0]:
            q_enc_log[tick + 1, k] = q_enc[k]
