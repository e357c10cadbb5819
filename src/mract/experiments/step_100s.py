"""`step-100s`: paper B Fig. 7, a 100 s torque step on the locked `mra-150` bench.

Controllers (c) `model-reference-ff` (paper B Fig. 5, Kp = 0.005, Ki = 0.5, Kd = 0, 1 ms) and (d)
`mract`. The step goes 0 -> 40 N m at t = 0.5 s (chosen: paper B states neither level nor time).
Paper B reports the steady state: error within +-0.5 N m, RMSE 0.21 N m, std 0.18 N m; here those
are computed against the torque sensor from 2 s after the step on (settled: > 30 identified lag
time constants), with `_true` twins against the plant's torque and the whole-run RMSE besides.

Paper B's Fig. 7c: the current of (c) "surges to a high value" at the step and then "exhibits a
creep-like decay before settling to a lower steady-state value", the model's compensation of the
fluid's torque creep. Here the model carries the slow field part identified from a long current step
(`mract.sysid.bench.identify_creep`), so the PID on the model lowers the current as the model's
field creeps up. Per controller, from the commanded current i(t):

* `current_peak_over_final` = max i / i_final, i_final the mean over the last 10 % of the run;
* `current_creep_A` = i(2 s) - i(end), each a mean over a window (0.2 s around t = 2 s, the last 1 s);
* `current_creep_time_s`: time from the step until the current, smoothed over 0.5 s, has come down to
  i_final + 0.1 (i(2 s) - i_final), i.e. 90 % of the creep seen after 2 s (nan without creep).

Before the step the demand is zero, below the clutch's zero-field torque: every controller clamps it
to the identified floor (`torque_floor_Nm`, drag plus zero-field yield, from the bench at rest) and
`zero_demand_torque_true_Nm` is the plant's mean torque over [0.1 s, 0.5 s). The saturated fractions
(`voltage_saturated_fraction`, `current_saturated_fraction`) and `reference_clamped_fraction` are
per controller, after settling for the first two, over the whole run for the last.

`controllers` (CLI `--controller`, repeatable) replaces the set; `c-fixed` is mract's controller in
fixed point (`control.c_fixed.CFixedMract`, chain "mract", run by the host build of the C library),
always beside its float twin `mract`, and `c_fixed_over_float_rmse` is the ratio of their RMSEs.
`device` (CLI `--device qemu:ELF` or `tcp://HOST:PORT`) runs `c-fixed` on that device, firmware in
the loop (`mract.device.fil.DeviceMract`), the whole 100 s (100 000 lock-step exchanges, about
2.5 min on QEMU); `instructions_per_step` is the device's largest count per control step.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mract import config
from mract.control.torque import limits_summary
from mract.device.fil import device_tracking
from mract.experiments.registry import register
from mract.report import figures
from mract.report.metrics import write_metrics
from mract.sim.layout import M_TORQUE
from mract.sim.signals import parse_reference
from mract.sysid.bench import identify_bench

STEP_NM, T_STEP_S, SETTLE_S, DURATION_S = 40.0, 0.5, 2.0, 100.0
CONTROLLERS = ("model-reference-ff", "mract")
SAVE_EVERY = 10  # ticks per saved row (100 Hz)


T_CREEP_S = 2.0  # "shortly after the surge": the creep is measured from here to the run's end
ZERO_FROM_S = 0.1  # the zero-demand window [0.1 s, step): after the sensors' and controllers' start


def current_creep(t, i, t_step: float, t_from: float = T_CREEP_S) -> dict:
    """Creep figures of a current trace (see the module docstring)."""
    after = t >= t_step
    ii = i[after]
    final = float(np.mean(ii[-max(1, ii.size // 10):]))
    peak = float(np.max(ii))
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    i_from = float(np.mean(i[np.abs(t - t_from) <= 0.1]))
    i_end = float(np.mean(i[t >= t[-1] - 1.0]))
    creep = i_from - i_end
    creep_time = float("nan")
    excess = i_from - final
    if excess > 0:
        w = max(1, int(round(0.5 / dt)))
        smooth = np.convolve(i, np.ones(w) / w, mode="same")
        ok = (t >= t_from) & (t <= t[-1] - 0.25) & (smooth - final <= 0.1 * excess)
        k = np.nonzero(ok)[0]
        if k.size:
            creep_time = float(t[k[0]] - t_step)
    return {"peak_over_final": peak / final if final else float("nan"), "creep_A": creep,
            "creep_time_s": creep_time, "i_at_creep_start_A": i_from, "i_end_A": i_end}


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


def estimate(kw: dict):
    from mract.experiments.registry import duration_estimate

    runs = len(tuple(kw["controllers"] or CONTROLLERS))
    return duration_estimate("--duration", kw["duration_s"], runs, kw["duration_s"], 1000.0)


@register("step-100s", default_config="mra-150", paper="B", estimate=estimate,
          quick_kwargs={"duration_s": 20.0},
          summary="Fig. 7: 100 s step; model-reference PID feedforward vs mract's controller",
          reference={"rmse_Nm": "0.21", "max_abs_error_after_settling_Nm": "0.5", "std_Nm": "0.18"},
          smoke_kwargs={"duration_s": 3.0})
def run(config_ref: str | Path | None, out: Path, duration_s: float = DURATION_S, controller_config=None,
        controllers=None, device: str | None = None) -> dict:
    names = tuple(controllers or (("c-fixed",) if device else CONTROLLERS))
    if "c-fixed" in names and "mract" not in names:
        names = ("mract",) + names
    act = config.load(config_ref or "mra-150")
    models = identify_bench(act)
    ref = parse_reference(f"step:amp={STEP_NM:g},t0={T_STEP_S:g}")
    keys = ("rmse_Nm", "rmse_true_Nm", "max_abs_error_after_settling_Nm", "max_abs_error_after_settling_true_Nm",
            "std_Nm", "std_true_Nm", "mean_error_Nm", "rmse_full_Nm")
    keys += ("current_peak_over_final", "current_creep_A", "current_creep_time_s", "zero_demand_torque_true_Nm",
             "torque_floor_Nm", "voltage_saturated_fraction", "current_saturated_fraction",
             "reference_clamped_fraction")
    metrics: dict = {k: {} for k in keys}
    metrics["current"] = {}
    per_ctrl = {}
    traces = {}
    with device_tracking(device) as track:  # `c-fixed` on the device when one is given
        runs = {c: track(act, models, c, ref, duration_s, skip_s=T_STEP_S + SETTLE_S, **_options(c, controller_config))
                for c in names}
    for c, (res, m) in runs.items():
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
        # the zero demand before the step: the clutch can give no less than its floor
        zero = (t >= ZERO_FROM_S) & (t < T_STEP_S)
        metrics["zero_demand_torque_true_Nm"][c] = float(np.mean(res.log["t_total_Nm"][zero]))
        metrics["torque_floor_Nm"][c] = models.torque_floor_Nm
        for k in ("voltage_saturated_fraction", "current_saturated_fraction", "reference_clamped_fraction"):
            metrics[k][c] = m[k]
        metrics["current"][c] = current_shape(t, res.i_cmd[:, 0], T_STEP_S)
        cr = current_creep(t, res.i_cmd[:, 0], T_STEP_S)
        metrics["current"][c].update({"i_at_2s_A": cr["i_at_creep_start_A"], "i_end_A": cr["i_end_A"]})
        metrics["current_peak_over_final"][c] = cr["peak_over_final"]
        metrics["current_creep_A"][c] = cr["creep_A"]
        metrics["current_creep_time_s"][c] = cr["creep_time_s"]
        traces[c] = (t, r, res.meas[:, M_TORQUE].copy(), res.log["t_total_Nm"].copy(), res.log["c0_i_A"].copy(),
                     res.i_cmd[:, 0].copy())
    if "c-fixed" in names:
        metrics["c_fixed_over_float_rmse"] = metrics["rmse_Nm"]["c-fixed"] / metrics["rmse_Nm"]["mract"]
    if device:
        metrics["device"] = device
        metrics["instructions_per_step"] = per_ctrl["c-fixed"]["instructions_per_step"]
    metrics.update(limits_summary(per_ctrl))
    metrics.update({"step_Nm": STEP_NM, "t_step_s": T_STEP_S, "settle_s": SETTLE_S, "duration_s": duration_s,
                    "identified_creep_fraction": models.creep_fraction, "identified_creep_tau_s": models.creep_tau_s})
    _save(traces, out / "step_100s.parquet")
    _plot(traces, metrics, out / "step_100s.png")
    return write_metrics(out, metrics)


def _options(name: str, controller_config) -> dict:
    """make_controller options: c-fixed runs mract's chain with mract's (tuned) gains."""
    from mract.control.cli import controller_options

    if name == "c-fixed":
        return {"chain": "mract", **controller_options("mract", controller_config)}
    return controller_options(name, controller_config)


def _save(traces, path):
    import pandas as pd

    frames = []
    for c, (t, r, y, yt, i, ic) in traces.items():
        k = slice(None, None, SAVE_EVERY)
        frames.append(pd.DataFrame({"controller": c, "t_s": t[k], "ref_Nm": r[k], "torque_meas_Nm": y[k],
                                    "torque_true_Nm": yt[k], "i_A": i[k], "i_cmd_A": ic[k]}))
    pd.concat(frames).to_parquet(path, index=False)


def _blocks(x, n):
    """Means over blocks of n samples (the whole-run view), so a noisy trace stays readable."""
    m = (x.size // n) * n
    return x[:m].reshape(-1, n).mean(axis=1)


def _plot(traces, metrics, path):
    fig, axes = figures.subplots(3, 2, size=(11.0, 7.5))
    for col, zoom in enumerate((None, (0.0, 1.5))):
        for c, (t, r, y, yt, i, ic) in traces.items():
            if zoom is None:  # 20 ms block means over the 100 s
                tt, yy, ee, cc = (_blocks(v, 20) for v in (t, y, y - r, ic))
            else:
                w = (t >= zoom[0]) & (t <= zoom[1])
                tt, yy, ee, cc = t[w], y[w], (y - r)[w], ic[w]
            axes[0, col].plot(tt, yy, lw=0.6, label=c)
            axes[1, col].plot(tt, ee, lw=0.5, label=c)
            lab = c if zoom is not None else (f"{c}: peak/final {metrics['current_peak_over_final'][c]:.2f}, "
                                              f"creep {1e3 * metrics['current_creep_A'][c]:.0f} mA")
            front = c == "model-reference-ff"  # paper B's smooth trace over mract's noisy one
            axes[2, col].plot(tt, cc, lw=1.0 if front else 0.6, alpha=1.0 if front else 0.7, zorder=3 if front else 2,
                              label=lab)
        t, r = next(iter(traces.values()))[:2]
        w = slice(None) if zoom is None else (t >= zoom[0]) & (t <= zoom[1])
        axes[0, col].plot(t[w], r[w], "k", lw=0.8, label="desired")
        axes[1, col].set_ylim(-1.0, 1.0)
        for y0 in (-0.5, 0.5):
            axes[1, col].axhline(y0, color="r", lw=0.5, ls="--")
        axes[0, col].set_ylabel("torque [N m]")
        axes[1, col].set_ylabel("error [N m]")
        axes[2, col].set_ylabel("commanded current [A]")
        axes[2, col].set_xlabel("time [s]")
        axes[0, col].legend(loc="lower right")
        axes[2, col].legend(loc="upper right")
        axes[0, col].set_title("100 s (20 ms means)" if zoom is None else "first 1.5 s")
    # the whole-run current axis shows the creep: from the lowest settled level to the paper-B controller's
    # surge (mract's short full-current lead at the step is off the scale; the zoom shows it)
    t = next(iter(traces.values()))[0]
    late = t >= T_STEP_S + 1.0
    lo = min(float(np.min(v[5][late])) for v in traces.values())
    hi = max(float(np.max(v[5][t >= T_STEP_S])) if c == "model-reference-ff" else float(np.max(v[5][late]))
             for c, v in traces.items())
    pad = 0.15 * max(hi - lo, 1e-3)  # a flat current (no creep, no surge) still gets a visible axis
    axes[2, 0].set_ylim(lo - pad, hi + pad)
    figures.save(fig, path)
