"""The closed-loop frequency response each torque controller would have on the *identified linear*
bench: what `bode` would measure if the coil never met its rail nor the amplifier its rating.

Plant, linearised at a torque T0 from the bench models only (`BenchModels`, all identified from the
sensors; mract.control.tuning's loop model):

    current command -> Hall reading   P_H(s) = g A(s) E(s) H(s) Z(s)          (tuning.LoopModel.plant)
    current command -> torque sensor  P_T(s) = k A(s) E(s) S(s) Z(s),  S = 1/(tau_s s + 1)

with g = dV_hall/dx and k = dT/dx the identified maps' slopes at T0, A the current loop's lag,
E = (1 - f)/(tau_e s + 1) + f/(tau_c s + 1) the eddy lag and creep, H the Hall sensor's lag,
tau_s = max(tau_T - tau_e, 0) the part of the identified current -> torque-sensor lag tau_T that the
field's lag does not explain (fluid and sensor), Z the zero-order hold. The controllers are the
discrete arithmetic of `mract.control.pid.PID` and `mract.control.torque` without their limits, at
z = e^(jwT):

    PI:  C(z) = Kp + Ki T z/(z - 1);   derivative on the measurement  D(z) = Kd/(Tf + T) (1 - z^-1)/(1 - a z^-1)
    sensor-pid          u = C r - (C + D) y_T,                     y_T = P_T u
    hall-pid            the same with y = ARX(z) s_h P_H u          (s_h = dT^/dV of the static Hall estimate)
    model-reference-ff  the same with y = z^-1 M(z) u               (M the current-driven model, exact ZOH)
    mract               u = (i_ff + C F H_d r_V) / (1 + f z^-1 X_c/(1 - f) + C F P_H),  r_V = r / (dT/dV)
                        i_ff = (1 + tau_e D_d(z)) r_V / (g (1 - f))

and the response is T/r = P_T u / r. It is linear, so it does not depend on the amplitude: the gap
between it and the measured response is what the rail, the rated current and the hysteresis do.
"""

from __future__ import annotations

import math

import numpy as np

from mract.control.tuning import loop_model


def _first_order_z(z, decay: float):
    """(1 - d) / (1 - d z^-1): x_k = u_k + (x_{k-1} - u_k) d."""
    return (1.0 - decay) / (1.0 - decay / z)


def _pid_parts(pid, z):
    """(C(z), D(z)) of a `PID`: C on the error, D the derivative on the measurement."""
    c = pid.kp + pid.ki * pid.dt * z / (z - 1.0)
    a = pid.tf / (pid.tf + pid.dt)
    d = pid.kd / (pid.tf + pid.dt) * (1.0 - 1.0 / z) / (1.0 - a / z)
    return c, d


def _slope(fn, x: float, h: float) -> float:
    return (float(fn(x + h)) - float(fn(x - h))) / (2.0 * h)


def closed_loop(ctrl, models, torque_Nm: float, w: np.ndarray) -> np.ndarray:
    """T/r at the angular frequencies w (rad/s) for the controller object `ctrl` (from
    `mract.control.torque.make_controller`) on the identified linear bench at torque_Nm."""
    dt = models.dt
    z = np.exp(1j * w * dt)
    s = 1j * w
    x0 = models.torque_of_current.inverse(torque_Nm)
    k = max(models.torque_of_current.slope(x0), 1e-12)
    zoh = (1.0 - np.exp(-s * dt)) / (s * dt)
    e = (1.0 - models.creep_fraction) / (models.eddy_lag_s * s + 1.0)
    if models.creep_fraction > 0 and models.creep_tau_s > 0:
        e = e + models.creep_fraction / (models.creep_tau_s * s + 1.0)
    tau_s = max(models.torque_lag_s - models.eddy_lag_s, 0.0)
    p_t = k * e * zoh / ((models.current_lag_s * s + 1.0) * (tau_s * s + 1.0))
    name = getattr(ctrl, "name", "")
    if name in ("sensor-pid", "hall-pid", "model-reference-ff"):
        c, d = _pid_parts(ctrl.pid, z)
        if name == "sensor-pid":
            fb = p_t
        elif name == "hall-pid":
            arx = models.arx
            num = sum(b * z ** (-(arx.nk + j)) for j, b in enumerate(arx.b))
            den = 1.0 + sum(a * z ** (-(j + 1)) for j, a in enumerate(arx.a))
            v_op = models.hall_of_current_up(x0) if models.hall_of_current_up is not None else models.hall_v0_V
            s_h = _slope(models.static_hall, float(v_op), 1e-4)
            fb = num / den * s_h * loop_model(models, torque_Nm).plant(w)
        else:
            m = ctrl.model
            mz = (1.0 - m.f) * _first_order_z(z, m.decay)
            if m.f > 0:
                mz = mz + m.f * _first_order_z(z, m.decay_c)
            fb = mz * k / z
        u = c / (1.0 + (c + d) * fb)
        return p_t * u
    if name == "mract":
        loop = loop_model(models, torque_Nm)
        p_h = loop.plant(w)
        g = loop.gain_V_per_A
        v_op = models.torque_of_hall.inverse(torque_Nm)
        kv = max(_slope(models.torque_of_hall, float(v_op), 1e-4), 1e-12)
        gains = ctrl.gains
        c = gains.kp_A_per_V + gains.kp_A_per_V / gains.ti_s * dt * z / (z - 1.0)
        f_z = _first_order_z(z, ctrl.a_f)
        h_d = _first_order_z(z, ctrl.a_h)
        a_d = ctrl.tau_d / (ctrl.tau_d + dt)
        d_d = (1.0 - a_d) * (1.0 - 1.0 / z) / dt / (1.0 - a_d / z)
        f = ctrl.f
        i_ff = (1.0 + ctrl.tau_e * d_d) / (g * (1.0 - f))
        creep = f / (1.0 - f) * _first_order_z(z, ctrl.decay_c) / z if f > 0 else 0.0
        u = (i_ff + c * f_z * h_d) / (1.0 + creep + c * f_z * p_h) / kv
        return p_t * u
    raise ValueError(f"no linear model for controller {name!r}")


def model_bandwidth_hz(ctrl, models, torque_Nm: float, f_lo_hz: float, f_max_hz: float) -> float:
    """-3 dB frequency of |T/r| normalised to f_lo_hz, on a log grid from f_lo_hz to f_max_hz; inf if
    the model stays above -3 dB up to f_max_hz."""
    f = np.logspace(math.log10(f_lo_hz), math.log10(f_max_hz), 600)
    g = np.abs(closed_loop(ctrl, models, torque_Nm, 2 * math.pi * f))
    return bandwidth_hz(f, 20.0 * np.log10(g / g[0]))


def bandwidth_hz(freqs, gain_db, level_db: float = -3.0) -> float:
    """First crossing of level_db, interpolated linearly in (log f, dB); inf if never crossed."""
    f = np.asarray(freqs, float)
    g = np.asarray(gain_db, float)
    below = np.nonzero(g < level_db)[0]
    if below.size == 0:
        return math.inf
    k = int(below[0])
    if k == 0:
        return float(f[0])
    x0, x1 = math.log10(f[k - 1]), math.log10(f[k])
    return float(10 ** (x0 + (level_db - g[k - 1]) * (x1 - x0) / (g[k] - g[k - 1])))
