"""`robustness`: mract's controller off its calibration point.

Cases (each tuned by the same identification and design rule as `mract tune`):

* `reference` -- the `mra-150` bench;
* `designed` -- the actuator `mract design` writes from `mra-150-spec` (optimum of paper B's GA; a
  coil of ~0.27 H, 5.4 Ohm instead of 0.075 H, 3 Ohm);
* `perturbed` -- `plants` seeded variants of `mra-150`, each tuned on itself: coil L and R, eddy lag,
  creep fraction and time constant, the hysteresis strength 1 - alpha and the fluid's yield stress
  each scaled by an independent factor uniform in [0.7, 1.3]. The yield scale s is set through the
  fluid's derating, 1 - k (T - T_ref) = s with k = 0.01 /K and T_ref = T + (s - 1)/k (the plant's
  viscosity is untouched);
* `mismatch` -- the same plants driven by the controller (gains and every identified model) tuned on
  the nominal `mra-150` only.

Per plant: a constant 20 N m demand for 1.5 s (stable: torque-sensor std after 0.5 s below 3x the
sensor's noise, i.e. no limit cycle), a 2.5 Hz sine of 4 N m around 20 N m (RMSE against the torque
sensor after 1 s), a 10 -> 30 N m step (overshoot of the plant's torque above the reference), and
the -3 dB bandwidth of 2 N m sines around 20 N m on `BANDWIDTH_FREQS_HZ`. Metrics keyed by case:
`stable_fraction`, `rmse_2p5hz_worst_Nm`, `rmse_2p5hz_median_Nm`, `step_overshoot_worst_Nm`,
`bandwidth_2nm_hz` (the lowest over the case's plants). The plants run in batches (`evaluate_batch`:
the closed-loop runs of a batch's plants advance together, `mract.sim.batch_loop`), each batch one
unit of work on an executor as in `mract sweep` (in-process for small runs, a Dask LocalCluster or
`tcp://` scheduler for many).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mract import config
from mract.experiments.registry import register
from mract.report import figures
from mract.report.metrics import write_metrics

CASES = ("reference", "designed", "perturbed", "mismatch")
PERTURBED = ("coil.inductance_H", "coil.resistance_ohm", "field.eddy_time_constant_s", "field.creep_fraction",
             "field.creep_time_constant_s", "hysteresis", "yield")
SPREAD = 0.3
YIELD_COEFF_PER_K = 0.01
BANDWIDTH_FREQS_HZ = (0.5, 5.0, 10.0, 20.0, 30.0, 40.0, 60.0, 80.0)
DEMAND_NM, SINE, STEP = 20.0, "sine:amp=4,offset=20,freq=2.5", "step:amp=20,offset=10,t0=0.3"
# measured single-core cost of one plant in a batch (13 Dec 2026, load ~4), for picking the executor:
# identified and tuned on itself (identification ~1.5 s, most of it the two-lag fits), and its
# closed-loop runs alone
PLANT_IDENTIFIED_S, PLANT_RUNS_S = 1.7, 0.2
MAX_BATCH = 25  # plants a batch: enough to spread each tick's kernel call, logs of ~50 MB


def perturbation_plan(n: int, seed: int) -> list[dict]:
    """n draws of the factors, one dict {name: factor} per plant (one seeded generator)."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(1.0 - SPREAD, 1.0 + SPREAD, (n, len(PERTURBED)))
    return [dict(zip(PERTURBED, row.tolist())) for row in u]


def perturbed_config(act, factors: dict):
    """The base config with every factor applied (see the module docstring)."""
    changes = {}
    for key, f in factors.items():
        if key == "hysteresis":
            changes["field.hysteresis_alpha"] = 1.0 - (1.0 - act.field.hysteresis_alpha) * f
        elif key == "yield":
            changes["fluid.yield_temp_coeff_per_K"] = YIELD_COEFF_PER_K
            changes["fluid.yield_ref_temp_C"] = act.fluid.temperature_C + (f - 1.0) / YIELD_COEFF_PER_K
        else:
            section, name = key.split(".")
            changes[key] = getattr(getattr(act, section), name) * f
    return act.replace(**changes)


def _plant_runs(act, models, gains) -> list:
    """The closed-loop runs of one plant: (duration_s, controller, keep), keep(result) -> the numbers
    its metrics need, so a batch holds few results at a time."""
    from mract.control.torque import make_controller, saturated_fractions, tracking_metrics
    from mract.experiments.bode import response_point, response_runs
    from mract.sim.layout import M_TORQUE
    from mract.sim.signals import parse_reference

    const = lambda t: np.full_like(np.asarray(t, float), DEMAND_NM)  # noqa: E731
    sine, step = parse_reference(SINE), parse_reference(STEP)
    ctrl = lambda ref: make_controller("mract", models, ref, act.motor.speed_rpm, gains=gains)  # noqa: E731

    def keep_const(res):
        return {"torque_std_Nm": float(np.std(res.meas[res.t_tick >= 0.5, M_TORQUE])),
                "voltage_saturated_fraction": saturated_fractions(act, res, 0.5)["voltage_saturated_fraction"]}

    def keep_step(res):
        after = res.log["t_s"] >= 0.3
        return {"step_overshoot_Nm": float(np.max(res.log["t_total_Nm"][after] - step(res.log["t_s"][after])))}

    def keep_bode(k, ref, c, f, dur, span):
        return lambda res: {("bode", k): response_point(act, res, ref, c, f, dur, span)[:2]}

    runs = [(1.5, ctrl(const), keep_const),
            (3.0, ctrl(sine), lambda res: {"rmse_2p5hz_Nm": tracking_metrics(act, res, sine, 1.0)["rmse_Nm"]}),
            (1.3, ctrl(step), keep_step)]
    for k, (f, (ref, c, dur, span)) in enumerate(zip(BANDWIDTH_FREQS_HZ, response_runs(
            act, models, "mract", BANDWIDTH_FREQS_HZ, 2.0, gains=gains))):
        runs.append((dur, c, keep_bode(k, ref, c, f, dur, span)))
    return runs


def _plant_metrics(act, gains, kept: dict) -> dict:
    from mract.experiments.bode import bandwidth_hz, response_curve

    points = [kept[("bode", k)] for k in range(len(BANDWIDTH_FREQS_HZ))]
    db, _ = response_curve([p[0] for p in points], [p[1] for p in points])
    std = kept["torque_std_Nm"]
    return {"torque_std_Nm": std, "stable": bool(std < 3.0 * act.sensors.torque_noise_Nm),
            "rmse_2p5hz_Nm": kept["rmse_2p5hz_Nm"], "step_overshoot_Nm": max(kept["step_overshoot_Nm"], 0.0),
            "bandwidth_2nm_hz": bandwidth_hz(BANDWIDTH_FREQS_HZ, db),
            "voltage_saturated_fraction": kept["voltage_saturated_fraction"],
            "crossover_hz": gains.crossover_hz, "phase_margin_deg": gains.phase_margin_deg,
            "gain_margin_db": gains.gain_margin_db}


def evaluate_batch(jobs: list, batched: bool = True) -> list[dict]:
    """The metrics of a batch of plants, each job (config, models or None, gains or None); None:
    identify and tune on that plant. batched: the closed-loop runs of all plants of the batch that
    last equally long advance together (`mract.sim.batch_loop`); False: one `simulate` per run. Both
    give the same numbers bit for bit."""
    from mract.control.tuning import tune_mract
    from mract.sim.batch_loop import ClosedLoopRun, simulate_closed_loop
    from mract.sim.loop import simulate
    from mract.sysid.bench import identify_bench

    plants, runs = [], []
    for j, (act, models, gains) in enumerate(jobs):
        if models is None:
            models = identify_bench(act, arx=False)
            gains = tune_mract(models)
        plants.append((act, gains))
        runs += [(j, ClosedLoopRun(act, dur, c), keep) for dur, c, keep in _plant_runs(act, models, gains)]
    kept: list[dict] = [{} for _ in jobs]
    for dur in sorted({r.duration_s for _, r, _ in runs}):
        group = [(j, r, keep) for j, r, keep in runs if r.duration_s == dur]
        if batched:
            results = simulate_closed_loop([r for _, r, _ in group])
        else:
            results = [simulate(r.act, r.duration_s, controller=r.controller) for _, r, _ in group]
        for (j, _, keep), res in zip(group, results):
            kept[j].update(keep(res))
    return [_plant_metrics(act, gains, k) for (act, gains), k in zip(plants, kept)]


def evaluate_unbatched(jobs: list) -> list[dict]:
    """`evaluate_batch` through the one-run path (the reference the batched path must equal)."""
    return evaluate_batch(jobs, batched=False)


def _designed_config(out: Path, designed_config):
    if designed_config is not None:
        return config.load(designed_config)
    from mract.design import report, spec

    report.run_design(spec.load("mra-150-spec"), out / "design", pareto=False, check_fea=False, progress=False)
    return config.load(out / "design" / "actuator.toml")


@register("robustness", default_config="mra-150", paper="mract",
          quick_kwargs={"plants": 6},
          summary="mract's controller tuned per plant on mra-150, the designed clutch and +-30 % perturbed plants",
          reference={}, smoke_kwargs={"plants": 1, "designed_config": "mra-150"})
def run(config_ref: str | Path | None, out: Path, plants: int = 200, seed: int = 7, designed_config=None,
        scheduler: str | None = None) -> dict:
    return batch_plan(config_ref, out, plants, seed, designed_config).run(scheduler)


def batch_plan(config_ref: str | Path | None, out: Path, plants: int = 200, seed: int = 7, designed_config=None):
    """The experiment as a `BatchPlan`: one job per plant and case, evaluated in batches of
    MAX_BATCH plants (`evaluate_batch`); `run` and `mract sweep` execute it."""
    from mract.control.tuning import tune_mract
    from mract.design.distributed import BatchPlan
    from mract.sysid.bench import identify_bench

    if not (isinstance(plants, int) and plants >= 1):
        from mract.errors import InputError

        raise InputError("robustness.plants", plants, "an integer >= 1")
    out = Path(out)
    base = config.load(config_ref or "mra-150")
    designed = _designed_config(out, designed_config)
    nominal = identify_bench(base, arx=False)
    nominal_gains = tune_mract(nominal)
    plan = perturbation_plan(plants, seed)
    variants = [perturbed_config(base, f) for f in plan]
    jobs = [(base, None, None), (designed, None, None)] + [(a, None, None) for a in variants] \
        + [(a, nominal, nominal_gains) for a in variants]
    work_s = (2 + plants) * PLANT_IDENTIFIED_S + plants * PLANT_RUNS_S

    def finish(results: list, executor: str) -> dict:
        by_case = {"reference": results[:1], "designed": results[1:2], "perturbed": results[2:2 + plants],
                   "mismatch": results[2 + plants:]}
        metrics: dict = {"stable_fraction": {}, "rmse_2p5hz_worst_Nm": {}, "rmse_2p5hz_median_Nm": {},
                         "step_overshoot_worst_Nm": {}, "bandwidth_2nm_hz": {}, "torque_std_worst_Nm": {},
                         "phase_margin_min_deg": {}, "gain_margin_min_db": {}}
        for case, rs in by_case.items():
            metrics["stable_fraction"][case] = float(np.mean([r["stable"] for r in rs]))
            rm = [r["rmse_2p5hz_Nm"] for r in rs]
            metrics["rmse_2p5hz_worst_Nm"][case] = float(np.max(rm))
            metrics["rmse_2p5hz_median_Nm"][case] = float(np.median(rm))
            metrics["step_overshoot_worst_Nm"][case] = float(np.max([r["step_overshoot_Nm"] for r in rs]))
            metrics["bandwidth_2nm_hz"][case] = float(np.min([r["bandwidth_2nm_hz"] for r in rs]))
            metrics["torque_std_worst_Nm"][case] = float(np.max([r["torque_std_Nm"] for r in rs]))
            metrics["phase_margin_min_deg"][case] = float(np.min([r["phase_margin_deg"] for r in rs]))
            metrics["gain_margin_min_db"][case] = float(np.min([r["gain_margin_db"] for r in rs]))
        metrics.update({"plants": plants, "seed": seed, "spread": SPREAD, "perturbed": list(PERTURBED),
                        "torque_noise_Nm": base.sensors.torque_noise_Nm, "executor": executor,
                        "designed_coil": {"inductance_H": designed.coil.inductance_H,
                                          "resistance_ohm": designed.coil.resistance_ohm}})
        _save(by_case, plan, out / "robustness.csv")
        _plot(by_case, metrics, out / "robustness.png")
        return write_metrics(out, metrics)

    return BatchPlan(jobs, evaluate_batch, MAX_BATCH, work_s, finish)


def _save(by_case, plan, path):
    import pandas as pd

    rows = []
    for case, rs in by_case.items():
        for k, r in enumerate(rs):
            factors = plan[k] if case in ("perturbed", "mismatch") else {}
            rows.append({"case": case, "plant": k, **{f"factor_{n}": v for n, v in factors.items()}, **r})
    pd.DataFrame(rows).to_csv(path, index=False)


def _plot(by_case, metrics, path):
    fig, axes = figures.subplots(1, 3, size=(12.0, 3.8))
    for j, (key, label) in enumerate((("torque_std_Nm", "torque std at 20 N m [N m]"),
                                      ("rmse_2p5hz_Nm", "2.5 Hz sine RMSE [N m]"),
                                      ("bandwidth_2nm_hz", "bandwidth at 2 N m [Hz]"))):
        ax = axes[0, j]
        data = [[r[key] if math.isfinite(r[key]) else np.nan for r in by_case[c]] for c in CASES]
        for i, d in enumerate(data):
            ax.plot(np.full(len(d), i) + np.linspace(-0.2, 0.2, len(d)), d, ".", ms=3)
        ax.set_xticks(range(len(CASES)))
        ax.set_xticklabels(CASES, fontsize=7)
        ax.set_ylabel(label)
        if key == "torque_std_Nm":
            ax.axhline(3.0 * metrics["torque_noise_Nm"], color="r", lw=0.6, ls="--")
    figures.save(fig, path)
