"""Grey-box identification of one MR clutch's plant parameters from a bench log (``mract identify actuator``).

The log holds only what a rig records (``LOG_COLUMNS``): time, the commanded coil current, the
measured current, the Hall sensor voltage, the torque sensor and the encoder, plus the motor speed
command. The fit also takes a ``RigSpec``: nameplate facts of the rig that no log carries (supply
voltage, amplifier bandwidth, Hall sensitivity, reducer ratio, which fluid, the torque sensor's
bandwidth and the fluid's response time). It never sees the plant, its internal log or its config.
The chain it fits is the plant's own (``mract.sim.kernels.field_chain_step``, equations in
``mract.physics``), stage by stage:

1. **Coil** (R, L). While the amplifier is saturated after a large current step the coil sees
   ``+-V``: ``L di/dt = +-V - R i``, so between samples ``i[k+1] = a i[k] + c s[k]`` exactly, with
   ``a = exp(-dt R / L)``, ``c = (1 - a) V / R`` and ``s`` the sign of the voltage. Least squares on
   the saturated samples (command error above 15 % of the largest command at both ends of the
   interval) gives ``a, c``, hence ``R = V (1 - a) / c`` and ``L = -R dt / ln a``.
2. **Field** (gain g, saturation B_sat, Bouc-Wen alpha, beta, gamma, n with A = 1, eddy time constant,
   creep fraction and time constant). The Hall voltage gives ``B = (V_hall - V_0) / gain`` with the
   offset ``V_0`` read at rest before the first command (and the current monitor's offset too, taken off
   the measured current before every stage). The model -- ``i_eff = i - (1 - alpha) z``,
   ``B_s = B_sat tanh(g i_eff / B_sat)``, ``B = (1 - f) B_fast + f B_slow`` with first-order lags
   ``tau_e`` and ``tau_c`` -- is driven by the measured current (linear between samples, ``SUBSTEPS``
   sub-steps) and fitted to B by ``scipy.optimize.least_squares`` on dimensionless parameters
   (logarithms of the positive ones).
3. **Torque** (yield scale K, drag T_d, viscous coefficient k_b). On a slipping clutch
   ``T = sgn(s) (K tau_y(B) + T_d) + k_b s`` (paper C eq. 2), with ``tau_y`` lagged by the fluid
   response and the sum low-passed by the torque sensor; slip ``s = beta omega_motor - dq/dt``. Given
   the measured B the model is linear in (K, T_d, k_b): one least-squares solve.

Validation: every stage is fitted on the first ``split`` of the log; the whole chain is then run
from the current *command* (amplifier PI with the identified R, L, as the rig's amplifier is tuned)
over the rest and its current, field and torque are compared with the measured ones (NRMSE).

``to_config`` writes the identified values into a base actuator config (geometry, sensors,
mechanics and everything not identified come from it): R, L, g, B_sat, the hysteresis, eddy and creep
keys directly; K as the effective outer radius that gives it (``K = (2/3) pi N (r_o^3 - r_i^3)`` times the
temperature derating, paper B eq. 5), and k_b as the viscosity that gives it with that radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.optimize import least_squares

from mract.errors import InputError
from mract.physics import fluid as fluid_model
from mract.physics.hysteresis import bouc_wen_step
from mract.sysid.device_models import nrmse

LOG_COLUMNS = ("t_s", "i_cmd_A", "i_meas_A", "hall_V", "torque_Nm", "q_enc_rad", "motor_rpm")
RPM = math.pi / 30.0
SUBSTEPS = 2  # field sub-steps per sample; 8 cost 4x and, on the round-trip log, moved the lags by < 0.5 %
AMP_SUBSTEPS = 10  # the current loop's sub-steps in the validation run (a PI at the sample rate would ring)


@dataclass(frozen=True)
class RigSpec:
    """Nameplate facts of the bench that a log does not carry."""

    supply_voltage_V: float
    amplifier_bandwidth_Hz: float
    hall_gain_V_per_T: float
    reducer_beta: float
    fluid: str = "mrf132dg"
    linear_c_Pa_per_T: float = 56.135e3
    fluid_response_time_s: float = 0.002
    torque_bandwidth_Hz: float = 0.0
    current_limit_A: float = math.inf

    @classmethod
    def from_actuator(cls, act) -> "RigSpec":
        """The rig facts of a config: its supply, amplifier, sensors, reducer and fluid type, nothing else."""
        return cls(act.coil.supply_voltage_V, act.coil.amplifier_bandwidth_Hz, act.sensors.hall_gain_V_per_T,
                   act.motor.beta, act.fluid.model, act.fluid.linear_c_Pa_per_T, act.fluid.response_time_s,
                   act.sensors.torque_bandwidth_Hz, act.coil.current_limit_A)


# --------------------------------------------------------------------------------------------------
# the virtual bench: the program a rig would run, logged as a rig logs it


def bench_program(t: np.ndarray, i_max: float, rpm_lo: float, rpm_hi: float):
    """Commands for one clutch: current steps (saturating the amplifier, holds for creep), slow
    triangles for the hysteresis loops, under a motor speed toggling between two levels; the pattern repeats three times with
    different levels so that a held-out tail sees all of it. Returns (i_cmd, motor_rpm)."""
    period = 12.0
    levels = (0.9, 0.6, 0.75)
    i = np.zeros_like(t)
    rpm = np.full_like(t, rpm_lo)
    for r, lev in enumerate(levels):
        tt = t - 1.0 - r * period
        on = (tt >= 0) & (tt < period)
        a = lev * i_max
        # 0-3 s: step up and hold; 3-5 s: off; 5-6 s: half step; 6-12 s: triangles 0..a..0 at 0.5 Hz
        ph = np.mod(tt - 6.0, 2.0) / 2.0
        tri = a * np.where(ph < 0.5, 2 * ph, 2 - 2 * ph)
        seg = np.where(tt < 3.0, a, np.where(tt < 5.0, 0.0, np.where(tt < 6.0, 0.5 * a, tri)))
        i = np.where(on, seg, i)
    # the speed toggles on its own clock (1.7 s half-period, incommensurate with the current pattern) so that
    # both speeds meet every field level: drag and viscous torque separate only so
    rpm = np.where((t >= 1.0) & (np.mod(t - 1.0, 3.4) >= 1.7), rpm_hi, rpm_lo)
    return i, rpm


def virtual_bench_log(act, duration_s: float = 37.0, seed: int | None = None) -> dict:
    """Drive the simulator (the virtual bench) with ``bench_program`` and keep only the recorded channels."""
    from mract.sim.layout import M_HALL0, M_I0, M_Q, M_TORQUE
    from mract.sim.loop import simulate

    dt_c = 1.0 / act.control.rate_Hz
    i_max = 0.9 * act.coil.current_limit_A
    lo, hi = 0.3 * act.motor.speed_limit_rpm, act.motor.speed_limit_rpm

    def currents(t):
        return np.column_stack([bench_program(t, i_max, lo, hi)[0], np.zeros_like(t)])

    res = simulate(act, duration_s, currents=currents, motor_rpm=lambda t: bench_program(t, i_max, lo, hi)[1],
                   seed=seed)
    n = res.t_tick.size
    from mract.physics.sensors import apply_current_monitor

    i_meas = apply_current_monitor(act.sensors, res.meas[:, M_I0], act.sim.seed if seed is None else seed)
    return {"t_s": res.t_tick, "i_cmd_A": res.i_cmd[:n, 0], "i_meas_A": i_meas,
            "hall_V": res.meas[:, M_HALL0], "torque_Nm": res.meas[:, M_TORQUE], "q_enc_rad": res.meas[:, M_Q],
            "motor_rpm": res.motor_rpm[:n], "_dt": dt_c}


def write_bench_log(act, path, duration_s: float = 37.0, seed: int | None = None):
    """``virtual_bench_log`` written as CSV or Parquet with exactly ``LOG_COLUMNS``."""
    from pathlib import Path

    import pandas as pd

    log = virtual_bench_log(act, duration_s, seed)
    frame = pd.DataFrame({c: log[c] for c in LOG_COLUMNS})
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    frame.to_csv(p, index=False) if p.suffix == ".csv" else frame.to_parquet(p, index=False)
    return p


# --------------------------------------------------------------------------------------------------
# stage models


@njit(cache=True)
def _field_sim(i: np.ndarray, g: float, bsat: float, alpha: float, beta: float, gamma: float, n: float,
               dec_e: float, frac: float, dec_c: float, sub: int) -> np.ndarray:
    """Field chain driven by sampled current (linear within a sample, ``sub`` sub-steps): B at each sample.
    ``dec_e``, ``dec_c``: exp(-h / tau) for the sub-step h."""
    out = np.empty_like(i)
    z = 0.0
    bf = 0.0
    bs = 0.0
    prev = i[0]
    out[0] = 0.0
    for k in range(i.shape[0] - 1):
        for j in range(sub):
            x = i[k] + (i[k + 1] - i[k]) * (j + 1.0) / sub
            z = bouc_wen_step(z, x - prev, 1.0, beta, gamma, n)
            prev = x
            b_static = bsat * math.tanh(g * (x - (1.0 - alpha) * z) / bsat)
            bf = b_static + (bf - b_static) * dec_e
            bs = b_static + (bs - b_static) * dec_c
        out[k + 1] = (1.0 - frac) * bf + frac * bs
    return out


@njit(cache=True)
def _first_order(x: np.ndarray, dec: float) -> np.ndarray:
    """y[k+1] = x[k] + (y[k] - x[k]) dec (zero-order hold), y[0] = x[0]."""
    y = np.empty_like(x)
    y[0] = x[0]
    for k in range(x.shape[0] - 1):
        y[k + 1] = x[k] + (y[k] - x[k]) * dec
    return y


@njit(cache=True)
def _amplifier_coil(i_cmd: np.ndarray, dt: float, sub: int, kp: float, ki: float, r: float, l_h: float,
                    vmax: float, ilim: float) -> np.ndarray:
    """The rig's current loop (PI with anti-windup, clamp to the supply) on the identified coil."""
    out = np.empty_like(i_cmd)
    i = 0.0
    integ = 0.0
    h = dt / sub
    dec = math.exp(-h * r / l_h)
    for k in range(i_cmd.shape[0]):
        out[k] = i
        ref = min(max(i_cmd[k], -ilim), ilim)
        for _ in range(sub):
            err = ref - i
            v = kp * err + integ
            if v > vmax:
                v = vmax
            elif v < -vmax:
                v = -vmax
            else:
                integ += ki * err * h
            iinf = v / r
            i = iinf + (i - iinf) * dec
    return out


@njit(cache=True)
def _first_order_foh(x: np.ndarray, dec: float, tau_over_h: float) -> np.ndarray:
    """Exact first-order lag for an input linear between samples (first-order hold), y[0] = x[0]:
    ``y1 = x1 + (y0 - x0) dec - (x1 - x0) (tau / h) (1 - dec)``."""
    y = np.empty_like(x)
    y[0] = x[0]
    for k in range(x.shape[0] - 1):
        y[k + 1] = x[k + 1] + (y[k] - x[k]) * dec - (x[k + 1] - x[k]) * tau_over_h * (1.0 - dec)
    return y


def _yield(b: np.ndarray, rig: RigSpec) -> np.ndarray:
    return np.asarray(fluid_model.yield_stress(np.abs(b), rig.fluid, rig.linear_c_Pa_per_T), dtype=float)


# --------------------------------------------------------------------------------------------------
# fitting


@dataclass(frozen=True)
class ActuatorFit:
    """Identified parameters (SI), per-stage fit errors, validation NRMSE per channel, warnings."""

    params: dict
    nrmse_fit: dict
    nrmse_validation: dict
    dt: float
    n_fit: int
    n_validation: int
    warnings: list = field(default_factory=list)
    # from the fits' Jacobians (`mract.sysid.uncertainty`): standard_errors, relative_standard_errors,
    # not_identifiable (on a bound or relative SE > 50 %)
    uncertainty: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"params": self.params, "nrmse_fit": self.nrmse_fit, "nrmse_validation": self.nrmse_validation,
                "fit_percent_validation": {k: 100 * (1 - v) for k, v in self.nrmse_validation.items()},
                "dt": self.dt, "n_fit": self.n_fit, "n_validation": self.n_validation, "warnings": self.warnings,
                **self.uncertainty}


def _as_arrays(log: dict) -> tuple[dict, float]:
    missing = [c for c in LOG_COLUMNS if c not in log]
    if missing:
        raise InputError("actuator.log", ", ".join(missing), "a bench log with the columns " + ", ".join(LOG_COLUMNS))
    arr = {c: np.asarray(log[c], dtype=float) for c in LOG_COLUMNS}
    n = arr["t_s"].size
    if n < 500 or any(a.shape != (n,) for a in arr.values()):
        raise InputError("actuator.log", n, "at least 500 samples in every column")
    for c, a in arr.items():
        if not np.all(np.isfinite(a)):
            raise InputError(f"actuator.log.{c}", "non-finite values", "finite numbers")
    dts = np.diff(arr["t_s"])
    dt = float(np.median(dts))
    if not dt > 0 or np.max(np.abs(dts - dt)) > 1e-3 * dt:
        raise InputError("actuator.log.t_s", "non-uniform", "uniformly sampled rows")
    return arr, dt


def fit_coil(i_cmd, i, dt, rig: RigSpec, with_cov: bool = False):
    """R, L from the saturated samples (module doc, stage 1); also the number of samples used, and with
    with_cov the covariance of (R, L) (the least squares' s^2 (Phi^T Phi)^-1 by the delta method)."""
    thr = 0.15 * float(np.max(np.abs(i_cmd)))
    err0 = i_cmd[:-1] - i[:-1]
    err1 = i_cmd[:-1] - i[1:]
    sat = (np.abs(err0) > thr) & (np.abs(err1) > thr) & (np.sign(err0) == np.sign(err1))
    if sat.sum() < 4 or thr <= 0:
        raise InputError("actuator.log.i_cmd_A", "no saturating steps",
                         "current steps large enough to saturate the amplifier (>= 4 such samples)")
    s = np.sign(err0[sat])
    phi = np.column_stack([i[:-1][sat], s])
    (a, c), *_ = np.linalg.lstsq(phi, i[1:][sat], rcond=None)
    if not (0 < a < 1 and c > 0):
        raise InputError("actuator.log", f"a={a:.4g}, c={c:.4g}", "a coil response of first order (0 < a < 1, c > 0)")
    r = rig.supply_voltage_V * (1.0 - a) / c
    out = float(r), float(-r * dt / math.log(a)), int(sat.sum())
    if not with_cov:
        return out
    from mract.sysid import uncertainty

    v = rig.supply_voltage_V
    cov_ac = uncertainty.covariance(phi, i[1:][sat] - phi @ np.array([a, c]))
    rl = lambda q: (v * (1 - q[0]) / q[1], -v * (1 - q[0]) / q[1] * dt / math.log(q[0]))  # noqa: E731
    return (*out, uncertainty.delta_method(rl, np.array([a, c]), cov_ac))


_FIELD_NAMES = ("gain_T_per_A", "saturation_T", "hysteresis_alpha", "bw_beta", "bw_gamma", "bw_n",
                "eddy_time_constant_s", "creep_fraction", "creep_time_constant_s")


def _field_phys(q, dt):
    h = dt / SUBSTEPS
    g, bsat = math.exp(q[0]), math.exp(q[1])
    alpha, beta = q[2], math.exp(q[3])
    gamma, n = q[4] * beta, q[5]
    tau_e, frac, tau_c = math.exp(q[6]), q[7], math.exp(q[8])
    return (g, bsat, alpha, beta, gamma, n, tau_e, frac, tau_c), (math.exp(-h / tau_e), math.exp(-h / tau_c))


def fit_field(i, b, dt, i_scale: float, with_uncertainty: bool = False):
    """Stage 2 (module doc): the field chain's 9 parameters, the NRMSE of B and bound warnings;
    with_uncertainty: also (their SI covariance from the fit's Jacobian, the names on a bound)."""
    ic = np.ascontiguousarray(i)

    def model(q):
        (g, bsat, alpha, beta, gamma, n, _, frac, _), (de, dc) = _field_phys(q, dt)
        return _field_sim(ic, g, bsat, alpha, beta, gamma, n, de, frac, dc, SUBSTEPS)

    span = float(np.std(b)) or 1.0
    resid = lambda q: (model(q) - b) / span  # noqa: E731
    # q: log g, log B_sat, alpha, log beta, gamma/beta, n, log tau_e, f, log tau_c
    lo = np.array([math.log(1e-3), math.log(0.05), 0.0, math.log(0.1 / i_scale), -0.9, 1.0, math.log(2 * dt / SUBSTEPS),
                   0.0, math.log(0.05)])
    hi = np.array([math.log(100.0), math.log(3.0), 1.0, math.log(1e3 / i_scale), 0.9, 4.0, math.log(1.0), 0.5,
                   math.log(200.0)])
    slope = float(np.max(b)) / max(float(np.max(i)), 1e-9)
    starts = []
    for tau_c in (1.0, 10.0):
        for alpha in (0.95,):
            starts.append(np.array([math.log(max(slope, 1e-3)), math.log(max(1.2 * float(np.max(b)), 0.06)), alpha,
                                    math.log(5.0 / i_scale), 0.2, 1.0, math.log(0.02), 0.05, math.log(tau_c)]))
    best = None
    for q0 in starts:
        q0 = np.clip(q0, lo + 1e-9, hi - 1e-9)
        r = least_squares(resid, q0, bounds=(lo, hi), max_nfev=60, diff_step=1e-4, x_scale="jac")
        if best is None or r.cost < best.cost:
            best = r
    best2 = least_squares(resid, best.x, bounds=(lo, hi), max_nfev=150, diff_step=1e-5, x_scale="jac",
                          xtol=1e-10, ftol=1e-10)
    if best2.cost <= best.cost:
        best = best2
    vals, _ = _field_phys(best.x, dt)
    bound = [nm for nm, v, a, c in zip(_FIELD_NAMES, best.x, lo, hi) if v - a <= 1e-6 * (c - a) or c - v <= 1e-6 * (c - a)]
    warns = [f"field: {nm} ended on its bound" for nm in bound]
    # standard errors from the fit's Jacobian (residuals scaled by span: so is s^2), mapped to SI
    from mract.sysid import uncertainty

    cov = uncertainty.delta_method(lambda q: _field_phys(q, dt)[0], best.x,
                                   uncertainty.covariance(best.jac, best.fun))
    out = dict(zip(_FIELD_NAMES, map(float, vals))), nrmse(b, model(best.x)), warns
    return (*out, (cov, bound)) if with_uncertainty else out


def _torque_regressors(b, slip, dt, rig: RigSpec):
    """Columns for (K, T_d, k_b). The field is sampled, so tau_y(B) is taken linear between samples
    (exact first-order-hold lags); the slip only changes with the speed command, held over a sample."""
    ty = np.ascontiguousarray(_yield(b, rig))
    tf = rig.fluid_response_time_s
    if tf > 0:
        ty = _first_order_foh(ty, math.exp(-dt / tf), tf / dt)
    sg = np.sign(slip)
    cols = [sg * ty, sg, slip]
    if rig.torque_bandwidth_Hz > 0:
        ts = 1.0 / (2.0 * math.pi * rig.torque_bandwidth_Hz)
        dec_s = math.exp(-dt / ts)
        cols = [_first_order_foh(np.ascontiguousarray(cols[0]), dec_s, ts / dt),
                *(_first_order(np.ascontiguousarray(c), dec_s) for c in cols[1:])]
    return np.column_stack(cols)


FIELD_CURRENT_WINDOW_S = 0.1  # chosen on the round trip: 0.01 s left beta, gamma and n on their bounds


def field_current(i_meas: np.ndarray, i_hat: np.ndarray, dt: float, noise_at_rest_A: float) -> np.ndarray:
    """The current the field stage is driven by. A noisy monitor's readings would enter the Bouc-Wen
    model as an input error: every noise step is a |dx| that moves its state z, which pushes beta,
    gamma, n onto their bounds and biases the lags and creep around them. With noise at rest (std > 0)
    the input is the coil model's current from the command (i_hat: identified R, L and the rig's
    amplifier) plus the measured-minus-model difference through a centred moving average over
    FIELD_CURRENT_WINDOW_S: the model's shape at the edges, the measurement's level in between. An
    ideal monitor (no noise at rest) is used as it is."""
    if not noise_at_rest_A > 0:
        return i_meas
    w = max(1, int(round(FIELD_CURRENT_WINDOW_S / dt)) | 1)  # odd: centred
    d = np.pad(i_meas - i_hat, w // 2, mode="edge")
    return i_hat + np.convolve(d, np.ones(w) / w, mode="valid")


def fit_actuator(log: dict, rig: RigSpec, split: float = 0.7) -> ActuatorFit:
    """Identify the clutch from a bench log (``LOG_COLUMNS``) and rig facts; validate on the last part."""
    if not 0.3 <= split <= 0.95:
        raise InputError("--split", split, "a fraction in [0.3, 0.95]")
    arr, dt = _as_arrays(log)
    n = arr["t_s"].size
    s = int(round(split * n))
    i_cmd, i = arr["i_cmd_A"], arr["i_meas_A"]
    rest = np.flatnonzero(np.abs(i_cmd) > 0)
    if rest.size == 0 or rest[0] < 10:
        raise InputError("actuator.log.i_cmd_A", "no rest at the start",
                         "at least 10 samples of zero current before the first command (the Hall offset)")
    if not rig.hall_gain_V_per_T > 0:
        raise InputError("rig.hall_gain_V_per_T", rig.hall_gain_V_per_T, "a Hall sensitivity > 0 V/T")
    offset = float(np.median(arr["hall_V"][: rest[0]]))
    # the current monitor's zero-current offset, read at rest like the Hall offset (a mean: the median
    # of ADC-quantized readings would keep up to half a step of it) and taken off the measured current
    i_offset = float(np.mean(i[: rest[0]]))
    i = i - i_offset
    b = (arr["hall_V"] - offset) / rig.hall_gain_V_per_T
    slip = rig.reducer_beta * arr["motor_rpm"] * RPM - np.gradient(arr["q_enc_rad"], dt)

    r_ohm, l_h, n_sat, coil_cov = fit_coil(i_cmd[:s], i[:s], dt, rig, with_cov=True)
    wc = 2.0 * math.pi * rig.amplifier_bandwidth_Hz
    i_hat = _amplifier_coil(np.ascontiguousarray(i_cmd), dt, AMP_SUBSTEPS, wc * l_h, wc * r_ohm, r_ohm, l_h,
                            rig.supply_voltage_V, rig.current_limit_A)
    i_field = field_current(i, i_hat, dt, float(np.std(i[: rest[0]])))
    fld, nb_fit, warns, (field_cov, field_bound) = fit_field(i_field[:s], b[:s], dt, float(np.max(np.abs(i))) or 1.0,
                                                             with_uncertainty=True)
    phi = _torque_regressors(b, slip, dt, rig)
    (k_yield, drag, k_b), *_ = np.linalg.lstsq(phi[:s], arr["torque_Nm"][:s], rcond=None)
    from mract.sysid import uncertainty

    torque_cov = uncertainty.covariance(phi[:s], arr["torque_Nm"][:s] - phi[:s] @ np.array([k_yield, drag, k_b]))
    params = {"resistance_ohm": r_ohm, "inductance_H": l_h, **fld, "yield_coefficient_m3": float(k_yield),
              "drag_torque_Nm": float(drag), "viscous_Nm_s_per_rad": float(k_b), "hall_offset_V": offset,
              "current_offset_A": i_offset}
    if drag < 0 or k_b < 0:
        warns.append("torque: a negative drag or viscous coefficient (the slip speeds may not separate them)")

    # validation: the identified chain from the command alone (i_hat), over the whole log, scored on the tail
    q = [math.log(fld["gain_T_per_A"]), math.log(fld["saturation_T"]), fld["hysteresis_alpha"], math.log(fld["bw_beta"]),
         fld["bw_gamma"] / fld["bw_beta"], fld["bw_n"], math.log(fld["eddy_time_constant_s"]), fld["creep_fraction"],
         math.log(fld["creep_time_constant_s"])]
    (g, bsat, alpha, beta, gamma, nn, _, frac, _), (de, dc) = _field_phys(q, dt)
    b_hat = _field_sim(i_hat, g, bsat, alpha, beta, gamma, nn, de, frac, dc, SUBSTEPS)
    t_hat = _torque_regressors(b_hat, slip, dt, rig) @ np.array([k_yield, drag, k_b])
    tq = arr["torque_Nm"]
    fit_err = {"current": nrmse(i[:s], i_hat[:s]), "field": nb_fit, "torque": nrmse(tq[:s], (phi @ [k_yield, drag, k_b])[:s])}
    val = {"current": nrmse(i[s:], i_hat[s:]), "field": nrmse(b[s:], b_hat[s:]), "torque": nrmse(tq[s:], t_hat[s:])}
    stuck = float(np.mean(np.abs(slip[:s]) < 1e-3 * (float(np.max(np.abs(slip))) or 1.0)))
    if stuck > 0.01:
        warns.append(f"torque: the slip is near zero in {stuck:.0%} of the samples; the torque law assumes a "
                     "slipping clutch (lock the output and keep the motor turning)")
    if n_sat < 10:
        warns.append(f"coil: only {n_sat} saturated samples; R and L rest on few points")
    fluid_check = _fluid_lag_check(b[:s], slip[:s], tq[:s], dt, rig, (k_yield, drag, k_b))
    if fluid_check["warning"]:
        warns.append(fluid_check["warning"])
    names = ["resistance_ohm", "inductance_H", *_FIELD_NAMES, "yield_coefficient_m3", "drag_torque_Nm",
             "viscous_Nm_s_per_rad"]
    cov = np.zeros((len(names), len(names)))
    cov[:2, :2], cov[2:11, 2:11], cov[11:, 11:] = coil_cov, field_cov, torque_cov
    unc = uncertainty.summary(names, [params[k] for k in names], cov, field_bound)
    for name in unc["not_identifiable"]:
        rel = unc["relative_standard_errors"][name]
        why = "on a bound of the fit" if name in field_bound else f"relative standard error {rel:.0%}"
        warns.append(f"not identifiable: {name} ({why})")
    unc = {**unc, "fluid_response_time_check": {k: v for k, v in fluid_check.items() if k != "warning"}}
    return ActuatorFit(params, fit_err, val, dt, s, n - s, warns, unc)


FLUID_LAG_TOL = 0.5  # warn when the torque data prefer a fluid lag this far (relative) from the stated one


def _fluid_lag_check(b, slip, torque, dt, rig: RigSpec, theta) -> dict:
    """The fluid response time is a rig fact the torque stage takes as stated; here it is also fitted
    (the torque stage's linear least squares at each lag, minimized over log tau_f in 0.2-50 ms) and
    the torque parameters' sensitivity to it given (the stated lag halved and doubled). A warning when
    the data prefer a lag more than FLUID_LAG_TOL away from the stated one."""
    import dataclasses

    from scipy.optimize import minimize_scalar

    def solve(tau):
        phi = _torque_regressors(b, slip, dt, dataclasses.replace(rig, fluid_response_time_s=tau))
        th, *_ = np.linalg.lstsq(phi, torque, rcond=None)
        return th, float(np.sqrt(np.mean((phi @ th - torque) ** 2)))

    res = minimize_scalar(lambda x: solve(math.exp(x))[1], bounds=(math.log(2e-4), math.log(5e-2)), method="bounded",
                          options={"xatol": 1e-3})
    tau_fit = float(math.exp(res.x))
    stated = rig.fluid_response_time_s
    names = ("yield_coefficient_m3", "drag_torque_Nm", "viscous_Nm_s_per_rad")
    sens = {}
    for f in (0.5, 2.0):
        th, rmse = solve(stated * f) if stated > 0 else solve(1e-3 * f)
        sens[f"x{f:g}"] = {**{n: float(t / t0 - 1.0) if t0 != 0 else None for n, t, t0 in zip(names, th, theta)},
                           "torque_rmse_Nm": rmse}
    warning = ""
    if stated > 0 and abs(tau_fit / stated - 1.0) > FLUID_LAG_TOL:
        warning = (f"torque: the data prefer a fluid response time of {1e3 * tau_fit:.3g} ms, not the stated "
                   f"{1e3 * stated:.3g} ms (doubling it moves k_b by {100 * sens['x2']['viscous_Nm_s_per_rad']:+.0f} %)")
    return {"stated_s": stated, "fitted_s": tau_fit, "torque_rmse_stated_Nm": solve(stated)[1] if stated > 0 else None,
            "torque_rmse_fitted_Nm": float(res.fun), "sensitivity": sens, "warning": warning}


def hysteresis_opening(params: dict, i_max: float, n: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """The loop's shape: ``B_down(i) - B_up(i)`` on ``i`` in (0, i_max) after one demagnetizing cycle, for
    the static chain (hysteresis and saturation, lags settled): what "hysteresis shape" is compared by."""
    ramp = np.linspace(0.0, i_max, n)
    i = np.r_[ramp, ramp[::-1], ramp, ramp[::-1]]
    p = params
    b = _field_sim(i, p["gain_T_per_A"], p["saturation_T"], p["hysteresis_alpha"], p["bw_beta"], p["bw_gamma"],
                   p["bw_n"], 0.0, 0.0, 0.0, 1)
    up, down = b[2 * n:3 * n], b[3 * n:][::-1]
    return ramp[1:-1], (down - up)[1:-1]


# --------------------------------------------------------------------------------------------------
# writing the config


def to_config(base, fit: ActuatorFit):
    """The base actuator config with the identified parameters in (module doc); validated by ``replace``."""
    from mract.physics import clutch as clutch_model

    p = fit.params
    c, f = base.clutch, base.fluid
    derate = float(fluid_model.yield_derating(f.temperature_C, f.yield_ref_temp_C, f.yield_temp_coeff_per_K))
    k_geom = max(p["yield_coefficient_m3"], 1e-12) / derate
    r_o = (k_geom / (2.0 / 3.0 * math.pi * c.faces) + c.r_inner_m ** 3) ** (1.0 / 3.0)
    # k_b is linear in the reference viscosity: scale the base's by the ratio at the effective radius
    kb_base = clutch_model.viscous_coefficient(
        float(fluid_model.viscosity(f.temperature_C, f.viscosity_Pa_s, f.viscosity_ref_temp_C,
                                    f.viscosity_temp_coeff_per_K)), c.faces, c.r_inner_m, r_o, c.gap_m)
    eta = f.viscosity_Pa_s * max(p["viscous_Nm_s_per_rad"], 0.0) / kb_base if kb_base > 0 else f.viscosity_Pa_s
    changes = {
        "coil.resistance_ohm": p["resistance_ohm"], "coil.inductance_H": p["inductance_H"],
        "field.gain_T_per_A": p["gain_T_per_A"], "field.saturation_T": p["saturation_T"],
        "field.eddy_time_constant_s": p["eddy_time_constant_s"], "field.creep_fraction": p["creep_fraction"],
        "field.creep_time_constant_s": p["creep_time_constant_s"], "field.hysteresis": "bouc-wen",
        "field.hysteresis_alpha": p["hysteresis_alpha"], "field.bw_A": 1.0, "field.bw_beta": p["bw_beta"],
        "field.bw_gamma": p["bw_gamma"], "field.bw_n": p["bw_n"], "clutch.r_outer_m": r_o,
        "clutch.drag_torque_Nm": max(p["drag_torque_Nm"], 0.0), "fluid.viscosity_Pa_s": eta,
        "sensors.hall_offset_V": p["hall_offset_V"],
        "sensors.current_offset_A": p.get("current_offset_A", base.sensors.current_offset_A),
    }
    return base.replace(**changes)
