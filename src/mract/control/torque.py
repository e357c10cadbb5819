"""Torque controllers (a)-(d) of issue 3 and their registry.

Every controller is a Python object for `mract.sim.loop.simulate`: `reset()` and
`step(t, meas) -> (i0_A, i1_A, motor_rpm)`, called once per control tick (fixed sample time
dt = 1/control.rate_Hz, ZOH). Each one knows only the bench's sensors (`meas`, see
`mract.sim.layout.MEAS_NAMES`) and the `BenchModels` identified from them
(`mract.sysid.bench.identify_bench`); none reads the plant's config. Every controller clamps its
torque reference to the identified floor (the zero-field torque: drag plus the fluid's zero-field
yield, the least the clutch can transmit) and ceiling (the torque at the rated current), and counts
the ticks it clamped (`reference_clamped_fraction`). Every controller has the same current range,
-I_max ... +I_max: a current against the remanent field's sign is what demagnetizes the core, so a
controller that may not go below zero cannot bring the field (and the torque) down to its floor.

* ``sensor-pid`` -- paper A configuration 2: PID on the torque sensor.
* ``hall-pid`` -- paper A configuration 1: PID on the torque estimate T^ = ARX(T_s(Hall)),
  paper A eq. 3-6.
* ``model-reference-ff`` -- paper B Fig. 5: the PID (Kp = 0.005, Ki = 0.5, Kd = 0, 1 ms) closes
  its loop on the current-driven model's torque (with the identified slow field part); its output
  current drives the clutch open loop.
* ``mract`` -- inverse static map + inverse eddy lag (lead) feedforward in the Hall-field domain,
  with a branch-switching inverse of the identified current -> field hysteresis and of the identified
  creep, plus a fast PI loop on the Hall field (the Hall sensor sees B after the eddy lag and with its
  creep, so the loop closes around both).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from mract.control.batch_mract import MractBatch
from mract.control.estimators import ArxEstimator, CurrentModelEstimator
from mract.control.pid import PID
from mract.control.tuning import MractGains, tune_mract
from mract.errors import InputError
from mract.sim.layout import M_HALL0, M_TORQUE
from mract.sysid.models import BenchModels

# paper A's PIDs "were optimised": normalized gains tuned on the dasa-hall bench over its four references
SENSOR_PID_GAINS = {"kp_n": 1.5, "ki_n": 3.0, "kd_n": 0.0, "tf_s": 0.002}
PAPER_B_GAINS = {"kp": 0.005, "ki": 0.5, "kd": 0.0}  # paper B section 4, A/(N m) and A/(N m s)


class RefTable:
    """A reference r(t) sampled on the control ticks, evaluated in blocks (vectorized) as needed."""

    BLOCK = 8192

    def __init__(self, reference: Callable[[np.ndarray], np.ndarray], dt: float):
        self.reference = reference
        self.dt = dt
        self.values: list[float] = []

    def __call__(self, t: float) -> float:
        k = int(round(t / self.dt))
        while k >= len(self.values):
            n0 = len(self.values)
            tt = (n0 + np.arange(self.BLOCK)) * self.dt
            self.values.extend(np.asarray(self.reference(tt), dtype=float).tolist())
        return self.values[k]


def operating_torque(reference, duration_s: float = 4.0) -> float:
    """Mean of the reference over its first seconds: the operating point the gains are set for."""
    t = np.linspace(0.0, duration_s, 4001)
    return float(np.mean(reference(t)))


def gain_scale(models: BenchModels, torque_Nm: float) -> float:
    """The dT/di (N m/A) PID gains are normalized by: the identified slope at torque_Nm, never less than
    the map's mean slope over the rated range (the map is flat near zero field, and gains scaled by
    that flat slope would be far too high as soon as the current leaves it)."""
    t_of_i, i_max = models.torque_of_current, models.current_limit_A
    mean_slope = (t_of_i(i_max) - t_of_i(0.0)) / i_max
    return max(models.gain_at(torque_Nm), mean_slope, 1e-6)


class _Base:
    name = ""

    def __init__(self, models: BenchModels, reference, motor_rpm: float):
        self.models = models
        self.dt = models.dt
        self.ref = RefTable(reference, self.dt)
        self.i_max = models.current_limit_A
        self.motor_rpm = float(motor_rpm)
        self.t_lo, self.t_hi = models.torque_floor_Nm, models.torque_ceiling_Nm
        self.t_op = min(max(operating_torque(reference), self.t_lo), self.t_hi)
        self.k_op = gain_scale(models, self.t_op)
        self.i_op = models.torque_of_current.inverse(self.t_op)
        self.ticks = self.clamped = 0

    def reset(self):
        self.ref.values.clear()
        self.ticks = self.clamped = 0

    def reference(self, t: float) -> float:
        """The reference at t, clamped to the identified floor and ceiling (counted)."""
        r = self.ref(t)
        self.ticks += 1
        if r < self.t_lo or r > self.t_hi:
            self.clamped += 1
            return self.t_lo if r < self.t_lo else self.t_hi
        return r

    @property
    def reference_clamped_fraction(self) -> float:
        return self.clamped / self.ticks if self.ticks else 0.0


class SensorPID(_Base):
    """Paper A configuration 2: i = PID(T_ref - T_sensor), gains normalized by identified data.

    Kp = kp_n / K^, Ki = ki_n / (K^ tau^), Kd = kd_n tau^ / K^ (A per N m): K^ the sweep's slope dT/di
    at the reference's mean, tau^ the first-order lag of a current step seen on the torque sensor
    (IMC-style scaling). kp_n = 1.5, ki_n = 3.0 were tuned on the dasa-hall bench over square, sine
    and multi-sine references, scored on the torque sensor (paper A: the PIDs "were optimised").
    """

    name = "sensor-pid"

    def __init__(self, models, reference, motor_rpm, *, kp_n=SENSOR_PID_GAINS["kp_n"], ki_n=SENSOR_PID_GAINS["ki_n"],
                 kd_n=SENSOR_PID_GAINS["kd_n"], tf_s=SENSOR_PID_GAINS["tf_s"]):
        super().__init__(models, reference, motor_rpm)
        tau = max(models.torque_lag_s, self.dt)
        ki_n, kd_n = ki_n / tau, kd_n * tau
        k = self.k_op
        self.pid = PID(kp_n / k, ki_n / k, kd_n / k, self.dt, tf=tf_s, u_min=-self.i_max, u_max=self.i_max)

    def reset(self):
        super().reset()
        self.pid.reset(integral=0.0)

    def feedback(self, meas) -> float:
        return meas[M_TORQUE]

    def step(self, t, meas):
        i = self.pid.step(self.reference(t), self.feedback(meas))
        return i, 0.0, self.motor_rpm


class HallPID(SensorPID):
    """Paper A configuration 1: the same PID on T^ = ARX(k (V_hall - V0)) (paper A eq. 3-6)."""

    name = "hall-pid"

    def __init__(self, models, reference, motor_rpm, **gains):
        if models.arx is None or models.static_hall is None:
            raise InputError("hall-pid", models.has_hall, "bench models with a Hall sensor and an identified ARX")
        super().__init__(models, reference, motor_rpm, **gains)
        self.est = ArxEstimator(models.arx, models.static_hall)

    def reset(self):
        super().reset()
        self.est.reset(y0=self.models.static_hall(self.models.hall_v0_V))

    def feedback(self, meas) -> float:
        return self.est.from_hall(meas[M_HALL0])


class ModelReferenceFF(_Base):
    """Paper B Fig. 5: e = T_ref - T_model; i = PID(e); T_model advanced by the current-driven model.

    Kp = 0.005 A/(N m), Ki = 0.5 A/(N m s), Kd = 0, 1 ms (paper B section 4). The clutch never
    feeds back: the loop is closed on the model only (open-loop torque control). The model is
    `CurrentModelEstimator` with the bench's identified creep (f, tau_c); as its field creeps up the
    PID lowers the current (paper B Fig. 7c: "a creep-like decay before settling"). creep_model=False
    drops the slow part (the plain lag model).
    """

    name = "model-reference-ff"

    def __init__(self, models, reference, motor_rpm, *, kp=PAPER_B_GAINS["kp"], ki=PAPER_B_GAINS["ki"],
                 kd=PAPER_B_GAINS["kd"], tau_model_s=None, creep_model=True):
        super().__init__(models, reference, motor_rpm)
        tau = models.coil_tau_s if tau_model_s is None else tau_model_s
        f, tc = (models.creep_fraction, models.creep_tau_s) if creep_model else (0.0, 0.0)
        self.model = CurrentModelEstimator(models.torque_of_current, tau, self.dt, f, tc)
        self.pid = PID(kp, ki, kd, self.dt, u_min=-self.i_max, u_max=self.i_max)
        self.t_model = 0.0

    def reset(self):
        super().reset()
        self.pid.reset()
        self.model.reset(0.0)
        self.t_model = self.model.torque()

    def step(self, t, meas):
        i = self.pid.step(self.reference(t), self.t_model)
        self.t_model = self.model.step(i)
        return i, 0.0, self.motor_rpm


class MractController(_Base):
    """mract's controller: field-domain feedforward through inverse maps and inverse lag, Hall PI.

    1. V_ref = T_hall^-1(T_ref): the Hall reading that gives the wanted torque (identified map), T_ref
       clamped to the identified floor and ceiling.
    2. Inverse eddy lag (lead): V_s = V_ref + tau_e dV_ref/dt, derivative filtered by tau_d
       (the inverse of B' = (B_s(i) - B)/tau_e with tau_e identified from a current step).
    3. Inverse hysteresis: x_ff = V_hall(x)^-1(V_s) on the identified ascending or descending branch,
       chosen by the sign of dV_s/dt (a play-type inverse of the current -> field loop); x is the
       equivalent current of the static maps (`CurrentModelEstimator`).
    4. Inverse creep, when the bench identification found a slow field part (f, tau_c): the fast
       part must make up what the slow part x_s has not reached yet,
       i_ff = (x_ff - f x_s) / (1 - f), with x_s' = (i - x_s)/tau_c advanced by the applied current.
    5. Feedback on the Hall field: i = i_ff + PI(V_exp - F(V_meas)), F the Hall low-pass of the gains
       and V_exp = F(H(V_ref)) what a Hall with the identified sensor lag H would read on target, so a
       fast reference does not read as an error. Gains (Kp, Ti, tau_f, tau_d) from
       `mract.control.tuning.tune_mract` on these bench models unless given (`mract tune` writes them).
    6. Output limited to the amplifier's rated current, both signs.
    """

    name = "mract"
    batch_stepper = MractBatch  # many runs in one compiled call per tick (sim.batch_loop)

    def __init__(self, models, reference, motor_rpm, *, gains: MractGains | None = None,
                 hysteresis_inverse=True, creep_inverse=True):
        if not models.has_hall:
            raise InputError("mract controller", models.has_hall, "bench models with a Hall sensor")
        super().__init__(models, reference, motor_rpm)
        self.gains = gains if gains is not None else tune_mract(models)
        g = self.gains
        self.tau_e = models.eddy_lag_s
        self.tau_d = g.lead_filter_s
        self.hyst = hysteresis_inverse
        self.f = models.creep_fraction if creep_inverse and models.creep_tau_s > 0 else 0.0
        self.decay_c = math.exp(-self.dt / models.creep_tau_s) if self.f > 0 else 0.0
        self.a_f = math.exp(-self.dt / g.hall_filter_s) if g.hall_filter_s > 0 else 0.0
        self.a_h = math.exp(-self.dt / models.hall_sensor_lag_s) if models.hall_sensor_lag_s > 0 else 0.0
        self.pid = PID(g.kp_A_per_V, g.kp_A_per_V / g.ti_s, 0.0, self.dt, u_min=-self.i_max, u_max=self.i_max)
        self.reset()

    def reset(self):
        super().reset()
        self.pid.reset()
        self.v_prev = None
        self.dv = 0.0
        self.rising = True
        self.x_s = 0.0
        self.v_meas_f = self.v_exp = self.v_exp_f = None

    def step(self, t, meas):
        m = self.models
        v_ref = m.torque_of_hall.inverse(self.reference(t))
        v_hall = meas[M_HALL0]
        if self.v_prev is None:
            self.v_prev = v_ref
            self.v_exp = self.v_exp_f = v_ref
            self.v_meas_f = v_hall
        a = self.tau_d / (self.tau_d + self.dt)
        self.dv = a * self.dv + (1.0 - a) * (v_ref - self.v_prev) / self.dt
        self.v_prev = v_ref
        v_s = v_ref + self.tau_e * self.dv
        if self.hyst:
            if self.dv > 1e-6:
                self.rising = True
            elif self.dv < -1e-6:
                self.rising = False
            branch = m.hall_of_current_up if self.rising else m.hall_of_current_down
        else:
            branch = m.hall_of_current_up
        i_ff = branch.inverse(v_s)
        if self.f > 0.0:
            i_ff = (i_ff - self.f * self.x_s) / (1.0 - self.f)
        i_ff = min(max(i_ff, -self.i_max), self.i_max)
        self.i_ff = i_ff  # the feedforward of this tick (the fixed-point chain's i_ff output)
        # the same low-pass on the reading and on the expected reading (which also carries the Hall lag)
        self.v_exp = v_ref + (self.v_exp - v_ref) * self.a_h
        self.v_exp_f = self.v_exp + (self.v_exp_f - self.v_exp) * self.a_f
        self.v_meas_f = v_hall + (self.v_meas_f - v_hall) * self.a_f
        i = self.pid.step(self.v_exp_f, self.v_meas_f, u_ff=i_ff)
        if self.f > 0.0:
            self.x_s = i + (self.x_s - i) * self.decay_c
        return i, 0.0, self.motor_rpm


CONTROLLERS: dict[str, type] = {
    "sensor-pid": SensorPID,
    "hall-pid": HallPID,
    "model-reference-ff": ModelReferenceFF,
    "mract": MractController,
    "c-fixed": lambda *a, **kw: __import__("mract.control.c_fixed", fromlist=["_"]).CFixedController(*a, **kw),
}
PAPER_CONTROLLERS = ("sensor-pid", "hall-pid", "model-reference-ff")


def make_controller(name: str, models: BenchModels, reference, motor_rpm: float, **options):
    """Build the controller registered as `name` for a reference r(t) (vectorized callable)."""
    if name not in CONTROLLERS:
        raise InputError("controller", name, "one of " + ", ".join(CONTROLLERS))
    return CONTROLLERS[name](models, reference, motor_rpm, **options)


# --------------------------------------------------------------------------------------------------
# running a controller on the bench and scoring it the way the papers do


def run_tracking(act, models: BenchModels, name: str, reference, duration_s: float, *, skip_s: float = 0.5,
                 seed: int | None = None, log_every: int | None = None, **options):
    """Simulate controller `name` tracking `reference`; returns (SimResult, metrics).

    Metrics: `tracking_metrics` plus the controller's `reference_clamped_fraction` (whole run).
    """
    from mract.sim.loop import simulate

    ctrl = make_controller(name, models, reference, act.motor.speed_rpm, **options)
    res = simulate(act, duration_s, controller=ctrl, seed=seed, log_every=log_every)
    return res, {**tracking_metrics(act, res, reference, skip_s),
                 "reference_clamped_fraction": ctrl.reference_clamped_fraction}


def saturated_fractions(act, res, skip_s: float = 0.0) -> dict:
    """Share of the time (after skip_s) the coil voltage sits on the supply rail, and the share of
    ticks the commanded current sits at the rated current (either sign)."""
    t_log = res.log["t_s"]
    v = np.abs(res.log["c0_v_coil_V"][t_log >= skip_s])
    i = np.abs(res.i_cmd[res.t_tick >= skip_s, 0])
    v_rail, i_lim = act.coil.supply_voltage_V, act.coil.current_limit_A
    return {"voltage_saturated_fraction": float(np.mean(v >= v_rail * (1 - 1e-9))) if v.size else 0.0,
            "current_saturated_fraction": float(np.mean(i >= i_lim * (1 - 1e-9))) if i.size else 0.0}


def tracking_metrics(act, res, reference, skip_s: float = 0.5) -> dict:
    """Metrics after `skip_s`: rmse_Nm against the torque sensor (as the papers compute it),
    rmse_true_Nm against the plant's transmitted torque, the saturated fractions
    (`saturated_fractions`); max_current_A / current_limit_A and max_coil_voltage_V /
    coil_voltage_limit_V over the whole run."""
    t = res.t_tick
    r = np.asarray(reference(t), dtype=float)
    s = t >= skip_s
    e = res.meas[s, M_TORQUE] - r[s]
    # the plant's true torque, sampled at the ticks (log rows are per tick unless log_every says otherwise)
    m = max(1, round(res.dt_ctrl / res.dt))
    idx = np.minimum(np.arange(t.size) * m // res.log_every, len(res.log["t_s"]) - 1)
    e_true = res.log["t_total_Nm"][idx][s] - r[s]
    return {
        "rmse_Nm": float(np.sqrt(np.mean(e ** 2))),
        "rmse_true_Nm": float(np.sqrt(np.mean(e_true ** 2))),
        **saturated_fractions(act, res, skip_s),
        "max_current_A": float(np.max(np.abs(res.log["c0_i_A"]))),
        "current_limit_A": float(act.coil.current_limit_A),
        "max_coil_voltage_V": float(np.max(np.abs(res.log["c0_v_coil_V"]))),
        "coil_voltage_limit_V": float(act.coil.supply_voltage_V),
    }


def sine_response(t, y, freq_hz: float):
    """Amplitude and phase (rad) of the freq_hz component of y(t), by least squares with an offset."""
    w = 2.0 * math.pi * freq_hz
    x = np.c_[np.sin(w * t), np.cos(w * t), np.ones_like(t)]
    (a, b, _), *_ = np.linalg.lstsq(x, y, rcond=None)
    return float(math.hypot(a, b)), float(math.atan2(b, a))


def limits_summary(per_controller: dict) -> dict:
    """Flat limit keys {metric: {controller: value}} from per-controller metric dicts (the largest
    over a controller's runs when it has several)."""
    keys = ("max_current_A", "current_limit_A", "max_coil_voltage_V", "coil_voltage_limit_V",
            "reference_clamped_fraction")
    return {k: {c: max(m[k] for m in ms) if isinstance(ms, list) else ms[k] for c, ms in per_controller.items()}
            for k in keys}


# --------------------------------------------------------------------------------------------------
# (e) antagonistic allocation and (f) the safety layer around any of the controllers above


class AntagonisticAllocator:
    """(e) A signed torque command -> the two clutch currents (`sim.allocation.allocate_antagonistic`).

    torque_per_a: the identified small-signal dT/di; bias_a keeps both fluids magnetized (so the
    remanence works for a sign flip); inside deadband_nm both hold the bias and their torques cancel.
    """

    def __init__(self, torque_per_a: float, bias_a: float = 0.02, deadband_nm: float = 0.0, i_max_a: float = 1.0):
        if not torque_per_a > 0:
            raise InputError("allocation.torque_per_a", torque_per_a, "> 0 N m/A")
        if not 0 <= bias_a < i_max_a:
            raise InputError("allocation.bias_a", bias_a, f">= 0 and < i_max_a = {i_max_a:g}")
        self.k, self.bias, self.deadband, self.i_max = float(torque_per_a), float(bias_a), float(deadband_nm), float(i_max_a)

    def __call__(self, torque_nm: float) -> tuple[float, float]:
        from mract.sim.allocation import allocate_antagonistic

        return allocate_antagonistic(float(torque_nm), self.k, self.bias, self.deadband, self.i_max)


class SafetyLayer:
    """(f) Wraps a controller: motor speed capped by paper C eq. 15 (kinetic-energy limit), each
    clutch current clipped by the thermal current limit, whose coil-temperature model it advances."""

    def __init__(self, inner, *, max_motor_rpm: float | None = None, thermal=None, dt: float):
        self.inner = inner
        self.max_rpm = math.inf if max_motor_rpm is None else float(max_motor_rpm)
        self.thermal = thermal  # a ThermalCurrentLimit (one model per clutch: a list of two) or None
        self.dt = float(dt)

    def reset(self):
        if hasattr(self.inner, "reset"):
            self.inner.reset()
        for th in self._thermals():
            th.reset()

    def _thermals(self):
        if self.thermal is None:
            return []
        return list(self.thermal) if isinstance(self.thermal, (list, tuple)) else [self.thermal]

    def step(self, t, meas):
        i0, i1, rpm = self.inner.step(t, meas)
        rpm = max(-self.max_rpm, min(self.max_rpm, rpm))
        ths = self._thermals()
        if ths:
            i0 = ths[0].limit(i0)
            ths[0].step(i0, self.dt)
            if len(ths) > 1:
                i1 = ths[1].limit(i1)
                ths[1].step(i1, self.dt)
        return i0, i1, rpm
