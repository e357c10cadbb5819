"""Closed-loop batches (`mract.sim.batch_loop`): bit for bit the one-run path, run by run."""

import numpy as np
import pytest

from mract import config
from mract.errors import InputError
from mract.sim.batch_loop import ClosedLoopRun, simulate_closed_loop
from mract.sim.loop import simulate


class Chirp:
    """A Python controller that reads its sensors: current from the Hall reading and the torque sensor."""

    def __init__(self, gain):
        self.gain = gain

    def reset(self):
        self.last = 0.0

    def step(self, t, meas):
        i = 0.3 + 0.2 * np.sin(40.0 * t) - self.gain * (meas[1] - 1.0) - 0.001 * meas[3] + 0.01 * self.last
        self.last = float(meas[3])
        return float(i), 0.05, 0.0


def _equal(a, b):
    assert a.log.keys() == b.log.keys()
    for k in a.log:
        assert np.array_equal(a.log[k], b.log[k]), k
    for k in ("meas", "i_cmd", "motor_rpm", "t_tick"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert (a.dt, a.dt_ctrl, a.log_every) == (b.dt, b.dt_ctrl, b.log_every)


def test_batch_equals_single_runs():
    base = config.load("mra-150")
    plants = [base, base.replace(**{"coil.inductance_H": 0.09, "field.eddy_time_constant_s": 0.004}),
              base.replace(**{"coil.resistance_ohm": 2.4, "fluid.temperature_C": 60.0})]
    # different plants, durations (runs drop out of the batch at different ticks), seeds and log rates
    runs = [ClosedLoopRun(a, d, Chirp(g), seed=s, log_every=le)
            for a, g in zip(plants, (0.01, 0.02, 0.03))
            for d, s, le in ((0.12, None, None), (0.05, 4, 1), (0.0805, 9, 7))]
    batch = simulate_closed_loop(runs)
    for run, res in zip(runs, batch):
        single = simulate(run.act, run.duration_s, controller=Chirp(run.controller.gain), seed=run.seed,
                          log_every=run.log_every)
        _equal(single, res)
    assert len({len(r.t_tick) for r in batch}) == 3


def test_bad_runs_are_refused():
    act = config.load("mra-150")
    with pytest.raises(InputError):
        simulate_closed_loop([ClosedLoopRun(act, 0.0, Chirp(0.0))])
    with pytest.raises(InputError):
        simulate_closed_loop([ClosedLoopRun(act.replace(**{"mechanics.mode": "prescribed"}), 0.1, Chirp(0.0))])
    with pytest.raises(InputError):
        simulate_closed_loop([ClosedLoopRun(act, 0.1, Chirp(0.0), log_every=0)])
