"""Coil heating, slip heat and fluid derating during long runs, for configs that carry a [thermal] table.

`mract design` writes the clutch's thermal network (paper B eq. 6-7, `mract.physics.thermal`) into
the actuator config it produces. When a config has one, the simulator advances it every
UPDATE_S of simulated time with each clutch's RMS coil current over that interval and its slip heat,
the mean of the logged T_c * slip over the interval (slip = q_in,k - q', paper C eq. 2: the power
the clutch dissipates in its fluid, a heat source at the fluid node), then puts the new temperatures
back into the plant: the coil resistance R(t_0) (so the amplifier needs more voltage as the coil
heats), and at the fluid node t_m the yield-stress derating and the viscosity. Thermal time
constants are tens of seconds, so a 0.1 s update is far below what it could miss.
"""

from __future__ import annotations

import math

import numpy as np

from mract.config import Actuator
from mract.physics import clutch as clutch_model
from mract.physics import fluid, thermal
from mract.sim import layout as L
from mract.sim.plant import PlantArrays

UPDATE_S = 0.1
COLUMNS = ("t_s", "coil_C", "fluid_C", "cap_C", "slip_W")


class ThermalTracker:
    """`log` / `log_every`: the run's log array, read for the slip heat (without it: no slip heat)."""

    def __init__(self, act: Actuator, plant: PlantArrays, log: np.ndarray | None = None, log_every: int = 1):
        self.act = act
        self.net = thermal.ThermalNetwork.from_table(act.extra["thermal"])
        self.n = act.clutch.count
        self.temps = [np.full(3, self.net.ambient_C) for _ in range(self.n)]
        self.slip_w = np.zeros(self.n)
        c = act.clutch
        self.k_geom = clutch_model.yield_torque_coefficient(c.faces, c.r_inner_m, c.r_outer_m)
        self.dt = plant.gp[L.GP_DT]
        self.log = log
        self.log_every = int(log_every)
        names = L.log_columns()
        self._qin, self._qd = names.index("qin_rad_s"), names.index("qd_rad_s")
        self._tc = [names.index(f"c{k}_t_c_Nm") for k in range(self.n)]
        self._dir = [float(plant.cp[k, L.CP_DIR]) for k in range(self.n)]
        self.rows: list[list[float]] = []
        self._apply(plant, 0.0)

    def slip_power(self, t_end: float, span_s: float) -> np.ndarray:
        """Each clutch's mean T_c * slip (W) over the logged rows of (t_end - span_s, t_end]."""
        if self.log is None:
            return np.zeros(self.n)
        s1 = int(round(t_end / self.dt))
        s0 = s1 - int(round(span_s / self.dt))
        r0, r1 = -(-s0 // self.log_every), -(-s1 // self.log_every)  # rows logged at steps in [s0, s1)
        if r1 <= r0:  # sparser log than the update: the last row logged before t_end
            r0, r1 = (s1 - 1) // self.log_every, (s1 - 1) // self.log_every + 1
        rows = self.log[r0:r1]
        return np.array([float(np.mean(rows[:, self._tc[k]] * (self._dir[k] * rows[:, self._qin] - rows[:, self._qd])))
                         for k in range(self.n)])

    def update(self, plant: PlantArrays, current_samples: np.ndarray, t_end: float, span_s: float) -> None:
        """Advance the network over span_s with the RMS of each clutch's sampled current and its slip heat."""
        self.slip_w = self.slip_power(t_end, span_s)
        for k in range(self.n):
            i_rms = float(np.sqrt(np.mean(current_samples[:, k] ** 2))) if current_samples.size else 0.0
            self.temps[k] = thermal.step(self.net, self.temps[k], i_rms, span_s, float(self.slip_w[k]))
        self._apply(plant, t_end)

    def _apply(self, plant: PlantArrays, t: float) -> None:
        f, c, coil = self.act.fluid, self.act.clutch, self.act.coil
        row = [t]
        for k in range(self.n):
            coil_c, fluid_c, cap_c = (float(x) for x in self.temps[k])
            r = self.net.resistance(coil_c)
            eta = float(fluid.viscosity(fluid_c, f.viscosity_Pa_s, f.viscosity_ref_temp_C, f.viscosity_temp_coeff_per_K))
            derate = float(fluid.yield_derating(fluid_c, f.yield_ref_temp_C, f.yield_temp_coeff_per_K))
            plant.cp[k, L.CP_INV_R] = 1.0 / r
            plant.cp[k, L.CP_DECAY_COIL] = math.exp(-self.dt * r / coil.inductance_H)
            plant.cp[k, L.CP_KYIELD] = self.k_geom * derate
            plant.cp[k, L.CP_KB] = clutch_model.viscous_coefficient(eta, c.faces, c.r_inner_m, c.r_outer_m, c.gap_m)
            row += [coil_c, fluid_c, cap_c, float(self.slip_w[k])]
        self.rows.append(row)

    def kernel_arrays(self, n_ticks: int, update_ticks: int, steps_per_tick: int, last_tick: int) -> tuple:
        """(thp, ths, th_buf, th_a, th_rows) for `kernels.run_ticks_thermal`, which then does what
        `update` does, compiled (`sim.thermal_kernel`); `take_rows` reads its rows back. last_tick: the
        run's tick count if a shorter last interval is updated too (as `simulate`'s chunks are), else -1."""
        from mract.sim import kernels as T

        net, f, c = self.net, self.act.fluid, self.act.clutch
        thp = np.zeros(T.N_TP)
        for i, name in enumerate(("g_coil_mantle_W_per_K", "g_coil_cap_W_per_K", "g_cap_mantle_W_per_K",
                                  "area_mantle_m2", "area_cap_m2", "convection_W_per_m2K", "emissivity",
                                  "ambient_C", "c_coil_J_per_K", "c_mantle_J_per_K", "c_cap_J_per_K",
                                  "resistance_20C_ohm", "temp_coeff_per_K")):
            thp[T.TP_G1 + i] = getattr(net, name)
        thp[T.TP_DT] = self.dt
        thp[T.TP_L] = self.act.coil.inductance_H
        thp[T.TP_KGEOM] = self.k_geom
        thp[T.TP_ETA_REF] = f.viscosity_Pa_s
        thp[T.TP_ETA_T] = f.viscosity_ref_temp_C
        thp[T.TP_ETA_K] = f.viscosity_temp_coeff_per_K
        thp[T.TP_YIELD_T] = f.yield_ref_temp_C
        thp[T.TP_YIELD_K] = f.yield_temp_coeff_per_K
        thp[T.TP_FACES] = c.faces
        thp[T.TP_R4] = c.r_outer_m**4 - c.r_inner_m**4  # as clutch.viscous_coefficient forms it
        thp[T.TP_TWO_GAP] = 2.0 * c.gap_m
        thp[T.TP_UPDATE_TICKS] = update_ticks
        thp[T.TP_STEPS_PER_TICK] = steps_per_tick
        thp[T.TP_LOG_EVERY] = self.log_every
        thp[T.TP_LAST_TICK] = last_tick
        thp[T.TP_SLIP_FROM_LOG] = 0.0 if self.log is None else 1.0
        thp[T.TP_NCLUTCH] = self.n
        ths = np.zeros(T.N_TS)
        for k in range(self.n):
            ths[3 * k:3 * k + 3] = self.temps[k]
            ths[T.TS_SLIP + k] = self.slip_w[k]
        ths[T.TS_ROW] = len(self.rows)
        th_buf = np.zeros(max(update_ticks, update_ticks * steps_per_tick // self.log_every + 2))
        th_rows = np.zeros((len(self.rows) + -(-n_ticks // update_ticks) + 1, 1 + 4 * self.n))
        th_rows[:len(self.rows)] = self.rows
        return thp, ths, th_buf, np.zeros((T.STACK, 4)), th_rows

    def take_rows(self, ths: np.ndarray, th_rows: np.ndarray) -> None:
        """The state and rows `kernels.run_ticks_thermal` left in the arrays of `kernel_arrays`."""
        from mract.sim import kernels as T

        for k in range(self.n):
            self.temps[k] = ths[3 * k:3 * k + 3].copy()
            self.slip_w[k] = ths[T.TS_SLIP + k]
        self.rows = th_rows[:int(ths[T.TS_ROW])].tolist()

    def table(self) -> dict[str, np.ndarray]:
        data = np.asarray(self.rows)
        cols = {"t_s": data[:, 0]}
        per = len(COLUMNS) - 1
        for k in range(self.n):
            for j, name in enumerate(COLUMNS[1:]):
                cols[f"c{k}_{name}"] = data[:, 1 + per * k + j]
        return cols
