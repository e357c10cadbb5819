"""Paper C's firmware chain in floating point: the float twin of `fx.oracle.PaperCFx`.

Per 1 kHz tick, as the STM32F407 firmware of paper C runs it:

1. joint velocity from the 17-bit encoder: backward difference through a first-order filter;
2. PI on the velocity error with a clamped integrator plus damping feedforward -> signed torque
   (the compiled `antagonistic_velocity` controller, control.controllers / sim.kernels);
3. antagonistic allocation (paper C eq. 3, `sim.allocation.allocate_antagonistic`): the clutch in the
   torque's direction carries bias + (|T| - deadband)/k_T, clipped at the current limit, the other
   the bias;
4. per clutch, the coil current loop a DRV8874 H-bridge needs: v = R i_ref + L di_ref/dt
   (feedforward from the coil's R and L) + PI(i_ref - i_meas), clamped to the supply with
   conditional integration; duty = v / V_supply;
5. the motor speed command clipped at paper C eq. 15, q_mot <= sqrt(2 lambda_max / (J beta^2));
6. the kinetic energy E_k = J q'^2 / 2 (eq. 11) against lambda_max, for the firmware's over-speed
   reaction.

`PaperCFloat.row` returns the same outputs as the integer chain, in SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mract.errors import InputError
from mract.sim.allocation import allocate_antagonistic


@dataclass
class PaperCGains:
    dt: float
    enc_bits: int
    tau_vel_s: float
    kp: float  # N m per rad/s
    ki: float  # N m per rad
    kff: float  # N m per rad/s of reference
    int_lim_Nm: float
    torque_per_a: float
    bias_a: float
    deadband_nm: float
    i_max_a: float
    r_ohm: float
    l_h: float
    current_bw_hz: float
    v_supply: float
    motor_max_rad_s: float
    inertia: float
    lambda_max_j: float

    def __post_init__(self):
        for name in ("dt", "tau_vel_s", "torque_per_a", "i_max_a", "v_supply", "lambda_max_j"):
            if not getattr(self, name) > 0:
                raise InputError(f"paper-c.{name}", getattr(self, name), "> 0")

    @property
    def ckp(self) -> float:  # current loop PI with pole-zero cancellation: Kp = w L, Ki = w R
        return 2.0 * math.pi * self.current_bw_hz * self.l_h

    @property
    def cki(self) -> float:
        return 2.0 * math.pi * self.current_bw_hz * self.r_ohm


def gains_from_velocity(ctrl, *, act, lambda_max_j: float, current_bw_hz: float = 100.0) -> PaperCGains:
    """The paper-C chain around a compiled `antagonistic_velocity` controller (its gains) and the
    datasheet values of the rig: coil R and L, H-bridge supply, encoder bits, J and beta for eq. 15."""
    from mract.physics.mechanics import motor_speed_limit
    from mract.sim import kernels as K

    p = ctrl.params
    rpm = 2.0 * math.pi / 60.0
    motor_max = min(motor_speed_limit(lambda_max_j, act.mechanics.inertia_kg_m2, act.motor.beta),
                    act.motor.speed_limit_rpm * rpm)
    return PaperCGains(dt=float(p[K.CV_DT]), enc_bits=int(act.sensors.encoder_bits), tau_vel_s=float(p[K.CV_TAU_VEL]),
                       kp=float(p[K.CV_KP]), ki=float(p[K.CV_KI]), kff=float(p[K.CV_KD_FF]),
                       int_lim_Nm=float(p[K.CV_INT_LIMIT]), torque_per_a=float(p[K.CV_TORQUE_PER_A]),
                       bias_a=float(p[K.CV_BIAS_A]), deadband_nm=float(p[K.CV_DEADBAND_NM]),
                       i_max_a=float(p[K.CV_I_MAX]), r_ohm=act.coil.resistance_ohm, l_h=act.coil.inductance_H,
                       current_bw_hz=current_bw_hz, v_supply=act.coil.supply_voltage_V,
                       motor_max_rad_s=motor_max, inertia=act.mechanics.inertia_kg_m2, lambda_max_j=lambda_max_j)


class PaperCFloat:
    """The chain of the module docstring in floats; `row(q_rad, v_ref, i0, i1, motor_req)`."""

    def __init__(self, g: PaperCGains):
        self.g = g
        self.reset()

    def reset(self):
        self.q_prev = None
        self.vel = 0.0
        self.integ = 0.0
        self.ci = [0.0, 0.0]
        self.i_prev = [0.0, 0.0]

    def _coil(self, k, i_ref, i_meas):
        g = self.g
        e = i_ref - i_meas
        di = i_ref - self.i_prev[k]
        self.i_prev[k] = i_ref
        ci = self.ci[k] + g.cki * g.dt * e
        v = g.r_ohm * i_ref + g.l_h * di / g.dt + g.ckp * e + ci
        if v > g.v_supply:
            if e < 0:
                self.ci[k] = ci
            v = g.v_supply
        elif v < -g.v_supply:
            if e > 0:
                self.ci[k] = ci
            v = -g.v_supply
        else:
            self.ci[k] = ci
        self.ci[k] = min(max(self.ci[k], -g.v_supply), g.v_supply)
        return v / g.v_supply

    def row(self, q_rad, v_ref, i0_meas, i1_meas, motor_req):
        g = self.g
        if self.q_prev is None:
            self.q_prev = q_rad
        raw = (q_rad - self.q_prev) / g.dt
        self.q_prev = q_rad
        self.vel += g.dt / (g.tau_vel_s + g.dt) * (raw - self.vel)
        e = v_ref - self.vel
        self.integ = min(max(self.integ + g.ki * e * g.dt, -g.int_lim_Nm), g.int_lim_Nm)
        torque = g.kp * e + self.integ + g.kff * v_ref
        i0, i1 = allocate_antagonistic(torque, g.torque_per_a, g.bias_a, g.deadband_nm, g.i_max_a)
        d0 = self._coil(0, i0, i0_meas)
        d1 = self._coil(1, i1, i1_meas)
        motor = min(max(motor_req, -g.motor_max_rad_s), g.motor_max_rad_s)
        e_k = 0.5 * g.inertia * self.vel ** 2
        return self.vel, torque, i0, i1, d0, d1, motor, e_k, e_k > g.lambda_max_j
