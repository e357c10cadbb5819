"""The batch kernel steps many runs exactly as the one-run path does, and its monitor is the same."""

import numpy as np
import pytest

from mract.errors import InputError
from mract.sim import batch as B
from mract.sim import kernels as K
from mract.sim import layout as L
from mract.sim.loop import simulate
from mract.sim.plant import build


def random_schedules(act, runs, seed, duration=0.6):
    rng = np.random.default_rng(seed)
    n_ticks = B.n_ticks_for(act, duration)
    m = round(act.sim.plant_rate_Hz / act.control.rate_Hz)
    seg = 5
    i_edges = np.zeros((runs, seg), dtype=np.int64)
    d_edges = np.zeros((runs, seg), dtype=np.int64)
    for r in range(runs):
        i_edges[r, 1:] = np.sort(rng.choice(np.arange(1, n_ticks), seg - 1, replace=False))
        d_edges[r, 1:] = np.sort(rng.choice(np.arange(1, n_ticks * m), seg - 1, replace=False))
    currents = B.Schedule(i_edges, rng.uniform(0.0, 0.3, (runs, seg, 2)))
    t_ext = B.Schedule(d_edges, rng.uniform(-45.0, 45.0, (runs, seg)))
    qd0 = rng.uniform(-0.2, 0.2, runs)
    qd0[0] = act.motor.beta * act.motor.speed_rpm * 2 * np.pi / 60  # starts stuck at q_in
    return currents, t_ext, qd0, n_ticks, m


@pytest.mark.parametrize("hysteresis", ["none", "bouc-wen"])
def test_batch_is_bit_identical_to_single_runs(joint, hysteresis):
    joint = joint.replace(**{"field.hysteresis": hysteresis})
    duration = 0.6
    currents, t_ext, qd0, n_ticks, m = random_schedules(joint, 6 if hysteresis == "none" else 3, seed=4,
                                                        duration=duration)
    stats = B.simulate_batch(joint, duration, currents, t_ext, qd0)
    for r in range(qd0.size):
        res = simulate(joint, duration, currents=currents.expand(r, n_ticks), t_ext=t_ext.expand(r, n_ticks * m),
                       qd0=qd0[r], log_every=1)
        single = B.monitor_log(joint, res, qd0[r])
        assert np.array_equal(stats[r], single), (r, stats[r] - single)
        assert stats[r, B.ST_QD] == res.log["qd_rad_s"][-1]
    assert stats[:, B.ST_STUCK_STEPS].sum() > 0 and stats[:, B.ST_BREAKAWAYS].sum() > 0
    assert np.all(stats[:, B.ST_BREAK_ERRORS] == 0)


def test_batch_rejects_plants_it_does_not_cover(mra, joint):
    sch = B.Schedule(np.zeros((1, 1), dtype=np.int64), np.zeros((1, 1, 2)))
    with pytest.raises(InputError, match="two clutches"):
        B.simulate_batch(mra, 0.1, sch, B.Schedule(np.zeros((1, 1), dtype=np.int64), np.zeros((1, 1))), np.zeros(1))
    bad = B.Schedule(np.array([[0, 5, 5]]), np.zeros((1, 3)))
    with pytest.raises(InputError, match="increasing"):
        B.simulate_batch(joint, 0.1, sch, bad, np.zeros(1))
    # a [thermal] table is refused, not silently left out (issue 21)
    from mract import config

    data = config.to_dict(joint)
    data["thermal"] = {"ambient_C": 25.0}
    with pytest.raises(InputError, match="thermal"):
        B.simulate_batch(config.from_dict(data), 0.1, sch, B.Schedule(np.zeros((1, 1), dtype=np.int64),
                                                                        np.zeros((1, 1))), np.zeros(1))


def steps_to_settle(act, currents, limit=20000):
    """Plant steps until both field chains reach a fixed point under constant commands (kernels.field_chain_settles),
    and the plant then."""
    plant = build(act)
    dt = plant.gp[L.GP_DT]
    for n in range(1, limit):
        done = [K.field_chain_settles(plant.cp, plant.cs, k, currents[k], dt, plant.preisach, plant.bouc_wen)
                for k in range(2)]
        if all(done):
            return n, plant
    raise AssertionError(f"no fixed point within {limit} steps")


@pytest.mark.parametrize("hysteresis", ["none", "bouc-wen", "preisach"])
def test_a_settled_field_chain_is_a_fixed_point(joint, hysteresis):
    """What the batch's skip relies on: once a step leaves the chain's state unchanged, further steps do too."""
    act = joint.replace(**{"field.hysteresis": hysteresis, "field.preisach_cells": 6})
    n, plant = steps_to_settle(act, (0.2, 0.05))
    assert 100 < n < 6000  # the lags settle to the last bit in well under 0.6 s at 10 kHz
    cs, relays = plant.cs.copy(), None if plant.preisach is None else plant.preisach.copy()
    for _ in range(50):
        for k, i in enumerate((0.2, 0.05)):
            K.field_chain_step(plant.cp, plant.cs, k, i, plant.gp[L.GP_DT], plant.preisach, plant.bouc_wen)
    assert np.array_equal(plant.cs, cs)
    assert relays is None or np.array_equal(plant.preisach, relays)


def test_batch_skipping_settled_chains_is_bit_identical(joint):
    """Currents held for 0.7 s (chains settle, then are skipped) and switched: still the one-run path bit for bit."""
    duration = 1.4
    n_ticks = B.n_ticks_for(joint, duration)
    m = round(joint.sim.plant_rate_Hz / joint.control.rate_Hz)
    levels = np.array([[[0.2, 0.05], [0.08, 0.25]], [[0.12, 0.12], [0.3, 0.01]]])
    assert steps_to_settle(joint, levels[0, 0])[0] < 0.7 * joint.sim.plant_rate_Hz
    currents = B.Schedule(np.array([[0, 700], [0, 700]], dtype=np.int64), levels)
    t_ext = B.Schedule(np.array([[0, 9000], [0, 3000]], dtype=np.int64), np.array([[0.0, 4.0], [-3.0, 20.0]]))
    qd0 = np.array([0.0, B.input_speed(joint)])
    stats = B.simulate_batch(joint, duration, currents, t_ext, qd0)
    for r in range(qd0.size):
        res = simulate(joint, duration, currents=currents.expand(r, n_ticks), t_ext=t_ext.expand(r, n_ticks * m),
                       qd0=qd0[r], log_every=1)
        assert np.array_equal(stats[r], B.monitor_log(joint, res, qd0[r])), r


def _held_case(joint):
    """Two runs stuck at +-q_in under held currents (chains settle), the disturbance stepped within the
    stuck clutch's capacity (still held, another torque) and then beyond it (breaks loose)."""
    duration = 0.9
    n_ticks = B.n_ticks_for(joint, duration)
    m = round(joint.sim.plant_rate_Hz / joint.control.rate_Hz)
    levels = np.array([[[0.2, 0.05]], [[0.05, 0.25]]])
    currents = B.Schedule(np.zeros((2, 1), dtype=np.int64), levels)
    t_ext = B.Schedule(np.array([[0, 4000, 6000], [0, 5000, 7000]], dtype=np.int64),
                       np.array([[0.0, -3.0, -60.0], [0.0, 2.0, 60.0]]))
    qin = B.input_speed(joint)
    qd0 = np.array([qin, -qin])
    return duration, n_ticks, m, currents, t_ext, qd0


def _run_batch_python(joint, duration, currents, t_ext, qd0):
    """`run_batch` interpreted (its py_func), so that a mutated `repeats_hold` takes effect."""
    from mract.sim.plant import set_initial

    plant = build(joint)
    w = B.motor_speed(joint)
    set_initial(plant, 0.0, 0.0, w)
    stats = np.zeros((qd0.size, B.N_ST))
    B.run_batch.py_func(plant.gp, plant.cp, plant.gs, plant.cs, np.empty_like(plant.gs), np.empty_like(plant.cs),
                        None, None, None, B.n_ticks_for(joint, duration), w, currents.edges, currents.levels,
                        t_ext.edges, t_ext.levels, qd0, B.monitor_params(joint), stats)
    return stats


def test_batch_skipping_held_steps_is_bit_identical(joint, monkeypatch):
    """A stuck joint under settled chains and a held disturbance repeats its hold step: the batch only
    advances q and the clock there (`repeats_hold`), and still gives the one-run path bit for bit; the
    skip is used, and a skip that ignores a changed disturbance or an unsettled chain is caught."""
    duration, n_ticks, m, currents, t_ext, qd0 = _held_case(joint)
    stats = B.simulate_batch(joint, duration, currents, t_ext, qd0)
    singles = []
    for r in range(qd0.size):
        res = simulate(joint, duration, currents=currents.expand(r, n_ticks), t_ext=t_ext.expand(r, n_ticks * m),
                       qd0=qd0[r], log_every=1)
        singles.append(B.monitor_log(joint, res, qd0[r]))
        assert np.array_equal(stats[r], singles[r]), r
        assert np.all(res.log["qd_rad_s"][100:4000] == qd0[r])  # stuck at q_in until the disturbance steps
    assert np.all(stats[:, B.ST_BREAKAWAYS] > 0) and np.all(stats[:, B.ST_BREAK_ERRORS] == 0)
    singles = np.array(singles)

    calls = []
    real = B.repeats_hold

    def counting(held, settled0, settled1, t_now, t_held):
        out = real(held, settled0, settled1, t_now, t_held)
        calls.append(out)
        return out

    monkeypatch.setattr(B, "repeats_hold", counting)
    assert np.array_equal(_run_batch_python(joint, duration, currents, t_ext, qd0), singles)
    assert sum(calls) > 0.3 * len(calls)  # a third of these runs' steps are skipped holds

    # negative controls: the skip without its disturbance check, and without its settled-chain check
    monkeypatch.setattr(B, "repeats_hold", lambda held, s0, s1, t_now, t_held: held and s0 and s1)
    assert not np.array_equal(_run_batch_python(joint, duration, currents, t_ext, qd0), singles)
    monkeypatch.setattr(B, "repeats_hold", lambda held, s0, s1, t_now, t_held: held and t_now == t_held)
    assert not np.array_equal(_run_batch_python(joint, duration, currents, t_ext, qd0), singles)
