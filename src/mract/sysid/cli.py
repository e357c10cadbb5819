"""``mract identify`` (arx, hysteresis, device, actuator) and ``mract predict``.

Registered by ``mract.cli`` through ``register(app)``. Bad input raises ``InputError`` naming the
option (``--input``, ``--na`` ...), which ``mract.cli.main`` prints as one line with exit code 2.

Every model is validated on held-out data: ``--validate FILE`` (a second log with the same columns) or
``--split FRACTION`` (fit on the first part of the log, validate on the rest; default 0.7). The
report (``--json``) carries ``nrmse_fit``, ``nrmse_validation``, ``fit_percent_fit``,
``fit_percent_validation``, ``dt``, ``units`` and ``warnings``; ``--save model.json`` writes a model
that ``mract predict`` runs on new data.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Optional

import numpy as np
import typer

from mract.errors import InputError
from mract.report.console import print_table

identify_app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                           help="Identify models (ARX of paper A eq. 6, hysteresis, MR device models, the actuator) "
                                "from logged data, validated on held-out data.")

_DATA_HELP = "CSV or Parquet log with a time column (t, time or time_s, or --time) and named columns"
_SPLIT_HELP = "fit on this first fraction of the log, validate on the rest (ignored with --validate)"


def _load(data, columns: dict, time, resample, dt=None, fs=None):
    from mract.sysid.data import load_logged

    return load_logged(data, columns=columns, time=time, resample=resample, time_field="--time", dt=dt, fs=fs)


def _check_split(split: float, save: Optional[Path] = None, residuals: Optional[Path] = None) -> None:
    """Option checks before any fitting: the split, and the suffixes of the files to write."""
    if not 0.1 <= split <= 0.95:
        raise InputError("--split", split, "a fraction in [0.1, 0.95]")
    if save is not None and save.suffix.lower() != ".json":
        raise InputError("--save", str(save), "a .json file name")
    if residuals is not None and residuals.suffix.lower() != ".png":
        raise InputError("--residuals", str(residuals), "a .png file name")


def _fit_pct(n: float) -> float:
    return 100.0 * (1.0 - n) if math.isfinite(n) else -math.inf


def _report(out: dict, as_json: bool, title: str, rows: list[tuple[str, str]]) -> None:
    if as_json:
        typer.echo(json.dumps(out, indent=2, default=float))
        return
    rows = rows + [("NRMSE fit", f"{out['nrmse_fit']:.4g}"), ("NRMSE validation", f"{out['nrmse_validation']:.4g}"),
                   ("fit % validation", f"{out['fit_percent_validation']:.2f}"), ("validated on", out["validation"]),
                   ("dt [s]", f"{out['dt']:.6g}")]
    print_table(title, rows, out["warnings"])


def _validation_fields(nfit, nval, n_fit, n_val, how, dt) -> dict:
    return {"nrmse_fit": nfit, "nrmse_validation": nval, "fit_percent_fit": _fit_pct(nfit),
            "fit_percent_validation": _fit_pct(nval), "n_fit": n_fit, "n_validation": n_val, "validation": how,
            "dt": dt}


def _residual_check(resid, inputs: dict, plot: Optional[Path], title: str):
    from mract.sysid.residuals import plot_residuals, residual_test

    n = len(resid)
    test = residual_test(resid, inputs, max_lag=max(5, min(25, n // 8)))
    if plot is not None:
        plot.parent.mkdir(parents=True, exist_ok=True)
        plot_residuals(test, plot, title)
    return test


# --------------------------------------------------------------------------------------------------
# ARX


@identify_app.command("arx")
def arx_command(
    data: Path = typer.Argument(..., help=_DATA_HELP),
    input_col: str = typer.Option(..., "--input", help="input column(s) u, comma separated for several (v,u)"),
    output_col: str = typer.Option(..., "--output", help="output column y (e.g. measured torque)"),
    na: Optional[int] = typer.Option(None, "--na", help="fixed output order (default 2 when --nb is given)"),
    nb: Optional[int] = typer.Option(None, "--nb", help="fixed input order (default 2 when --na is given)"),
    nk: int = typer.Option(1, "--nk", help="input delay in samples (paper A eq. 6: 1)"),
    select: Optional[str] = typer.Option(None, "--select",
                                         help="aic|bic|validation: search na, nb in 1..--max-order "
                                              "(default bic when no --na/--nb; one input; every candidate fitted "
                                              "and scored by --method)"),
    max_order: int = typer.Option(4, "--max-order", help="largest na and nb searched by --select"),
    method: str = typer.Option("ols", "--method", help="ols|iv|armax (IV and ARMAX stay unbiased under coloured noise)"),
    nc: int = typer.Option(1, "--nc", help="ARMAX noise order"),
    offset: bool = typer.Option(False, "--offset", help="add a constant term d to the model"),
    split: float = typer.Option(0.7, "--split", help=_SPLIT_HELP),
    validate: Optional[Path] = typer.Option(None, "--validate", help="validate on this log instead of a split"),
    save: Optional[Path] = typer.Option(None, "--save", help="write the model as JSON for mract predict"),
    residuals: Optional[Path] = typer.Option(None, "--residuals", help="write the residual-analysis plot (PNG)"),
    time: Optional[str] = typer.Option(None, "--time", help="time column (default t, time or time_s)"),
    dt: Optional[float] = typer.Option(None, "--dt", help="true sample step in s (rounded or missing time column)"),
    fs: Optional[float] = typer.Option(None, "--fs", help="true sample rate in Hz (rounded or missing time column)"),
    resample: bool = typer.Option(False, "--resample", help="sort and interpolate onto a uniform grid"),
    as_json: bool = typer.Option(False, "--json", help="print JSON instead of a table"),
):
    """Fit y(t) = -a1 y(t-1) ... + sum_j b_j u_j(t-nk) ... [+ d] (paper A eq. 6, several inputs), validated."""
    from mract.sysid import arx_multi
    from mract.sysid.arx import CRITERIA, select_order

    inputs = [c.strip() for c in input_col.split(",") if c.strip()]
    if not inputs or len(set(inputs)) != len(inputs):
        raise InputError("--input", input_col, "one or more distinct column names, comma separated")
    if output_col in inputs:
        raise InputError("--output", output_col, "a column other than the --input columns")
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
    _check_split(split, save, residuals)
    search = na is None and nb is None
    if search and (len(inputs) > 1 or offset):
        raise InputError("--na", None, "a fixed --na/--nb with several inputs or --offset (the order search, "
                                       "--select, is single-input)")
    cols = {f"--input {c}" if i else "--input": c for i, c in enumerate(inputs)}
    cols["--output"] = output_col
    logged = _load(data, cols, time, resample, dt, fs)
    U = np.column_stack([logged.columns[c] for c in inputs])
    y = logged.columns[output_col]
    if validate is not None:
        vlog = _load(validate, cols, time, resample, dt, fs)
        Uf, yf, Uv, yv = U, y, np.column_stack([vlog.columns[c] for c in inputs]), vlog.columns[output_col]
        how = str(validate)
    else:
        s = int(round(split * y.size))
        Uf, yf, Uv, yv = U[:s], y[:s], U[s:], y[s:]
        how = f"last {1 - split:.0%} of {data}"
    selection = None
    if search:
        if method.lower() == "ols":
            selection = select_order(Uf[:, 0], yf, range(1, max_order + 1), range(1, max_order + 1), nk,
                                     (select or "bic").lower(), logged.dt, split)
        else:  # each candidate fitted and scored by the method itself
            selection = arx_multi.select_order_with(method.lower(), Uf[:, 0], yf, max_order, nk,
                                                    (select or "bic").lower(), logged.dt, split, nc)
        na_, nb_ = selection.model.na, selection.model.nb
    else:
        na_, nb_ = 2 if na is None else na, 2 if nb is None else nb
    model = arx_multi.fit(Uf, yf, na_, nb_, nk, logged.dt, offset, method, nc, tuple(inputs))
    sf = arx_multi.score(model, Uf, yf)
    if validate is None:  # the free run into the validation part starts from the outputs just before it
        lag = model.lag
        sv = arx_multi.score(model, np.vstack([Uf[-lag:], Uv]) if lag else Uv, np.r_[yf[-lag:], yv] if lag else yv)
    else:
        sv = arx_multi.score(model, Uv, yv)
    test = _residual_check(sf.residuals, {c: Uf[model.lag:, j] for j, c in enumerate(inputs)}, residuals,
                           f"ARX {output_col}")
    warnings = test.warnings(model.method)
    if not all(abs(p) < 1 for p in np.roots(np.r_[1.0, model.a])) and model.na:
        warnings.append("the identified model is unstable (a pole on or outside the unit circle)")
    d = model.to_dict()
    if len(inputs) == 1:
        d["b"] = d["b"][0]
    # the one-step prediction error: for ARMAX the innovations (the equation error filtered by 1/C,
    # `arx_multi.score`), not the ARX equation error
    one_step = sf.residuals
    out = {"model": "arx", **d, "rmse_one_step": float(np.sqrt(np.mean(one_step ** 2))),
           "rmse_free_run": sf.rmse_free_run, "fit_percent_free_run": sf.fit_percent,
           **_validation_fields(sf.nrmse_free_run, sv.nrmse_free_run, sf.n, sv.n, how, logged.dt),
           "stable": bool(all(abs(p) < 1 for p in np.roots(np.r_[1.0, model.a]))), "residuals": test.to_dict(),
           "input": inputs[0] if len(inputs) == 1 else inputs, "output": output_col, "data": str(data),
           "resampled": logged.resampled, "units": {c: logged.units.get(c) for c in inputs + [output_col]},
           "warnings": warnings}
    if selection is not None:
        # the search scores fits by --method itself (arx_multi.select_order_with for iv and armax)
        out["selection"] = {**selection.to_dict(), "searched_with": model.method, "fitted_with": model.method}
    if save is not None:
        from mract.sysid.predict import save_model

        save_model(save, "arx", model.to_dict(), {"inputs": inputs, "output": output_col}, logged.dt, out["units"])
        out["saved"] = str(save)
    rows = [("method", model.method), ("na, nb, nk", f"{model.na}, {model.nb}, {model.nk}")]
    rows += [(f"a{i + 1}", f"{v:.6g}") for i, v in enumerate(model.a)]
    for j, c in enumerate(inputs):
        rows += [(f"b{k + 1} ({c})", f"{v:.6g}") for k, v in enumerate(model.b[j])]
    rows += [(f"c{k + 1}", f"{v:.6g}") for k, v in enumerate(model.c)]
    if offset:
        rows.append(("offset d", f"{model.d:.6g}"))
    rows += [("RMSE one-step", f"{out['rmse_one_step']:.6g}"), ("RMSE free-run", f"{sf.rmse_free_run:.6g}"),
             ("residuals white", str(test.white)), ("stable", str(out["stable"]))]
    if selection is not None:
        rows.insert(0, ("order selected by", selection.criterion))
    _report(out, as_json, f"ARX {output_col} <- {', '.join(inputs)}", rows)


# --------------------------------------------------------------------------------------------------
# rate-independent hysteresis


@identify_app.command("hysteresis")
def hysteresis_command(
    data: Path = typer.Argument(..., help=_DATA_HELP),
    model: str = typer.Option("bouc-wen", "--model", help="bouc-wen|preisach"),
    input_col: str = typer.Option(..., "--input", help="input column (coil current)"),
    output_col: str = typer.Option(..., "--output", help="output column (field or torque)"),
    cells: int = typer.Option(16, "--cells", help="Preisach grid levels"),
    alpha_max: float = typer.Option(1.0, "--alpha-max",
                                    help="Bouc-Wen alpha bound; > 1 fits loops whose descending branch is on top"),
    split: float = typer.Option(0.7, "--split", help=_SPLIT_HELP),
    validate: Optional[Path] = typer.Option(None, "--validate", help="validate on this log instead of a split"),
    save: Optional[Path] = typer.Option(None, "--save", help="write the model as JSON for mract predict"),
    time: Optional[str] = typer.Option(None, "--time", help="time column (default t, time or time_s)"),
    dt: Optional[float] = typer.Option(None, "--dt", help="true sample step in s"),
    fs: Optional[float] = typer.Option(None, "--fs", help="true sample rate in Hz"),
    resample: bool = typer.Option(False, "--resample", help="sort and interpolate onto a uniform grid"),
    as_json: bool = typer.Option(False, "--json", help="print JSON instead of a table"),
):
    """Fit Bouc-Wen (gain, alpha, beta, gamma, n; A = 1) or Preisach (span, width, NNLS weights), validated."""
    from mract.sysid.device_models import nrmse
    from mract.sysid.hysteresis_fit import MODELS, fit_bouc_wen, fit_preisach

    kind = model.lower()
    if kind not in MODELS:
        raise InputError("--model", model, "one of " + ", ".join(MODELS))
    if not 2 <= cells <= 64:
        raise InputError("--cells", cells, "an integer in 2..64")
    if not 0 < alpha_max <= 100:
        raise InputError("--alpha-max", alpha_max, "a number in (0, 100]")
    if input_col == output_col:
        raise InputError("--output", output_col, "a column other than --input")
    _check_split(split, save)
    cols = {"--input": input_col, "--output": output_col}
    logged = _load(data, cols, time, resample, dt, fs)
    x, y = logged.columns[input_col], logged.columns[output_col]
    s = x.size if validate is not None else int(round(split * x.size))
    fit = fit_bouc_wen(x[:s], y[:s], alpha_max=alpha_max) if kind == "bouc-wen" else \
        fit_preisach(x[:s], y[:s], cells=cells)
    if validate is not None:
        vlog = _load(validate, cols, time, resample, dt, fs)
        yv, pv, how = vlog.columns[output_col], fit.predict(vlog.columns[input_col]), str(validate)
    else:  # the hysteresis state runs on through the fitting part into the validation part
        yv, pv, how = y[s:], fit.predict(x)[s:], f"last {1 - split:.0%} of {data}"
    nfit = nrmse(y[:s], fit.predict(x[:s]))
    out = {**fit.to_dict(), "input": input_col, "output": output_col, "data": str(data),
           "resampled": logged.resampled, **_validation_fields(nfit, nrmse(yv, pv), s, int(yv.size), how, logged.dt),
           "units": {c: logged.units.get(c) for c in (input_col, output_col)},
           "warnings": list(fit.extra.get("warnings", []))}
    if save is not None:
        from mract.sysid.predict import save_model

        save_model(save, "hysteresis", {"model": fit.model, "params": out["params"]},
                   {"input": input_col, "output": output_col}, logged.dt, out["units"])
        out["saved"] = str(save)
    rows = [(k, f"{v:.6g}") for k, v in fit.params.items() if k != "weights"]
    if "weights" in fit.params:
        rows.append(("relays", str(len(fit.params["weights"]))))
    rows += [("RMSE fit", f"{fit.rmse:.6g}")]
    _report(out, as_json, f"{kind} {output_col} <- {input_col}", rows)


# --------------------------------------------------------------------------------------------------
# MR device models


@identify_app.command("device")
def device_command(
    data: Path = typer.Argument(..., help=_DATA_HELP),
    model: str = typer.Option("spencer", "--model",
                              help="bingham|bouc-wen|spencer|dahl|lugre|clutch (see docs/sysid.md)"),
    output_col: str = typer.Option(..., "--output", help="force (N) or torque (N m) column"),
    x_col: Optional[str] = typer.Option(None, "--x", help="displacement or slip-angle column"),
    v_col: Optional[str] = typer.Option(None, "--v", help="velocity or slip-velocity column (default: d/dt of --x)"),
    u_col: Optional[str] = typer.Option(None, "--u", help="coil current or voltage column (optional)"),
    split: float = typer.Option(0.7, "--split", help=_SPLIT_HELP),
    validate: Optional[Path] = typer.Option(None, "--validate", help="validate on this log instead of a split"),
    save: Optional[Path] = typer.Option(None, "--save", help="write the model as JSON for mract predict"),
    residuals: Optional[Path] = typer.Option(None, "--residuals", help="write the residual-analysis plot (PNG)"),
    time: Optional[str] = typer.Option(None, "--time", help="time column (default t, time or time_s)"),
    dt: Optional[float] = typer.Option(None, "--dt", help="true sample step in s"),
    fs: Optional[float] = typer.Option(None, "--fs", help="true sample rate in Hz"),
    resample: bool = typer.Option(False, "--resample", help="sort and interpolate onto a uniform grid"),
    as_json: bool = typer.Option(False, "--json", help="print JSON instead of a table"),
):
    """Fit an MR damper/clutch model (force from displacement, velocity and current), validated."""
    from mract.sysid.device_models import FAMILIES, fit_device, nrmse
    from mract.sysid.predict import device_signals, save_model, to_si

    fam = model.lower()
    if fam not in FAMILIES:
        raise InputError("--model", model, "one of " + ", ".join(FAMILIES))
    _check_split(split, save, residuals)
    names = {"--x": x_col, "--v": v_col, "--u": u_col, "--output": output_col}
    cols = {k: c for k, c in names.items() if c}
    if len(set(cols.values())) != len(cols):
        raise InputError("--output", output_col, "distinct columns for --x, --v, --u and --output")
    logged = _load(data, cols, time, resample, dt, fs)
    spec = {"x": x_col, "v": v_col, "u": u_col, "output": output_col}
    x, v, u, units = device_signals(logged, spec)
    y, units[output_col] = to_si(logged.columns[output_col], logged.units.get(output_col), "--output unit")
    s = x.size if validate is not None else int(round(split * x.size))
    cut = (lambda a: None if a is None else a[:s])  # noqa: E731
    fit = fit_device(fam, x[:s], v[:s], y[:s], logged.dt, cut(u))
    if validate is not None:
        vlog = _load(validate, cols, time, resample, dt, fs)
        xv, vv, uv, _ = device_signals(vlog, spec)
        yv, _ = to_si(vlog.columns[output_col], vlog.units.get(output_col), "--output unit")
        pv, how = fit.model.predict(xv, vv, uv, vlog.dt), str(validate)
    else:  # the model's states run on from the fitting part into the validation part
        yv, pv, how = y[s:], fit.model.predict(x, v, u)[s:], f"last {1 - split:.0%} of {data}"
    resid = y[:s] - fit.model.predict(x[:s], v[:s], cut(u))
    test = _residual_check(resid, {"v": v[:s]}, residuals, f"{fam} {output_col}")
    warnings = list(fit.warnings)
    if not test.white:
        warnings.append(f"residuals are not white (portmanteau {test.chi2:.0f} > {test.chi2_limit:.0f}): "
                        "structure the model misses, or coloured measurement noise")
    out = {"model": fam, "params": fit.model.params, "uses_input": fit.model.uses_input,
           **_validation_fields(fit.nrmse_fit, nrmse(yv, pv), s, int(yv.size), how, logged.dt),
           "units": units, "residuals": test.to_dict(), "warnings": warnings, "data": str(data),
           "resampled": logged.resampled}
    if save is not None:
        save_model(save, "device", fit.model.to_dict(), spec, logged.dt, units)
        out["saved"] = str(save)
    rows = [(k, f"{val:.6g}") for k, val in fit.model.params.items()]
    _report(out, as_json, f"{fam} {output_col}", rows)


# --------------------------------------------------------------------------------------------------
# predict


def predict_command(
    model: Path = typer.Argument(..., help="model JSON written by mract identify ... --save"),
    data: Path = typer.Argument(..., help="CSV or Parquet log with the model's input columns"),
    out: Path = typer.Option(..., "--out", help="prediction CSV to write (t, <output>_pred[, <output>])"),
    time: Optional[str] = typer.Option(None, "--time", help="time column (default t, time or time_s)"),
    dt: Optional[float] = typer.Option(None, "--dt", help="true sample step in s"),
    fs: Optional[float] = typer.Option(None, "--fs", help="true sample rate in Hz"),
    as_json: bool = typer.Option(False, "--json", help="print the summary as JSON"),
):
    """Run a saved identified model on a new log; with the measured output present, report its NRMSE."""
    from mract.sysid.predict import predict_file

    summary = predict_file(model, data, out, time, dt, fs)
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
        return
    rows = [(k, f"{v:.4g}" if isinstance(v, float) else str(v)) for k, v in summary.items()]
    print_table(f"prediction {model.name}", rows)


def register(app: typer.Typer) -> None:
    """Add ``identify`` (arx, hysteresis, device, actuator) and ``predict`` to the main ``mract`` app."""
    from mract.sysid.actuator_cli import actuator_command

    identify_app.command("actuator")(actuator_command)

    app.add_typer(identify_app, name="identify")
    app.command("predict")(predict_command)
