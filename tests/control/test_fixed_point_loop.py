"""Closed loop on the identified dasa-hall bench: the fixed-point chain (C library and oracle) against
the float hall-pid it was converted from."""

import pytest

from mract import config
from mract.control.torque import run_tracking
from mract.sim.signals import PAPER_A_REFERENCES as REFERENCES
from mract.sim.signals import parse_reference
from mract.sysid.bench import identify_bench


@pytest.fixture(scope="module")
def bench():
    act = config.load("dasa-hall")
    return act, identify_bench(act)


@pytest.mark.parametrize("key", sorted(REFERENCES))
def test_c_fixed_rmse_within_5_percent_of_float(bench, key):
    act, models = bench
    ref = parse_reference(REFERENCES[key])
    flt = run_tracking(act, models, "hall-pid", ref, 4.0)[1]["rmse_Nm"]
    fix = run_tracking(act, models, "c-fixed", ref, 4.0)[1]["rmse_Nm"]
    assert abs(fix / flt - 1.0) <= 0.05, (key, fix, flt)


def test_c_library_and_oracle_close_the_same_loop(bench):
    from mract.control.c_fixed import CFixedController
    from mract.sim.loop import simulate

    act, models = bench
    ref = parse_reference(REFERENCES["multisine"])
    logs = []
    for backend in ("c", "python"):
        ctrl = CFixedController(models, ref, act.motor.speed_rpm, backend=backend)
        simulate(act, 1.0, controller=ctrl)
        logs.append(ctrl.log)
    assert len(logs[0]) == 500 and logs[0] == logs[1]


@pytest.fixture(scope="module")
def bounds(bench):
    from mract.control.c_fixed import CFixedController
    from mract.fx import bounds as fx_bounds

    act, models = bench
    c = CFixedController(models, parse_reference(REFERENCES["square"]), act.motor.speed_rpm, backend="python")
    return fx_bounds.paper_a_bounds(c, c.params, c.adc)


def test_static_map_error_over_every_code_within_the_analytic_bound(bounds):
    assert 0 < bounds["static_exhaustive_Nm"] <= bounds["static_bound_Nm"] < 0.01


@pytest.mark.parametrize("key", ["square", "sine-5hz"])
def test_oracle_within_the_bound_of_the_float_controller_in_closed_loop(bench, bounds, key):
    """The integer estimate against the float estimator on every tick of a closed-loop run, and the
    two closed loops' tracking RMSEs, within the analysis' bounds."""
    from mract.control.c_fixed import CFixedController
    from mract.control.estimators import ArxEstimator
    from mract.sim.loop import simulate

    act, models = bench
    ref = parse_reference(REFERENCES[key])
    c = CFixedController(models, ref, act.motor.speed_rpm, backend="python")
    simulate(act, 4.0, controller=c)
    est = ArxEstimator(models.arx, models.static_hall)
    est.reset(y0=models.static_hall(models.hall_v0_V))
    diff = max(abs(est.from_hall(code * c.adc.lsb_V) - t_hat * 2.0 ** -12) for code, _, _, t_hat, _ in c.log)
    assert diff <= bounds["estimate_bound_Nm"]
    flt = run_tracking(act, models, "hall-pid", ref, 4.0)[1]["rmse_Nm"]
    fix = run_tracking(act, models, "c-fixed", ref, 4.0, backend="python")[1]["rmse_Nm"]
    assert abs(fix - flt) <= bounds["rmse_bound_Nm"]


def test_bad_c_fixed_options_are_input_errors(bench):
    from mract.control.c_fixed import CFixedController
    from mract.errors import InputError
    from mract.fx.clib import qemu_bench

    act, models = bench
    ref = parse_reference(REFERENCES["square"])
    with pytest.raises(InputError):
        CFixedController(models, ref, act.motor.speed_rpm, chain="paper-z")
    with pytest.raises(InputError):
        CFixedController(models, ref, act.motor.speed_rpm, backend="fpga")
    with pytest.raises(InputError):
        qemu_bench("coil")


@pytest.mark.parametrize("kind", ["random", "windup"])
def test_whole_chain_open_loop_within_its_running_bound(bench, kind):
    """Paper A's chain and the float hall-pid on the same ADC codes and Q5.12 references, open loop:
    T_s and T^ within E_s and E_est, the PID's output, integrator and derivative state within
    fx_bounds.PaperABound on every tick. Random: reference levels over the identified range and a
    Hall random walk (the output saturates both ways, so the two sides' conditional integration may
    switch apart: measured 0.43 A of 0.87 A bound on i_cmd); wind-up: the reference near the ceiling
    with the Hall reading at zero field for 1.5 s, then released."""
    import numpy as np

    from mract.control.c_fixed import CFixedController
    from mract.control.torque import HallPID
    from mract.fx import oracle as fx
    from mract.fx.bounds import PaperABound

    act, models = bench
    rng = np.random.default_rng(4)
    n, dt = 2000, models.dt
    lo, hi = models.torque_floor_Nm, models.torque_ceiling_Nm
    if kind == "random":
        refs = np.repeat(rng.uniform(lo, hi, n // 100), 100)
        codes = np.clip(np.cumsum(rng.integers(-3, 4, n)) + 800, 0, 4095)
    else:
        refs, codes = np.full(n, 0.9 * hi), np.where(np.arange(n) < 1500, 410, 3000)
    refs = np.round(refs * 4096) / 4096  # Q5.12-exact: the same reference on both sides
    ref = lambda t: refs[np.minimum(np.round(np.asarray(t) / dt).astype(int), n - 1)]
    c = CFixedController(models, ref, act.motor.speed_rpm, backend="python")
    flt = HallPID(models, ref, act.motor.speed_rpm)
    flt.reset()
    b = PaperABound(c.params, flt, c.adc)
    chain = fx.PaperAFx(c.params)
    scale = {"t_s": 2 ** -12, "t_hat": 2 ** -12, "i_cmd": 2 ** -14, "integ": 2 ** -28, "d": 2 ** -28}
    ratio = dict.fromkeys(scale, 0.0)
    for k in range(n):
        out = dict(zip(fx.PaperAFx.OUTPUTS, chain.row(int(codes[k]), fx.to_q(refs[k], 12))))
        bd = b.step(k * dt, int(codes[k]))
        for name, s in scale.items():
            err = abs(out[name] * s - bd[name + "_f"])
            assert err <= bd[name], (k, name, err, bd[name])
            ratio[name] = max(ratio[name], err / bd[name] if bd[name] else 0.0)
    if kind == "random":
        assert ratio["t_hat"] >= 0.3 and ratio["i_cmd"] >= 0.3  # measured 0.54, 0.81
