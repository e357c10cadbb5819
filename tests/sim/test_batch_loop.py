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


def test_mract_controllers_stepped_together_equal_single_runs():
    """`MractBatch` (every run's mract controller in one compiled call a tick) against the Python
    objects: trajectories, commands and the clamp counter, with and without the hysteresis and
    creep inverses, on references that leave the identified torque range."""
    from mract.control.batch_mract import MractBatch
    from mract.control.torque import make_controller
    from mract.sim.batch_loop import _batch_stepper
    from mract.sim.signals import parse_reference
    from mract.sysid.bench import identify_bench

    base = config.load("mra-150")
    models = identify_bench(base, arx=False)
    plants = [base, base.replace(**{"coil.inductance_H": 0.09, "field.hysteresis_alpha": 0.97})]
    refs = ["sine:amp=30,offset=20,freq=8", "step:amp=20,offset=10,t0=0.05", "sine:amp=2,offset=20,freq=40"]
    options = [{}, {"hysteresis_inverse": False, "creep_inverse": False}]

    def make(a, ref, opt):
        return make_controller("mract", models, parse_reference(ref), a.motor.speed_rpm, **opt)

    cases = [(a, ref, opt, d, seed) for a in plants for ref in refs for opt in options
             for d, seed in ((0.15, None), (0.1, 5))]
    runs = [ClosedLoopRun(a, d, make(a, ref, opt), seed=seed) for a, ref, opt, d, seed in cases]
    assert _batch_stepper([r.controller for r in runs]) is MractBatch  # the batched path, not the per-run one
    batch = simulate_closed_loop(runs)
    clamped = []
    for (a, ref, opt, d, seed), run, res in zip(cases, runs, batch):
        ctrl = make(a, ref, opt)
        _equal(simulate(a, d, controller=ctrl, seed=seed), res)
        assert run.controller.reference_clamped_fraction == ctrl.reference_clamped_fraction
        clamped.append(ctrl.reference_clamped_fraction)
    assert max(clamped) > 0.0 and min(clamped) == 0.0
