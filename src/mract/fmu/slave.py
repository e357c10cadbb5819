"""The FMU's slave: an FMI 2.0 co-simulation model of one actuator, stepping `mract.sim.stepper`.

pythonfmu (PyPI) wraps this class in a binary that embeds Python: the importing environment must
have mract and its dependencies (numpy, scipy, numba ...), see docs/fmu.md. The actuator config is
the FMU's resources/actuator.toml; every numeric config key is an FMU parameter of the same dotted
name (e.g. ``coil.resistance_ohm``), read at the end of initialization. The variable names are the
columns of `mract simulate`'s simulation.parquet:

inputs   c0_i_cmd_A (c1_i_cmd_A)  clutch current command, A (the amplifier and coil are in the model)
         motor_rpm                 input (motor) speed, rpm
         t_ext_Nm                  external torque on the joint, N m
outputs  c{k}_t_c_Nm, t_total_Nm   clutch torque(s) and their sum on the joint, N m
         qd_rad_s, q_rad           joint speed and angle
         c{k}_B_T, meas_hall{k}_V  field in the gap (what the Hall sensor measures), T; its reading, V
         c{k}_i_A, c{k}_v_coil_V   coil current, A; coil voltage, V
         c{k}_coil_C               coil temperature, C (thermal network of a config with [thermal];
                                   else the constant fluid.temperature_C the model is taken at)

Inputs are held over each communication step (zero-order hold); a step must be a whole number of
controller ticks (1 / control.rate_Hz).
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from mract import config as cfg
from mract.sim.stepper import Stepper

CONFIG_FILE = "actuator.toml"
FIXED_KEYS = ("clutch.count",)  # sets the model's inputs and outputs, so it is not a parameter


def parameter_keys(act: cfg.Actuator) -> list[tuple[str, type, object]]:
    """(dotted key, type, value) of every numeric config key the FMU exposes as a parameter."""
    keys = []
    for section in cfg.SECTIONS:
        table = getattr(act, section)
        for f in dataclasses.fields(table):
            value = getattr(table, f.name)
            key = f"{section}.{f.name}"
            if key in FIXED_KEYS or isinstance(value, (bool, str)) or not isinstance(value, (int, float)):
                continue
            keys.append((key, int if isinstance(value, int) else float, value))
    return keys


def output_names(n_clutch: int) -> list[str]:
    names = ["t_total_Nm", "qd_rad_s", "q_rad", "qin_rad_s"]
    for k in range(n_clutch):
        names += [f"c{k}_t_c_Nm", f"c{k}_t_m_Nm", f"c{k}_B_T", f"meas_hall{k}_V", f"c{k}_i_A", f"c{k}_v_coil_V",
                  f"c{k}_coil_C"]
    return names + ["meas_q_enc_rad", "meas_torque_meas_Nm"]


class ActuatorSlave(Fmi2Slave):
    author = "mract"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        path = Path(self.resources) / CONFIG_FILE
        self.base = cfg.from_dict(tomllib.loads(path.read_text()), source=str(path))
        self.modelName = self.__class__.__name__
        self.description = f"mract MR clutch actuator {self.base.name}: {self.base.description}"
        tick = 1.0 / self.base.control.rate_Hz
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=1.0, step_size=tick)
        n = self.base.clutch.count
        self.inputs = {f"c{k}_i_cmd_A": 0.0 for k in range(n)}
        self.inputs["motor_rpm"] = float(self.base.motor.speed_rpm)
        self.inputs["t_ext_Nm"] = 0.0
        self.params = {"q0_rad": 0.0, "qd0_rad_s": 0.0}
        self.params.update({key: value for key, _, value in parameter_keys(self.base)})
        self.stepper: Stepper | None = None
        self.out = dict.fromkeys(output_names(n), 0.0)

        def get(store, key):
            return lambda: store[key]

        def put(store, key, kind):
            def setter(v):
                store[key] = kind(v)
            return setter

        for key, value in self.inputs.items():
            self.register_variable(Real(key, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
                                        getter=get(self.inputs, key), setter=put(self.inputs, key, float)))
        kinds = {"q0_rad": float, "qd0_rad_s": float}
        kinds.update({key: kind for key, kind, _ in parameter_keys(self.base)})
        for key, kind in kinds.items():
            var = Integer if kind is int else Real
            self.register_variable(var(key, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                                       getter=get(self.params, key), setter=put(self.params, key, kind)))
        for key in self.out:
            self.register_variable(Real(key, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                                        getter=get(self.out, key)))

    def exit_initialization_mode(self):
        base = {key: value for key, _, value in parameter_keys(self.base)}
        changed = {k: v for k, v in self.params.items() if k in base and v != base[k]}
        act = self.base.replace(**changed) if changed else self.base
        self.stepper = Stepper(act, self.params["q0_rad"], self.params["qd0_rad_s"], self.inputs["motor_rpm"])
        self.out.update({k: v for k, v in self.stepper.outputs().items() if k in self.out})

    def do_step(self, current_time: float, step_size: float) -> bool:
        st = self.stepper
        if abs(current_time - st.time) > 1e-9 * max(1.0, current_time):
            self.log(f"communication point {current_time} is not the model time {st.time} (no rollback)",
                     Fmi2Status.error)
            return False
        n = st.ticks_for(step_size)
        i_cmd = (self.inputs["c0_i_cmd_A"], self.inputs.get("c1_i_cmd_A", 0.0))
        st.advance(n, i_cmd, self.inputs["motor_rpm"], self.inputs["t_ext_Nm"])
        self.out.update({k: v for k, v in st.outputs().items() if k in self.out})
        return True
