"""`mract fmu`: the FMU validates (fmpy) and an fmpy co-simulation reproduces `mract simulate`.

Inputs are piecewise constant on the communication grid (their steps fall between plant steps just
before a communication point), so the FMU's zero-order hold and `mract simulate`'s per-tick (current,
motor) and per-plant-step (torque) sampling see the same values. `simulate --log-every 1` logs the
state after every plant step; its row (k+1) h / dt - 1 is the state at the FMU's time (k+1) h.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from fmpy.validation import validate_fmu  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from mract import config  # noqa: E402
from mract.cli import app  # noqa: E402
from mract.sim.loop import simulate  # noqa: E402
from mract.sim.signals import parse_reference  # noqa: E402

H = 0.002  # communication step: two controller ticks of the 1 kHz configs
DURATION = 0.3
CURRENT0 = "prbs:amp=0.1,offset=0.2,period=0.02,seed=3"
CURRENT1 = "step:amp=0.15,t0=0.14995,offset=0.05"
TORQUE = "step:amp=4,t0=0.09995"
RPM = 40.0
COMPARED = ("t_total_Nm", "c0_t_c_Nm", "c1_t_c_Nm", "qd_rad_s", "q_rad", "c0_B_T", "c1_B_T", "c0_i_A", "c1_i_A",
            "c0_v_coil_V", "c0_t_m_Nm")


# a [thermal] table of the shape `mract design` writes (the values of tests/sim/test_thermal_tracking.py)
NETWORK = {
    "g_coil_mantle_W_per_K": 0.75, "g_coil_cap_W_per_K": 0.26, "g_cap_mantle_W_per_K": 11.1,
    "area_mantle_m2": 0.0216, "area_cap_m2": 0.0132, "convection_W_per_m2K": 6.0, "emissivity": 0.3,
    "ambient_C": 25.0, "c_coil_J_per_K": 16.6, "c_mantle_J_per_K": 60.0, "c_cap_J_per_K": 80.0,
    "resistance_20C_ohm": 3.0, "temp_coeff_per_K": 0.00393,
}


def _invoke(args):
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, (args, r.output, r.exception)
    return r


@pytest.fixture(scope="module")
def joint_fmu(tmp_path_factory):
    path = tmp_path_factory.mktemp("fmu") / "actuator.fmu"
    _invoke(["fmu", "antagonistic-joint", "--out", str(path)])
    return path


def _inputs(n_clutch=2, current=(CURRENT0, CURRENT1), torque=TORQUE, rpm=RPM, stop=DURATION, h=H):
    t = np.arange(int(round(stop / h)) + 1) * h
    cols = [("time", t)]
    for k in range(n_clutch):
        cols.append((f"c{k}_i_cmd_A", parse_reference(current[k])(t)))
    cols += [("motor_rpm", np.full_like(t, rpm)),
             ("t_ext_Nm", parse_reference(torque)(t) if torque else np.zeros_like(t))]
    table = np.zeros(t.size, dtype=[(name, float) for name, _ in cols])
    for name, values in cols:
        table[name] = values
    return table


def _cosimulate(path, outputs, start_values=None, stop=DURATION, h=H, **kw):
    return fmpy.simulate_fmu(str(path), stop_time=stop, step_size=h, output_interval=h, input=_inputs(stop=stop, h=h, **kw),
                             output=list(outputs), start_values=start_values or {})


def _worst(fmu_result, frame, names, dt):
    """Largest |fmu - simulate| / max|simulate| over the communication points, per signal."""
    t = fmu_result["time"][1:]
    rows = np.rint(t / dt).astype(int) - 1
    assert np.allclose(frame["t_s"].to_numpy()[rows], t, rtol=0, atol=1e-12)
    out = {}
    for name in names:
        ref = frame[name].to_numpy()[rows]
        scale = max(float(np.max(np.abs(ref))), 1e-12)
        out[name] = float(np.max(np.abs(fmu_result[name][1:] - ref)) / scale)
    return out


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    _invoke(["simulate", "antagonistic-joint", "--duration", str(DURATION), "--current", f"{CURRENT0};{CURRENT1}",
             "--torque", TORQUE, "--motor-rpm", str(RPM), "--log-every", "1", "--out", str(out)])
    return pd.read_parquet(out / "simulation.parquet")


def test_fmu_validates_and_declares_the_interface(joint_fmu):
    assert validate_fmu(str(joint_fmu)) == []
    md = fmpy.read_model_description(str(joint_fmu))
    by = {v.name: v for v in md.modelVariables}
    assert {n for n, v in by.items() if v.causality == "input"} == {"c0_i_cmd_A", "c1_i_cmd_A", "motor_rpm", "t_ext_Nm"}
    outputs = {n for n, v in by.items() if v.causality == "output"}
    for name in ("c0_t_c_Nm", "c1_t_c_Nm", "t_total_Nm", "qd_rad_s", "c0_B_T", "meas_hall0_V", "c0_i_A", "c0_coil_C"):
        assert name in outputs
    act = config.load("antagonistic-joint")
    assert by["mechanics.inertia_kg_m2"].causality == "parameter"
    assert float(by["mechanics.inertia_kg_m2"].start) == act.mechanics.inertia_kg_m2
    assert md.defaultExperiment.stepSize == str(1.0 / act.control.rate_Hz) or \
        float(md.defaultExperiment.stepSize) == pytest.approx(1.0 / act.control.rate_Hz)


def test_fmpy_cosimulation_matches_mract_simulate(joint_fmu, simulated):
    res = _cosimulate(joint_fmu, COMPARED + ("c0_coil_C",))
    dt = 1.0 / config.load("antagonistic-joint").sim.plant_rate_Hz
    worst = _worst(res, simulated, COMPARED, dt)
    assert max(worst.values()) <= 1e-6, worst
    # the run exercises the model: currents switch, the clutches slip and stick, the torque steps
    assert np.ptp(res["c0_i_A"]) > 0.15 and np.ptp(res["t_total_Nm"]) > 5.0 and np.ptp(res["qd_rad_s"]) > 0.05
    assert np.all(res["c0_coil_C"] == 25.0)  # no [thermal] table: the config's temperature


def test_parameters_reach_the_model(joint_fmu, simulated):
    """Negative control: a changed FMU parameter no longer matches the baseline, and matches a
    `simulate` of the config with that value."""
    act = config.load("antagonistic-joint").replace(**{"mechanics.inertia_kg_m2": 0.9})
    res = _cosimulate(joint_fmu, COMPARED, start_values={"mechanics.inertia_kg_m2": 0.9})
    dt = 1.0 / act.sim.plant_rate_Hz
    assert _worst(res, simulated, ("qd_rad_s",), dt)["qd_rad_s"] > 1e-3

    def current(t):
        return np.column_stack([parse_reference(CURRENT0)(t), parse_reference(CURRENT1)(t)])

    ref = simulate(act, DURATION, currents=current, motor_rpm=RPM, t_ext=parse_reference(TORQUE), log_every=1)
    assert max(_worst(res, pd.DataFrame(ref.columns()), COMPARED, dt).values()) <= 1e-6


def test_thermal_config_coil_temperature_matches_simulate(tmp_path):
    """A config with a [thermal] table (as `mract design` writes): the coil node heats, with the
    slip heat of the locked bench, on the same 0.1 s updates as `simulate`'s thermal.parquet."""
    data = config.to_dict(config.load("mra-150"))
    data["thermal"] = dict(NETWORK)
    hot = config.from_dict(data)
    path = tmp_path / "hot.toml"
    path.write_text(config.dumps(hot))
    fmu = tmp_path / "hot.fmu"
    _invoke(["fmu", str(path), "--out", str(fmu)])
    stop, h = 1.0, 0.01
    HOT_I = "step:amp=0,offset=2.0"
    res = fmpy.simulate_fmu(str(fmu), stop_time=stop, step_size=h, output_interval=h,
                            input=_inputs(1, (HOT_I,), None, hot.motor.speed_rpm, stop, h),
                            output=["c0_coil_C", "c0_t_c_Nm"])
    ref = simulate(hot, stop, currents=lambda t: np.column_stack([parse_reference(HOT_I)(t),
                                                                  np.zeros_like(t)]))
    temps = ref.extra["thermal"]
    at = np.rint(temps["t_s"] / h).astype(int)
    fmu_coil = res["c0_coil_C"][at]
    assert np.max(np.abs(fmu_coil - temps["c0_coil_C"])) <= 1e-6 * np.max(np.abs(temps["c0_coil_C"]))
    assert temps["c0_coil_C"][-1] > temps["c0_coil_C"][0] + 0.1  # it heats


def test_two_instances_in_one_process_and_a_clean_exit(joint_fmu, tmp_path):
    """pythonfmu 0.7's loader mishandles a reference to the entry module (mract.fmu.build._SCRIPT):
    without the fix a second instance fails to instantiate and the process aborts at exit with a
    corrupted heap. A fresh interpreter runs the FMU twice and must exit 0."""
    import os
    import subprocess
    import sys

    code = ("import fmpy, sys\n"
            "for _ in range(2):\n"
            "    r = fmpy.simulate_fmu(sys.argv[1], stop_time=0.01, step_size=0.001, output=['qd_rad_s'])\n"
            "print(len(r))\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    p = subprocess.run([sys.executable, "-c", code, str(joint_fmu)], capture_output=True, text=True, env=env,
                       timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == "11", (p.returncode, p.stdout, p.stderr[-2000:])


def test_bundle_carries_the_source(tmp_path):
    import zipfile

    path = tmp_path / "b.fmu"
    _invoke(["fmu", "antagonistic-joint", "--out", str(path), "--bundle"])
    names = set(zipfile.ZipFile(path).namelist())
    assert {"resources/mract_src/mract/sim/kernels.py", "resources/mract_src/mract/fmu/slave.py",
            "resources/actuator.toml", "binaries/linux64/mract_antagonistic_joint.so"} <= names
    assert not any("__pycache__" in n for n in names)


def test_bad_inputs_are_input_errors(tmp_path):
    from mract.errors import InputError

    r = CliRunner().invoke(app, ["fmu", "antagonistic-joint", "--out", str(tmp_path / "x.zip")])
    assert isinstance(r.exception, InputError) and r.exception.field == "--out"
    from mract.sim.stepper import Stepper

    st = Stepper(config.load("antagonistic-joint"))
    with pytest.raises(InputError, match="step size"):
        st.ticks_for(0.0015)
    with pytest.raises(InputError, match="motor_rpm"):
        st.advance(1, (0.1, 0.1), 1e6)
