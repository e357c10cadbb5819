"""The compiled hot loop: one plant step and the multi-rate loop around it.

`sim/reference.py` implements the same step in readable Python on top of `mract.physics`; a test
keeps the two equal. Equations and sources are in the docstrings of `mract.physics`; here each
block names the equation it advances.

The joint is advanced exactly for piecewise-constant inputs: between slip events the dynamics are
linear, J v' = F - D v, and are integrated in closed form; a slip event (joint speed reaching a
clutch's input speed) splits the step at the exact crossing time, where the clutch enters the stuck
state and either stays stuck (the torque that keeps it stuck fits in +-T_m) or breaks loose on the
other side. So torque reversals happen at the crossing itself, not up to a step later.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mract.physics.fluid import MRF132DG_B_MAX_T
from mract.physics.hysteresis import bouc_wen_step
from mract.physics.thermal import KELVIN, SIGMA
from mract.sim.allocation import allocate_antagonistic
from mract.sim.layout import (
    CP_ALPHA,
    CP_AMP_KI,
    CP_AMP_KP,
    CP_BRAKE,
    CP_BSAT,
    CP_CREEP_FRAC,
    CP_DECAY_COIL,
    CP_DECAY_CREEP,
    CP_DECAY_EDDY,
    CP_DECAY_FLUID,
    CP_DIR,
    CP_DRAG,
    CP_FLUID,
    CP_GAIN_OVER_BSAT,
    CP_HALL_BITS,
    CP_HALL_DECAY,
    CP_HALL_GAIN,
    CP_HALL_OFFSET,
    CP_HALL_RANGE,
    CP_ILIM,
    CP_INV_R,
    CP_KB,
    CP_KYIELD,
    CP_LIN_C,
    CP_P_SPAN,
    CP_VMAX,
    CS_B,
    CS_B_FAST,
    CS_B_HALL,
    CS_B_SLOW,
    CS_GAP,
    CS_I,
    CS_INTEG,
    CS_MODE,
    CS_P_HI,
    CS_P_LO,
    CS_P_OUT,
    CS_TAU,
    CS_TM,
    CS_TORQUE,
    CS_VCOIL,
    CS_XPREV,
    CS_Z,
    FLUID_LINEAR,
    GP_BACKLASH,
    GP_BETA,
    GP_DT,
    GP_ENC_RES,
    GP_GRAV,
    GP_J,
    GP_KD,
    GP_MODE,
    GP_NCLUTCH,
    GP_STEPS_PER_TICK,
    GP_TSENS_DECAY,
    GS_DECAY_D,
    GS_DECAY_E,
    GS_INV_D,
    GS_Q,
    GS_QD,
    GS_QIN,
    GS_T,
    GS_TSENS,
    LOG_CLUTCH,
    LOG_GLOBAL,
    M_HALL0,
    M_I0,
    M_Q,
    M_QD_TRUE,
    M_TORQUE,
    MODE_FREE,
    MODE_LOCKED,
    MODE_PRESCRIBED,
    N_HALL0,
    N_TORQUE,
)

N_LOG_GLOBAL = len(LOG_GLOBAL)
N_LOG_CLUTCH = len(LOG_CLUTCH)
MAX_EVENTS = 8  # slip events handled inside one plant step


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _yield_stress(b: float, model: float, lin_c: float) -> float:
    b = abs(b)
    if model == FLUID_LINEAR:
        return lin_c * b
    if b > MRF132DG_B_MAX_T:
        b = MRF132DG_B_MAX_T
    return 1e3 * ((((52.962 * b - 176.51) * b + 158.79) * b + 13.708) * b + 0.1442)


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def field_chain_step(cp, cs, k, i_cmd, dt, preisach, bouc_wen):
    """Amplifier -> coil -> hysteresis -> saturation -> eddy lag -> fluid lag -> T_m for one clutch.

    Current amplifier: PI with pole-zero cancellation (Kp = 2 pi f L, Ki = 2 pi f R), output clamped
    to the supply voltage with conditional integration (anti-windup). Coil: L di/dt = v - R i,
    integrated exactly for the held voltage. The state is read into locals once and written back at
    the end: numba cannot prove the arrays do not alias, so every store would force the reloads.
    """
    ilim = cp[k, CP_ILIM]
    i_ref = min(max(i_cmd, -ilim), ilim)
    i_old = cs[k, CS_I]
    integ = cs[k, CS_INTEG]
    err = i_ref - i_old
    v = cp[k, CP_AMP_KP] * err + integ
    vmax = cp[k, CP_VMAX]
    if v > vmax:
        v = vmax
    elif v < -vmax:
        v = -vmax
    else:
        integ += cp[k, CP_AMP_KI] * err * dt
    i_inf = v * cp[k, CP_INV_R]
    i_new = i_inf + (i_old - i_inf) * cp[k, CP_DECAY_COIL]

    # The hysteresis model is chosen by the argument types (None or an array): numba compiles one
    # kernel per model and drops the others' code, which would otherwise slow every step.
    i_eff = i_new
    if bouc_wen is not None:
        z = bouc_wen_step(cs[k, CS_Z], i_new - cs[k, CS_XPREV], bouc_wen[0], bouc_wen[1],
                          bouc_wen[2], bouc_wen[3])
        cs[k, CS_Z] = z
        i_eff = i_new - (1.0 - cp[k, CP_ALPHA]) * z
    if preisach is not None:
        i_eff = cp[k, CP_ALPHA] * i_new + (1.0 - cp[k, CP_ALPHA]) * _preisach_output(preisach, cs, k, i_new) \
            * cp[k, CP_P_SPAN]
    cs[k, CS_XPREV] = i_new

    # tanh(x) = 1 - 2 / (1 + exp(2x)): one exp is cheaper than libm's tanh in the hot loop
    x2 = 2.0 * cp[k, CP_GAIN_OVER_BSAT] * i_eff
    if x2 > 700.0:
        x2 = 700.0
    b_static = cp[k, CP_BSAT] * (1.0 - 2.0 / (1.0 + math.exp(x2)))
    # eddy-current lag, and a slow after-effect part (magnetic viscosity) when creep_fraction > 0
    b_fast = b_static + (cs[k, CS_B_FAST] - b_static) * cp[k, CP_DECAY_EDDY]
    frac = cp[k, CP_CREEP_FRAC]
    if frac > 0.0:
        b_slow = b_static + (cs[k, CS_B_SLOW] - b_static) * cp[k, CP_DECAY_CREEP]
        cs[k, CS_B_SLOW] = b_slow
        b = (1.0 - frac) * b_fast + frac * b_slow
    else:
        b = b_fast
    # Hall sensor's own bandwidth (exact first-order step; decay 0 = ideal sensor)
    cs[k, CS_B_HALL] = b + (cs[k, CS_B_HALL] - b) * cp[k, CP_HALL_DECAY]
    tau_target = _yield_stress(b, cp[k, CP_FLUID], cp[k, CP_LIN_C])
    tau = tau_target + (cs[k, CS_TAU] - tau_target) * cp[k, CP_DECAY_FLUID]
    cs[k, CS_I] = i_new
    cs[k, CS_INTEG] = integ
    cs[k, CS_VCOIL] = v
    cs[k, CS_B_FAST] = b_fast
    cs[k, CS_B] = b
    cs[k, CS_TAU] = tau
    cs[k, CS_TM] = cp[k, CP_KYIELD] * tau + cp[k, CP_DRAG]


# the per-clutch state a field-chain step reads: equal before and after a step means a fixed point
CHAIN_STATE = (CS_I, CS_INTEG, CS_Z, CS_XPREV, CS_B_FAST, CS_B_SLOW, CS_B_HALL, CS_TAU, CS_P_LO, CS_P_HI, CS_P_OUT)


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def field_chain_settles(cp, cs, k, i_cmd, dt, preisach, bouc_wen):
    """`field_chain_step`, returning True when the step left every state it reads unchanged.

    The step is a deterministic function of that state and its inputs (the command, cp and the
    hysteresis arrays, which hold still), so after such a step every further step with the same command
    would write the same numbers again: the caller may skip them until the command changes. The first-order
    lags settle to a fixed point of their floating-point update a few hundred ms after a command step.
    (Preisach relays need no check: re-evaluating them at the same current sets them the same way.)
    """
    before = (cs[k, CS_I], cs[k, CS_INTEG], cs[k, CS_Z], cs[k, CS_XPREV], cs[k, CS_B_FAST], cs[k, CS_B_SLOW],
              cs[k, CS_B_HALL], cs[k, CS_TAU], cs[k, CS_P_LO], cs[k, CS_P_HI], cs[k, CS_P_OUT])
    field_chain_step(cp, cs, k, i_cmd, dt, preisach, bouc_wen)
    same = True
    for j in range(len(CHAIN_STATE)):
        same = same and cs[k, CHAIN_STATE[j]] == before[j]
    return same


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _preisach_output(preisach, cs, k, i):
    """Discrete Preisach output sum_r w_r s_r for current i; relays: s_r = +1 once i >= up_r, -1 once i <= down_r.

    preisach rows: up thresholds, down thresholds, weights, relay states of clutch 0, of clutch 1.
    No relay can switch while i stays strictly between the thresholds that bracketed the last full
    evaluation, so then the cached output is returned: the same number the full sum would give.
    """
    if cs[k, CS_P_LO] < i < cs[k, CS_P_HI]:
        return cs[k, CS_P_OUT]
    out = 0.0
    lo = -1e300
    hi = 1e300
    exact = False
    for r in range(preisach.shape[1]):
        up = preisach[0, r]
        down = preisach[1, r]
        if i >= up:
            preisach[3 + k, r] = 1.0
        elif i <= down:
            preisach[3 + k, r] = -1.0
        out += preisach[2, r] * preisach[3 + k, r]
        for th in (up, down):
            if th < i:
                lo = max(lo, th)
            elif th > i:
                hi = min(hi, th)
            else:
                exact = True
    if exact:  # sitting on a threshold: no cache, evaluate in full next step
        lo = hi = 0.0
    cs[k, CS_P_LO] = lo
    cs[k, CS_P_HI] = hi
    cs[k, CS_P_OUT] = out
    return out


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _advance_linear(q, v, f, d, j, h):
    """Exact solution of J v' = F - D v over time h: returns (q, v)."""
    if d > 0.0:
        v_inf = f / d
        e = math.exp(-d * h / j)
        return q + v_inf * h + (v - v_inf) * (j / d) * (1.0 - e), v_inf + (v - v_inf) * e
    a = f / j
    return q + v * h + 0.5 * a * h * h, v + a * h


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _crossing_time(v, f, d, j, target, h):
    """Time in (0, h] at which v(t) of J v' = F - D v reaches `target`, or -1 if it does not."""
    if d > 0.0:
        v_inf = f / d
        den = v - v_inf
        if den == 0.0:
            return -1.0
        ratio = (target - v_inf) / den
        if ratio <= 0.0 or ratio >= 1.0:
            return -1.0
        t = -(j / d) * math.log(ratio)
    else:
        if f == 0.0:
            return -1.0
        t = (target - v) * j / f
    if t <= 0.0 or t > h:
        return -1.0
    return t


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _slip_yield(cp, cs, k, mode):
    """mode * T_m of a slipping clutch; while braking (slip against its input's direction) the clutch
    transmits the fraction cp[k, CP_BRAKE] of T_m (1 = the Bingham law; below 1 a fault model)."""
    scale = cp[k, CP_BRAKE] if mode * cp[k, CP_DIR] < 0.0 else 1.0
    return mode * (cs[k, CS_TM] * scale)


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def joint_step(gp, gs, cp, cs, n_clutch, t_ext, dt):
    """Advance the free joint J q'' + k_d q' + g(q) = sum_k T_c,k + T_ext (paper C eq. 4-5) by dt.

    Clutch k: T_c = T_m sgn(slip) + k_b slip, slip = q_in,k - q' (paper C eq. 2); stuck (slip = 0)
    while the torque that keeps it stuck fits in [-T_m, T_m]. Inputs are held over the step, so
    stuck clutches have zero input acceleration.

    Returns True when the step was a hold from its start (the stuck clutches held at the first pass:
    speed, modes and torques unchanged, q += q' dt): given the same inputs again (speed, modes, T_m,
    T_ext, q_in, and no gravity) the next step is the same hold, which `sim.batch.run_batch` uses to
    skip it. The flag changes no arithmetic.
    """
    j = gp[GP_J]
    kd = gp[GP_KD]
    q = gs[GS_Q]
    v = gs[GS_QD]
    grav = gp[GP_GRAV]
    g_q = grav * math.sin(q) if grav != 0.0 else 0.0  # a balanced joint skips the sine
    remaining = dt
    released = 0  # bit k set: clutch k broke loose at this instant (it starts on its own crossing)
    # a held input speed may have jumped at this tick: modes follow the slip's sign where it is nonzero
    for k in range(n_clutch):
        slip = gs[GS_QIN] * cp[k, CP_DIR] - v
        if slip > 0.0:
            cs[k, CS_MODE] = 1.0
        elif slip < 0.0:
            cs[k, CS_MODE] = -1.0
    first_hold = False
    for it in range(MAX_EVENTS):
        # forces of the slipping clutches at the current mode assignment
        f = t_ext - g_q
        d = kd
        stuck_cap = 0.0
        n_stuck = 0
        for k in range(n_clutch):
            vin = gs[GS_QIN] * cp[k, CP_DIR]
            if cs[k, CS_MODE] == 0.0:
                stuck_cap += cs[k, CS_TM]
                n_stuck += 1
            else:
                f += _slip_yield(cp, cs, k, cs[k, CS_MODE]) + cp[k, CP_KB] * vin
                d += cp[k, CP_KB]
        if n_stuck > 0:
            # torque the stuck clutches must supply to hold q'' = 0 at q' = q_in
            t_req = d * v - f
            if abs(t_req) <= stuck_cap:
                for k in range(n_clutch):
                    if cs[k, CS_MODE] == 0.0:
                        share = cs[k, CS_TM] / stuck_cap if stuck_cap > 0.0 else 1.0 / n_stuck
                        cs[k, CS_TORQUE] = t_req * share
                q += v * remaining
                remaining = 0.0
                first_hold = it == 0
                break
            # breaks loose in the direction of the demand
            sgn = 1.0 if t_req > 0.0 else -1.0
            for k in range(n_clutch):
                if cs[k, CS_MODE] == 0.0:
                    cs[k, CS_MODE] = sgn
                    released |= 1 << k
            continue
        # where the speed ends if nothing happens; only a clutch whose input speed lies between the
        # two speeds can be reached within the step, and only then is the exact time solved for
        if d > 0.0:
            if remaining == dt and d == gs[GS_DECAY_D]:
                e = gs[GS_DECAY_E]
                inv_d = gs[GS_INV_D]
            else:
                e = math.exp(-d * remaining / j)
                inv_d = 1.0 / d
                if remaining == dt:
                    gs[GS_DECAY_D] = d
                    gs[GS_DECAY_E] = e
                    gs[GS_INV_D] = inv_d
            v_inf = f * inv_d
            v_end = v_inf + (v - v_inf) * e
        else:
            v_end = v + f / j * remaining
        t_hit = remaining + 1.0
        k_hit = -1
        for k in range(n_clutch):
            if released & (1 << k):
                continue
            vin = gs[GS_QIN] * cp[k, CP_DIR]
            if (v - vin) * (v_end - vin) <= 0.0:
                tk = _crossing_time(v, f, d, j, vin, remaining)
                if tk > 0.0 and tk < t_hit:
                    t_hit = tk
                    k_hit = k
        if k_hit < 0:
            if d > 0.0:
                q += v_inf * remaining + (v - v_inf) * j * inv_d * (1.0 - e)
            else:
                q += v * remaining + 0.5 * f / j * remaining * remaining
            v = v_end
            remaining = 0.0
            break
        q, v = _advance_linear(q, v, f, d, j, t_hit)
        v = gs[GS_QIN] * cp[k_hit, CP_DIR]
        remaining -= t_hit
        cs[k_hit, CS_MODE] = 0.0
        released = 0
    if remaining > 0.0:
        # event budget spent (chattering at zero torque): finish the step with the current modes
        q += v * remaining
    gs[GS_Q] = q
    gs[GS_QD] = v
    for k in range(n_clutch):
        if cs[k, CS_MODE] != 0.0:
            vin = gs[GS_QIN] * cp[k, CP_DIR]
            cs[k, CS_TORQUE] = _slip_yield(cp, cs, k, cs[k, CS_MODE]) + cp[k, CP_KB] * (vin - v)
    return first_hold


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def kinematic_clutch_torque(gp, gs, cp, cs, k, v, dt):
    """Clutch torque on an output whose speed v is imposed (locked bench or external motion).

    Without backlash: T_c = T_m sgn(slip) + k_b slip (paper C eq. 2), zero at exactly zero slip (an
    imposed-motion output has nothing for a stuck clutch to hold). With backlash b the output disk
    (massless) sits in a gap of width b to the link: while it floats it turns with the input and
    transmits nothing (paper C Fig. 7, "momentary decoupling"); it transmits T_c while pressed to a wall.
    """
    vin = gs[GS_QIN] * cp[k, CP_DIR]
    slip = vin - v
    if slip > 0.0:
        mode = 1.0
    elif slip < 0.0:
        mode = -1.0
    else:
        mode = 0.0
    torque = _slip_yield(cp, cs, k, mode) + cp[k, CP_KB] * slip
    half = 0.5 * gp[GP_BACKLASH]
    if half > 0.0:
        gap = cs[k, CS_GAP]  # disk angle minus link angle
        at_top = gap >= half and torque > 0.0
        at_bottom = gap <= -half and torque < 0.0
        if not (at_top or at_bottom):
            gap += slip * dt  # floating: the disk turns with the input
            if gap > half:
                gap = half
            elif gap < -half:
                gap = -half
            torque = 0.0
            mode = 0.0
        cs[k, CS_GAP] = gap
    cs[k, CS_MODE] = mode
    cs[k, CS_TORQUE] = torque


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def plant_step(gp, gs, cp, cs, i_cmd0, i_cmd1, motor_speed, t_ext, q_imp, v_imp,
               preisach, bouc_wen):
    """One plant step of length gp[GP_DT]: field chains of every clutch, then the mechanics."""
    return _plant_step(gp, gs, cp, cs, i_cmd0, i_cmd1, motor_speed, t_ext, q_imp, v_imp, preisach, bouc_wen,
                       int(gp[GP_NCLUTCH]), gp[GP_MODE])


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _plant_step(gp, gs, cp, cs, i_cmd0, i_cmd1, motor_speed, t_ext, q_imp, v_imp, preisach, bouc_wen,
                n_clutch, mode):
    """`plant_step` with the clutch count and mechanics mode read once per kernel call."""
    dt = gp[GP_DT]
    field_chain_step(cp, cs, 0, i_cmd0, dt, preisach, bouc_wen)
    if n_clutch > 1:
        field_chain_step(cp, cs, 1, i_cmd1, dt, preisach, bouc_wen)
    total, _ = _mechanics_step(gp, gs, cp, cs, motor_speed, t_ext, q_imp, v_imp, n_clutch, mode, dt)
    return total


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _plant_step_settling(gp, gs, cp, cs, i_cmd0, i_cmd1, motor_speed, t_ext, q_imp, v_imp, preisach, bouc_wen,
                         n_clutch, mode, settled0, settled1):
    """`_plant_step` for a caller that knows when the commands change: a clutch whose chain has settled
    (`field_chain_settles`) under the command it still gets is not stepped. Returns (total torque,
    settled0, settled1, held: the free joint's step was a hold from its start, `joint_step`); pass
    False for a clutch whose command changed."""
    dt = gp[GP_DT]
    if not settled0:
        settled0 = field_chain_settles(cp, cs, 0, i_cmd0, dt, preisach, bouc_wen)
    if n_clutch > 1 and not settled1:
        settled1 = field_chain_settles(cp, cs, 1, i_cmd1, dt, preisach, bouc_wen)
    total, held = _mechanics_step(gp, gs, cp, cs, motor_speed, t_ext, q_imp, v_imp, n_clutch, mode, dt)
    return total, settled0, settled1, held


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _mechanics_step(gp, gs, cp, cs, motor_speed, t_ext, q_imp, v_imp, n_clutch, mode, dt):
    """The plant step after the field chains: mechanics, torque sensor, clock; returns the total torque
    and whether a free joint's step was a hold from its start (`joint_step`)."""
    gs[GS_QIN] = gp[GP_BETA] * motor_speed
    held = False
    if mode == MODE_FREE:
        held = joint_step(gp, gs, cp, cs, n_clutch, t_ext, dt)
    else:
        if mode == MODE_LOCKED:
            q_imp = 0.0
            v_imp = 0.0
        for k in range(n_clutch):
            kinematic_clutch_torque(gp, gs, cp, cs, k, v_imp, dt)
        gs[GS_Q] = q_imp
        gs[GS_QD] = v_imp
    total = 0.0
    for k in range(n_clutch):
        total += cs[k, CS_TORQUE]
    # torque sensor: first-order mechanical bandwidth on the transmitted torque
    gs[GS_TSENS] = total + (gs[GS_TSENS] - total) * gp[GP_TSENS_DECAY]
    gs[GS_T] += dt
    return total, held


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def measure(gp, gs, cp, cs, noise, meas, tick):
    """Sensor readings into meas[tick]: encoder, Hall sensors (ADC), torque sensor, current monitor.

    Rows are indexed here rather than passed as views: a view per tick costs reference counting.
    """
    res = gp[GP_ENC_RES]
    meas[tick, M_Q] = math.floor(gs[GS_Q] / res + 0.5) * res
    meas[tick, M_QD_TRUE] = gs[GS_QD]
    n_clutch = int(gp[GP_NCLUTCH])
    for k in range(2):
        if k < n_clutch and cp[k, CP_HALL_GAIN] > 0.0:
            volts = cp[k, CP_HALL_GAIN] * cs[k, CS_B_HALL] + cp[k, CP_HALL_OFFSET] + noise[tick, N_HALL0 + k]
            full = cp[k, CP_HALL_RANGE]
            levels = 2.0 ** cp[k, CP_HALL_BITS] - 1.0
            volts = min(max(volts, 0.0), full)
            meas[tick, M_HALL0 + k] = math.floor(volts / full * levels + 0.5) * full / levels
        else:
            meas[tick, M_HALL0 + k] = 0.0
        meas[tick, M_I0 + k] = cs[k, CS_I] if k < n_clutch else 0.0
    meas[tick, M_TORQUE] = gs[GS_TSENS] + noise[tick, N_TORQUE]


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _log_row(gs, cs, n_clutch, i_cmd0, i_cmd1, t_ext, total, log, i):
    log[i, 0] = gs[GS_T]
    log[i, 1] = gs[GS_Q]
    log[i, 2] = gs[GS_QD]
    log[i, 3] = gs[GS_QIN]
    log[i, 4] = t_ext
    log[i, 5] = total
    for k in range(n_clutch):
        base = N_LOG_GLOBAL + k * N_LOG_CLUTCH
        log[i, base + 0] = i_cmd0 if k == 0 else i_cmd1
        log[i, base + 1] = cs[k, CS_I]
        log[i, base + 2] = cs[k, CS_VCOIL]
        log[i, base + 3] = cs[k, CS_B]
        log[i, base + 4] = cs[k, CS_TAU]
        log[i, base + 5] = cs[k, CS_TM]
        log[i, base + 6] = cs[k, CS_TORQUE]
        log[i, base + 7] = cs[k, CS_MODE]


@njit(cache=True, fastmath=True, error_model="numpy", _nrt=False)
def run_ticks(gp, gs, cp, cs, preisach, bouc_wen,
              i_cmd, motor_cmd, t_ext, q_imp, v_imp, noise, meas,
              tick0, n_ticks, log, log_every, ctrl_kind, ctrl_p, ctrl_s, ctrl_ref):
    """Run controller ticks tick0 .. tick0 + n_ticks - 1 with their plant steps.

    At each tick the sensors are read into meas[tick]; ctrl_kind 0 holds the commands given in
    i_cmd[tick] / motor_cmd[tick] (open loop), ctrl_kind 1 runs the compiled antagonistic velocity
    controller and ctrl_kind 3 the compiled torque PI, which write their commands into those arrays,
    and ctrl_kind 2 is a Python controller that measured and filled in the commands before the call.
    Plant-rate arrays (t_ext, q_imp, v_imp) are indexed by the global plant step; one log row is
    written every `log_every` plant steps.

    Compiled without reference counting (_nrt=False; it allocates nothing, and its callees must not
    either): with it, every inlined helper that takes arrays got an atomic incref/decref pair per
    call, about 40 % of a step, and those opaque calls kept the state out of registers.
    """
    _ticks(gp, gs, cp, cs, preisach, bouc_wen, i_cmd, motor_cmd, t_ext, q_imp, v_imp, noise, meas,
           tick0, n_ticks, log, log_every, ctrl_kind, ctrl_p, ctrl_s, ctrl_ref, int(gp[GP_NCLUTCH]), gp[GP_MODE])


@njit(cache=True, error_model="numpy", _nrt=False)
def run_ticks_thermal(gp, gs, cp, cs, preisach, bouc_wen,
                      i_cmd, motor_cmd, t_ext, q_imp, v_imp, noise, meas,
                      tick0, n_ticks, log, log_every, ctrl_kind, ctrl_p, ctrl_s, ctrl_ref,
                      thp, ths, th_buf, th_a, th_rows):
    """`run_ticks` with the thermal network advanced in between (`thermal_update`): after every
    thp[TP_UPDATE_TICKS]-th tick, and after tick thp[TP_LAST_TICK] - 1 over the ticks since the last
    update (the end of a run whose length is not a whole number of updates; -1: never).

    Compiled without fastmath: the thermal arithmetic is Python's operation for operation. (Called
    from inside the fastmath tick loop, `thermal_update` computed 300 * 1e-4 * 10 as 0.3 where Python
    gives 0.30000000000000004, as if it had taken the loop's fast flags; a two-function example did
    not show it, so the update is kept out of every fastmath function.) The ticks themselves are
    `run_ticks`, with its own flags.
    """
    every = int(thp[TP_UPDATE_TICKS])
    last = int(thp[TP_LAST_TICK])
    tick = tick0
    end = tick0 + n_ticks
    while tick < end:
        stop = min(end, (tick // every + 1) * every)
        run_ticks(gp, gs, cp, cs, preisach, bouc_wen, i_cmd, motor_cmd, t_ext, q_imp, v_imp, noise, meas,
                  tick, stop - tick, log, log_every, ctrl_kind, ctrl_p, ctrl_s, ctrl_ref)
        if stop % every == 0:
            thermal_update(thp, ths, th_buf, th_a, th_rows, cp, meas, log, stop, every)
        elif stop == last:
            thermal_update(thp, ths, th_buf, th_a, th_rows, cp, meas, log, stop, stop % every)
        tick = stop


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def _ticks(gp, gs, cp, cs, preisach, bouc_wen, i_cmd, motor_cmd, t_ext, q_imp, v_imp, noise, meas,
           tick0, n_ticks, log, log_every, ctrl_kind, ctrl_p, ctrl_s, ctrl_ref, n_clutch, mode):
    m = int(gp[GP_STEPS_PER_TICK])
    imposed = 1 if mode == MODE_PRESCRIBED else 0  # q_imp/v_imp are length 1 otherwise
    # next plant step to log and its row; a counter, not step % log_every (an integer division per step)
    next_log = ((tick0 * m + log_every - 1) // log_every) * log_every
    row = next_log // log_every
    for tick in range(tick0, tick0 + n_ticks):
        if ctrl_kind != 2:  # kind 2: the caller already measured (Python controller path)
            measure(gp, gs, cp, cs, noise, meas, tick)
        if ctrl_kind == 1:
            antagonistic_velocity_tick(ctrl_p, ctrl_s, meas, tick, ctrl_ref[tick], i_cmd, motor_cmd)
        elif ctrl_kind == 3:
            torque_pi_tick(ctrl_p, ctrl_s, meas, tick, ctrl_ref[tick], i_cmd, motor_cmd)
        c0 = i_cmd[tick, 0]
        c1 = i_cmd[tick, 1]
        w = motor_cmd[tick]
        for sub in range(m):
            step = tick * m + sub
            total = _plant_step(gp, gs, cp, cs, c0, c1, w, t_ext[step], q_imp[step * imposed],
                                v_imp[step * imposed], preisach, bouc_wen, n_clutch, mode)
            if step == next_log:
                _log_row(gs, cs, n_clutch, c0, c1, t_ext[step], total, log, row)
                next_log += log_every
                row += 1


# --- compiled controller: antagonistic joint velocity tracking (paper C experiments) ---------------
# parameters ctrl_p[*]
CV_KP, CV_KI, CV_TAU_VEL, CV_DT, CV_TORQUE_PER_A, CV_BIAS_A, CV_DEADBAND_NM, CV_I_MAX, CV_KD_FF = range(9)
CV_MOTOR_SPEED, CV_INT_LIMIT = 9, 10
N_CV = 11
# state ctrl_s[*]
CVS_Q_PREV, CVS_VEL, CVS_INT, CVS_STARTED = range(4)
N_CVS = 4


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def antagonistic_velocity_tick(p, s, meas, tick, v_ref, i_cmd, motor_cmd):
    """PI on the encoder velocity -> signed torque -> antagonistic allocation (bias + deadband).

    Velocity: backward difference of the 17-bit encoder through a first-order filter. The positive
    torque goes to clutch 0 (CCW input), the negative to clutch 1 (CW input); the idle clutch keeps a
    bias current. The motor runs at the speed the safety layer allows (held in p[CV_MOTOR_SPEED]).
    """
    dt = p[CV_DT]
    q = meas[tick, M_Q]
    if s[CVS_STARTED] == 0.0:
        s[CVS_Q_PREV] = q
        s[CVS_STARTED] = 1.0
    raw = (q - s[CVS_Q_PREV]) / dt
    s[CVS_Q_PREV] = q
    a = dt / (p[CV_TAU_VEL] + dt)
    s[CVS_VEL] += a * (raw - s[CVS_VEL])
    err = v_ref - s[CVS_VEL]
    s[CVS_INT] += p[CV_KI] * err * dt
    lim = p[CV_INT_LIMIT]
    s[CVS_INT] = min(max(s[CVS_INT], -lim), lim)
    torque = p[CV_KP] * err + s[CVS_INT] + p[CV_KD_FF] * v_ref
    i_pos, i_neg = allocate_antagonistic(torque, p[CV_TORQUE_PER_A], p[CV_BIAS_A], p[CV_DEADBAND_NM], p[CV_I_MAX])
    i_cmd[tick, 0] = i_pos
    i_cmd[tick, 1] = i_neg
    motor_cmd[tick] = p[CV_MOTOR_SPEED]


# --- compiled controller: torque PI on the torque sensor (locked bench) ---------------------------
# parameters ctrl_p[*]
CT_KP, CT_KI, CT_DT, CT_FF_A_PER_NM, CT_I_MIN, CT_I_MAX, CT_INT_LIMIT, CT_MOTOR_SPEED = range(8)
N_CT = 8
# state ctrl_s[*]
CTS_INT = 0
N_CTS = 1


@njit(cache=True, fastmath=True, error_model="numpy", inline="always")
def torque_pi_tick(p, s, meas, tick, t_ref, i_cmd, motor_cmd):
    """Clutch 0 current from the torque sensor: i = k_ff T_ref + Kp e + Ki int e dt, e = T_ref - T_meas.

    The integral is clamped to +-p[CT_INT_LIMIT] A (anti-windup) and the current to [i_min, i_max].
    """
    err = t_ref - meas[tick, M_TORQUE]
    lim = p[CT_INT_LIMIT]
    s[CTS_INT] = min(max(s[CTS_INT] + p[CT_KI] * err * p[CT_DT], -lim), lim)
    i = p[CT_FF_A_PER_NM] * t_ref + p[CT_KP] * err + s[CTS_INT]
    i_cmd[tick, 0] = min(max(i, p[CT_I_MIN]), p[CT_I_MAX])
    i_cmd[tick, 1] = 0.0
    motor_cmd[tick] = p[CT_MOTOR_SPEED]


# --- thermal tracking inside the kernel ----------------------------------------------------------
# The thermal update of `sim.thermal_tracking`, compiled, so that `kernels.run_ticks_thermal` runs it
# inside the kernel instead of returning to Python every 0.1 s.
#
# It is the arithmetic of `ThermalTracker.update` written out in scalar form, operation for operation:
# the RMS current and the mean slip heat T_c * (q_in,k - q') of the interval (paper C eq. 2) as numpy's
# `mean` forms them (its pairwise summation, `pairwise_sum`), one linearly implicit Euler step of the
# three-node network C dT/dt = heat in - heat out (paper B eq. 6-7, `mract.physics.thermal.step`, the
# 3x3 system solved by Gaussian elimination with partial pivoting), then R(t_0), the coil's decay
# factor exp(-dt R / L), the fluid's yield derating and viscosity at t_m put back into the plant
# (`ThermalTracker._apply`). Compiled without fastmath, so the compiler may not reorder it. The
# Python tracker stays the reference (`simulate(..., thermal_kernel=False)`). The only step that
# could round differently is the 3x3 solve (LAPACK's dgesv against the elimination here); on the
# free joint with every model on the two paths give the same logs, measurements and temperatures bit
# for bit (tests/sim/test_thermal_kernel.py).

# thermal parameters thp[TP_*]: the network (ThermalNetwork's fields), the plant constants _apply uses,
# and the update schedule
(TP_G1, TP_G2, TP_G3, TP_AREA_M, TP_AREA_C, TP_H, TP_EPS, TP_AMB, TP_C_COIL, TP_C_MANTLE, TP_C_CAP,
 TP_R20, TP_ALPHA) = range(13)
(TP_DT, TP_L, TP_KGEOM, TP_ETA_REF, TP_ETA_T, TP_ETA_K, TP_YIELD_T, TP_YIELD_K, TP_FACES, TP_R4, TP_TWO_GAP) = \
    range(13, 24)
TP_UPDATE_TICKS, TP_STEPS_PER_TICK, TP_LOG_EVERY, TP_LAST_TICK, TP_SLIP_FROM_LOG, TP_NCLUTCH = range(24, 30)
N_TP = 30
# thermal state ths[TS_*]: per clutch k the temperatures at 3k .. 3k+2 (coil, fluid, cap), then
TS_ROW = 6  # rows written to th_rows so far
TS_SLIP = 7  # slip heat of clutch k at TS_SLIP + k
N_TS = 9
# log columns the slip heat reads (sim.layout.log_columns)
LOG_QD, LOG_QIN = 2, 3
LOG_TC = (6 + 6, 6 + 8 + 6)  # c0_t_c_Nm, c1_t_c_Nm


@njit(cache=True, error_model="numpy", _nrt=False)
def _block_sum(a, lo, n):
    """numpy's pairwise_sum on a block of n <= 128: eight running sums, then the rest in order."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0 = a[lo]
    r1 = a[lo + 1]
    r2 = a[lo + 2]
    r3 = a[lo + 3]
    r4 = a[lo + 4]
    r5 = a[lo + 5]
    r6 = a[lo + 6]
    r7 = a[lo + 7]
    i = 8
    top = n - n % 8
    while i < top:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True, error_model="numpy", _nrt=False)
def pairwise_sum(a, n, stack):
    """sum(a[:n]) added in numpy's order (its add.reduce's `pairwise_sum`: blocks of up to 128, longer
    runs cut in halves at a multiple of 8), so that sum / n is bit for bit what np.mean returns.
    Without recursion (a cached numba function that recurses crashed on loading): `stack` (STACK, 4)
    holds the frames: start, length, phase (0 new, 1 left half running, 2 right half running) and the
    left half's sum."""
    depth = 0
    stack[0, 0] = 0.0
    stack[0, 1] = n
    stack[0, 2] = 0.0
    ret = 0.0
    while depth >= 0:
        lo = int(stack[depth, 0])
        cnt = int(stack[depth, 1])
        if cnt <= 128:
            ret = _block_sum(a, lo, cnt)
            depth -= 1
            continue
        half = cnt // 2
        half -= half % 8
        phase = stack[depth, 2]
        if phase == 0.0:
            stack[depth, 2] = 1.0
            start, length = lo, half
        elif phase == 1.0:
            stack[depth, 3] = ret
            stack[depth, 2] = 2.0
            start, length = lo + half, cnt - half
        else:
            ret = stack[depth, 3] + ret
            depth -= 1
            continue
        depth += 1
        stack[depth, 0] = start
        stack[depth, 1] = length
        stack[depth, 2] = 0.0
    return ret


STACK = 64  # frames: halving from 2**63 samples down to 128 takes 56


@njit(cache=True, error_model="numpy", _nrt=False)
def network_step(thp, ths, k, current, dt_s, slip_w, a):
    """`mract.physics.thermal.step` for clutch k's temperatures ths[3k:3k+3] (in place); `a` is a 3x4
    scratch for the augmented system diag(C / dt) - J | f."""
    t0 = ths[3 * k]
    tm = ths[3 * k + 1]
    tc = ths[3 * k + 2]
    g1 = thp[TP_G1]
    g2 = thp[TP_G2]
    g3 = thp[TP_G3]
    i2 = math.pow(current, 2.0)
    p = i2 * (thp[TP_R20] * (1.0 + thp[TP_ALPHA] * (t0 - 20.0)))
    dp = i2 * thp[TP_R20] * thp[TP_ALPHA]
    # surface losses, paper B eq. 7: convection + radiation, and their derivatives
    h = thp[TP_H]
    eps = thp[TP_EPS]
    amb = thp[TP_AMB]
    ta4 = math.pow(amb + KELVIN, 4.0)
    am = thp[TP_AREA_M]
    t = tm + KELVIN
    qm = h * am * (tm - amb) + eps * SIGMA * am * (math.pow(t, 4.0) - ta4)
    dqm = h * am + 4.0 * eps * SIGMA * am * math.pow(t, 3.0)
    ac = thp[TP_AREA_C]
    t = tc + KELVIN
    qc = h * ac * (tc - amb) + eps * SIGMA * ac * (math.pow(t, 4.0) - ta4)
    dqc = h * ac + 4.0 * eps * SIGMA * ac * math.pow(t, 3.0)
    # net heat into each node (eq. 6, slip heat at the fluid node) and its Jacobian
    f0 = p - g1 * (t0 - tm) - g2 * (t0 - tc)
    f1 = g1 * (t0 - tm) + g3 * (tc - tm) - qm + slip_w
    f2 = g2 * (t0 - tc) - g3 * (tc - tm) - qc
    a[0, 0] = thp[TP_C_COIL] / dt_s - (dp - g1 - g2)
    a[0, 1] = 0.0 - g1
    a[0, 2] = 0.0 - g2
    a[1, 0] = 0.0 - g1
    a[1, 1] = thp[TP_C_MANTLE] / dt_s - (-g1 - g3 - dqm)
    a[1, 2] = 0.0 - g3
    a[2, 0] = 0.0 - g2
    a[2, 1] = 0.0 - g3
    a[2, 2] = thp[TP_C_CAP] / dt_s - (-g2 - g3 - dqc)
    a[0, 3] = f0
    a[1, 3] = f1
    a[2, 3] = f2
    # Gaussian elimination with partial pivoting (the first largest |pivot|, as LAPACK's getf2)
    for j in range(3):
        piv = j
        for i in range(j + 1, 3):
            if abs(a[i, j]) > abs(a[piv, j]):
                piv = i
        if piv != j:
            for c in range(4):
                tmp = a[j, c]
                a[j, c] = a[piv, c]
                a[piv, c] = tmp
        for i in range(j + 1, 3):
            lij = a[i, j] / a[j, j]
            for c in range(j + 1, 4):
                a[i, c] -= lij * a[j, c]
    x2 = a[2, 3] / a[2, 2]
    x1 = (a[1, 3] - a[1, 2] * x2) / a[1, 1]
    x0 = (a[0, 3] - a[0, 1] * x1 - a[0, 2] * x2) / a[0, 0]
    ths[3 * k] = t0 + x0
    ths[3 * k + 1] = tm + x1
    ths[3 * k + 2] = tc + x2


@njit(cache=True, error_model="numpy", _nrt=False)
def apply_temperatures(thp, ths, cp, th_rows, t):
    """`ThermalTracker._apply`: R, the coil decay, the derated yield and the viscous coefficient at the
    new temperatures into cp, and a row (t, then per clutch coil, fluid, cap temperature and slip heat)."""
    row = int(ths[TS_ROW])
    th_rows[row, 0] = t
    for k in range(int(thp[TP_NCLUTCH])):
        coil_c = ths[3 * k]
        fluid_c = ths[3 * k + 1]
        r = thp[TP_R20] * (1.0 + thp[TP_ALPHA] * (coil_c - 20.0))
        eta = thp[TP_ETA_REF] * math.exp(-thp[TP_ETA_K] * (fluid_c - thp[TP_ETA_T]))
        derate = max(0.0, 1.0 - thp[TP_YIELD_K] * (fluid_c - thp[TP_YIELD_T]))
        cp[k, CP_INV_R] = 1.0 / r
        cp[k, CP_DECAY_COIL] = math.exp(-thp[TP_DT] * r / thp[TP_L])
        cp[k, CP_KYIELD] = thp[TP_KGEOM] * derate
        cp[k, CP_KB] = math.pi * eta * thp[TP_FACES] * thp[TP_R4] / thp[TP_TWO_GAP]
        th_rows[row, 1 + 4 * k] = coil_c
        th_rows[row, 2 + 4 * k] = fluid_c
        th_rows[row, 3 + 4 * k] = ths[3 * k + 2]
        th_rows[row, 4 + 4 * k] = ths[TS_SLIP + k]
    ths[TS_ROW] = row + 1


@njit(cache=True, error_model="numpy", _nrt=False)
def thermal_update(thp, ths, th_buf, th_a, th_rows, cp, meas, log, tick_end, n):
    """`ThermalTracker.update` after tick tick_end - 1, over the n ticks just run. th_a: scratch of
    (STACK, 4), its first 3 rows the linear system's, the whole of it pairwise_sum's frames."""
    th_stack = th_a
    dt = thp[TP_DT]
    m = thp[TP_STEPS_PER_TICK]
    n_clutch = int(thp[TP_NCLUTCH])
    t_end = tick_end * dt * m
    span = n * dt * m
    # slip heat: the mean T_c * slip over the log rows of the interval (slip_power)
    if thp[TP_SLIP_FROM_LOG] != 0.0:
        le = int(thp[TP_LOG_EVERY])
        s1 = int(np.rint(t_end / dt))
        s0 = s1 - int(np.rint(span / dt))
        r0 = -(-s0 // le)
        r1 = -(-s1 // le)
        if r1 <= r0:
            r0 = (s1 - 1) // le
            r1 = r0 + 1
        r1 = min(r1, log.shape[0])
        cnt = max(r1 - r0, 0)
        for k in range(n_clutch):
            d = cp[k, CP_DIR]
            col = LOG_TC[k]
            for i in range(cnt):
                th_buf[i] = log[r0 + i, col] * (d * log[r0 + i, LOG_QIN] - log[r0 + i, LOG_QD])
            ths[TS_SLIP + k] = pairwise_sum(th_buf, cnt, th_stack) / cnt
    else:
        for k in range(n_clutch):
            ths[TS_SLIP + k] = 0.0
    for k in range(n_clutch):
        for i in range(n):
            x = meas[tick_end - n + i, M_I0 + k]
            th_buf[i] = x * x
        i_rms = math.sqrt(pairwise_sum(th_buf, n, th_stack) / n)
        network_step(thp, ths, k, i_rms, span, ths[TS_SLIP + k], th_a)
    apply_temperatures(thp, ths, cp, th_rows, t_end)
