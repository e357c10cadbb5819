"""Gains and margins from the identified bench models (`mract tune`).

mract's controller closes a PI loop on the Hall reading (`mract.control.torque.MractController`).
Around the operating point its loop, from the current command to the filtered Hall reading, is

    G(s) = g A(s) E(s) H(s) Z(s),   A = 1/(tau_a s + 1)                 current loop (identified lag)
                                    E = (1 - f)/(tau_e s + 1) + f/(tau_c s + 1)   eddy lag + creep
                                    H = 1/(tau_h s + 1)                 Hall sensor's bandwidth
                                    Z = (1 - e^(-sT))/(sT)              zero-order hold, T = 1/rate

with g = dV_hall/dx the identified map's slope (V per equivalent ampere). The controller is discrete,
C(z) = Kp + Ki T z/(z - 1) acting on the Hall reading low-passed by F(z) = (1 - a) z/(z - a),
a = e^(-T/tau_f); the loop L = C F G is evaluated at z = e^(jwT) up to the Nyquist frequency.

Design rule, for a crossover w_c (Astrom and Murray, *Feedback Systems*, ch. 11-12):
  Ti = 4/w_c (the PI zero two octaves below crossover), tau_f = 1/(4 w_c), Kp so that |L(j w_c)| = 1.
The tuned crossover is the highest w_c on a grid up to a tenth of the control rate for which

  * the phase margin is >= 45 deg and the gain margin >= 6 dB on the identified model, and
  * the Hall noise the loop passes to the current command stays within the amplifier's voltage:
    3 L sigma_du / T <= 1/4 (V_s - R i_op), with sigma_du = Kp sigma_V (1 - a) sqrt(2/(1 + a)) the
    std of the command's tick-to-tick change (white Hall noise sigma_V through F), L sigma_du / T the
    voltage that moves the current by that much within one tick, and V_s - R i_op the voltage left
    at the operating current.

A coil with a large L (a designed clutch with many turns) thus gets a lower crossover instead of
an amplifier that sits on its rail and a loop that limit-cycles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mract.errors import InputError

PM_MIN_DEG, GM_MIN_DB = 45.0, 6.0
NOISE_VOLTAGE_SHARE = 0.25  # chosen: the share of the voltage headroom the command's noise may use (3 sigma)
TI_FACTOR, TF_FACTOR = 4.0, 4.0  # Ti = 4/w_c, tau_f = 1/(4 w_c)
MAX_CROSSOVER_FRACTION = 0.1  # crossover <= a tenth of the control rate (sampled-data rule of thumb)


@dataclass(frozen=True)
class LoopModel:
    """The identified small-signal plant of the Hall loop at one operating point (module docstring)."""

    gain_V_per_A: float
    eddy_lag_s: float
    hall_lag_s: float
    current_lag_s: float
    creep_fraction: float
    creep_tau_s: float
    dt: float

    def plant(self, w: np.ndarray) -> np.ndarray:
        s = 1j * w
        e = (1.0 - self.creep_fraction) / (self.eddy_lag_s * s + 1.0)
        if self.creep_fraction > 0 and self.creep_tau_s > 0:
            e = e + self.creep_fraction / (self.creep_tau_s * s + 1.0)
        zoh = (1.0 - np.exp(-s * self.dt)) / (s * self.dt)
        return self.gain_V_per_A * e / ((self.current_lag_s * s + 1.0) * (self.hall_lag_s * s + 1.0)) * zoh


@dataclass(frozen=True)
class MractGains:
    """Gains of mract's Hall PI loop and its feedforward derivative filter."""

    kp_A_per_V: float
    ti_s: float
    hall_filter_s: float
    lead_filter_s: float
    crossover_hz: float
    phase_margin_deg: float
    gain_margin_db: float
    noise_voltage_V: float  # 3 sigma of L du/T from the Hall noise
    voltage_headroom_V: float


def controller_response(w, kp: float, ti: float, tf: float, dt: float) -> np.ndarray:
    """C(z) F(z) at z = e^(jwT): discrete PI on the low-passed Hall reading (pid.PID's arithmetic)."""
    z = np.exp(1j * w * dt)
    c = kp + (kp / ti) * dt * z / (z - 1.0)
    if tf > 0:
        a = math.exp(-dt / tf)
        c = c * (1.0 - a) * z / (z - a)
    return c


def margins(w: np.ndarray, loop: np.ndarray) -> tuple[float, float, float]:
    """(phase margin deg, gain margin dB, crossover rad/s) of a loop response on an increasing grid.

    Crossover: the last |L| = 1 crossing (interpolated in log |L|); gain margin: -20 log |L| at the
    first -180 deg crossing of the unwrapped phase (inf if the phase never gets there).
    """
    mag = np.abs(loop)
    ph = np.unwrap(np.angle(loop))
    above = np.nonzero(mag >= 1.0)[0]
    if above.size == 0 or above[-1] == mag.size - 1:
        return -math.inf, -math.inf, math.nan
    k = int(above[-1])
    x = (0.0 - math.log(mag[k])) / (math.log(mag[k + 1]) - math.log(mag[k]))
    wc = float(w[k] * (w[k + 1] / w[k]) ** x)
    pm = math.degrees(float(ph[k] + x * (ph[k + 1] - ph[k]))) + 180.0
    cross = np.nonzero(ph <= -math.pi)[0]
    if cross.size == 0:
        gm = math.inf
    else:
        j = int(cross[0])
        if j == 0:
            gm = -20.0 * math.log10(mag[0])
        else:
            y = (-math.pi - ph[j - 1]) / (ph[j] - ph[j - 1])
            gm = -20.0 * math.log10(float(mag[j - 1] * (mag[j] / mag[j - 1]) ** y))
    return pm, gm, wc


def loop_model(models, torque_Nm: float) -> LoopModel:
    """The Hall loop's identified plant at a torque level (the fast part of the map's slope)."""
    if not models.has_hall:
        raise InputError("tune", "no Hall sensor", "bench models with a Hall sensor")
    x = models.torque_of_current.inverse(torque_Nm)
    g = max(models.hall_of_current_up.slope(x), 1e-9)
    return LoopModel(g, models.eddy_lag_s, models.hall_sensor_lag_s, models.current_lag_s, models.creep_fraction,
                     models.creep_tau_s, models.dt)


def _frequency_grid(dt: float) -> np.ndarray:
    return np.logspace(-1, math.log10(0.999 * math.pi / dt), 1500)


def evaluate(model: LoopModel, kp: float, ti: float, tf: float) -> tuple[float, float, float]:
    w = _frequency_grid(model.dt)
    return margins(w, controller_response(w, kp, ti, tf, model.dt) * model.plant(w))


def tune_mract(models, torque_Nm: float | None = None, noise_share: float = NOISE_VOLTAGE_SHARE) -> MractGains:
    """The design rule of the module docstring; torque_Nm: the operating point (default 1/8 of the ceiling);
    noise_share: the share of the voltage headroom the command's noise may use (math.inf: no noise
    budget, the margins alone pick the crossover -- the chattering negative control of `robustness`)."""
    t_op = float(torque_Nm) if torque_Nm is not None else 0.125 * models.torque_ceiling_Nm
    model = loop_model(models, t_op)
    dt = model.dt
    w = _frequency_grid(dt)
    plant = model.plant(w)
    i_op = models.torque_of_current.inverse(t_op)
    headroom = models.supply_voltage_V - models.coil_resistance_ohm * abs(i_op)
    if not headroom > 0:
        raise InputError("tune", f"{headroom:.3g} V headroom", "an operating current below V_s/R")
    inductance = models.coil_inductance_H
    best = None
    for wc in np.logspace(math.log10(2 * math.pi * 1.0), math.log10(MAX_CROSSOVER_FRACTION * 2 * math.pi / dt), 120):
        ti, tf = TI_FACTOR / wc, 1.0 / (TF_FACTOR * wc)
        c1 = controller_response(np.array([wc]), 1.0, ti, tf, dt) * model.plant(np.array([wc]))
        kp = 1.0 / float(np.abs(c1[0]))
        pm, gm, wx = margins(w, controller_response(w, kp, ti, tf, dt) * plant)
        a = math.exp(-dt / tf)
        noise_v = 3.0 * inductance * kp * models.hall_noise_V * (1.0 - a) * math.sqrt(2.0 / (1.0 + a)) / dt
        if pm >= PM_MIN_DEG and gm >= GM_MIN_DB and noise_v <= noise_share * headroom:
            best = MractGains(*(float(v) for v in (kp, ti, tf, 2.0 * dt, wx / (2 * math.pi), pm, gm, noise_v, headroom)))
    if best is None:
        raise InputError("tune", "no crossover", f"a loop with PM >= {PM_MIN_DEG:g} deg and GM >= {GM_MIN_DB:g} dB")
    return best


def sensor_pid_margins(models, kp: float, ki: float, torque_Nm: float) -> tuple[float, float, float]:
    """Margins of a PI on the torque sensor, plant K A(s) / (tau_T s + 1) Z(s), K the identified dT/di at torque_Nm."""
    k = max(models.gain_at(torque_Nm), 1e-9)
    model = LoopModel(k, models.torque_lag_s, 0.0, models.current_lag_s, 0.0, 0.0, models.dt)
    return evaluate(model, kp, kp / ki if ki > 0 else math.inf, 0.0)
