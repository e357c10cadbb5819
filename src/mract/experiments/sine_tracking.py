"""`sine-tracking`: paper B Fig. 9, sine torque tracking at 0.5, 2.5, 5 and 10 Hz on `mra-150`.

One amplitude and offset for every frequency and controller: 4 N m around 20 N m (chosen: paper B
states neither; ~4 N m is the amplitude at which a 50 ms lag gives its 0.45 / 1.8 N m, REFERENCE.md).
RMSE against the torque sensor after a 1 s settling time over at least 2 s, `_true` against the
plant's torque; `voltage_saturated_fraction` and `current_saturated_fraction` (keyed like the RMSEs)
over the same window. Paper B: 0.45 N m at 0.5 Hz, 1.8 N m at 2.5 Hz; 5 Hz degraded, 10 Hz severe.
"""

from __future__ import annotations

from pathlib import Path

from mract import config
from mract.control.torque import limits_summary, run_tracking
from mract.experiments.registry import register
from mract.report import figures
from mract.report.metrics import write_metrics
from mract.sim.layout import M_TORQUE
from mract.sim.signals import parse_reference
from mract.sysid.bench import identify_bench

AMP_NM, OFFSET_NM = 4.0, 20.0
FREQS = ("0.5", "2.5", "5", "10")
SETTLE_S = 1.0
CONTROLLERS = ("sensor-pid", "hall-pid", "model-reference-ff", "mract")  # the float controllers on mra-150


@register("sine-tracking", default_config="mra-150", paper="B",
          quick_kwargs={"controllers": ("model-reference-ff", "mract")},
          summary="Fig. 9: 0.5/2.5/5/10 Hz sine tracking at 4 N m around 20 N m, every controller",
          reference={"rmse_Nm.0.5.model-reference-ff": "0.45", "rmse_Nm.2.5.model-reference-ff": "1.8",
                     "rmse_Nm.5.model-reference-ff": "degraded (not stated)",
                     "rmse_Nm.10.model-reference-ff": "severe lag and attenuation (not stated)"},
          smoke_kwargs={"controllers": ("mract",)})
def run(config_ref: str | Path | None, out: Path, controllers=None, controller_config=None) -> dict:
    from mract.control.cli import controller_options

    act = config.load(config_ref or "mra-150")
    models = identify_bench(act, arx_current=(0.4, 0.3))
    names = tuple(controllers or CONTROLLERS)
    rmse = {f: {} for f in FREQS}
    rmse_true = {f: {} for f in FREQS}
    sat = {k: {f: {} for f in FREQS} for k in ("voltage_saturated_fraction", "current_saturated_fraction")}
    per_ctrl = {c: [] for c in names}
    traces = {}
    for f in FREQS:
        ref = parse_reference(f"sine:amp={AMP_NM:g},offset={OFFSET_NM:g},freq={f}")
        dur = SETTLE_S + max(2.0, 4.0 / float(f))
        for c in names:
            res, m = run_tracking(act, models, c, ref, dur, skip_s=SETTLE_S, **controller_options(c, controller_config))
            rmse[f][c] = m["rmse_Nm"]
            for k in sat:
                sat[k][f][c] = m[k]
            rmse_true[f][c] = m["rmse_true_Nm"]
            per_ctrl[c].append(m)
            traces[(f, c)] = (res.t_tick, ref(res.t_tick), res.meas[:, M_TORQUE].copy(), res.i_cmd[:, 0].copy())
    metrics = {"rmse_Nm": rmse, "rmse_true_Nm": rmse_true, **sat, "amplitude_Nm": AMP_NM, "offset_Nm": OFFSET_NM,
               "settle_s": SETTLE_S, **limits_summary(per_ctrl)}
    _save(traces, out / "sine_tracking.parquet")
    _plot(traces, names, rmse, out / "sine_tracking.png")
    return write_metrics(out, metrics)


def _save(traces, path):
    import pandas as pd

    rows = [pd.DataFrame({"freq_hz": float(f), "controller": c, "t_s": t, "ref_Nm": r, "torque_meas_Nm": y,
                          "i_cmd_A": i}) for (f, c), (t, r, y, i) in traces.items()]
    pd.concat(rows).to_parquet(path, index=False)


def _plot(traces, names, rmse, path):
    fig, axes = figures.subplots(len(FREQS), 1, size=(9.0, 2.3 * len(FREQS)))
    for ax, f in zip(axes[:, 0], FREQS):
        t, r, _, _ = traces[(f, names[0])]
        w = (t >= SETTLE_S) & (t <= SETTLE_S + 3.0 / float(f))
        ax.plot(t[w], r[w], "k", lw=1.0, label="desired")
        for c in names:
            ax.plot(t[w], traces[(f, c)][2][w], lw=0.7, label=f"{c} ({rmse[f][c]:.2f})")
        ax.set_title(f"{f} Hz")
        ax.set_ylabel("torque [N m]")
        ax.legend(loc="upper right", ncol=3)
    axes[-1, 0].set_xlabel("time [s]")
    figures.save(fig, path)
