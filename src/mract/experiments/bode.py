"""`bode`: paper B Fig. 8, the measured frequency response of every torque controller on `mra-150`.

Each controller tracks sines of 2 N m around 20 N m (chosen operating point) at frequencies from
0.2 to 80 Hz; gain and phase of the torque-sensor reading relative to the reference come from a
least-squares sine fit over whole periods after a settling time. The gain is normalized by the
lowest frequency's gain, and the -3 dB bandwidth is interpolated (log frequency, dB) at the first
crossing. Paper B: about 20 rad/s (3.2 Hz) for its model-reference PID feedforward.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mract import config
from mract.control.estimators import identify_bench
from mract.control.torque import CONTROLLERS, limits_summary, make_controller, sine_response, tracking_metrics
from mract.experiments.registry import register, write_metrics
from mract.report import figures
from mract.sim.layout import M_TORQUE
from mract.sim.loop import simulate
from mract.sysid.signals import parse_reference

AMP_NM, OFFSET_NM = 2.0, 20.0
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


def measure_response(act, models, name: str, freqs=FREQS_HZ, amp=AMP_NM, offset=OFFSET_NM, periods: int = 3):
    """Gain (dB, normalized to the first frequency) and phase (deg) of one controller, plus limits."""
    gains, phases, lim = [], [], []
    for f in freqs:
        ref = parse_reference(f"sine:amp={amp:g},offset={offset:g},freq={f:g}")
        span = max(periods / f, 0.4)
        dur = SETTLE_S + span
        res = simulate(act, dur, controller=make_controller(name, models, ref, act.motor.speed_rpm))
        s = res.t_tick >= dur - span
        a, ph = sine_response(res.t_tick[s], res.meas[s, M_TORQUE], f)
        a_r, ph_r = sine_response(res.t_tick[s], ref(res.t_tick[s]), f)
        gains.append(a / a_r)
        phases.append(math.degrees((ph - ph_r + math.pi) % (2 * math.pi) - math.pi))
        lim.append(tracking_metrics(act, res, ref, SETTLE_S))
    g = np.asarray(gains)
    db = 20.0 * np.log10(g / g[0])
    return db, np.unwrap(np.radians(phases)) * 180 / math.pi, lim


@register("bode", default_config="mra-150", paper="B",
          summary="Fig. 8: measured frequency response and -3 dB bandwidth of every controller",
          reference={"bandwidth_hz": "3.2 (model-reference-ff; 20 rad/s)"})
def run(config_ref: str | Path | None, out: Path, freqs=FREQS_HZ, controllers=None) -> dict:
    act = config.load(config_ref or "mra-150")
    models = identify_bench(act, arx_current=(0.4, 0.3))  # chosen: hall-pid's ARX around the operating point
    names = tuple(controllers or CONTROLLERS)
    curves, per_ctrl = {}, {}
    for c in names:
        db, ph, lim = measure_response(act, models, c, freqs)
        curves[c] = (db, ph)
        per_ctrl[c] = lim
    bw = {c: bandwidth_hz(freqs, curves[c][0]) for c in names}
    metrics = {
        "bandwidth_hz": bw,
        "bandwidth_rad_s": {c: 2 * math.pi * v for c, v in bw.items()},
        "peak_gain_db": {c: float(np.max(curves[c][0])) for c in names},
        "gain_db": {c: curves[c][0].tolist() for c in names},
        "phase_deg": {c: curves[c][1].tolist() for c in names},
        "frequencies_hz": list(freqs), "amplitude_Nm": AMP_NM, "offset_Nm": OFFSET_NM,
        **limits_summary(per_ctrl),
    }
    _save(freqs, curves, out / "bode.parquet")
    _plot(freqs, curves, bw, out / "bode.png")
    return write_metrics(out, metrics)


def _save(freqs, curves, path):
    import pandas as pd

    rows = [pd.DataFrame({"controller": c, "freq_hz": freqs, "gain_db": db, "phase_deg": ph})
            for c, (db, ph) in curves.items()]
    pd.concat(rows).to_parquet(path, index=False)


def _plot(freqs, curves, bw, path):
    fig, axes = figures.subplots(2, 1, size=(8.0, 6.5), sharex=True)
    for c, (db, ph) in curves.items():
        axes[0, 0].semilogx(freqs, db, "o-", ms=3, lw=1.0, label=f"{c} ({bw[c]:.1f} Hz)")
        axes[1, 0].semilogx(freqs, ph, "o-", ms=3, lw=1.0, label=c)
    axes[0, 0].axhline(-3.0, color="r", lw=0.6, ls="--")
    axes[0, 0].set_ylabel("gain [dB]")
    axes[0, 0].legend(loc="lower left")
    axes[1, 0].set_ylabel("phase [deg]")
    axes[1, 0].set_xlabel("frequency [Hz]")
    figures.save(fig, path)
