"""`bode`: paper B Fig. 8, the measured frequency response of every torque controller on `mra-150`.

Each controller tracks sines around 20 N m (chosen operating point) at frequencies from 0.2 to
80 Hz, at every amplitude of `amplitudes` (default 0.5, 2, 5 and 10 N m: the large-signal response,
where the coil voltage and the rated current run out); gain and phase of the torque-sensor reading
relative to the reference come from a least-squares sine fit over whole periods after a settling
time. The gain is normalized by the lowest frequency's gain, and the -3 dB bandwidth is interpolated
(log frequency, dB) at the first crossing. Paper B: about 20 rad/s (3.2 Hz) for its model-reference PID
feedforward, at 2 N m here (its amplitude is not stated).

Per controller and amplitude (keys "0.5", "2", ...): `bandwidth_hz`, `peak_gain_db`, `gain_db`,
`phase_deg`; per frequency (keys as `frequencies_hz` prints them) `voltage_saturated_fraction` (share
of the measuring window the coil voltage sits on the supply rail) and `current_saturated_fraction`
(share of ticks the command sits at the rated current).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mract import config
from mract.control.torque import limits_summary, make_controller, sine_response, tracking_metrics
from mract.experiments.registry import register
from mract.report import figures
from mract.report.metrics import write_metrics
from mract.sim.layout import M_TORQUE
from mract.sim.loop import simulate
from mract.sim.signals import parse_reference
from mract.sysid.bench import identify_bench

AMPLITUDES_NM, OFFSET_NM = (0.5, 2.0, 5.0, 10.0), 20.0
CONTROLLERS = ("sensor-pid", "hall-pid", "model-reference-ff", "mract")  # the float controllers on mra-150
FREQS_HZ = (0.2, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 8.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 60.0, 80.0)
SETTLE_S = 0.6


def bandwidth_hz(freqs, gain_db, level_db: float = -3.0) -> float:
    """First crossing of level_db, interpolated linearly in (log f, dB); inf if never crossed."""
    f = np.asarray(freqs, float)
    g = np.asarray(gain_db, float)
    below = np.nonzero(g < level_db)[0]
    if below.size == 0:
        return math.inf
    k = int(below[0])
    if k == 0:
        return float(f[0])
    x0, x1 = math.log10(f[k - 1]), math.log10(f[k])
    return float(10 ** (x0 + (level_db - g[k - 1]) * (x1 - x0) / (g[k] - g[k - 1])))


def measure_response(act, models, name: str, freqs=FREQS_HZ, amp=2.0, offset=OFFSET_NM, periods: int = 3,
                     **options):
    """Gain (dB, normalized to the first frequency), phase (deg) and per-frequency metrics of one controller."""
    points = [response_point(act, simulate(act, dur, controller=ctrl), ref, ctrl, f, dur, span)
              for f, (ref, ctrl, dur, span) in zip(freqs, response_runs(act, models, name, freqs, amp, offset,
                                                                          periods, **options))]
    db, ph = response_curve([p[0] for p in points], [p[1] for p in points])
    return db, ph, [p[2] for p in points]


def response_runs(act, models, name: str, freqs=FREQS_HZ, amp=2.0, offset=OFFSET_NM, periods: int = 3, **options):
    """The closed-loop runs of `measure_response`: (reference, controller, duration_s, span_s) per frequency,
    span_s the measuring window at the end of the run."""
    runs = []
    for f in freqs:
        ref = parse_reference(f"sine:amp={amp:g},offset={offset:g},freq={f:g}")
        span = max(periods / f, 0.4)
        runs.append((ref, make_controller(name, models, ref, act.motor.speed_rpm, **options), SETTLE_S + span, span))
    return runs


def response_point(act, res, ref, ctrl, freq: float, dur: float, span: float):
    """Gain, phase (deg) and tracking metrics of one sine run over its measuring window."""
    s = res.t_tick >= dur - span
    a, ph = sine_response(res.t_tick[s], res.meas[s, M_TORQUE], freq)
    a_r, ph_r = sine_response(res.t_tick[s], ref(res.t_tick[s]), freq)
    per_f = {**tracking_metrics(act, res, ref, dur - span), "reference_clamped_fraction": ctrl.reference_clamped_fraction}
    return a / a_r, math.degrees((ph - ph_r + math.pi) % (2 * math.pi) - math.pi), per_f


def response_curve(gains, phases):
    """Gain in dB normalized to the first frequency, and the unwrapped phase in degrees."""
    g = np.asarray(gains)
    return 20.0 * np.log10(g / g[0]), np.unwrap(np.radians(phases)) * 180 / math.pi


def amplitude_key(a: float) -> str:
    return f"{a:g}"


@register("bode", default_config="mra-150", paper="B",
          quick_kwargs={"freqs": (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 8.0, 10.0, 20.0, 40.0, 60.0, 80.0),
                        "amplitudes": (2.0, 10.0), "controllers": ("model-reference-ff", "mract")},
          summary="Fig. 8: measured frequency response and -3 dB bandwidth of every controller, 0.5-10 N m",
          reference={"bandwidth_hz": "3.2 (model-reference-ff; 20 rad/s)"},
          smoke_kwargs={"freqs": (0.5, 5.0, 40.0), "amplitudes": (2.0,), "controllers": ("mract",)})
def run(config_ref: str | Path | None, out: Path, freqs=FREQS_HZ, controllers=None, amplitudes=AMPLITUDES_NM,
        controller_config: str | Path | None = None) -> dict:
    from mract.control.cli import controller_options

    act = config.load(config_ref or "mra-150")
    models = identify_bench(act, arx_current=(0.4, 0.3))  # chosen: hall-pid's ARX around the operating point
    names = tuple(controllers or CONTROLLERS)
    fkeys = [f"{f:g}" for f in freqs]
    curves, per_ctrl = {}, {}
    metrics: dict = {k: {c: {} for c in names} for k in ("bandwidth_hz", "peak_gain_db", "gain_db", "phase_deg",
                                                          "voltage_saturated_fraction", "current_saturated_fraction")}
    for c in names:
        options = controller_options(c, controller_config)
        per_ctrl[c] = []
        for amp in amplitudes:
            ak = amplitude_key(amp)
            db, ph, per_f = measure_response(act, models, c, freqs, amp, **options)
            curves[(c, ak)] = (db, ph)
            per_ctrl[c] += per_f
            metrics["bandwidth_hz"][c][ak] = bandwidth_hz(freqs, db)
            metrics["peak_gain_db"][c][ak] = float(np.max(db))
            metrics["gain_db"][c][ak] = db.tolist()
            metrics["phase_deg"][c][ak] = ph.tolist()
            for key in ("voltage_saturated_fraction", "current_saturated_fraction"):
                metrics[key][c][ak] = {fk: m[key] for fk, m in zip(fkeys, per_f)}
    metrics.update({"bandwidth_rad_s": {c: {a: 2 * math.pi * v for a, v in bw.items()}
                                        for c, bw in metrics["bandwidth_hz"].items()},
                    "frequencies_hz": list(freqs), "amplitudes_Nm": list(amplitudes), "offset_Nm": OFFSET_NM,
                    **limits_summary(per_ctrl)})
    _save(freqs, curves, metrics, out / "bode.parquet")
    _plot(freqs, curves, metrics, out / "bode.png")
    return write_metrics(out, metrics)


def _save(freqs, curves, metrics, path):
    import pandas as pd

    rows = []
    for (c, ak), (db, ph) in curves.items():
        fk = [f"{f:g}" for f in freqs]
        rows.append(pd.DataFrame({"controller": c, "amplitude_Nm": float(ak), "freq_hz": freqs, "gain_db": db,
                                  "phase_deg": ph,
                                  "voltage_saturated_fraction": [metrics["voltage_saturated_fraction"][c][ak][k] for k in fk],
                                  "current_saturated_fraction": [metrics["current_saturated_fraction"][c][ak][k] for k in fk]}))
    pd.concat(rows).to_parquet(path, index=False)


def _plot(freqs, curves, metrics, path):
    """Gain, phase and the voltage-saturated share per frequency; one colour per controller, one line
    style per amplitude."""
    fig, axes = figures.subplots(3, 1, size=(8.5, 9.0), sharex=True)
    names = list(dict.fromkeys(c for c, _ in curves))
    amps = list(dict.fromkeys(a for _, a in curves))
    styles = ["-", "--", "-.", ":"]
    for (c, ak), (db, ph) in curves.items():
        color = f"C{names.index(c)}"
        ls = styles[amps.index(ak) % len(styles)]
        bw = metrics["bandwidth_hz"][c][ak]
        axes[0, 0].semilogx(freqs, db, ls, color=color, marker="o", ms=2, lw=1.0, label=f"{c} {ak} N m ({bw:.1f} Hz)")
        axes[1, 0].semilogx(freqs, ph, ls, color=color, lw=1.0)
        vs = [metrics["voltage_saturated_fraction"][c][ak][f"{f:g}"] for f in freqs]
        axes[2, 0].semilogx(freqs, vs, ls, color=color, lw=1.0)
    axes[0, 0].axhline(-3.0, color="r", lw=0.6, ls="--")
    axes[0, 0].set_ylabel("gain [dB]")
    axes[0, 0].legend(loc="lower left", fontsize=6, ncol=2)
    axes[1, 0].set_ylabel("phase [deg]")
    axes[2, 0].set_ylabel("time on the voltage rail [-]")
    axes[2, 0].set_xlabel("frequency [Hz]")
    figures.save(fig, path)
