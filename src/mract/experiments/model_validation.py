"""`model-validation`: paper A Fig. 6, the Hall-field torque estimator checked against the load cell.

Paper A section IV: identify the static estimator T_s = k B (eq. 3-5, tau_y = c B) and the ARX model
of eq. 6 on one multi-sine current (footnote 1: the average of 10 sinusoids, 2-5 Hz), then run the
estimator in free run on a fresh multi-sine realization and on a swept-sine (footnote 2, 2-5 Hz)
and compare with the measured torque. The same records also score the variant mract's hall-pid uses:
the static Bingham map with the fluid's full MRF-132DG yield curve (`BinghamHallEstimator`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mract import config
from mract.experiments.registry import register
from mract.report import figures
from mract.report.metrics import write_metrics
from mract.sim.layout import M_HALL0, M_TORQUE
from mract.sim.loop import simulate
from mract.sim.signals import parse_reference
from mract.sysid.bench import identify_bench, identify_hall_arx

DURATION_S = 10.0
NA = NB = 2  # chosen: paper A does not state its ARX order
ID_SEED, VAL_SEED = 1, 2  # multi-sine realizations: identification, validation


def _record(act, text: str, duration: float, noise_seed: int):
    ref = parse_reference(text)
    res = simulate(act, duration, currents=lambda t: np.c_[ref(t), np.zeros_like(t)], seed=noise_seed)
    return res


def _rmse(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


@register("model-validation", default_config="dasa-hall", paper="A",
          quick_kwargs={"duration_s": 5.0},
          summary="Fig. 6: static k B + ARX torque estimate from the Hall field vs the load cell",
          reference={"rmse_multisine_Nm": "0.1635", "rmse_sweptsine_Nm": "0.3527"},
          smoke_kwargs={"duration_s": 3.0})
def run(config_ref: str | Path | None, out: Path, duration_s: float = DURATION_S) -> dict:
    act = config.load(config_ref or "dasa-hall")
    models = identify_bench(act)
    lim = act.coil.current_limit_A
    off, amp = 0.5 * lim, 0.5 * lim  # chosen: the current spans 0 .. the rated current
    ident = identify_hall_arx(act, models.hall_v0_V, sweep=models.sweep, offset_A=off, amp_A=amp,
                              duration_s=duration_s, na=NA, nb=NB, seed=ID_SEED)
    signals = {
        "multisine": f"multisine:amp={amp:g},offset={off:g},seed={VAL_SEED}",
        "sweptsine": f"sweptsine:amp={amp:g},offset={off:g},duration={duration_s:g}",
    }
    metrics: dict = {"identification": ident.reference, "arx": ident.model.to_dict(),
                     "static_k_Nm_per_V": ident.static.k_Nm_per_V, "hall_v0_V": ident.static.v0_V,
                     "current_offset_A": off, "current_amp_A": amp, "validation_signals": signals}
    frames = {}
    for key, text in signals.items():
        res = _record(act, text, duration_s, noise_seed=7)
        v = res.meas[:, M_HALL0]
        meas = res.meas[:, M_TORQUE]
        true = res.log["t_total_Nm"]
        est = ident.model.simulate(ident.static.k_Nm_per_V * (v - ident.static.v0_V))
        ts_b = np.array([ident.bingham(x) for x in v])
        est_b = ident.bingham_model.simulate(ts_b)
        s = slice(ident.model.lag, None)
        metrics[f"rmse_{key}_Nm"] = _rmse(est[s], meas[s])
        metrics[f"rmse_{key}_true_Nm"] = _rmse(est[s], true[s])
        metrics[f"rmse_{key}_bingham_Nm"] = _rmse(est_b[s], meas[s])
        metrics[f"rmse_{key}_bingham_true_Nm"] = _rmse(est_b[s], true[s])
        half = res.t_tick < 0.5 * duration_s
        metrics[f"rmse_{key}_first_half_Nm"] = _rmse(est[s][half[s]], meas[s][half[s]])
        metrics[f"rmse_{key}_second_half_Nm"] = _rmse(est[s][~half[s]], meas[s][~half[s]])
        frames[key] = (res.t_tick, meas, true, est, est_b)
    _save(frames, out / "model_validation.parquet")
    _plot(frames, metrics, out / "model_validation.png")
    return write_metrics(out, metrics)


def _save(frames, path):
    import pandas as pd

    cols = {}
    for key, (t, meas, true, est, est_b) in frames.items():
        cols.update({f"{key}_t_s": t, f"{key}_torque_meas_Nm": meas, f"{key}_torque_true_Nm": true,
                     f"{key}_estimate_Nm": est, f"{key}_estimate_bingham_Nm": est_b})
    pd.DataFrame(cols).to_parquet(path, index=False)


def _plot(frames, metrics, path):
    fig, axes = figures.subplots(2, 1, size=(9.0, 6.0))
    for ax, (key, (t, meas, true, est, est_b)) in zip(axes[:, 0], frames.items()):
        ax.plot(t, meas, lw=0.7, label="measured (load cell)")
        ax.plot(t, est, lw=0.7, ls="--", label=f"ARX estimate, k B (RMSE {metrics[f'rmse_{key}_Nm']:.3f} N m)")
        ax.set_title(key)
        ax.set_ylabel("torque [N m]")
        ax.legend(loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    figures.save(fig, path)
