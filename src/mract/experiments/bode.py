"""`bode`: paper B Fig. 8, the measured frequency response of every torque controller on `mra-150`.

Each controller tracks sines around 20 N m (chosen operating point) at frequencies from 0.2 to
80 Hz, at every amplitude of `amplitudes` (default 0.5, 2, 5 and 10 N m: the large-signal response,
where the coil voltage and the rated current run out); gain and phase of the torque-sensor reading
relative to the reference come from a least-squares sine fit over whole periods after a settling
time. The gain is normalized by the lowest frequency's gain, and the -3 dB bandwidth is interpolated
(log frequency, dB) at the first crossing. Paper B: about 20 rad/s (3.2 Hz) for its model-reference PID
feedforward, at 2 N m here (its amplitude is not stated).

Per controller and amplitude (keys "0.5", "2", ...): `bandwidth_hz` (null with
`bandwidth_above_f_max` true when the gain stays above -3 dB up to the highest frequency),
`peak_gain_db`, `gain_db`, `phase_deg`, and, beside the bandwidth, what it costs:

* `bandwidth_unsaturated_hz`: the bandwidth counted only where the coil stays off its rail: the -3 dB
  crossing if every frequency up to it has < 5 % rail time, else the highest frequency of the run of
  frequencies from the lowest up that all have < 5 % rail time (`UNSATURATED_RAIL_FRACTION`);
* `phase_bandwidth_hz`: the first -90 deg crossing of the unwrapped phase (null, flag
  `phase_bandwidth_above_f_max`);
* `model_bandwidth_hz`: the -3 dB bandwidth of the same controller on the identified linear bench
  (`mract.control.linear_response`: no rail, no rated current, no hysteresis), same frequency range;
* `bandwidth_limit_hz`: the physical limit of the coil for that amplitude, from the identified R, L,
  eddy lag tau_e and torque gain k = dT/di at 20 N m and the rail V_s: a torque sine of amplitude a
  needs a current sine of amplitude I_a = (a/k) sqrt(1 + (w tau_e)^2) (the eddy lag's inverse) on the
  operating current I_0, and L dI/dt + R I <= V_s holds over its period while
  R I_0 + I_a sqrt(R^2 + (w L)^2) <= V_s, i.e. while the dI/dt it needs, w I_a, stays below about
  (V_s - I R)/L; `bandwidth_limit_hz` is the w/2pi where it stops holding (`voltage_limit_hz`), and
  `bandwidth_over_limit` = `bandwidth_hz` / `bandwidth_limit_hz` (near or above 1: the figure is
  at or past what the coil's voltage allows for a sine, i.e. reached on the rail);
* `rail_fraction_at_bandwidth`: the most rail time over the frequencies up to `bandwidth_hz`.

Per frequency (keys as `frequencies_hz` prints them): `voltage_saturated_fraction` (share of the
measuring window the coil voltage sits on the supply rail), `current_saturated_fraction` (share of
ticks the command sits at the rated current) and `thd` (total harmonic distortion of the torque
sensor's reading: sqrt(sum of the harmonics 2..10 below Nyquist squared) / the fundamental, least
squares over the measuring window).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mract import config
from mract.control.linear_response import bandwidth_hz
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
UNSATURATED_RAIL_FRACTION = 0.05  # issue 21: "unsaturated" = under 5 % of the window on the rail
THD_HARMONICS = 10




def phase_bandwidth_hz(freqs, phase_deg, level_deg: float = -90.0) -> float:
    """First crossing of level_deg by the unwrapped phase, interpolated in (log f, deg); inf if never."""
    return bandwidth_hz(freqs, phase_deg, level_deg)


def unsaturated_bandwidth_hz(freqs, gain_db, rail_fractions, limit: float = UNSATURATED_RAIL_FRACTION) -> float:
    """The -3 dB bandwidth counted only over the frequencies (from the lowest up) with < limit rail time:
    the crossing when it lies inside that run, else the run's last frequency (0 if the first point is
    already on the rail)."""
    f = np.asarray(freqs, float)
    ok = np.asarray(rail_fractions, float) < limit
    n = int(np.argmin(ok)) if not ok.all() else ok.size  # length of the leading unsaturated run
    if n == 0:
        return 0.0
    bw = bandwidth_hz(f, gain_db)
    return float(min(bw, f[n - 1])) if n < ok.size or math.isfinite(bw) else math.inf


def thd(t, y, freq_hz: float, fs_hz: float, harmonics: int = THD_HARMONICS) -> float:
    """sqrt(sum_k>=2 A_k^2) / A_1 of y(t) over harmonics 2..`harmonics` below fs/2 (least squares with an
    offset); 0 when no harmonic lies below Nyquist."""
    kmax = min(harmonics, int(math.floor((0.5 * fs_hz - 1e-9) / freq_hz)))
    w = 2.0 * math.pi * freq_hz * np.asarray(t, float)
    cols = [np.ones_like(w)]
    for k in range(1, max(kmax, 1) + 1):
        cols += [np.sin(k * w), np.cos(k * w)]
    coef, *_ = np.linalg.lstsq(np.stack(cols, axis=1), np.asarray(y, float), rcond=None)
    amp = np.hypot(coef[1::2], coef[2::2])
    return float(math.sqrt(float(np.sum(amp[1:] ** 2))) / amp[0]) if amp[0] > 0 else math.inf


def voltage_limit_hz(models, amp_Nm: float, offset_Nm: float = OFFSET_NM, f_max_hz: float = 1e4) -> float:
    """The frequency above which the coil's rail cannot drive a torque sine of amp_Nm around offset_Nm
    (module docstring: R I_0 + I_a(w) |R + j w L| = V_s, I_a = (a/k) sqrt(1 + (w tau_e)^2)), from the
    identified models; 0 if not even a slow sine fits, inf if every frequency up to f_max_hz does."""
    r, l_h, v = models.coil_resistance_ohm, models.coil_inductance_H, models.supply_voltage_V
    i0 = abs(models.torque_of_current.inverse(offset_Nm))
    k = max(models.gain_at(offset_Nm), 1e-12)
    tau = models.eddy_lag_s

    def excess(f):
        w = 2.0 * math.pi * f
        return r * i0 + (amp_Nm / k) * math.sqrt(1.0 + (w * tau) ** 2) * math.hypot(r, w * l_h) - v

    if excess(0.0) >= 0.0:
        return 0.0
    if excess(f_max_hz) < 0.0:
        return math.inf
    lo, hi = 0.0, f_max_hz
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess(mid) < 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


def _finite_or_none(x: float):
    return float(x) if math.isfinite(x) else None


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
    per_f = {**tracking_metrics(act, res, ref, dur - span), "reference_clamped_fraction": ctrl.reference_clamped_fraction,
             "thd": thd(res.t_tick[s], res.meas[s, M_TORQUE], freq, 1.0 / res.dt_ctrl)}
    return a / a_r, math.degrees((ph - ph_r + math.pi) % (2 * math.pi) - math.pi), per_f


def response_curve(gains, phases):
    """Gain in dB normalized to the first frequency, and the unwrapped phase in degrees."""
    g = np.asarray(gains)
    return 20.0 * np.log10(g / g[0]), np.unwrap(np.radians(phases)) * 180 / math.pi


def amplitude_key(a: float) -> str:
    return f"{a:g}"


SIM_COST_S = 0.06  # measured: single-core seconds per simulated second of one closed-loop run (252 runs, 35 s)


def estimate(kw: dict):
    """Memory (the longest run's log, one run at a time) and single-core time of the sweep."""
    from mract.experiments.registry import Estimate

    freqs = tuple(kw["freqs"])
    runs = len(tuple(kw["controllers"] or CONTROLLERS)) * len(tuple(kw["amplitudes"]))
    sim_s = runs * sum(SETTLE_S + max(3.0 / f, 0.4) for f in freqs)
    longest = SETTLE_S + max(3.0 / min(freqs), 0.4)
    return Estimate("freqs", min(freqs), 10e3 * longest * 64 * 8.0 * 2, SIM_COST_S * sim_s)


@register("bode", default_config="mra-150", paper="B", estimate=estimate,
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
    from mract.control.linear_response import model_bandwidth_hz

    names = tuple(controllers or CONTROLLERS)
    fkeys = [f"{f:g}" for f in freqs]
    curves, per_ctrl = {}, {}
    metrics: dict = {k: {c: {} for c in names} for k in (
        "bandwidth_hz", "bandwidth_above_f_max", "bandwidth_unsaturated_hz", "phase_bandwidth_hz",
        "phase_bandwidth_above_f_max", "model_bandwidth_hz", "model_bandwidth_above_f_max", "bandwidth_limit_hz",
        "bandwidth_over_limit", "rail_fraction_at_bandwidth", "peak_gain_db", "gain_db", "phase_deg",
        "voltage_saturated_fraction", "current_saturated_fraction", "thd")}
    for c in names:
        options = controller_options(c, controller_config)
        per_ctrl[c] = []
        for amp in amplitudes:
            ak = amplitude_key(amp)
            db, ph, per_f = measure_response(act, models, c, freqs, amp, **options)
            curves[(c, ak)] = (db, ph)
            per_ctrl[c] += per_f
            rail = [m["voltage_saturated_fraction"] for m in per_f]
            bw = bandwidth_hz(freqs, db)
            limit = voltage_limit_hz(models, amp)
            ctrl = make_controller(c, models, parse_reference(f"sine:amp={amp:g},offset={OFFSET_NM:g},freq=1"),
                                   act.motor.speed_rpm, **options)
            try:
                bw_model = model_bandwidth_hz(ctrl, models, OFFSET_NM, freqs[0], freqs[-1])
            except ValueError:  # a controller without a linear model (c-fixed)
                bw_model = math.nan
            pbw = phase_bandwidth_hz(freqs, ph)
            metrics["bandwidth_hz"][c][ak] = _finite_or_none(bw)
            metrics["bandwidth_above_f_max"][c][ak] = not math.isfinite(bw)
            metrics["bandwidth_unsaturated_hz"][c][ak] = _finite_or_none(unsaturated_bandwidth_hz(freqs, db, rail))
            metrics["phase_bandwidth_hz"][c][ak] = _finite_or_none(pbw)
            metrics["phase_bandwidth_above_f_max"][c][ak] = math.isinf(pbw)
            metrics["model_bandwidth_hz"][c][ak] = _finite_or_none(bw_model)
            metrics["model_bandwidth_above_f_max"][c][ak] = math.isinf(bw_model)
            metrics["bandwidth_limit_hz"][c][ak] = _finite_or_none(limit)
            # above f_max the ratio is at least f_max / limit: null, flagged by bandwidth_above_f_max
            metrics["bandwidth_over_limit"][c][ak] = _finite_or_none(bw / limit) if limit > 0 else None
            metrics["rail_fraction_at_bandwidth"][c][ak] = float(max(r for f, r in zip(freqs, rail) if f <= bw)
                                                                 if freqs[0] <= bw else rail[0])
            metrics["peak_gain_db"][c][ak] = float(np.max(db))
            metrics["gain_db"][c][ak] = db.tolist()
            metrics["phase_deg"][c][ak] = ph.tolist()
            for key in ("voltage_saturated_fraction", "current_saturated_fraction", "thd"):
                metrics[key][c][ak] = {fk: m[key] for fk, m in zip(fkeys, per_f)}
    metrics.update({"bandwidth_rad_s": {c: {a: None if v is None else 2 * math.pi * v for a, v in bw.items()}
                                        for c, bw in metrics["bandwidth_hz"].items()},
                    "frequencies_hz": list(freqs), "amplitudes_Nm": list(amplitudes), "offset_Nm": OFFSET_NM,
                    "unsaturated_rail_fraction": UNSATURATED_RAIL_FRACTION,
                    "identified_coil": {"resistance_ohm": models.coil_resistance_ohm,
                                        "inductance_H": models.coil_inductance_H, "eddy_lag_s": models.eddy_lag_s,
                                        "torque_gain_Nm_per_A": models.gain_at(OFFSET_NM),
                                        "supply_voltage_V": models.supply_voltage_V},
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
        bw_text = f"> {freqs[-1]:g} Hz" if bw is None else f"{bw:.1f} Hz"
        axes[0, 0].semilogx(freqs, db, ls, color=color, marker="o", ms=2, lw=1.0, label=f"{c} {ak} N m ({bw_text})")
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
