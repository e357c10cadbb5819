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
# rotational inertia about the joint origin, armature; gravity (3); tool placement in its joint's frame;
# per joint 1 where the placement's rotation is the identity (R_i = Rot(a_i, q_i), the product skipped)
Chain = namedtuple("Chain", "parent axis rot trans mass hcom inertia armature gravity tool_rot tool_trans tool_joint "
                            "plain")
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
        if out["parent"][k] != k - 1:  # the algorithms carry the parent's terms in locals
            raise InputError(f"urdf joint {pin_model.names[i]}", f"parent {pin_model.parents[i]}",
                             f"a serial chain (parent {i - 1})")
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
    out["plain"] = np.array([np.array_equal(r, np.eye(3)) for r in out["rot"]], dtype=np.int64)
    return out


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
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
        if ch.plain[k] != 0:  # exactly the product with the identity
            wk.rl[k, 0, 0], wk.rl[k, 0, 1], wk.rl[k, 0, 2] = r00, r01, r02
            wk.rl[k, 1, 0], wk.rl[k, 1, 1], wk.rl[k, 1, 2] = r10, r11, r12
            wk.rl[k, 2, 0], wk.rl[k, 2, 1], wk.rl[k, 2, 2] = r20, r21, r22
            continue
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


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _rot(R, x0, x1, x2):
    return (R[0, 0] * x0 + R[0, 1] * x1 + R[0, 2] * x2, R[1, 0] * x0 + R[1, 1] * x1 + R[1, 2] * x2,
            R[2, 0] * x0 + R[2, 1] * x1 + R[2, 2] * x2)


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _rot_t(R, x0, x1, x2):
    return (R[0, 0] * x0 + R[1, 0] * x1 + R[2, 0] * x2, R[0, 1] * x0 + R[1, 1] * x1 + R[2, 1] * x2,
            R[0, 2] * x0 + R[1, 2] * x1 + R[2, 2] * x2)


@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
def bias(ch, wk, v, n, with_velocity, h):
    """h = C(q, q') q' + g(q) (RNEA, q'' = 0) after `kinematics`; with_velocity False: g(q) alone (v unread).
    The chain is serial (`chain_arrays` checks it), so the parent's motion and the child's force are
    carried in locals (numba cannot prove the work arrays do not alias, so stored values would be reloaded)."""
    # the base's spatial velocity (w, x) and acceleration (a, l): at rest, accelerated at -g
    w0 = w1 = w2 = 0.0
    x0 = x1 = x2 = 0.0
    a0 = a1 = a2 = 0.0
    l0, l1, l2 = -ch.gravity[0], -ch.gravity[1], -ch.gravity[2]
    for k in range(n):
        # the parent's motion at this joint's origin (linear parts + w x t), in this joint's frame (R^T)
        tx, ty, tz = ch.trans[k, 0], ch.trans[k, 1], ch.trans[k, 2]
        c0, c1, c2 = _cross(w0, w1, w2, tx, ty, tz)
        d0, d1, d2 = _cross(a0, a1, a2, tx, ty, tz)
        R = wk.rl[k]
        w0, w1, w2 = _rot_t(R, w0, w1, w2)
        x0, x1, x2 = _rot_t(R, x0 + c0, x1 + c1, x2 + c2)
        a0, a1, a2 = _rot_t(R, a0, a1, a2)
        l0, l1, l2 = _rot_t(R, l0 + d0, l1 + d1, l2 + d2)
        if with_velocity:
            qd = v[k]
            s0, s1, s2 = ch.axis[k, 0] * qd, ch.axis[k, 1] * qd, ch.axis[k, 2] * qd
            w0 += s0
            w1 += s1
            w2 += s2
            # a += v x (S q'): angular w x s, linear x x s
            c0, c1, c2 = _cross(w0, w1, w2, s0, s1, s2)
            a0 += c0
            a1 += c1
            a2 += c2
            c0, c1, c2 = _cross(x0, x1, x2, s0, s1, s2)
            l0 += c0
            l1 += c1
            l2 += c2
        # f = I a + v x* (I v), I [w; x] = [I_O w + h x x; m x - h x w]
        m = ch.mass[k]
        hx, hy, hz = ch.hcom[k, 0], ch.hcom[k, 1], ch.hcom[k, 2]
        J = ch.inertia[k]
        c0, c1, c2 = _cross(hx, hy, hz, l0, l1, l2)
        n0, n1, n2 = _rot(J, a0, a1, a2)
        n0 += c0
        n1 += c1
        n2 += c2
        c0, c1, c2 = _cross(hx, hy, hz, a0, a1, a2)
        f0, f1, f2 = m * l0 - c0, m * l1 - c1, m * l2 - c2
        if with_velocity:
            c0, c1, c2 = _cross(hx, hy, hz, x0, x1, x2)
            i0, i1, i2 = _rot(J, w0, w1, w2)
            i0 += c0
            i1 += c1
            i2 += c2
            c0, c1, c2 = _cross(hx, hy, hz, w0, w1, w2)
            j0, j1, j2 = m * x0 - c0, m * x1 - c1, m * x2 - c2
            # v x* [i; j] = [w x i + x x j; w x j]
            c0, c1, c2 = _cross(w0, w1, w2, i0, i1, i2)
            d0, d1, d2 = _cross(x0, x1, x2, j0, j1, j2)
            n0 += c0 + d0
            n1 += c1 + d1
            n2 += c2 + d2
            c0, c1, c2 = _cross(w0, w1, w2, j0, j1, j2)
            f0 += c0
            f1 += c1
            f2 += c2
        wk.fn[k, 0], wk.fn[k, 1], wk.fn[k, 2] = n0, n1, n2
        wk.ff[k, 0], wk.ff[k, 1], wk.ff[k, 2] = f0, f1, f2
    # backward: each joint's force plus its child's subtree's, the child's carried in (n, f) locals
    n0 = n1 = n2 = 0.0
    f0 = f1 = f2 = 0.0
    for k in range(n - 1, -1, -1):
        n0 += wk.fn[k, 0]
        n1 += wk.fn[k, 1]
        n2 += wk.fn[k, 2]
        f0 += wk.ff[k, 0]
        f1 += wk.ff[k, 1]
        f2 += wk.ff[k, 2]
        h[k] = ch.axis[k, 0] * n0 + ch.axis[k, 1] * n1 + ch.axis[k, 2] * n2
        # to the parent's frame: f' = R f, n' = R n + t x f'
        R = wk.rl[k]
        f0, f1, f2 = _rot(R, f0, f1, f2)
        c0, c1, c2 = _cross(ch.trans[k, 0], ch.trans[k, 1], ch.trans[k, 2], f0, f1, f2)
        n0, n1, n2 = _rot(R, n0, n1, n2)
        n0 += c0
        n1 += c1
        n2 += c2


@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
def mass_matrix(ch, wk, n, M):
    """M(q) (full, symmetric) by the composite-rigid-body algorithm after `kinematics`, the serial chain's
    composite inertia (m, h, I_O) carried in locals from the tip to the base."""
    m = 0.0
    h0 = h1 = h2 = 0.0
    i00 = i01 = i02 = i11 = i12 = i22 = 0.0
    for k in range(n - 1, -1, -1):
        if k < n - 1:
            # the subtree of joint k + 1 into joint k's frame: rotate (h' = R h, I' = R I R^T), then shift
            # the origin by t: h += m t, I += (2 h.t + m |t|^2) 1 - (h t^T + t h^T + m t t^T), h rotated
            R = wk.rl[k + 1]
            t0, t1, t2 = ch.trans[k + 1, 0], ch.trans[k + 1, 1], ch.trans[k + 1, 2]
            h0, h1, h2 = _rot(R, h0, h1, h2)
            # B = R I (I symmetric), then I' = B R^T
            b00, b10, b20 = _rot(R, i00, i01, i02)
            b01, b11, b21 = _rot(R, i01, i11, i12)
            b02, b12, b22 = _rot(R, i02, i12, i22)
            j00 = b00 * R[0, 0] + b01 * R[0, 1] + b02 * R[0, 2]
            j01 = b00 * R[1, 0] + b01 * R[1, 1] + b02 * R[1, 2]
            j02 = b00 * R[2, 0] + b01 * R[2, 1] + b02 * R[2, 2]
            j11 = b10 * R[1, 0] + b11 * R[1, 1] + b12 * R[1, 2]
            j12 = b10 * R[2, 0] + b11 * R[2, 1] + b12 * R[2, 2]
            j22 = b20 * R[2, 0] + b21 * R[2, 1] + b22 * R[2, 2]
            dot = 2.0 * (h0 * t0 + h1 * t1 + h2 * t2) + m * (t0 * t0 + t1 * t1 + t2 * t2)
            i00 = j00 + dot - 2.0 * h0 * t0 - m * t0 * t0
            i11 = j11 + dot - 2.0 * h1 * t1 - m * t1 * t1
            i22 = j22 + dot - 2.0 * h2 * t2 - m * t2 * t2
            i01 = j01 - h0 * t1 - t0 * h1 - m * t0 * t1
            i02 = j02 - h0 * t2 - t0 * h2 - m * t0 * t2
            i12 = j12 - h1 * t2 - t1 * h2 - m * t1 * t2
            h0 += m * t0
            h1 += m * t1
            h2 += m * t2
        J = ch.inertia[k]
        m += ch.mass[k]
        h0 += ch.hcom[k, 0]
        h1 += ch.hcom[k, 1]
        h2 += ch.hcom[k, 2]
        i00 += J[0, 0]
        i01 += J[0, 1]
        i02 += J[0, 2]
        i11 += J[1, 1]
        i12 += J[1, 2]
        i22 += J[2, 2]
        # F = I_c S = [I_O a; a x h], M_kk = a . I_O a
        ax, ay, az = ch.axis[k, 0], ch.axis[k, 1], ch.axis[k, 2]
        e0 = i00 * ax + i01 * ay + i02 * az
        e1 = i01 * ax + i11 * ay + i12 * az
        e2 = i02 * ax + i12 * ay + i22 * az
        g0, g1, g2 = _cross(ax, ay, az, h0, h1, h2)
        M[k, k] = ax * e0 + ay * e1 + az * e2 + ch.armature[k]
        # carry F to each ancestor j: f' = R f, n' = R n + t x f' with joint j + 1's placement
        for j in range(k - 1, -1, -1):
            R = wk.rl[j + 1]
            g0, g1, g2 = _rot(R, g0, g1, g2)
            c0, c1, c2 = _cross(ch.trans[j + 1, 0], ch.trans[j + 1, 1], ch.trans[j + 1, 2], g0, g1, g2)
            e0, e1, e2 = _rot(R, e0, e1, e2)
            e0 += c0
            e1 += c1
            e2 += c2
            val = ch.axis[j, 0] * e0 + ch.axis[j, 1] * e1 + ch.axis[j, 2] * e2
            M[k, j] = val
            M[j, k] = val


@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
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
