"""Clutch coil under a current amplifier.

Coil: L di/dt = v - R i (series R-L), integrated exactly over a step with the voltage held.
Amplifier: a PI current loop with pole-zero cancellation, Kp = 2 pi f_c L and Ki = 2 pi f_c R, which
makes the unsaturated closed loop first order with bandwidth f_c; its output is clamped to the supply
voltage and the integrator only runs while unclamped (conditional-integration anti-windup). The
command is clamped to the amplifier's current limit first. The supply limit is what bounds how fast
the current, and so the field, can move: di/dt <= (V - R i) / L.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def coil_step(i: float, v: float, r_ohm: float, l_h: float, dt: float) -> float:
    """Exact R-L step: i(t + dt) = v/R + (i - v/R) exp(-R dt / L)."""
    i_inf = v / r_ohm
    return i_inf + (i - i_inf) * math.exp(-r_ohm * dt / l_h)


@dataclass
class CurrentAmplifier:
    r_ohm: float
    l_h: float
    supply_v: float
    current_limit_a: float
    bandwidth_hz: float
    integral: float = 0.0

    def voltage(self, i_cmd: float, i: float, dt: float) -> float:
        """Voltage applied to the coil for this step; updates the integrator."""
        wc = 2.0 * math.pi * self.bandwidth_hz
        i_ref = min(max(i_cmd, -self.current_limit_a), self.current_limit_a)
        err = i_ref - i
        v = wc * self.l_h * err + self.integral
        if abs(v) > self.supply_v:
            return math.copysign(self.supply_v, v)
        self.integral += wc * self.r_ohm * err * dt
        return v


def time_constant(r_ohm: float, l_h: float) -> float:
    """Electrical time constant L/R of the coil in s; it limits the open-loop field bandwidth."""
    return l_h / r_ohm
