"""Readable reference of the plant step, built from `mract.physics` only.

Slow (pure Python) and written for reading: it is the oracle the compiled kernel is tested against
(`tests/sim/test_kernel_vs_reference.py`), step for step, on every mode of the plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mract.config import Actuator
from mract.physics import clutch as law
from mract.physics import fluid, mechanics, sensors
from mract.physics.coil import CurrentAmplifier, coil_step
from mract.physics.hysteresis import bouc_wen_step, preisach_grid, preisach_step
from mract.sim import kernels as K
from mract.sim.allocation import allocate_antagonistic
from mract.sim.layout import M_HALL0, M_I0, M_Q, M_QD_TRUE, M_TORQUE, MEAS_NAMES
from mract.sim.plant import viscous_coefficient, yield_coefficient


@dataclass
class ClutchChannel:
    """One clutch: its amplifier/coil/field/fluid chain and its slip state."""

    act: Actuator
    direction: float  # +1: input turns with +beta q_mot (CCW clutch), -1: the CW clutch
    amp: CurrentAmplifier = None
    i: float = 0.0
    v_coil: float = 0.0
    z: float = 0.0
    i_prev: float = 0.0
    b: float = 0.0
    b_fast: float = 0.0
    b_slow: float = 0.0
    b_hall: float = 0.0
    tau: float = 0.0
    t_m: float = 0.0
    mode: int = 0
    torque: float = 0.0
    gap: float = 0.0
    relays: np.ndarray = field(default=None)

    def __post_init__(self):
        c = self.act.coil
        self.amp = CurrentAmplifier(c.resistance_ohm, c.inductance_H, c.supply_voltage_V, c.current_limit_A,
                                    c.amplifier_bandwidth_Hz)
        self.k_yield = yield_coefficient(self.act)
        self.k_b = viscous_coefficient(self.act)
        self.tau = float(fluid.yield_stress(0.0, self.act.fluid.model, self.act.fluid.linear_c_Pa_per_T))
        self.t_m = self.k_yield * self.tau + self.act.clutch.drag_torque_Nm
        f = self.act.field
        if f.hysteresis == "preisach":
            self.grid = preisach_grid(f.preisach_span_A, f.preisach_cells, f.preisach_width_A)
            self.relays = np.where(np.arange(self.grid[0].size) % 2 == 0, 1.0, -1.0)

    def slip_yield(self, mode: int) -> float:
        """mode * T_m while slipping; braking (slip against the input's direction) transmits
        clutch.braking_torque_fraction of T_m (1 = the Bingham law)."""
        braking = mode * self.direction < 0
        return mode * self.t_m * (self.act.clutch.braking_torque_fraction if braking else 1.0)

    def field_step(self, i_cmd: float, dt: float) -> None:
        f, fl, c = self.act.field, self.act.fluid, self.act.coil
        self.v_coil = self.amp.voltage(i_cmd, self.i, dt)
        self.i = coil_step(self.i, self.v_coil, c.resistance_ohm, c.inductance_H, dt)
        if f.hysteresis == "bouc-wen":
            self.z = bouc_wen_step(self.z, self.i - self.i_prev, f.bw_A, f.bw_beta, f.bw_gamma, f.bw_n)
            i_eff = self.i - (1.0 - f.hysteresis_alpha) * self.z
        elif f.hysteresis == "preisach":
            ups, downs, w = self.grid
            p = preisach_step(self.relays, self.i, ups, downs, w, f.preisach_span_A)
            i_eff = f.hysteresis_alpha * self.i + (1.0 - f.hysteresis_alpha) * p
        else:
            i_eff = self.i
        self.i_prev = self.i
        b_static = f.saturation_T * math.tanh(f.gain_T_per_A * i_eff / f.saturation_T)
        self.b_fast = fluid.first_order_step(self.b_fast, b_static, f.eddy_time_constant_s, dt)
        if f.creep_fraction > 0 and f.creep_time_constant_s > 0:
            # magnetic after-effect: part of the field reaches the static map only over seconds
            self.b_slow = fluid.first_order_step(self.b_slow, b_static, f.creep_time_constant_s, dt)
            self.b = (1.0 - f.creep_fraction) * self.b_fast + f.creep_fraction * self.b_slow
        else:
            self.b = self.b_fast
        self.b_hall = sensors.hall_field_filter(self.b_hall, self.b, self.act.sensors.hall_bandwidth_Hz, dt)
        tau_target = float(fluid.yield_stress(self.b, fl.model, fl.linear_c_Pa_per_T))
        self.tau = fluid.first_order_step(self.tau, tau_target, fl.response_time_s, dt)
        self.t_m = self.k_yield * self.tau + self.act.clutch.drag_torque_Nm


class ReferencePlant:
    """The plant of `mract.sim.kernels.plant_step`, one readable step at a time."""

    def __init__(self, act: Actuator, q: float = 0.0, qd: float = 0.0, motor_speed: float = 0.0):
        self.act = act
        self.dt = 1.0 / act.sim.plant_rate_Hz
        self.channels = [ClutchChannel(act, +1.0), ClutchChannel(act, -1.0)][: act.clutch.count]
        self.q, self.qd = q, qd
        self.qd_in = act.motor.beta * motor_speed
        self.t = 0.0
        self.torque_sensor = 0.0
        for ch in self.channels:
            ch.mode = int(np.sign(self.input_speed(ch) - qd))

    def measure(self, noise_row) -> np.ndarray:
        """What the DAQ records at a controller tick, in `MEAS_NAMES` order; noise_row: (Hall 0, Hall 1, torque)."""
        s = self.act.sensors
        meas = np.zeros(len(MEAS_NAMES))
        meas[M_Q] = sensors.encoder_reading(self.q, s.encoder_bits)
        meas[M_QD_TRUE] = self.qd
        for k, ch in enumerate(self.channels):
            if s.hall_gain_V_per_T > 0.0:
                meas[M_HALL0 + k] = sensors.hall_reading(ch.b_hall, s.hall_gain_V_per_T, s.hall_offset_V,
                                                         noise_row[k], s.hall_adc_bits, s.hall_adc_range_V)
            meas[M_I0 + k] = ch.i
        meas[M_TORQUE] = self.torque_sensor + noise_row[2]
        return meas

    def input_speed(self, ch: ClutchChannel) -> float:
        return ch.direction * self.qd_in

    def step(self, i_cmd, motor_speed: float, t_ext: float = 0.0, q_imp: float = 0.0, v_imp: float = 0.0) -> float:
        for ch, cmd in zip(self.channels, i_cmd):
            ch.field_step(cmd, self.dt)
        self.qd_in = self.act.motor.beta * motor_speed
        mode = self.act.mechanics.mode
        if mode == "free":
            self._joint_step(t_ext)
        else:
            if mode == "locked":
                q_imp = v_imp = 0.0
            for ch in self.channels:
                self._imposed_motion_torque(ch, v_imp)
            self.q, self.qd = q_imp, v_imp
        total = sum(ch.torque for ch in self.channels)
        self.torque_sensor = sensors.torque_sensor_filter(self.torque_sensor, total,
                                                          self.act.sensors.torque_bandwidth_Hz, self.dt)
        self.t += self.dt
        return total

    def _imposed_motion_torque(self, ch: ClutchChannel, v: float) -> None:
        slip = self.input_speed(ch) - v
        mode = law.clutch_torque(ch.t_m, ch.k_b, slip, 0.0).mode
        torque = ch.slip_yield(mode) + ch.k_b * slip
        half = 0.5 * self.act.mechanics.backlash_rad
        if half > 0.0:
            pressed = (ch.gap >= half and torque > 0.0) or (ch.gap <= -half and torque < 0.0)
            if not pressed:
                ch.gap = min(max(ch.gap + slip * self.dt, -half), half)
                torque, mode = 0.0, law.STUCK
        ch.torque, ch.mode = torque, mode

    def _joint_step(self, t_ext: float) -> None:
        m = self.act.mechanics
        j, kd = m.inertia_kg_m2, m.damping_Nm_s_per_rad
        g_q = m.gravity_torque_Nm * math.sin(self.q)
        q, v = self.q, self.qd
        for ch in self.channels:
            slip = self.input_speed(ch) - v
            if slip != 0.0:
                ch.mode = law.FORWARD if slip > 0 else law.BACKWARD
        remaining, released = self.dt, []  # clutches that broke loose at this instant
        for _ in range(8):
            slipping = [ch for ch in self.channels if ch.mode != law.STUCK]
            stuck = [ch for ch in self.channels if ch.mode == law.STUCK]
            f = t_ext - g_q + sum(ch.slip_yield(ch.mode) + ch.k_b * self.input_speed(ch) for ch in slipping)
            d = kd + sum(ch.k_b for ch in slipping)
            if stuck:
                demand = d * v - f  # what the stuck clutches must give for q'' = 0
                capacity = sum(ch.t_m for ch in stuck)
                if abs(demand) <= capacity:
                    for ch in stuck:
                        ch.torque = demand * (ch.t_m / capacity if capacity > 0 else 1.0 / len(stuck))
                    q += v * remaining
                    remaining = 0.0
                    break
                for ch in stuck:  # break loose toward the demand (Modelica Stuck -> Forward/Backward)
                    ch.mode = law.FORWARD if demand > 0 else law.BACKWARD
                    released.append(ch)
                continue
            hits = [(mechanics.time_to_reach(v, f, d, j, self.input_speed(ch)), i)
                    for i, ch in enumerate(self.channels) if all(ch is not r for r in released)]
            hits = [(t, i) for t, i in hits if t <= remaining]
            if not hits:
                q, v = mechanics.linear_solution(q, v, f, d, j, remaining)
                remaining = 0.0
                break
            t_hit, i_hit = min(hits)
            q, v = mechanics.linear_solution(q, v, f, d, j, t_hit)
            v = self.input_speed(self.channels[i_hit])
            remaining -= t_hit
            self.channels[i_hit].mode = law.STUCK
            released = []
        if remaining > 0.0:
            q += v * remaining
        self.q, self.qd = q, v
        for ch in self.channels:
            if ch.mode != law.STUCK:
                ch.torque = ch.slip_yield(ch.mode) + ch.k_b * (self.input_speed(ch) - v)


# the plain Python function behind the compiled one (itself when NUMBA_DISABLE_JIT=1)
_allocate = getattr(allocate_antagonistic, "py_func", allocate_antagonistic)


class ReferenceVelocityController:
    """Readable twin of the compiled `kernels.antagonistic_velocity_tick`, on the same parameter array.

    Encoder velocity by backward difference through a first-order filter, PI with a clamped
    integral plus a damping feed-forward, then the antagonistic split of the signed torque.
    """

    def __init__(self, params: np.ndarray):
        self.p = params
        self.q_prev = None
        self.vel = 0.0
        self.integral = 0.0

    def step(self, meas: np.ndarray, v_ref: float) -> tuple[float, float, float]:
        """(i_pos, i_neg, motor speed in rad/s) for this tick's measurements."""
        p = self.p
        dt = p[K.CV_DT]
        q = meas[M_Q]
        if self.q_prev is None:
            self.q_prev = q
        raw = (q - self.q_prev) / dt
        self.q_prev = q
        self.vel += dt / (p[K.CV_TAU_VEL] + dt) * (raw - self.vel)
        err = v_ref - self.vel
        lim = p[K.CV_INT_LIMIT]
        self.integral = min(max(self.integral + p[K.CV_KI] * err * dt, -lim), lim)
        torque = p[K.CV_KP] * err + self.integral + p[K.CV_KD_FF] * v_ref
        i_pos, i_neg = _allocate(torque, p[K.CV_TORQUE_PER_A], p[K.CV_BIAS_A],
                                                     p[K.CV_DEADBAND_NM], p[K.CV_I_MAX])
        return i_pos, i_neg, p[K.CV_MOTOR_SPEED]


class ReferenceTorquePI:
    """Readable twin of the compiled `kernels.torque_pi_tick`, on the same parameter array."""

    def __init__(self, params: np.ndarray):
        self.p = params
        self.integral = 0.0

    def step(self, meas: np.ndarray, t_ref: float) -> tuple[float, float, float]:
        p = self.p
        err = t_ref - meas[M_TORQUE]
        lim = p[K.CT_INT_LIMIT]
        self.integral = min(max(self.integral + p[K.CT_KI] * err * p[K.CT_DT], -lim), lim)
        i = p[K.CT_FF_A_PER_NM] * t_ref + p[K.CT_KP] * err + self.integral
        return min(max(i, p[K.CT_I_MIN]), p[K.CT_I_MAX]), 0.0, p[K.CT_MOTOR_SPEED]
