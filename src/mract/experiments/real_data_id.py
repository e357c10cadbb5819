"""`real-data-id`: every MR device model family fitted to measured MR damper data, validated held out.

The data are the shipped Labcontrol shaking-table records (``data/mr-damper-labcontrol/``, MIT licence,
see ``data/README.md``): damper displacement and force at 100 Hz under a ~1.5 Hz sine, three series
at three (unrecorded, constant) field levels. For each series the models are fitted on one run and
validated on another run of the same series (``A-1 -> A-2``, ``B-1 -> B-3``, ``vali-2 -> vali-3``):
the validation run is simulated from rest with the fitted parameters, seeing only its displacement
and velocity (central differences of the displacement).

Families: those of ``mract.sysid.device_models`` that need no varying current (``bingham``,
``bouc-wen``, ``spencer``, ``dahl``, ``lugre``), and a two-input ARX (``v``, ``x`` -> ``F``, na = nb = 2,
offset, free run) from ``mract.sysid.arx_multi``. Baseline: the static degree-5 polynomial
``F = p(v)`` fitted by least squares on the same fitting run. Metric: NRMSE
``||F - F_hat|| / ||F - mean F||`` on the validation run, per series and averaged over the series.

The actuator config argument is not used: the data set is the experiment.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from mract.errors import InputError
from mract.experiments.registry import register
from mract.report import figures
from mract.report.metrics import write_metrics
from mract.sysid import arx_multi
from mract.sysid.data import load_logged
from mract.sysid.device_models import fit_device, nrmse, poly_baseline
from mract.sysid.predict import device_signals, to_si

DATA_DIR = Path(__file__).resolve().parents[3] / "data" / "mr-damper-labcontrol"
SERIES = {"A": ("A-1", "A-2"), "B": ("B-1", "B-3"), "vali": ("vali-2", "vali-3")}
FAMILIES = ("bingham", "bouc-wen", "spencer", "dahl", "lugre")
COLS = {"x": "x", "v": None, "u": None, "output": "F"}


def _load(name: str):
    path = DATA_DIR / f"{name}.csv"
    if not path.is_file():
        raise InputError("real-data-id.data", str(path), "the shipped data set (data/mr-damper-labcontrol/)")
    logged = load_logged(path, columns=["x", "F"])
    x, v, _, _ = device_signals(logged, COLS)
    f, _ = to_si(logged.columns["F"], logged.units.get("F"), "F unit")
    return x, v, f, logged.dt


def _arx(fit_run, val_run):
    x, v, f, dt = fit_run
    model = arx_multi.fit(np.column_stack([v, x]), f, 2, 2, 1, dt, offset=True, inputs=("v", "x"))
    xv, vv, fv, _ = val_run
    return model.simulate(np.column_stack([vv, xv]), fv[: model.na])


@register("real-data-id", default_config="antagonistic-joint", paper="-", config_kind="none",
          quick_kwargs={"series": ("A",)},
          smoke_kwargs={"series": ("A",)},
          summary="MR device models on measured MR damper data (Labcontrol, MIT): held-out NRMSE per family "
                  "vs a static degree-5 polynomial",
          reference={"best_nrmse": "~0.18 (literature models fitted by least squares)"})
def run(config_ref: str | Path | None, out: Path, series: tuple = tuple(SERIES)) -> dict:
    for s in series:
        if s not in SERIES:
            raise InputError("real-data-id.series", s, "one of " + ", ".join(SERIES))
    per: dict[str, dict] = {fam: {} for fam in (*FAMILIES, "arx", "poly5")}
    fit_nrmse: dict[str, dict] = {fam: {} for fam in FAMILIES}
    warnings: list[str] = []
    rows = []
    for s in series:
        fit_run, val_run = _load(SERIES[s][0]), _load(SERIES[s][1])
        x, v, f, dt = fit_run
        xv, vv, fv, _ = val_run
        preds = {"poly5": np.polyval(poly_baseline(v, f, 5), vv), "arx": _arx(fit_run, val_run)}
        for fam in FAMILIES:
            res = fit_device(fam, x, v, f, dt)
            preds[fam] = res.model.predict(xv, vv)
            fit_nrmse[fam][s] = res.nrmse_fit
            warnings += [f"{s}: {w}" for w in res.warnings]
        for fam, p in preds.items():
            per[fam][s] = nrmse(fv, p)
        rows.append(pd.DataFrame({"series": s, "t_s": np.arange(fv.size) * dt, "x_m": xv, "v_m_s": vv, "F_N": fv,
                                  **{f"F_{k.replace('-', '_')}_N": p for k, p in preds.items()}}))
        _plot_series(s, vv, fv, preds, per, out / f"real_data_{s}.png")
    pd.concat(rows).to_parquet(out / "real_data_id_validation.parquet", index=False)
    mean = {fam: float(np.mean(list(d.values()))) for fam, d in per.items()}
    baseline = mean.pop("poly5")
    best = min(mean, key=mean.get)
    metrics = {
        "validation_nrmse": mean,
        "validation_nrmse_by_series": {fam: d for fam, d in per.items() if fam != "poly5"},
        "fit_nrmse_by_series": fit_nrmse,
        "baseline_poly5_nrmse": baseline,
        "baseline_poly5_nrmse_by_series": per["poly5"],
        "best_family": best,
        "best_nrmse": mean[best],
        "best_improvement_over_poly5": 1.0 - mean[best] / baseline,
        "series": {s: {"fit": SERIES[s][0], "validation": SERIES[s][1]} for s in series},
        "warnings": warnings,
        "data_source": "labcontrol-data/mr-damper (MIT), doi:10.5281/zenodo.4445334",
    }
    _plot_summary(mean, baseline, out / "real_data_id_nrmse.png")
    return write_metrics(out, metrics)


def _plot_series(s, v, f, preds, per, path):
    fig, axes = figures.subplots(1, 2, size=(11.0, 4.0))
    t = np.arange(f.size) * 0.01
    best = min((k for k in preds if k != "poly5"), key=lambda k: per[k][s])
    ax = axes[0, 0]
    ax.plot(t, f, "k", lw=1.0, label="measured")
    ax.plot(t, preds[best], lw=0.9, label=f"{best} (NRMSE {per[best][s]:.3f})")
    ax.plot(t, preds["poly5"], lw=0.9, ls="--", label=f"poly5 of v (NRMSE {per['poly5'][s]:.3f})")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force [N]")
    ax.set_title(f"series {s}: validation run")
    ax.legend(fontsize=7)
    ax = axes[0, 1]
    ax.plot(v, f, "k.", ms=2, label="measured")
    ax.plot(v, preds[best], lw=0.8, label=best)
    ax.plot(v, preds["poly5"], lw=0.8, ls="--", label="poly5")
    ax.set_xlabel("velocity [m/s]")
    ax.set_ylabel("force [N]")
    ax.legend(fontsize=7)
    figures.save(fig, path)


def _plot_summary(mean, baseline, path):
    fig, axes = figures.subplots(1, 1, size=(7.0, 3.5))
    ax = axes[0, 0]
    names = sorted(mean, key=mean.get)
    ax.bar(names, [mean[n] for n in names])
    ax.axhline(baseline, color="r", ls="--", label=f"static poly5 baseline {baseline:.3f}")
    ax.axhline(0.7 * baseline, color="r", ls=":", label="30 % better than the baseline")
    ax.set_ylabel("validation NRMSE (mean of series)")
    ax.legend(fontsize=8)
    figures.save(fig, path)
