"""Run-time torque estimators: what a controller runs every tick on the models a bench identified.

Controllers see only sensors and what these estimators were identified from (bench procedures read
the sensor channels, `mract.sysid.bench`, into `mract.sysid.models`), never the plant, its log or its
config:

* `ArxEstimator` -- paper A eq. 6: T^(t) = -a1 T^(t-1) ... + b1 T_s(t-1) ..., run online in free run
  on a static Hall map (`mract.sysid.models.StaticHallEstimator` / `BinghamHallEstimator`);
* `CurrentModelEstimator` -- paper B's current-driven model (Fig. 5): a static Bingham map T(i),
  identified from a static current sweep on the torque sensor, driven through a first-order lag
  tau_m (the coil's L/R, identified from the current monitor while the amplifier is on its rail) -- the
  field build-up the designers model; the eddy-current lag of the iron is what it lacks. A fraction
  f of the field follows the current only with a slow time constant tau_c (the "torque creep" of
  paper B section 4, "magnetic flux relaxation"), identified from a long current step read on the
  torque sensor (`identify_creep`).
"""

from __future__ import annotations

import math

from mract.errors import InputError
from mract.sysid.arx import ArxModel
from mract.sysid.models import MonotoneMap


class ArxEstimator:
    """Paper A eq. 6 run online: T^(t) = -sum a_j T^(t-j) + sum b_j T_s(t-nk-j+1), in free run.

    `step(ts)` takes the static estimate T_s of this tick and returns T^ for this tick; the state is
    the past estimates and inputs (zero before the first call, or `reset(y0)` to a steady value).
    """

    def __init__(self, model: ArxModel, static=None):
        self.model = model
        self.static = static
        self.a = list(model.a)
        self.b = list(model.b)
        self.nk = int(model.nk)
        self.reset()

    def reset(self, y0: float = 0.0, u0: float | None = None) -> None:
        na, nb = len(self.a), len(self.b)
        if u0 is None:
            u0 = y0 / self.model.dc_gain if self.model.dc_gain not in (0.0, math.inf) else 0.0
        self.y = [float(y0)] * max(na, 1)  # y[0] = T^(t-1)
        self.u = [float(u0)] * (nb + self.nk)  # u[0] = T_s(t), u[1] = T_s(t-1), ...

    def step(self, ts: float) -> float:
        u = self.u
        u.insert(0, ts)
        u.pop()
        acc = 0.0
        for j, aj in enumerate(self.a):
            acc -= aj * self.y[j]
        for j, bj in enumerate(self.b):
            acc += bj * u[self.nk + j]
        if self.a:
            self.y.insert(0, acc)
            self.y.pop()
        return acc

    def from_hall(self, hall_V: float) -> float:
        return self.step(self.static(hall_V))


class CurrentModelEstimator:
    """Paper B's current-driven torque model, with the slow field part when one was identified.

    In equivalent-current units (x: the current whose static field equals the present field),
    exact ZOH steps of

        x_f' = (i - x_f) / tau_m          the field build-up (coil L/R)
        x_s' = (i - x_s) / tau_c          the slow after-effect ("torque creep", paper B sec. 4)
        x    = (1 - f) x_f + f x_s,       T^ = T_s(x)

    T_s is the static map identified from a current sweep on the torque sensor (paper B eq. 5's
    role: the Bingham torque of the magnetic circuit's field); f = 0 gives the plain lag model.
    """

    def __init__(self, static_map: MonotoneMap, tau_s: float, dt: float, creep_fraction: float = 0.0,
                 creep_tau_s: float = 0.0):
        if not tau_s >= 0:
            raise InputError("model.tau_s", tau_s, ">= 0 s")
        if not 0.0 <= creep_fraction < 1.0:
            raise InputError("model.creep_fraction", creep_fraction, "0 <= f < 1")
        if not creep_tau_s >= 0:
            raise InputError("model.creep_tau_s", creep_tau_s, ">= 0 s")
        self.map = static_map
        self.tau_s = float(tau_s)
        self.decay = math.exp(-dt / tau_s) if tau_s > 0 else 0.0
        self.f = float(creep_fraction) if creep_tau_s > 0 else 0.0
        self.creep_tau_s = float(creep_tau_s)
        self.decay_c = math.exp(-dt / creep_tau_s) if creep_tau_s > 0 else 0.0
        self.reset()

    def reset(self, i0: float = 0.0) -> None:
        self.x_f = float(i0)
        self.x_s = float(i0)
        self.x = float(i0)

    def step(self, i_A: float) -> float:
        """Advance one tick with the current held at i_A; returns the torque at the tick's end."""
        self.x_f = i_A + (self.x_f - i_A) * self.decay
        if self.f > 0.0:
            self.x_s = i_A + (self.x_s - i_A) * self.decay_c
            self.x = (1.0 - self.f) * self.x_f + self.f * self.x_s
        else:
            self.x = self.x_f
        return self.map(self.x)

    def torque(self) -> float:
        return self.map(self.x)
