"""Thermal current limit (issue 3 (f)): a first-order coil-temperature model gives the allowed current.

C_th dT/dt = P - (T - T_amb)/R_th with P = I^2 R(T), R(T) = R_20 (1 + alpha (T - 20 C)) (copper,
alpha = 0.00393 /K). The model is advanced exactly over each tick for the held current (the
resistance taken at the tick's start temperature). The allowed current is the largest I that keeps
the coil at or below T_max forever (steady state, I_ss^2 R(T_max) R_th = T_max - T_amb) plus the
transient headroom: the current that brings the coil exactly to T_max at the end of `horizon_s`
from the present temperature. Nominal R_th, C_th and R_20 come from the caller (design data or a
datasheet), never from the plant: this module is independent of the design subsystem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mract.errors import InputError

ALPHA_CU_PER_K = 0.00393


@dataclass
class ThermalCurrentLimit:
    """Coil temperature estimate and the current it allows; `limit(i)` clips a command to it."""

    r_th_K_per_W: float
    c_th_J_per_K: float
    r20_ohm: float
    t_max_C: float = 130.0  # paper B: t_m <= 130 C
    t_amb_C: float = 25.0
    horizon_s: float = 1.0
    hard_limit_A: float = math.inf

    def __post_init__(self):
        for name in ("r_th_K_per_W", "c_th_J_per_K", "r20_ohm", "horizon_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"thermal.{name}", v, "a finite number > 0")
        if not self.t_max_C > self.t_amb_C:
            raise InputError("thermal.t_max_C", self.t_max_C, f"> t_amb_C = {self.t_amb_C:g}")
        self.temp_C = float(self.t_amb_C)

    def reset(self, temp_C: float | None = None) -> None:
        self.temp_C = float(self.t_amb_C if temp_C is None else temp_C)

    def resistance(self, temp_C: float) -> float:
        return self.r20_ohm * (1.0 + ALPHA_CU_PER_K * (temp_C - 20.0))

    @property
    def tau_s(self) -> float:
        return self.r_th_K_per_W * self.c_th_J_per_K

    def steady_current(self) -> float:
        """I_ss: the current the coil carries forever at T_max."""
        return math.sqrt((self.t_max_C - self.t_amb_C) / (self.r_th_K_per_W * self.resistance(self.t_max_C)))

    def allowed_current(self) -> float:
        """Largest current that reaches no more than T_max within the horizon (>= I_ss)."""
        rise_max = self.t_max_C - self.t_amb_C
        now = self.temp_C - self.t_amb_C
        e = math.exp(-self.horizon_s / self.tau_s)
        # T(h) - T_amb = now e + P R_th (1 - e) <= rise_max
        p = (rise_max - now * e) / (self.r_th_K_per_W * (1.0 - e))
        i = math.sqrt(max(p, 0.0) / self.resistance(self.t_max_C))
        return min(max(i, self.steady_current() if now <= rise_max else 0.0), self.hard_limit_A)

    def step(self, current_A: float, dt_s: float) -> float:
        """Advance the temperature with current_A held for dt_s; returns the new temperature."""
        p = current_A * current_A * self.resistance(self.temp_C)
        target = self.t_amb_C + p * self.r_th_K_per_W
        self.temp_C = target + (self.temp_C - target) * math.exp(-dt_s / self.tau_s)
        return self.temp_C

    def limit(self, current_A: float) -> float:
        """current_A clipped (keeping its sign) to the allowed current."""
        a = self.allowed_current()
        return max(-a, min(a, current_A))
