"""Discrete PID with a filtered derivative, output limits and anti-windup (conditional integration).

At a fixed sample time dt, with e = r - y (Astrom and Hagglund, *Advanced PID Control*, ch. 3):

    P_k = Kp e_k
    I_k = I_{k-1} + Ki dt e_k                 (frozen while the output is saturated and e pushes
                                               further into the limit: conditional integration)
    D_k = Tf/(Tf + dt) D_{k-1} - Kd/(Tf + dt) (y_k - y_{k-1})   (backward Euler of Kd s/(Tf s + 1),
                                               on the measurement, so a reference step kicks nothing)
    u_k = clip(u_ff + P_k + I_k + D_k, u_min, u_max)

The integrator is also clamped to the output range, so it never holds more than the limit. Plain
Python floats: a controller tick costs a few microseconds.
"""

from __future__ import annotations

import math

from mract.errors import InputError


class PID:
    """Discrete PID, see the module docstring; `step(r, y, u_ff=0)` returns the limited output."""

    def __init__(self, kp: float, ki: float, kd: float, dt: float, *, tf: float | None = None,
                 u_min: float = -math.inf, u_max: float = math.inf):
        for name, v in (("kp", kp), ("ki", ki), ("kd", kd)):
            if not (math.isfinite(v) and v >= 0.0):
                raise InputError(f"pid.{name}", v, "a finite number >= 0")
        if not (dt > 0 and math.isfinite(dt)):
            raise InputError("pid.dt", dt, "a sample time > 0 s")
        if not u_max > u_min:
            raise InputError("pid.u_max", u_max, f"> u_min = {u_min:g}")
        self.kp, self.ki, self.kd, self.dt = float(kp), float(ki), float(kd), float(dt)
        self.tf = 10.0 * dt if tf is None else float(tf)
        if self.tf < 0:
            raise InputError("pid.tf", tf, "a derivative filter time >= 0 s")
        self.u_min, self.u_max = float(u_min), float(u_max)
        self._a = self.tf / (self.tf + self.dt)
        self._b = self.kd / (self.tf + self.dt)
        self.reset()

    def reset(self, integral: float = 0.0) -> None:
        self.integral = float(integral)
        self.d = 0.0
        self.y_prev = None
        self.saturated = False

    def step(self, r: float, y: float, u_ff: float = 0.0) -> float:
        e = r - y
        if self.y_prev is None:
            self.y_prev = y
        self.d = self._a * self.d - self._b * (y - self.y_prev)
        self.y_prev = y
        p = self.kp * e
        integral = self.integral + self.ki * self.dt * e
        u = u_ff + p + integral + self.d
        lo, hi = self.u_min, self.u_max
        if u > hi:
            self.saturated = True
            if e < 0.0:  # the error pulls back out of the limit: let the integrator follow
                self.integral = integral
            u = hi
        elif u < lo:
            self.saturated = True
            if e > 0.0:
                self.integral = integral
            u = lo
        else:
            self.saturated = False
            self.integral = integral
        # the integrator alone never exceeds the output range
        if self.integral > hi - u_ff:
            self.integral = hi - u_ff
        elif self.integral < lo - u_ff:
            self.integral = lo - u_ff
        return u
