"""Compiled rigid-body dynamics of the arm's kinematic tree of revolute joints, as free functions.

The tree (joint placements, axes, body inertias with every fixed link merged in, armature, gravity, the
tool frame) is read once from the Pinocchio model that `ArmModel` builds from the URDF (`chain_arrays`);
the functions below then evaluate, allocation-free inside the arm kernel, what the loop used to ask
Pinocchio for through Python at every refresh:

- `kinematics`: each joint's rotation from its parent, R_i = R_place,i Rot(a_i, q_i) (Rodrigues: one sine
  and one cosine per joint, shared by the algorithms below).
- `bias`: h = C(q, q') q' + g(q) by the recursive Newton-Euler algorithm with q'' = 0 and the base
  accelerated at -g (Featherstone, Rigid Body Dynamics Algorithms, 2008, Table 5.1).
- `mass_matrix`: M(q) by the composite-rigid-body algorithm (ibid. Table 6.2), armature on the diagonal
  (as Pinocchio's `crba`).
- `tool_point`: the tool point's world position and its 3 x n linear Jacobian, world-aligned axes
  (Pinocchio's LOCAL_WORLD_ALIGNED): column k = z_k x (p_tool - o_k) for the tool's ancestor joints.

Spatial vectors are split into angular and linear 3-vectors in each joint's own frame; a body's inertia
about its frame origin is (m, h = m c, I_O = I_c + m (|c|^2 1 - c c^T)), so that
I [w; v] = [I_O w + h x v; m v - h x w]. tests/arm/test_arm_stages.py checks all four against Pinocchio.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from mract.errors import InputError

# the tree's arrays (`chain_arrays`), n joints: parent index (-1: the base), unit axis in the joint frame,
# placement in the parent joint's frame (rotation, translation), body mass, first moment m c and
# rotational inertia about the joint origin, armature; gravity (3); tool placement in its joint's frame
Chain = namedtuple("Chain", "parent axis rot trans mass hcom inertia armature gravity tool_rot tool_trans tool_joint")
# work of one evaluation: local rotations, world rotations and origins, spatial velocity (w, v), spatial
# acceleration (aw, av), force (n, f) per joint
ChainWork = namedtuple("ChainWork", "rl orot opos w v aw av fn ff")
N_CHAIN_WORK = 9 + 9 + 3 + 3 * 6  # floats per joint


def chain_arrays(pin_model, tool_frame: int) -> dict:
    """The tree of a Pinocchio model of revolute joints (RX, RY, RZ or unaligned) as plain arrays."""
    n = pin_model.nv
    out = {"parent": np.zeros(n, np.int64), "axis": np.zeros((n, 3)), "rot": np.zeros((n, 3, 3)),
           "trans": np.zeros((n, 3)), "mass": np.zeros(n), "hcom": np.zeros((n, 3)), "inertia": np.zeros((n, 3, 3)),
           "armature": np.asarray(pin_model.armature, dtype=float).copy(),
           "gravity": np.asarray(pin_model.gravity.linear, dtype=float).copy()}
    for i in range(1, pin_model.njoints):
        k = i - 1
        joint = pin_model.joints[i]
        kind = joint.shortname()
        axes = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}
        if kind in axes:
            out["axis"][k] = axes[kind]
        elif kind == "JointModelRevoluteUnaligned":
            out["axis"][k] = np.asarray(joint.extract().axis, dtype=float)
        else:
            raise InputError(f"urdf joint {pin_model.names[i]}", kind, "a revolute joint")
        if joint.idx_v != k or joint.idx_q != k:
            raise InputError(f"urdf joint {pin_model.names[i]}", joint.idx_v, f"velocity index {k}")
        out["parent"][k] = pin_model.parents[i] - 1
        place = pin_model.jointPlacements[i]
        out["rot"][k] = place.rotation
        out["trans"][k] = place.translation
        body = pin_model.inertias[i]
        c = np.asarray(body.lever, dtype=float)
        out["mass"][k] = body.mass
        out["hcom"][k] = body.mass * c
        out["inertia"][k] = np.asarray(body.inertia) + body.mass * (c @ c * np.eye(3) - np.outer(c, c))
    frame = pin_model.frames[tool_frame]
    out["tool_rot"] = np.asarray(frame.placement.rotation, dtype=float).copy()
    out["tool_trans"] = np.asarray(frame.placement.translation, dtype=float).copy()
    out["tool_joint"] = int(frame.parentJoint) - 1
    return out


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True, fastmath=True, error_model="numpy")
def kinematics(ch, wk, q, n, world):
    """Local rotations R_i = R_place,i Rot(a_i, q_i) into wk.rl; with `world`, also each joint frame's
    world rotation and origin (wk.orot, wk.opos)."""
    for k in range(n):
        s = np.sin(q[k])
        c = np.cos(q[k])
        ax, ay, az = ch.axis[k, 0], ch.axis[k, 1], ch.axis[k, 2]
        t = 1.0 - c
        # Rodrigues: Rot = c 1 + s [a]x + (1 - c) a a^T
        r00, r01, r02 = c + t * ax * ax, t * ax * ay - s * az, t * ax * az + s * ay
        r10, r11, r12 = t * ay * ax + s * az, c + t * ay * ay, t * ay * az - s * ax
        r20, r21, r22 = t * az * ax - s * ay, t * az * ay + s * ax, c + t * az * az
        for i in range(3):
            p0, p1, p2 = ch.rot[k, i, 0], ch.rot[k, i, 1], ch.rot[k, i, 2]
            wk.rl[k, i, 0] = p0 * r00 + p1 * r10 + p2 * r20
            wk.rl[k, i, 1] = p0 * r01 + p1 * r11 + p2 * r21
            wk.rl[k, i, 2] = p0 * r02 + p1 * r12 + p2 * r22
    if world:
        for k in range(n):
            p = ch.parent[k]
            for i in range(3):
                if p < 0:
                    wk.opos[k, i] = ch.trans[k, i]
                    for j in range(3):
                        wk.orot[k, i, j] = wk.rl[k, i, j]
                else:
                    acc = wk.opos[p, i]
                    for j in range(3):
                        acc += wk.orot[p, i, j] * ch.trans[k, j]
                    wk.opos[k, i] = acc
                    for j in range(3):
                        wk.orot[k, i, j] = (wk.orot[p, i, 0] * wk.rl[k, 0, j] + wk.orot[p, i, 1] * wk.rl[k, 1, j]
                                            + wk.orot[p, i, 2] * wk.rl[k, 2, j])


@njit(cache=True, fastmath=True, error_model="numpy")
def bias(ch, wk, v, n, with_velocity, h):
    """h = C(q, q') q' + g(q) (RNEA, q'' = 0) after `kinematics`; with_velocity False: g(q) alone (v unread)."""
    for k in range(n):
        p = ch.parent[k]
        # the parent's motion at this joint's origin, in this joint's frame: R^T (x_p + w_p x t) for the
        # linear parts, R^T w_p for the angular ones; the base moves with acceleration -g
        if p < 0:
            pw0 = pw1 = pw2 = 0.0
            pv0 = pv1 = pv2 = 0.0
            pa0 = pa1 = pa2 = 0.0
            pl0, pl1, pl2 = -ch.gravity[0], -ch.gravity[1], -ch.gravity[2]
        else:
            tx, ty, tz = ch.trans[k, 0], ch.trans[k, 1], ch.trans[k, 2]
            cx, cy, cz = _cross(wk.w[p, 0], wk.w[p, 1], wk.w[p, 2], tx, ty, tz)
            pw0, pw1, pw2 = wk.w[p, 0], wk.w[p, 1], wk.w[p, 2]
            pv0, pv1, pv2 = wk.v[p, 0] + cx, wk.v[p, 1] + cy, wk.v[p, 2] + cz
            cx, cy, cz = _cross(wk.aw[p, 0], wk.aw[p, 1], wk.aw[p, 2], tx, ty, tz)
            pa0, pa1, pa2 = wk.aw[p, 0], wk.aw[p, 1], wk.aw[p, 2]
            pl0, pl1, pl2 = wk.av[p, 0] + cx, wk.av[p, 1] + cy, wk.av[p, 2] + cz
        R = wk.rl[k]
        w0 = R[0, 0] * pw0 + R[1, 0] * pw1 + R[2, 0] * pw2
        w1 = R[0, 1] * pw0 + R[1, 1] * pw1 + R[2, 1] * pw2
        w2 = R[0, 2] * pw0 + R[1, 2] * pw1 + R[2, 2] * pw2
        v0 = R[0, 0] * pv0 + R[1, 0] * pv1 + R[2, 0] * pv2
        v1 = R[0, 1] * pv0 + R[1, 1] * pv1 + R[2, 1] * pv2
        v2 = R[0, 2] * pv0 + R[1, 2] * pv1 + R[2, 2] * pv2
        a0 = R[0, 0] * pa0 + R[1, 0] * pa1 + R[2, 0] * pa2
        a1 = R[0, 1] * pa0 + R[1, 1] * pa1 + R[2, 1] * pa2
        a2 = R[0, 2] * pa0 + R[1, 2] * pa1 + R[2, 2] * pa2
        l0 = R[0, 0] * pl0 + R[1, 0] * pl1 + R[2, 0] * pl2
        l1 = R[0, 1] * pl0 + R[1, 1] * pl1 + R[2, 1] * pl2
        l2 = R[0, 2] * pl0 + R[1, 2] * pl1 + R[2, 2] * pl2
        if with_velocity:
            qd = v[k]
            s0, s1, s2 = ch.axis[k, 0] * qd, ch.axis[k, 1] * qd, ch.axis[k, 2] * qd
            w0 += s0
            w1 += s1
            w2 += s2
            # a += v x (S q'): angular w x s, linear v_lin x s
            c0, c1, c2 = _cross(w0, w1, w2, s0, s1, s2)
            a0 += c0
            a1 += c1
            a2 += c2
            c0, c1, c2 = _cross(v0, v1, v2, s0, s1, s2)
            l0 += c0
            l1 += c1
            l2 += c2
        wk.w[k, 0], wk.w[k, 1], wk.w[k, 2] = w0, w1, w2
        wk.v[k, 0], wk.v[k, 1], wk.v[k, 2] = v0, v1, v2
        wk.aw[k, 0], wk.aw[k, 1], wk.aw[k, 2] = a0, a1, a2
        wk.av[k, 0], wk.av[k, 1], wk.av[k, 2] = l0, l1, l2
        # f = I a + v x* (I v), I [w; v] = [I_O w + h x v; m v - h x w]
        m = ch.mass[k]
        hx, hy, hz = ch.hcom[k, 0], ch.hcom[k, 1], ch.hcom[k, 2]
        J = ch.inertia[k]
        c0, c1, c2 = _cross(hx, hy, hz, l0, l1, l2)
        n0 = J[0, 0] * a0 + J[0, 1] * a1 + J[0, 2] * a2 + c0
        n1 = J[1, 0] * a0 + J[1, 1] * a1 + J[1, 2] * a2 + c1
        n2 = J[2, 0] * a0 + J[2, 1] * a1 + J[2, 2] * a2 + c2
        c0, c1, c2 = _cross(hx, hy, hz, a0, a1, a2)
        f0, f1, f2 = m * l0 - c0, m * l1 - c1, m * l2 - c2
        if with_velocity:
            c0, c1, c2 = _cross(hx, hy, hz, v0, v1, v2)
            i0 = J[0, 0] * w0 + J[0, 1] * w1 + J[0, 2] * w2 + c0
            i1 = J[1, 0] * w0 + J[1, 1] * w1 + J[1, 2] * w2 + c1
            i2 = J[2, 0] * w0 + J[2, 1] * w1 + J[2, 2] * w2 + c2
            c0, c1, c2 = _cross(hx, hy, hz, w0, w1, w2)
            j0, j1, j2 = m * v0 - c0, m * v1 - c1, m * v2 - c2
            # v x* [i; j] = [w x i + v x j; w x j]
            c0, c1, c2 = _cross(w0, w1, w2, i0, i1, i2)
            d0, d1, d2 = _cross(v0, v1, v2, j0, j1, j2)
            n0 += c0 + d0
            n1 += c1 + d1
            n2 += c2 + d2
            c0, c1, c2 = _cross(w0, w1, w2, j0, j1, j2)
            f0 += c0
            f1 += c1
            f2 += c2
        wk.fn[k, 0], wk.fn[k, 1], wk.fn[k, 2] = n0, n1, n2
        wk.ff[k, 0], wk.ff[k, 1], wk.ff[k, 2] = f0, f1, f2
    for k in range(n - 1, -1, -1):
        h[k] = ch.axis[k, 0] * wk.fn[k, 0] + ch.axis[k, 1] * wk.fn[k, 1] + ch.axis[k, 2] * wk.fn[k, 2]
        p = ch.parent[k]
        if p >= 0:
            _force_to_parent(ch, wk, k, p)


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _force_to_parent(ch, wk, k, p):
    """Add joint k's force (wk.fn, wk.ff) to its parent's: f_p += R f, n_p += R n + t x (R f)."""
    R = wk.rl[k]
    f0 = R[0, 0] * wk.ff[k, 0] + R[0, 1] * wk.ff[k, 1] + R[0, 2] * wk.ff[k, 2]
    f1 = R[1, 0] * wk.ff[k, 0] + R[1, 1] * wk.ff[k, 1] + R[1, 2] * wk.ff[k, 2]
    f2 = R[2, 0] * wk.ff[k, 0] + R[2, 1] * wk.ff[k, 1] + R[2, 2] * wk.ff[k, 2]
    c0, c1, c2 = _cross(ch.trans[k, 0], ch.trans[k, 1], ch.trans[k, 2], f0, f1, f2)
    for i in range(3):
        wk.fn[p, i] += R[i, 0] * wk.fn[k, 0] + R[i, 1] * wk.fn[k, 1] + R[i, 2] * wk.fn[k, 2]
    wk.fn[p, 0] += c0
    wk.fn[p, 1] += c1
    wk.fn[p, 2] += c2
    wk.ff[p, 0] += f0
    wk.ff[p, 1] += f1
    wk.ff[p, 2] += f2


@njit(cache=True, fastmath=True, error_model="numpy")
def mass_matrix(ch, wk, n, M):
    """M(q) (full, symmetric) by the composite-rigid-body algorithm after `kinematics`. The composite
    inertia of joint k's subtree lives in (wk.aw[k, 0] = m, wk.v[k] = h, wk.orot[k] = I_O) while it is
    accumulated (so `kinematics(world=True)` output is overwritten; call `tool_point` first)."""
    for k in range(n):  # joints on different branches do not couple
        for j in range(n):
            M[k, j] = 0.0
    for k in range(n):
        wk.aw[k, 0] = ch.mass[k]
        for i in range(3):
            wk.v[k, i] = ch.hcom[k, i]
            for j in range(3):
                wk.orot[k, i, j] = ch.inertia[k, i, j]
    for k in range(n - 1, -1, -1):
        m = wk.aw[k, 0]
        hx, hy, hz = wk.v[k, 0], wk.v[k, 1], wk.v[k, 2]
        ax, ay, az = ch.axis[k, 0], ch.axis[k, 1], ch.axis[k, 2]
        # F = I_c S: [I_O a; a x h]
        J = wk.orot[k]
        wk.fn[k, 0] = J[0, 0] * ax + J[0, 1] * ay + J[0, 2] * az
        wk.fn[k, 1] = J[1, 0] * ax + J[1, 1] * ay + J[1, 2] * az
        wk.fn[k, 2] = J[2, 0] * ax + J[2, 1] * ay + J[2, 2] * az
        wk.ff[k, 0], wk.ff[k, 1], wk.ff[k, 2] = _cross(ax, ay, az, hx, hy, hz)
        M[k, k] = ax * wk.fn[k, 0] + ay * wk.fn[k, 1] + az * wk.fn[k, 2] + ch.armature[k]
        # carry F up the tree in the work rows of the ancestors' (its own slot reused)
        j = k
        f_n0, f_n1, f_n2 = wk.fn[k, 0], wk.fn[k, 1], wk.fn[k, 2]
        f_f0, f_f1, f_f2 = wk.ff[k, 0], wk.ff[k, 1], wk.ff[k, 2]
        while ch.parent[j] >= 0:
            R = wk.rl[j]
            t0, t1, t2 = ch.trans[j, 0], ch.trans[j, 1], ch.trans[j, 2]
            g0 = R[0, 0] * f_f0 + R[0, 1] * f_f1 + R[0, 2] * f_f2
            g1 = R[1, 0] * f_f0 + R[1, 1] * f_f1 + R[1, 2] * f_f2
            g2 = R[2, 0] * f_f0 + R[2, 1] * f_f1 + R[2, 2] * f_f2
            c0, c1, c2 = _cross(t0, t1, t2, g0, g1, g2)
            e0 = R[0, 0] * f_n0 + R[0, 1] * f_n1 + R[0, 2] * f_n2 + c0
            e1 = R[1, 0] * f_n0 + R[1, 1] * f_n1 + R[1, 2] * f_n2 + c1
            e2 = R[2, 0] * f_n0 + R[2, 1] * f_n1 + R[2, 2] * f_n2 + c2
            f_n0, f_n1, f_n2, f_f0, f_f1, f_f2 = e0, e1, e2, g0, g1, g2
            j = ch.parent[j]
            val = ch.axis[j, 0] * f_n0 + ch.axis[j, 1] * f_n1 + ch.axis[j, 2] * f_n2
            M[k, j] = val
            M[j, k] = val
        p = ch.parent[k]
        if p >= 0:
            # the subtree's composite inertia in the parent's frame: rotate (h' = R h, I' = R I R^T), then
            # shift the origin by t: h += m t, I += (2 h.t + m |t|^2) 1 - (h t^T + t h^T + m t t^T), h rotated
            R = wk.rl[k]
            t0, t1, t2 = ch.trans[k, 0], ch.trans[k, 1], ch.trans[k, 2]
            r0 = R[0, 0] * hx + R[0, 1] * hy + R[0, 2] * hz
            r1 = R[1, 0] * hx + R[1, 1] * hy + R[1, 2] * hz
            r2 = R[2, 0] * hx + R[2, 1] * hy + R[2, 2] * hz
            dot = 2.0 * (r0 * t0 + r1 * t1 + r2 * t2) + m * (t0 * t0 + t1 * t1 + t2 * t2)
            rv = (r0, r1, r2)
            tv = (t0, t1, t2)
            for i in range(3):
                # (R J)[i, :]
                b0 = R[i, 0] * J[0, 0] + R[i, 1] * J[1, 0] + R[i, 2] * J[2, 0]
                b1 = R[i, 0] * J[0, 1] + R[i, 1] * J[1, 1] + R[i, 2] * J[2, 1]
                b2 = R[i, 0] * J[0, 2] + R[i, 1] * J[1, 2] + R[i, 2] * J[2, 2]
                for jj in range(3):
                    val = b0 * R[jj, 0] + b1 * R[jj, 1] + b2 * R[jj, 2]
                    val -= rv[i] * tv[jj] + tv[i] * rv[jj] + m * tv[i] * tv[jj]
                    if i == jj:
                        val += dot
                    wk.orot[p, i, jj] += val
            wk.v[p, 0] += r0 + m * t0
            wk.v[p, 1] += r1 + m * t1
            wk.v[p, 2] += r2 + m * t2
            wk.aw[p, 0] += m


@njit(cache=True, fastmath=True, error_model="numpy")
def tool_point(ch, wk, n, p_tool, jac):
    """World position of the tool point and its 3 x n world-aligned linear Jacobian, after
    `kinematics(world=True)`."""
    t = ch.tool_joint[0]
    for i in range(3):
        acc = wk.opos[t, i]
        for j in range(3):
            acc += wk.orot[t, i, j] * ch.tool_trans[j]
        p_tool[i] = acc
    for k in range(n):
        for i in range(3):
            jac[i, k] = 0.0
    a = t
    while a >= 0:
        z0 = wk.orot[a, 0, 0] * ch.axis[a, 0] + wk.orot[a, 0, 1] * ch.axis[a, 1] + wk.orot[a, 0, 2] * ch.axis[a, 2]
        z1 = wk.orot[a, 1, 0] * ch.axis[a, 0] + wk.orot[a, 1, 1] * ch.axis[a, 1] + wk.orot[a, 1, 2] * ch.axis[a, 2]
        z2 = wk.orot[a, 2, 0] * ch.axis[a, 0] + wk.orot[a, 2, 1] * ch.axis[a, 1] + wk.orot[a, 2, 2] * ch.axis[a, 2]
        jac[0, a], jac[1, a], jac[2, a] = _cross(z0, z1, z2, p_tool[0] - wk.opos[a, 0], p_tool[1] - wk.opos[a, 1],
                                                 p_tool[2] - wk.opos[a, 2])
        a = ch.parent[a]
