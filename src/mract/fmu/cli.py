"""`mract fmu`: export an actuator config as an FMI 2.0 co-simulation FMU."""

from __future__ import annotations

import json
from pathlib import Path

import typer


def fmu_command(
    config: str = typer.Argument(..., help="actuator TOML file or reference name (antagonistic-joint, mra-150, dasa-hall)"),
    out: Path = typer.Option(Path("actuator.fmu"), "--out", help="FMU file to write (.fmu)"),
    bundle: bool = typer.Option(False, "--bundle", help="also carry mract's Python source inside the FMU, for a "
                                "Python that has mract's dependencies but not mract"),
):
    """Export the actuator as an FMI 2.0 co-simulation FMU (inputs: clutch current commands, motor speed,
    external torque; outputs: clutch torque, joint speed, field and Hall reading, coil current and
    temperature). See docs/fmu.md."""
    from mract import config as cfg
    from mract.fmu.build import build_fmu, model_identifier

    act = cfg.load(config)
    path = build_fmu(act, out, bundle=bundle)
    typer.echo(json.dumps({"out": str(path), "model": model_identifier(act), "step_s": 1.0 / act.control.rate_Hz}))


def register(app: typer.Typer) -> None:
    app.command("fmu")(fmu_command)
