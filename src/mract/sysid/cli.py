"""``mract identify``: ARX and hysteresis identification from logged CSV/Parquet data.

Registered by ``mract.cli`` through ``register(app)``. Bad input raises ``InputError`` naming the
option (``--input``, ``--na`` ...), which ``mract.cli.main`` prints as one line with exit code 2.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from mract.errors import InputError

identify_app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                           help="Identify models (ARX of paper A eq. 6, Bouc-Wen, Preisach) from logged data.")

_DATA_HELP = "CSV or Parquet log with a time column (t or time_s, or --time) and named columns"


def _load(data: Path, input_col: str, output_col: str, time: Optional[str], resample: bool):
    from mract.sysid.data import load_logged

    if input_col == output_col:
        raise InputError("--output", output_col, "a column other than --input")
    return load_logged(data, columns={"--input": input_col, "--output": output_col}, time=time,
                       resample=resample, time_field="--time")


def _print_table(title: str, rows: list[tuple[str, str]]) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for k, v in rows:
        table.add_row(k, v)
    Console().print(table)


@identify_app.command("arx")
def arx_command(
    data: Path = typer.Argument(..., help=_DATA_HELP),
    input_col: str = typer.Option(..., "--input", help="input column u (e.g. static torque or current)"),
    output_col: str = typer.Option(..., "--output", help="output column y (e.g. measured torque)"),
    na: Optional[int] = typer.Option(None, "--na", help="fixed output order (default 2 when --nb is given)"),
    nb: Optional[int] = typer.Option(None, "--nb", help="fixed input order (default 2 when --na is given)"),
    nk: int = typer.Option(1, "--nk", help="input delay in samples (paper A eq. 6: 1)"),
    select: Optional[str] = typer.Option(None, "--select",
                                         help="aic|bic|validation: search na, nb in 1..--max-order "
                                              "(default bic when no --na/--nb)"),
    max_order: int = typer.Option(4, "--max-order", help="largest na and nb searched by --select"),
    split: float = typer.Option(0.7, "--split", help="estimation fraction for --select validation"),
    time: Optional[str] = typer.Option(None, "--time", help="time column (default t, else time_s)"),
    resample: bool = typer.Option(False, "--resample", help="sort and interpolate onto a uniform grid"),
    as_json: bool = typer.Option(False, "--json", help="print JSON instead of a table"),
):
    """Fit the ARX model y(t) = -a1 y(t-1) ... + b1 u(t-nk) ... (paper A eq. 6) by least squares."""
    from mract.sysid.arx import CRITERIA, fit_arx, select_order

    if select is not None and (na is not None or nb is not None):
        raise InputError("--select", select, "either --na/--nb (a fixed order) or --select (a search), not both")
    if select is not None and select.lower() not in CRITERIA:
        raise InputError("--select", select, "one of " + ", ".join(CRITERIA))
    if na is not None and na < 0:
        raise InputError("--na", na, "an integer >= 0")
    if nb is not None and nb < 1:
        raise InputError("--nb", nb, "an integer >= 1")
    if nk < 0:
        raise InputError("--nk", nk, "an integer >= 0")
    if not 1 <= max_order <= 20:
        raise InputError("--max-order", max_order, "an integer in 1..20")
    if not 0.1 <= split <= 0.95:
        raise InputError("--split", split, "a fraction in [0.1, 0.95]")
    logged = _load(data, input_col, output_col, time, resample)
    u, y = logged.columns[input_col], logged.columns[output_col]
    selection = None
    if na is None and nb is None:
        selection = select_order(u, y, range(1, max_order + 1), range(1, max_order + 1), nk,
                                 (select or "bic").lower(), logged.dt, split)
        model = selection.model
    else:
        model = fit_arx(u, y, 2 if na is None else na, 2 if nb is None else nb, nk, logged.dt)
    m = model.metrics(u, y)
    out = {"model": "arx", **model.to_dict(), **m.to_dict(), "dc_gain": model.dc_gain,
           "stable": bool(all(abs(p) < 1 for p in model.poles())),
           "input": input_col, "output": output_col, "data": str(data), "resampled": logged.resampled}
    if selection is not None:
        out["selection"] = selection.to_dict()
    if as_json:
        typer.echo(json.dumps(out, indent=2))
        return
    rows = [("na, nb, nk", f"{model.na}, {model.nb}, {model.nk}"), ("dt [s]", f"{model.dt:.6g}")]
    rows += [(f"a{i + 1}", f"{v:.6g}") for i, v in enumerate(model.a)]
    rows += [(f"b{j + 1}", f"{v:.6g}") for j, v in enumerate(model.b)]
    rows += [("RMSE one-step", f"{m.rmse_one_step:.6g}"), ("RMSE free-run", f"{m.rmse_free_run:.6g}"),
             ("fit free-run [%]", f"{m.fit_percent_free_run:.2f}"), ("DC gain", f"{model.dc_gain:.6g}"),
             ("stable", str(out["stable"])), ("samples", str(m.n_samples))]
    if selection is not None:
        rows.insert(0, ("order selected by", selection.criterion))
    _print_table(f"ARX {output_col} <- {input_col}", rows)


@identify_app.command("hysteresis")
def hysteresis_command(
    data: Path = typer.Argument(..., help=_DATA_HELP),
    model: str = typer.Option("bouc-wen", "--model", help="bouc-wen|preisach"),
    input_col: str = typer.Option(..., "--input", help="input column (coil current)"),
    output_col: str = typer.Option(..., "--output", help="output column (field or torque)"),
    cells: int = typer.Option(16, "--cells", help="Preisach grid levels"),
    alpha_max: float = typer.Option(1.0, "--alpha-max",
                                    help="Bouc-Wen alpha bound; > 1 fits loops whose descending branch is on top"),
    time: Optional[str] = typer.Option(None, "--time", help="time column (default t, else time_s)"),
    resample: bool = typer.Option(False, "--resample", help="sort and interpolate onto a uniform grid"),
    as_json: bool = typer.Option(False, "--json", help="print JSON instead of a table"),
):
    """Fit Bouc-Wen (gain, alpha, beta, gamma, n; A = 1) or Preisach (span, width, NNLS weights)."""
    from mract.sysid.hysteresis_fit import MODELS, fit_bouc_wen, fit_preisach

    kind = model.lower()
    if kind not in MODELS:
        raise InputError("--model", model, "one of " + ", ".join(MODELS))
    if not 2 <= cells <= 64:
        raise InputError("--cells", cells, "an integer in 2..64")
    if not 0 < alpha_max <= 100:
        raise InputError("--alpha-max", alpha_max, "a number in (0, 100]")
    logged = _load(data, input_col, output_col, time, resample)
    x, y = logged.columns[input_col], logged.columns[output_col]
    fit = fit_bouc_wen(x, y, alpha_max=alpha_max) if kind == "bouc-wen" else fit_preisach(x, y, cells=cells)
    out = {**fit.to_dict(), "input": input_col, "output": output_col, "data": str(data),
           "resampled": logged.resampled}
    if as_json:
        typer.echo(json.dumps(out, indent=2))
        return
    rows = [(k, f"{v:.6g}") for k, v in fit.params.items() if k != "weights"]
    if "weights" in fit.params:
        rows.append(("relays", str(len(fit.params["weights"]))))
    rows += [("RMSE", f"{fit.rmse:.6g}"), ("samples", str(fit.n_samples))]
    rows += [(k, f"{v:.6g}") for k, v in fit.extra.items() if isinstance(v, float)]
    _print_table(f"{kind} {output_col} <- {input_col}", rows)


def register(app: typer.Typer) -> None:
    """Add ``identify`` (arx, hysteresis) to the main ``mract`` app."""
    app.add_typer(identify_app, name="identify")
