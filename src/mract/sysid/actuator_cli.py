"""``mract identify actuator LOG --base CONFIG --out actuator.toml``: bench log -> actuator config.

The base config supplies the rig's nameplate facts (``RigSpec.from_actuator``: supply voltage,
amplifier bandwidth, Hall sensitivity, reducer ratio, fluid type, torque-sensor bandwidth) and the
template for everything the fit does not identify (geometry, mechanics, sensors); its plant
parameters are not read by the fit, which sees only the log.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from mract.errors import InputError
from mract.report.console import print_table


def actuator_command(
    log: Path = typer.Argument(..., help="bench log (CSV/Parquet) with columns t_s, i_cmd_A, i_meas_A, hall_V, "
                                         "torque_Nm, q_enc_rad, motor_rpm"),
    out: Path = typer.Option(..., "--out", help="actuator config to write (.toml)"),
    base: str = typer.Option(..., "--base", help="the rig's config: nameplate facts and the template for the rest"),
    split: float = typer.Option(0.7, "--split", help="fit on this first fraction of the log, validate on the rest"),
    as_json: bool = typer.Option(False, "--json", help="print the identification report as JSON"),
    save: Optional[Path] = typer.Option(None, "--save", help="also write the report as JSON"),
):
    """Grey-box fit of coil R and L, field chain (gain, saturation, Bouc-Wen, eddy lag, creep), yield scale,
    drag and viscous coefficient from a bench log; writes a config that runs as it is."""
    from mract import config
    from mract.sysid.actuator_fit import LOG_COLUMNS, RigSpec, fit_actuator, to_config
    from mract.sysid.data import load_logged

    if out.suffix.lower() != ".toml":
        raise InputError("--out", str(out), "a .toml file name")
    act = config.load(base)
    logged = load_logged(log, columns=[c for c in LOG_COLUMNS if c != "t_s"], time="t_s")
    cols = {"t_s": logged.t, **logged.columns}
    fit = fit_actuator(cols, RigSpec.from_actuator(act), split)
    written = to_config(act, fit)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(config.dumps(written))
    report = {**fit.to_dict(), "nrmse_validation_mean": sum(fit.nrmse_validation.values()) / 3.0,
              "config": str(out), "base": str(base), "log": str(log),
              "units": {"resistance_ohm": "ohm", "inductance_H": "H", "yield_coefficient_m3": "m^3 (T = K tau_y)",
                        "viscous_Nm_s_per_rad": "N m s/rad", "drag_torque_Nm": "N m"}}
    if save is not None:
        save.parent.mkdir(parents=True, exist_ok=True)
        save.write_text(json.dumps(report, indent=2))
    if as_json:
        typer.echo(json.dumps(report, indent=2))
        return
    rows = [(k, f"{v:.6g}") for k, v in fit.params.items()]
    rows += [(f"NRMSE validation {k}", f"{v:.4g}") for k, v in fit.nrmse_validation.items()]
    rows.append(("written", str(out)))
    print_table(f"actuator from {log.name}", rows, fit.warnings)
