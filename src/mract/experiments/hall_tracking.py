"""`hall-tracking`: paper A Fig. 7, torque control on the Hall estimate vs on the load cell.

References (torque, on `dasa-hall`, 500 Hz): a square, 1 Hz and 5 Hz sines and a 2-5 Hz multi-sine,
tracked by (a) `sensor-pid` (paper A configuration 2, load cell in the loop), (b) `hall-pid`
(configuration 1: PID on the static Bingham + ARX estimate from the Hall field) and (d) `mract`.
RMSEs against the load cell (as paper A) and, under `rmse_true_Nm`, against the true torque.
`controllers` (CLI `--controller`, repeatable) replaces the set; `c-fixed` (hall-pid's chain in fixed
point, run by the C library) always runs beside its float twin `hall-pid`, and
`c_fixed_over_float_rmse` gives their ratio per reference. `device` (CLI `--device tcp://HOST:PORT`)
runs `c-fixed` on that device, firmware in the loop (`mract.device.fil`), by default beside hall-pid only.
"""

from __future__ import annotations

from pathlib import Path

from mract import config
from mract.control.torque import limits_summary
from mract.device.fil import device_tracking
from mract.experiments.registry import register
from mract.report import figures
from mract.report.metrics import write_metrics
from mract.sim.signals import PAPER_A_REFERENCES as REFERENCES
from mract.sim.signals import parse_reference
from mract.sysid.bench import identify_bench

CONTROLLERS = ("sensor-pid", "hall-pid", "mract")
DURATION_S, SKIP_S = 4.0, 0.5


def estimate(kw: dict):
    from mract.experiments.registry import duration_estimate

    runs = len(kw["references"] or REFERENCES) * (len(tuple(kw["controllers"] or CONTROLLERS)) + 1)
    return duration_estimate("--duration", kw["duration_s"], runs, kw["duration_s"], 1000.0)


@register("hall-tracking", default_config="dasa-hall", paper="A", estimate=estimate,
          quick_kwargs={"duration_s": 2.0},
          summary="Fig. 7: square, 1 Hz, 5 Hz and multi-sine torque tracking, Hall vs load-cell feedback",
          reference={"rmse_Nm": "config 1 (Hall) close to config 2 (load cell); no RMSE published"},
          smoke_kwargs={"duration_s": 1.0, "references": {"sine-1hz": REFERENCES["sine-1hz"]}})
def run(config_ref: str | Path | None, out: Path, duration_s: float = DURATION_S,
        references: dict | None = None, controllers=None, controller_config=None,
        device: str | None = None) -> dict:
    from mract.control.cli import controller_options

    act = config.load(config_ref or "dasa-hall")
    models = identify_bench(act)
    refs = references or REFERENCES
    rmse: dict = {k: {} for k in refs}
    rmse_true: dict = {k: {} for k in refs}
    names = tuple(controllers or (("c-fixed",) if device else CONTROLLERS))
    if "c-fixed" in names and "hall-pid" not in names:
        names = ("hall-pid",) + names
    per_ctrl: dict = {c: [] for c in names}
    traces = {}
    with device_tracking(device) as track:  # `c-fixed` on the device when one is given
        for key, text in refs.items():
            ref = parse_reference(text)
            for c in names:
                res, m = track(act, models, c, ref, duration_s, skip_s=SKIP_S,
                               **controller_options(c, controller_config))
                rmse[key][c] = m["rmse_Nm"]
                rmse_true[key][c] = m["rmse_true_Nm"]
                per_ctrl[c].append(m)
                traces[(key, c)] = (res.t_tick, ref(res.t_tick), res.meas[:, 3].copy(), res.i_cmd[:, 0].copy())
    metrics = {"references": dict(refs), "rmse_Nm": rmse, "rmse_true_Nm": rmse_true}
    if device:
        metrics["device"] = device
    if {"hall-pid", "sensor-pid"} <= set(names):
        ratio = {k: rmse[k]["hall-pid"] / rmse[k]["sensor-pid"] for k in refs}
        metrics.update(hall_over_sensor_rmse=ratio, hall_within_1p2_of_sensor=bool(max(ratio.values()) <= 1.2))
    if "c-fixed" in names:
        metrics["c_fixed_over_float_rmse"] = {k: rmse[k]["c-fixed"] / rmse[k]["hall-pid"] for k in refs}
    metrics.update({**limits_summary(per_ctrl),
                    "arx": models.arx.to_dict(), "duration_s": duration_s, "skip_s": SKIP_S})
    _save(traces, out / "hall_tracking.parquet")
    _plot(traces, refs, rmse, names, out / "hall_tracking.png")
    return write_metrics(out, metrics)


def _save(traces, path):
    import pandas as pd

    rows = []
    for (key, c), (t, r, y, i) in traces.items():
        rows.append(pd.DataFrame({"reference": key, "controller": c, "t_s": t, "ref_Nm": r, "torque_meas_Nm": y,
                                  "i_cmd_A": i}))
    pd.concat(rows).to_parquet(path, index=False)


def _plot(traces, refs, rmse, names, path):
    fig, axes = figures.subplots(len(refs), 1, size=(9.0, 2.4 * len(refs)))
    for ax, key in zip(axes[:, 0], refs):
        t, r, _, _ = traces[(key, names[0])]
        w = t <= min(t[-1], 2.5)
        ax.plot(t[w], r[w], "k", lw=1.0, label="desired")
        for c in names:
            y = traces[(key, c)][2]
            ax.plot(t[w], y[w], lw=0.7, label=f"{c} (RMSE {rmse[key][c]:.3f})")
        ax.set_title(key)
        ax.set_ylabel("torque [N m]")
        ax.legend(loc="upper right", ncol=2)
    axes[-1, 0].set_xlabel("time [s]")
    figures.save(fig, path)
