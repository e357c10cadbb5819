"""Exact stuck sets of coupled clutches: the box-constrained LCP on the joint-space Delassus matrix.

With the clutches S stuck (zero slip), the slip accelerations are s'' = b - A lam, with
A = W^T M^-1 W (the Delassus matrix: W's column w_c is the gradient of clutch c's slip with respect
to the generalized velocities) and b = W^T M^-1 f (f: every other generalized force). Each stuck
clutch transmits lam_c in [-T_m,c, T_m,c] (paper C's "transition" state, eq. 1-2) and

    lam_c = +T_m  =>  s''_c >= 0     (it breaks loose forward: "active")
    lam_c = -T_m  =>  s''_c <= 0     (it breaks loose backward: "braking")
    |lam_c| < T_m =>  s''_c  = 0     (it stays stuck)

which is MuJoCo's/Modelica's box-friction problem. `solve_box_lcp` warm-starts with projected
Gauss-Seidel sweeps, then runs block principal pivoting (Judice & Pires 1994): the interior set is
solved exactly, bounds and sign conditions are checked, and violators swap sides (one at a time,
Murty's rule, once the block swaps stop making progress). The result is exact to rounding; its
residual is the natural map |lam - clip(lam + s''/A_ii, -T, T)|, in N m.
"""

from __future__ import annotations

from numba import njit

PGS_SWEEPS = 8
MAX_PIVOTS = 40


@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
def _solve_free(A, rhs, free, m, lam, fw, iw):
    """lam[free] = A_FF^-1 rhs_F by Gaussian elimination with complete pivoting (work arrays as
    `solve_box_lcp`'s).

    A_FF may be singular (two stuck clutches that constrain the same motion, e.g. both clutches of a
    joint with the motor at rest): pivots below 1e-13 of the largest are dropped and their unknowns
    set to zero, which gives one exact solution of the consistent system (the torque split between
    such clutches is not determined by the dynamics; the accelerations are).
    """
    cap = fw.shape[1]
    idx = iw[0]
    col = iw[1]
    nf = 0
    for i in range(m):
        if free[i] != 0:
            idx[nf] = i
            nf += 1
    if nf == 0:
        return
    a = fw  # its top-left nf x nf block
    r = fw[cap]
    x = fw[cap + 1]
    for i in range(nf):
        r[i] = rhs[idx[i]]
        for j in range(nf):
            a[i, j] = A[idx[i], idx[j]]
    for i in range(nf):
        col[i] = i
    scale = 0.0
    for i in range(nf):
        scale = max(scale, abs(a[i, i]))
    rank = nf
    for p in range(nf):
        bi, bj, best = p, p, 0.0
        for i in range(p, nf):
            for j in range(p, nf):
                if abs(a[i, j]) > best:
                    best, bi, bj = abs(a[i, j]), i, j
        if best <= 1e-13 * scale:
            rank = p
            break
        if bi != p:
            for j in range(nf):
                a[p, j], a[bi, j] = a[bi, j], a[p, j]
            r[p], r[bi] = r[bi], r[p]
        if bj != p:
            for i in range(nf):
                a[i, p], a[i, bj] = a[i, bj], a[i, p]
            col[p], col[bj] = col[bj], col[p]
        for i in range(p + 1, nf):
            f = a[i, p] / a[p, p]
            if f != 0.0:
                for j in range(p, nf):
                    a[i, j] -= f * a[p, j]
                r[i] -= f * r[p]
    for p in range(nf):
        x[p] = 0.0
    for p in range(rank - 1, -1, -1):
        acc = r[p]
        for j in range(p + 1, rank):
            acc -= a[p, j] * x[j]
        x[p] = acc / a[p, p]
    for p in range(nf):
        lam[idx[col[p]]] = x[p]


@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
def lcp_residual(A, b, lo, hi, lam, m):
    """Natural-map residual max_i |lam_i - clip(lam_i + s''_i / A_ii, lo_i, hi_i)|, N m."""
    res = 0.0
    for i in range(m):
        sdd = b[i]
        for j in range(m):
            sdd -= A[i, j] * lam[j]
        trial = lam[i] + sdd / A[i, i]
        proj = min(max(trial, lo[i]), hi[i])
        res = max(res, abs(lam[i] - proj))
    return res


@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
def solve_box_lcp(A, b, lo, hi, lam, m, fw, iw, max_pivots=MAX_PIVOTS):
    """Solve the box LCP above in place in lam[:m]; returns (residual N m, capped): capped is True when
    `max_pivots` pivoting rounds ran out before every sign condition held (the result is then the
    clipped last iterate, its residual says how far off it is; the kernel counts these as `lcp_cap_hits`).

    lam holds a warm start on entry (zeros are fine). A is symmetric positive semidefinite.
    fw (cap + 3, cap) floats and iw (4, cap) ints, cap >= m, are work arrays (workspace): the solver
    allocates nothing, so it runs inside the arm's reference-count-free tick.
    """
    for _ in range(PGS_SWEEPS):
        for i in range(m):
            r = b[i]
            for j in range(m):
                r -= A[i, j] * lam[j]
            lam[i] = min(max(lam[i] + r / A[i, i], lo[i]), hi[i])
    # side of each unknown: 0 interior, +1 at hi, -1 at lo
    side = iw[2]
    for i in range(m):
        side[i] = 0
        scale = 1e-12 * max(1.0, hi[i] - lo[i])
        if lam[i] >= hi[i] - scale:
            side[i] = 1
        elif lam[i] <= lo[i] + scale:
            side[i] = -1
    free = iw[3]
    rhs = fw[fw.shape[1] + 2]
    best_bad = m + 1
    stalled = 0
    converged = False
    for _ in range(max_pivots):
        for i in range(m):
            free[i] = 1 if side[i] == 0 else 0
            if side[i] == 1:
                lam[i] = hi[i]
            elif side[i] == -1:
                lam[i] = lo[i]
        for i in range(m):
            r = b[i]
            for j in range(m):
                if free[j] == 0:
                    r -= A[i, j] * lam[j]
            rhs[i] = r
        _solve_free(A, rhs, free, m, lam, fw, iw)
        bad = 0
        first = -1
        for i in range(m):
            sdd = b[i]
            for j in range(m):
                sdd -= A[i, j] * lam[j]
            tol = 1e-12 * (1.0 + abs(b[i]))
            wrong = ((side[i] == 0 and (lam[i] > hi[i] or lam[i] < lo[i]))
                     or (side[i] == 1 and sdd < -tol) or (side[i] == -1 and sdd > tol))
            if wrong:
                bad += 1
                if first < 0:
                    first = i
        if bad == 0:
            converged = True
            break
        if bad < best_bad:
            best_bad = bad
            stalled = 0
        else:
            stalled += 1
        for i in range(m):
            if stalled > 2 and i != first:
                continue  # Murty's rule: swap only the first violator
            sdd = b[i]
            for j in range(m):
                sdd -= A[i, j] * lam[j]
            tol = 1e-12 * (1.0 + abs(b[i]))
            if side[i] == 0 and lam[i] > hi[i]:
                side[i] = 1
            elif side[i] == 0 and lam[i] < lo[i]:
                side[i] = -1
            elif side[i] != 0 and side[i] * sdd < -tol:
                side[i] = 0
    for i in range(m):
        lam[i] = min(max(lam[i], lo[i]), hi[i])
    return lcp_residual(A, b, lo, hi, lam, m), not converged
