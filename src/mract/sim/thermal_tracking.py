"""Coil heating and fluid derating during long runs, for configs that carry a [thermal] table.

`mract design` writes the clutch's thermal network (paper B eq. 6-7, `mract.physics.thermal`) into
the actuator config it produces. When a config has one, the simulator advances it every
UPDATE_S of simulated time with each clutch's RMS coil current over that interval, then puts the
new temperatures back into the plant: the coil resistance R(t_0) (so the amplifier needs more
voltage as the coil heats), and at the fluid node t_m the yield-stress derating and the viscosity.
Thermal time constants are tens of seconds, so a 0.1 s update is far below what it could miss.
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
COLUMNS = ("t_s", "coil_C", "fluid_C", "cap_C")


class ThermalTracker:
    def __init__(self, act: Actuator, plant: PlantArrays):
        self.act = act
        self.net = thermal.ThermalNetwork.from_table(act.extra["thermal"])
        self.n = act.clutch.count
        self.temps = [np.full(3, self.net.ambient_C) for _ in range(self.n)]
        c = act.clutch
        self.k_geom = clutch_model.yield_torque_coefficient(c.faces, c.r_inner_m, c.r_outer_m)
        self.dt = plant.gp[L.GP_DT]
        self.rows: list[list[float]] = []
        self._apply(plant, 0.0)

    def update(self, plant: PlantArrays, current_samples: np.ndarray, t_end: float, span_s: float) -> None:
        """Advance the network over span_s with the RMS of each clutch's sampled current."""
        for k in range(self.n):
            i_rms = float(np.sqrt(np.mean(current_samples[:, k] ** 2))) if current_samples.size else 0.0
            self.temps[k] = thermal.step(self.net, self.temps[k], i_rms, span_s)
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
            row += [coil_c, fluid_c, cap_c]
        self.rows.append(row)

    def table(self) -> dict[str, np.ndarray]:
        data = np.asarray(self.rows)
        cols = {"t_s": data[:, 0]}
        for k in range(self.n):
            for j, name in enumerate(COLUMNS[1:]):
                cols[f"c{k}_{name}"] = data[:, 1 + 3 * k + j]
        return cols
