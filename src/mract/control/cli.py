"""`mract tune CONFIG --out DIR`: identify a (virtual) actuator from its sensors, derive the gains,
write `controller.toml`; and the reader experiments use for `--controller-config`.

controller.toml, top level: `phase_margin_deg`, `gain_margin_db` and `crossover_hz` of mract's Hall
loop on the identified model, the config it was tuned on and the design target; tables `[mract]`
(the `MractGains`), `[sensor-pid]` (normalized gains and the margins they give on the torque loop),
`[model-reference-ff]` (paper B's published gains) and `[identified]` (the bench model the gains came
from: coil R and L/R, current-loop lag, eddy and Hall-sensor lags, creep, noise, torque floor and
ceiling, the loop's gain at the operating point); `not_identifiable` and the tables
`[standard_errors]`, `[relative_standard_errors]`: the identified loop parameters' standard errors from
their fits' Jacobians (`mract.sysid.bench.bench_uncertainty`), flagged not identifiable on a bound of
their fit or with a relative standard error above 50 % (each flag also a warning on stderr).
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import asdict, fields
from pathlib import Path
from typing import Optional

import typer

from mract.control.torque import PAPER_B_GAINS, gain_scale
from mract.control.torque import SENSOR_PID_GAINS as SENSOR_PID_DEFAULTS
from mract.errors import InputError


def tune_document(act, source: str, torque_Nm: float | None = None, bench=None) -> dict:
    """Identify `act` on a VirtualBench (or on `bench`: a rig log's `ReplayBench`, a recording bench)
    and derive every controller's gains: the controller.toml content."""
    from mract.control import tuning
    from mract.sysid.bench import identify_bench

    models = identify_bench(act if bench is None else bench, arx=False)
    t_op = float(torque_Nm) if torque_Nm is not None else 0.125 * models.torque_ceiling_Nm
    if not models.torque_floor_Nm < t_op < models.torque_ceiling_Nm:
        raise InputError("--torque", t_op, f"between the identified floor {models.torque_floor_Nm:.3g} and "
                                           f"ceiling {models.torque_ceiling_Nm:.4g} N m")
    g = tuning.tune_mract(models, t_op)
    loop = tuning.loop_model(models, t_op)
    k = gain_scale(models, t_op)
    tau = max(models.torque_lag_s, models.dt)
    kp, ki = SENSOR_PID_DEFAULTS["kp_n"] / k, SENSOR_PID_DEFAULTS["ki_n"] / (k * tau)
    pm_s, gm_s, wc_s = tuning.sensor_pid_margins(models, kp, ki, t_op)
    unc = models.extra.get("uncertainty", {})
    return {
        "phase_margin_deg": g.phase_margin_deg, "gain_margin_db": g.gain_margin_db, "crossover_hz": g.crossover_hz,
        "tuned_on": source, "operating_torque_Nm": t_op,
        "target": {"phase_margin_min_deg": tuning.PM_MIN_DEG, "gain_margin_min_db": tuning.GM_MIN_DB,
                   "crossover_max_hz": tuning.MAX_CROSSOVER_FRACTION / models.dt,
                   "noise_voltage_share": tuning.NOISE_VOLTAGE_SHARE},
        "mract": asdict(g),
        "sensor-pid": {**SENSOR_PID_DEFAULTS, "kp_A_per_Nm": kp, "ki_A_per_Nm_s": ki, "phase_margin_deg": pm_s,
                       "gain_margin_db": gm_s, "crossover_hz": wc_s / (2 * math.pi)},
        "model-reference-ff": dict(PAPER_B_GAINS),
        "identified": {
            "coil_resistance_ohm": models.coil_resistance_ohm, "coil_tau_s": models.coil_tau_s,
            "coil_inductance_H": models.coil_inductance_H, "current_lag_s": models.current_lag_s,
            "eddy_lag_s": models.eddy_lag_s, "hall_sensor_lag_s": models.hall_sensor_lag_s,
            "torque_lag_s": models.torque_lag_s, "creep_fraction": models.creep_fraction,
            "creep_tau_s": models.creep_tau_s, "hall_noise_V": models.hall_noise_V,
            "torque_noise_Nm": models.torque_noise_Nm, "torque_floor_Nm": models.torque_floor_Nm,
            "torque_ceiling_Nm": models.torque_ceiling_Nm, "loop_gain_V_per_A": loop.gain_V_per_A,
            "pid_gain_scale_Nm_per_A": k, "supply_voltage_V": models.supply_voltage_V,
            "current_limit_A": models.current_limit_A, "control_rate_Hz": 1.0 / models.dt},
        # the identified loop parameters' standard errors from their fits' Jacobians (sysid.bench.bench_uncertainty)
        "not_identifiable": list(unc.get("not_identifiable", [])),
        "standard_errors": dict(unc.get("standard_errors", {})),
        "relative_standard_errors": {k: v for k, v in unc.get("relative_standard_errors", {}).items() if v is not None},
    }


def _toml_value(v) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        v = float(v)
        return "inf" if v == math.inf else repr(v)
    return json.dumps(str(v))


def to_toml(doc: dict) -> str:
    """TOML text of a two-level document (scalars at the top, then one table per dict)."""
    lines = ["# written by `mract tune`: gains derived from the bench identification (docs/control.md)"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for name, table in doc.items():
        if isinstance(table, dict):
            key = name if name.replace("_", "").isalnum() else json.dumps(name)
            lines += ["", f"[{key}]"] + [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def load_controller_config(path: str | Path) -> dict:
    """Read and validate a controller.toml; every problem is an InputError naming the key."""
    p = Path(path)
    if not p.is_file():
        raise InputError("--controller-config", str(path), "an existing controller.toml written by `mract tune`")
    try:
        doc = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputError("--controller-config", str(path), f"valid TOML ({exc})") from None
    from mract.control.tuning import MractGains

    for key in ("phase_margin_deg", "gain_margin_db"):
        if not isinstance(doc.get(key), (int, float)):
            raise InputError(f"controller.{key}", doc.get(key), "a number (written by `mract tune`)")
    table = doc.get("mract")
    if not isinstance(table, dict):
        raise InputError("controller.mract", table, "a [mract] table of gains")
    positive = ("kp_A_per_V", "ti_s", "lead_filter_s")
    for f in fields(MractGains):
        v = table.get(f.name)
        if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or (f.name in positive and v <= 0):
            raise InputError(f"controller.mract.{f.name}", v, "a finite number " + ("> 0" if f.name in positive else ">= 0"))
    sp = doc.get("sensor-pid", {})
    for key in SENSOR_PID_DEFAULTS:
        if key in sp and not (isinstance(sp[key], (int, float)) and math.isfinite(sp[key]) and sp[key] >= 0):
            raise InputError(f"controller.sensor-pid.{key}", sp[key], "a finite number >= 0")
    return doc


def controller_options(name: str, controller_config: str | Path | dict | None) -> dict:
    """Keyword options for `make_controller(name, ...)` from a controller.toml (none without one)."""
    if controller_config is None:
        return {}
    doc = controller_config if isinstance(controller_config, dict) else load_controller_config(controller_config)
    if name == "mract":
        from mract.control.tuning import MractGains

        return {"gains": MractGains(**{f.name: float(doc["mract"][f.name]) for f in fields(MractGains)})}
    if name in ("sensor-pid", "hall-pid"):
        sp = doc.get("sensor-pid", {})
        return {k: float(sp[k]) for k in SENSOR_PID_DEFAULTS if k in sp}
    if name == "model-reference-ff":
        return {k: float(v) for k, v in doc.get("model-reference-ff", {}).items() if k in PAPER_B_GAINS}
    return {}


def tune_command(
    config: str = typer.Argument(..., help="actuator TOML or reference name (e.g. mra-150, out/design/actuator.toml)"),
    out: Path = typer.Option(Path("out/tune"), "--out", help="output directory for controller.toml"),
    torque: Optional[float] = typer.Option(None, "--torque", help="operating torque in N m the loop is tuned at "
                                           "(default: 1/8 of the identified ceiling)"),
    log: Optional[Path] = typer.Option(None, "--log", help="tune from this recorded sensor log (CSV or Parquet, "
                                       "columns in docs/control.md 'Rig logs') instead of the virtual bench; "
                                       "CONFIG then gives only the amplifier's ratings"),
    record: Optional[Path] = typer.Option(None, "--record", help="also write the virtual bench's sensor log of the "
                                          "identification program here (the format --log reads)"),
):
    """Identify the actuator from its sensors and derive every controller gain; writes OUT/controller.toml."""
    from mract import config as cfg

    if log is not None and record is not None:
        raise InputError("--record", str(record), "no --record with --log (a recorded log is not re-recorded)")
    act = cfg.load(config)
    bench = None
    if log is not None:
        from mract.sysid.rig_log import ReplayBench

        bench = ReplayBench(log, act.coil.supply_voltage_V, act.coil.current_limit_A)
    elif record is not None:
        from mract.sysid.bench import VirtualBench
        from mract.sysid.rig_log import RecordingBench

        bench = RecordingBench(VirtualBench(act))
    doc = tune_document(act, str(log) if log is not None else str(config), torque, bench)
    if record is not None:
        bench.save(record)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "controller.toml"
    path.write_text(to_toml(doc))
    shown = {k: round(doc[k], 2) if math.isfinite(doc[k]) else str(doc[k])  # JSON has no infinity
             for k in ("phase_margin_deg", "gain_margin_db", "crossover_hz")}
    typer.echo(json.dumps({"controller": str(path), **shown, "not_identifiable": doc["not_identifiable"]}))
    import sys

    for name in doc["not_identifiable"]:
        rel = doc["relative_standard_errors"].get(name)
        why = f"relative standard error {rel:.0%}" if rel is not None and rel > 0.5 else "on a bound of its fit"
        print(f"warning: not identifiable: {name} ({why})", file=sys.stderr)


def register(app) -> None:
    app.command("tune")(tune_command)
