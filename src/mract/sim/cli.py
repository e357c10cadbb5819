"""`mract simulate`: run the virtual bench on any actuator config with external inputs."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Optional

import numpy as np
import typer

from mract.errors import InputError


def _currents(text: str, count: int):
    from mract.sim.signals import parse_reference

    parts = [p for p in text.split(";") if p.strip()]
    if not 1 <= len(parts) <= 2:
        raise InputError("--current", text, "one or two current references separated by ';' (A)")
    refs = []
    for k, part in enumerate(parts):
        try:
            value = float(part)
            refs.append(lambda t, v=value: np.full_like(t, v))
        except ValueError:
            refs.append(parse_reference(part, field=f"--current[{k}]"))
    if len(refs) == 1:
        refs.append(lambda t: np.zeros_like(t))
    if count == 1 and len(parts) == 2:
        raise InputError("--current", text, "one current for a config with clutch.count = 1")
    return lambda t: np.column_stack([refs[0](t), refs[1](t)])


def _signal(text: Optional[str], field: str):
    if text is None:
        return None
    from mract.sim.signals import parse_reference

    try:
        value = float(text)
        return lambda t: np.full_like(t, value)
    except ValueError:
        return parse_reference(text, field=field)


def simulate_command(
    config: str = typer.Argument(..., help="actuator TOML file or reference name (antagonistic-joint, mra-150, dasa-hall)"),
    duration: float = typer.Option(..., "--duration", help="simulated time in s"),
    out: Path = typer.Option(Path("out/simulate"), "--out", help="output directory"),
    current: str = typer.Option("0.2", "--current", help="clutch current(s) in A: a number or a reference "
                                "(e.g. 'sine:amp=0.5,offset=1,freq=2'); two clutches: 'I0;I1'"),
    motor_rpm: Optional[float] = typer.Option(None, "--motor-rpm", help="motor speed in rpm (default: config motor.speed_rpm)"),
    torque: Optional[str] = typer.Option(None, "--torque", help="external joint torque in N m: a number or a reference"),
    motion: Optional[str] = typer.Option(None, "--motion", help="imposed joint angle in rad (a reference); sets "
                                         "mechanics.mode = prescribed"),
    q0: float = typer.Option(0.0, "--q0", help="initial joint angle, rad"),
    qd0: float = typer.Option(0.0, "--qd0", help="initial joint speed, rad/s"),
    seed: Optional[int] = typer.Option(None, "--seed", help="noise seed (default: config sim.seed)"),
    log_every: Optional[int] = typer.Option(None, "--log-every", help="log one plant step in N (default: one per control tick)"),
):
    """Simulate an actuator open loop; writes simulation.parquet, metrics.json and simulation.png
    (and thermal.parquet for a config with a \\[thermal] table)."""
    from mract import config as cfg
    from mract.report import figures
    from mract.report.console import print_metrics
    from mract.report.metrics import write_metrics
    from mract.sim.loop import simulate

    act = cfg.load(config)
    imposed = None
    if motion is not None:
        angle = _signal(motion, "--motion")
        act = act.replace(**{"mechanics.mode": "prescribed"})

        def angle_and_speed(t):
            q = angle(t)
            return q, np.gradient(q, t)

        imposed = angle_and_speed
    elif act.mechanics.mode == "prescribed":
        raise InputError("--motion", None, "an imposed angle reference: the config has mechanics.mode = 'prescribed'")
    res = simulate(act, duration, currents=_currents(current, act.clutch.count), motor_rpm=motor_rpm,
                   t_ext=_signal(torque, "--torque"), motion=imposed, q0=q0, qd0=qd0, seed=seed, log_every=log_every)
    out.mkdir(parents=True, exist_ok=True)
    res.save(out / "simulation.parquet")
    log = res.log
    n = act.clutch.count
    metrics = {
        "config": act.name,
        "duration_s": duration,
        "rows": int(len(log["t_s"])),
        "final_q_rad": float(log["q_rad"][-1]),
        "max_abs_qd_rad_s": float(np.max(np.abs(log["qd_rad_s"]))),
        "mean_torque_Nm": float(np.mean(log["t_total_Nm"])),
        "max_abs_torque_Nm": float(np.max(np.abs(log["t_total_Nm"]))),
        "max_current_A": float(max(np.max(np.abs(log[f"c{k}_i_A"])) for k in range(n))),
        "max_coil_voltage_V": float(max(np.max(np.abs(log[f"c{k}_v_coil_V"])) for k in range(n))),
        "max_field_T": float(max(np.max(np.abs(log[f"c{k}_B_T"])) for k in range(n))),
    }
    if "thermal" in res.extra:  # configs from `mract design` carry their thermal network
        import pandas as pd

        temps = res.extra["thermal"]
        pd.DataFrame(temps).to_parquet(out / "thermal.parquet", index=False)
        metrics["final_coil_temp_C"] = float(max(temps[f"c{k}_coil_C"][-1] for k in range(n)))
        metrics["final_fluid_temp_C"] = float(max(temps[f"c{k}_fluid_C"][-1] for k in range(n)))
    write_metrics(out, metrics)
    fig, axes = figures.subplots(3, 1, size=(8.0, 6.5), sharex=True)
    t = log["t_s"]
    for k in range(n):
        axes[0, 0].plot(t, log[f"c{k}_i_A"], lw=0.8, label=f"clutch {k} current")
        axes[1, 0].plot(t, log[f"c{k}_t_c_Nm"], lw=0.8, label=f"clutch {k} torque")
    axes[1, 0].plot(t, log["t_total_Nm"], lw=0.8, color="k", label="total")
    axes[2, 0].plot(t, log["qd_rad_s"] * 180 / math.pi, lw=0.8)
    axes[0, 0].set_ylabel("current [A]")
    axes[1, 0].set_ylabel("torque [N m]")
    axes[2, 0].set_ylabel("joint speed [deg/s]")
    axes[2, 0].set_xlabel("time [s]")
    axes[0, 0].legend()
    axes[1, 0].legend()
    figures.save(fig, out / "simulation.png")
    print_metrics(f"simulate {act.name}", metrics)
    typer.echo(json.dumps({"out": str(out)}))


def register(app: typer.Typer) -> None:
    app.command("simulate")(simulate_command)
