"""The compiled thermal update (`kernels.run_ticks_thermal`) against the Python tracker it replaced.

`simulate` advances a [thermal] network inside the kernel; `thermal_kernel=False` runs the reference,
`ThermalTracker.update` in Python between kernel chunks. Both must give the same run bit for bit:
every log column, every measurement and every row of the temperature table. (Where numpy's exp is not
libm's, as numpy's AVX-512 exp is not, the tracker's viscosity rounds differently from the kernel's
math.exp; there the comparison is to 1e-9 relative and the 1e-12 mutant is not tried.)
"""

import math

import numpy as np
import pytest

from mract import config
from mract.control.controllers import antagonistic_velocity
from mract.sim import kernels as K
from mract.sim import scenarios
from mract.sim.loop import simulate
from mract.sim.thermal_tracking import ThermalTracker

DEG = np.pi / 180.0
_PROBE = np.linspace(-2.0, 0.5, 2001)
EXACT = all(float(np.exp(np.asarray(x))) == math.exp(x) for x in _PROBE)  # numpy's exp is libm's here


@pytest.fixture(scope="module")
def full_joint():
    """The free antagonistic joint with every model on (as `realtime_factor_full` runs it)."""
    return scenarios.full_joint(config.load("antagonistic-joint"))


def reference(t):
    return np.where(np.floor(np.asarray(t) / 0.5) % 2 == 0, 1.0, -1.0) * 3.5 * DEG


def push(t):
    """An 18 N m half-sine push past the input speed: active, stuck and braking phases."""
    t = np.asarray(t, dtype=float)
    return np.where((t > 0.3) & (t < 0.9), -18.0 * np.sin(np.pi * (t - 0.3) / 0.6), 0.0)


def velocity(act):
    return antagonistic_velocity(rate_hz=act.control.rate_Hz, motor_rpm=act.motor.speed_rpm, reference=reference)


def same(x, y):
    return np.array_equal(x, y) if EXACT else np.allclose(x, y, rtol=1e-9, atol=1e-12)


def assert_same_run(a, b):
    for name in b.log:
        assert same(a.log[name], b.log[name]), name
    assert same(a.meas, b.meas) and same(a.i_cmd, b.i_cmd)
    ta, tb = a.extra["thermal"], b.extra["thermal"]
    assert ta.keys() == tb.keys()
    for name in tb:
        assert same(ta[name], tb[name]), name


def test_compiled_thermal_update_is_the_python_one_bit_for_bit(full_joint):
    # 1.05 s: ten updates and a last half interval; stick-slip under the compiled velocity PI
    runs = [simulate(full_joint, 1.05, controller=velocity(full_joint), t_ext=push, thermal_kernel=tk)
            for tk in (True, False)]
    assert_same_run(*runs)
    temps = runs[0].extra["thermal"]
    assert temps["t_s"].size == 12 and temps["t_s"][-1] == pytest.approx(1.05)
    assert np.all(np.diff(temps["c0_coil_C"]) > 0) and temps["c0_slip_W"].max() > 0.0 < temps["c1_slip_W"].max()
    stuck = np.abs(np.abs(runs[0].log["qd_rad_s"]) - runs[0].log["qin_rad_s"]) < 1e-12
    assert 0.05 < stuck.mean() < 0.95  # both stuck and slipping phases were stepped
    # open loop with a sparse log (13 plant steps a row: the slip heat's rows do not line up with ticks)
    runs = [simulate(full_joint, 0.45, currents=(0.8, 0.3), t_ext=push, log_every=13, thermal_kernel=tk)
            for tk in (True, False)]
    assert_same_run(*runs)


def test_python_controller_path_runs_the_compiled_update_too(full_joint):
    class Hold:
        def step(self, t, meas):
            return 0.5 + 0.4 * (t > 0.15), 0.2, full_joint.motor.speed_rpm

    runs = [simulate(full_joint, 0.35, controller=Hold(), t_ext=push, thermal_kernel=tk) for tk in (True, False)]
    assert_same_run(*runs)
    assert runs[0].extra["thermal"]["t_s"].size == 4  # no update for the last half interval on this path


@pytest.mark.parametrize("mutation", ["slip heat dropped", "mantle capacity 1e-12 off"])
def test_the_comparison_sees_a_mutated_update(full_joint, monkeypatch, mutation):
    """Negative controls: the compiled update without the slip heat, or with one heat capacity off by a
    relative 1e-12, fails the comparison."""
    if mutation != "slip heat dropped" and not EXACT:
        pytest.skip("numpy's exp is not libm's here: the runs agree to round-off only")
    made = ThermalTracker.kernel_arrays

    def mutated(self, *args):
        arrays = made(self, *args)
        if mutation == "slip heat dropped":
            arrays[0][K.TP_SLIP_FROM_LOG] = 0.0
        else:
            arrays[0][K.TP_C_MANTLE] *= 1.0 + 1e-12
        return arrays

    ref = simulate(full_joint, 0.45, controller=velocity(full_joint), t_ext=push, thermal_kernel=False)
    monkeypatch.setattr(ThermalTracker, "kernel_arrays", mutated)
    mutant = simulate(full_joint, 0.45, controller=velocity(full_joint), t_ext=push)
    with pytest.raises(AssertionError):
        assert_same_run(mutant, ref)


def test_pairwise_sum_is_numpys_mean():
    rng = np.random.default_rng(3)
    stack = np.zeros((K.STACK, 4))
    for n in list(range(1, 300)) + [1000, 1003, 4097]:
        a = rng.normal(size=n) * 10.0 ** rng.uniform(-3, 3, size=n)
        assert K.pairwise_sum(a, n, stack) / n == np.mean(a), n
