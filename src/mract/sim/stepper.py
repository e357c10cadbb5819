"""Step-wise access to the simulator kernel: advance one actuator by whole controller ticks.

`simulate` (sim/loop.py) runs a whole experiment from input arrays known up front. A co-simulation
master (an FMU's slave, `mract.fmu`) only knows the inputs of the next communication step, so
`Stepper` keeps one plant's state between calls and advances it with `kernels.run_ticks` (open
loop, ctrl_kind 0) over the ticks of each step, inputs held over the step (zero-order hold). The
kernel, the plant arrays (`sim/plant.build`) and the thermal tracking are those of `simulate`, so a
run through `Stepper` with the inputs `simulate` would see reproduces it: the same state after each
tick, to rounding (tests/fmu/test_fmu.py compares the two through an FMU).

Two differences from `simulate`, both stated where they matter: sensor noise is not drawn (the
readings carry the ADC and encoder quantization only; `simulate` draws its noise for the whole run
up front from the seed, which a step-wise caller cannot know), and imposed motion
(mechanics.mode = "prescribed") is not supported.
"""

from __future__ import annotations

import math

import numpy as np

from mract.config import Actuator
from mract.errors import InputError
from mract.sim import kernels
from mract.sim import layout as L
from mract.sim.plant import build, set_initial
from mract.sim.thermal_tracking import UPDATE_S as THERMAL_UPDATE_S
from mract.sim.thermal_tracking import ThermalTracker

RPM = 2.0 * math.pi / 60.0  # rad/s per rpm
_LOG = {name: j for j, name in enumerate(L.log_columns())}


class _WindowTracker(ThermalTracker):
    """`ThermalTracker` fed from the log rows of the current update interval only (one row per tick,
    at its first plant step, as `simulate` logs by default), since a stepper keeps no whole-run log."""

    def __init__(self, act: Actuator, plant, rows_per_update: int):
        super().__init__(act, plant, None, 1)
        self.window = np.zeros((rows_per_update, L.N_LOG))

    def slip_power(self, t_end: float, span_s: float) -> np.ndarray:
        rows = self.window
        return np.array([float(np.mean(rows[:, self._tc[k]] * (self._dir[k] * rows[:, self._qin] - rows[:, self._qd])))
                         for k in range(self.n)])


class Stepper:
    """One actuator's plant, advanced by whole controller ticks (1 / control.rate_Hz).

    q0, qd0: initial joint angle (rad) and speed (rad/s); motor_rpm0: the input speed at t = 0 (it
    sets each clutch's initial slip direction, as `simulate` does with its first command).
    thermal: track coil heating (`sim.thermal_tracking`), default on for a config with [thermal].
    """

    def __init__(self, act: Actuator, q0: float = 0.0, qd0: float = 0.0, motor_rpm0: float | None = None,
                 thermal: bool | None = None):
        if act.mechanics.mode == "prescribed":
            raise InputError("mechanics.mode", "prescribed", "free or locked (a stepper takes no imposed motion)")
        self.act = act
        self.plant = build(act)
        gp = self.plant.gp
        self.dt = float(gp[L.GP_DT])
        self.m = int(gp[L.GP_STEPS_PER_TICK])
        self.dt_ctrl = self.dt * self.m
        self.n_clutch = act.clutch.count
        rpm0 = act.motor.speed_rpm if motor_rpm0 is None else float(motor_rpm0)
        self._check_rpm(rpm0)
        set_initial(self.plant, q0, qd0, rpm0 * RPM)
        self.tick = 0  # ticks run so far
        self.total_Nm = 0.0
        self.meas = np.zeros((1, L.N_M))
        self._noise = np.zeros((1, L.N_NOISE))
        self._last_log = np.zeros(L.N_LOG)
        if thermal is None:
            thermal = "thermal" in act.extra
        if thermal and "thermal" not in act.extra:
            raise InputError("thermal", True, "a config with a [thermal] table (written by `mract design`)")
        self.update_ticks = max(1, int(round(THERMAL_UPDATE_S / self.dt_ctrl)))
        self.tracker = _WindowTracker(act, self.plant, self.update_ticks) if thermal else None
        self._win_i = np.zeros((self.update_ticks, 2))
        self._measure()

    def _check_rpm(self, rpm: float) -> None:
        if not math.isfinite(rpm) or abs(rpm) > self.act.motor.speed_limit_rpm * (1 + 1e-12):
            raise InputError("motor_rpm", rpm, f"|speed| <= motor.speed_limit_rpm = {self.act.motor.speed_limit_rpm:g}")

    @property
    def time(self) -> float:
        return self.tick * self.dt_ctrl

    def ticks_for(self, step_s: float) -> int:
        """The number of whole ticks in a step of `step_s` seconds; InputError if it is not a multiple."""
        n = int(round(step_s / self.dt_ctrl))
        if n < 1 or abs(n * self.dt_ctrl - step_s) > 1e-9 * max(1.0, step_s):
            raise InputError("step size", step_s, f"a positive multiple of the control tick 1/control.rate_Hz = "
                             f"{self.dt_ctrl:g} s")
        return n

    def advance(self, n_ticks: int, i_cmd=(0.0, 0.0), motor_rpm: float | None = None, t_ext: float = 0.0) -> None:
        """Run `n_ticks` ticks with the commands held: clutch currents (A), motor speed (rpm), external
        joint torque (N m). Thermal updates fall on the same ticks as in `simulate`."""
        rpm = self.act.motor.speed_rpm if motor_rpm is None else float(motor_rpm)
        self._check_rpm(rpm)
        i0, i1 = float(i_cmd[0]), float(i_cmd[1]) if len(i_cmd) > 1 else 0.0
        for name, v in (("i_cmd", i0), ("i_cmd", i1), ("t_ext", t_ext)):
            if not math.isfinite(v):
                raise InputError(name, v, "a finite number")
        done = 0
        while done < n_ticks:
            n = n_ticks - done
            if self.tracker is not None:  # stop at the next thermal update
                n = min(n, self.update_ticks - self.tick % self.update_ticks)
            self._run(n, i0, i1, rpm, float(t_ext))
            done += n

    def _run(self, n: int, i0: float, i1: float, rpm: float, t_ext: float) -> None:
        p, m = self.plant, self.m
        i_cmd = np.empty((n, 2))
        i_cmd[:, 0], i_cmd[:, 1] = i0, i1
        motor = np.full(n, rpm * RPM)
        text = np.full(n * m, t_ext)
        meas = np.zeros((n, L.N_M))
        noise = np.zeros((n, L.N_NOISE))
        log = np.zeros((n * m, L.N_LOG))  # every plant step: the last row is the state at the step's end
        dummy = np.zeros(1)
        kernels.run_ticks(p.gp, p.gs, p.cp, p.cs, p.preisach, p.bouc_wen, i_cmd, motor, text, dummy, dummy,
                          noise, meas, 0, n, log, 1, 0, dummy, dummy, np.zeros(n))
        self._last_log = log[-1]
        self.total_Nm = float(log[-1, _LOG["t_total_Nm"]])
        if self.tracker is not None:
            pos = self.tick % self.update_ticks
            self._win_i[pos:pos + n] = meas[:, L.M_I0:L.M_I0 + 2]
            self.tracker.window[pos:pos + n] = log[::m]
        self.tick += n
        if self.tracker is not None and self.tick % self.update_ticks == 0:
            k = self.n_clutch
            self.tracker.update(p, self._win_i[:, :k], self.time, self.update_ticks * self.dt_ctrl)
        self._measure()

    def _measure(self) -> None:
        """The sensor readings the next tick's controller would get (noise-free)."""
        p = self.plant
        kernels.measure(p.gp, p.gs, p.cp, p.cs, self._noise, self.meas, 0)

    # ---- outputs, named as `mract simulate`'s simulation.parquet columns
    def outputs(self) -> dict[str, float]:
        """The state at the end of the last step: joint, per-clutch chain, readings, coil temperature."""
        gs, cs = self.plant.gs, self.plant.cs
        out = {"t_s": float(gs[L.GS_T]), "q_rad": float(gs[L.GS_Q]), "qd_rad_s": float(gs[L.GS_QD]),
               "qin_rad_s": float(gs[L.GS_QIN]), "t_total_Nm": float(sum(cs[k, L.CS_TORQUE] for k in range(self.n_clutch)))}
        for k in range(self.n_clutch):
            out[f"c{k}_i_A"] = float(cs[k, L.CS_I])
            out[f"c{k}_v_coil_V"] = float(cs[k, L.CS_VCOIL])
            out[f"c{k}_B_T"] = float(cs[k, L.CS_B])
            out[f"c{k}_t_m_Nm"] = float(cs[k, L.CS_TM])
            out[f"c{k}_t_c_Nm"] = float(cs[k, L.CS_TORQUE])
            out[f"meas_hall{k}_V"] = float(self.meas[0, L.M_HALL0 + k])
            out[f"c{k}_coil_C"] = self.coil_temperature(k)
        out["meas_q_enc_rad"] = float(self.meas[0, L.M_Q])
        out["meas_torque_meas_Nm"] = float(self.meas[0, L.M_TORQUE])
        return out

    def coil_temperature(self, k: int) -> float:
        """Coil node temperature (C) of the thermal network; without one, the config's operating
        temperature fluid.temperature_C, at which the coil's resistance_ohm is taken as given."""
        if self.tracker is None:
            return float(self.act.fluid.temperature_C)
        return float(self.tracker.temps[k][0])
