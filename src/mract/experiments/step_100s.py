"""`step-100s`: paper B Fig. 7, a 100 s torque step on the locked `mra-150` bench.

Controllers (c) `model-reference-ff` (paper B Fig. 5, Kp = 0.005, Ki = 0.5, Kd = 0, 1 ms) and (d)
`mract`. The step goes 0 -> 40 N m at t = 0.5 s (chosen: paper B states neither level nor time).
Paper B reports the steady state: error within +-0.5 N m, RMSE 0.21 N m, std 0.18 N m; here those
are computed against the torque sensor from 2 s after the step on (settled: > 30 identified lag
time constants), with `_true` twins against the plant's torque and the whole-run RMSE besides.
The current trace of (c) surges when the step comes and then decays to its steady value.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mract import config
from mract.control.estimators import identify_bench
from mract.control.torque import limits_summary, run_tracking
from mract.experiments.registry import register, write_metrics
from mract.report import figures
from mract.sim.layout import M_TORQUE
from mract.sysid.signals import parse_reference

STEP_NM, T_STEP_S, SETTLE_S, DURATION_S = 40.0, 0.5, 2.0, 100.0
CONTROLLERS = ("model-reference-ff", "mract")
SAVE_EVERY = 10  # ticks per saved row (100 Hz)


def current_shape(t, i, t_step: float) -> dict:
    """Surge-then-decay figures of a current trace: peak, final (last 10 %), ratio, 90 % decay time."""
    after = t >= t_step
    tt, ii = t[after] - t_step, i[after]
    final = float(np.mean(ii[-max(1, ii.size // 10):]))
    k = int(np.argmax(ii))
    peak = float(ii[k])
    over = peak - final
    decay = float("nan")
    if over > 0:
        below = np.nonzero(ii[k:] - final <= 0.1 * over)[0]
        if below.size:
            decay = float(tt[k + below[0]] - tt[k])
    return {"i_peak_A": peak, "i_final_A": final, "surge_ratio": peak / final if final else float("nan"),
            "t_peak_s": float(tt[k]), "decay_90pct_s": decay}


@register("step-100s", default_config="mra-150", paper="B",
          summary="Fig. 7: 100 s step; model-reference PID feedforward vs mract's controller",
          reference={"rmse_Nm": "0.21", "max_abs_error_after_settling_Nm": "0.5", "std_Nm": "0.18"})
def run(config_ref: str | Path | None, out: Path, duration_s: float = DURATION_S) -> dict:
    act = config.load(config_ref or "mra-150")
    models = identify_bench(act)
    ref = parse_reference(f"step:amp={STEP_NM:g},t0={T_STEP_S:g}")
    keys = ("rmse_Nm", "rmse_true_Nm", "max_abs_error_after_settling_Nm", "max_abs_error_after_settling_true_Nm",
            "std_Nm", "std_true_Nm", "mean_error_Nm", "rmse_full_Nm")
    metrics: dict = {k: {} for k in keys}
    metrics["current"] = {}
    per_ctrl = {}
    traces = {}
    for c in CONTROLLERS:
        res, m = run_tracking(act, models, c, ref, duration_s, skip_s=T_STEP_S + SETTLE_S)
        per_ctrl[c] = m
        t = res.t_tick
        r = ref(t)
        s = t >= T_STEP_S + SETTLE_S
        e = res.meas[:, M_TORQUE] - r
        et = res.log["t_total_Nm"] - r
        metrics["rmse_Nm"][c] = m["rmse_Nm"]
        metrics["rmse_true_Nm"][c] = m["rmse_true_Nm"]
        metrics["max_abs_error_after_settling_Nm"][c] = float(np.max(np.abs(e[s])))
        metrics["max_abs_error_after_settling_true_Nm"][c] = float(np.max(np.abs(et[s])))
        metrics["std_Nm"][c] = float(np.std(e[s]))
        metrics["std_true_Nm"][c] = float(np.std(et[s]))
        metrics["mean_error_Nm"][c] = float(np.mean(e[s]))
        metrics["rmse_full_Nm"][c] = float(np.sqrt(np.mean(e ** 2)))
        metrics["current"][c] = current_shape(t, res.i_cmd[:, 0], T_STEP_S)
        traces[c] = (t, r, res.meas[:, M_TORQUE].copy(), res.log["t_total_Nm"].copy(), res.log["c0_i_A"].copy())
    metrics.update(limits_summary(per_ctrl))
    metrics.update({"step_Nm": STEP_NM, "t_step_s": T_STEP_S, "settle_s": SETTLE_S, "duration_s": duration_s})
    _save(traces, out / "step_100s.parquet")
    _plot(traces, out / "step_100s.png")
    return write_metrics(out, metrics)


def _save(traces, path):
    import pandas as pd

    frames = []
    for c, (t, r, y, yt, i) in traces.items():
        k = slice(None, None, SAVE_EVERY)
        frames.append(pd.DataFrame({"controller": c, "t_s": t[k], "ref_Nm": r[k], "torque_meas_Nm": y[k],
                                    "torque_true_Nm": yt[k], "i_A": i[k]}))
    pd.concat(frames).to_parquet(path, index=False)


def _plot(traces, path):
    fig, axes = figures.subplots(3, 2, size=(11.0, 7.5))
    for col, zoom in enumerate((None, (0.0, 1.5))):
        for c, (t, r, y, yt, i) in traces.items():
            w = slice(None) if zoom is None else (t >= zoom[0]) & (t <= zoom[1])
            k = 20 if zoom is None else 1
            axes[0, col].plot(t[w][::k], y[w][::k], lw=0.6, label=c)
            axes[1, col].plot(t[w][::k], (y - r)[w][::k], lw=0.5, label=c)
            axes[2, col].plot(t[w][::k], i[w][::k], lw=0.8, label=c)
        t, r = next(iter(traces.values()))[:2]
        w = slice(None) if zoom is None else (t >= zoom[0]) & (t <= zoom[1])
        axes[0, col].plot(t[w], r[w], "k", lw=0.8, label="desired")
        axes[1, col].set_ylim(-1.0, 1.0)
        for y0 in (-0.5, 0.5):
            axes[1, col].axhline(y0, color="r", lw=0.5, ls="--")
        axes[0, col].set_ylabel("torque [N m]")
        axes[1, col].set_ylabel("error [N m]")
        axes[2, col].set_ylabel("current [A]")
        axes[2, col].set_xlabel("time [s]")
        axes[0, col].legend(loc="lower right")
        axes[0, col].set_title("100 s" if zoom is None else "first 1.5 s")
    figures.save(fig, path)
