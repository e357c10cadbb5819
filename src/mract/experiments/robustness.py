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

Per plant: a constant demand for 1.5 s at each of `DEMANDS_NM` (2, 20 and 100 N m: the low end, the
operating point and the upper half of a 150 N m-class clutch's range), judged over 0.5-1.5 s by
`mract.experiments.verdicts.stability_verdict` -- stable at a demand: coil voltage on its rail < 1 %
of the window, no spectral line of the torque sensor > 10 dB over the noise floor, torque-sensor
std < 3x the sensor's noise; a plant is stable when it is stable at all three --, a 2.5 Hz sine of
4 N m around 20 N m (RMSE against the torque sensor after 1 s), a 10 -> 30 N m step (overshoot of
the plant's torque above the reference), and the -3 dB bandwidth of 2 N m sines around 20 N m on
`BANDWIDTH_FREQS_HZ`. Metrics keyed by case: `stable_fraction`, `rail_fraction_max` (the most time
on the rail over the case's plants and demands), `spectral_line_max_db`, `torque_std_worst_Nm`
(over the demands too), `rmse_2p5hz_worst_Nm`, `rmse_2p5hz_median_Nm`, `step_overshoot_worst_Nm`,
`bandwidth_2nm_hz` (the lowest over the case's plants), `phase_margin_min_deg` and
`gain_margin_min_db`: the margins of the controller that runs on the plant, on that plant's
identified loop model at the controller's operating point (`perturbed`: its own gains; `mismatch`:
the nominal gains on each plant's identified model, computed in the `perturbed` job that identifies
that plant). The plants run in batches (`evaluate_batch`:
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
from mract.experiments.verdicts import LINE_DB_MAX, RAIL_FRACTION_MAX
from mract.report import figures
from mract.report.metrics import write_metrics

CASES = ("reference", "designed", "perturbed", "mismatch")
PERTURBED = ("coil.inductance_H", "coil.resistance_ohm", "field.eddy_time_constant_s", "field.creep_fraction",
             "field.creep_time_constant_s", "hysteresis", "yield")
SPREAD = 0.3
YIELD_COEFF_PER_K = 0.01
BANDWIDTH_FREQS_HZ = (0.5, 5.0, 10.0, 20.0, 30.0, 40.0, 60.0, 80.0)
DEMANDS_NM = (2.0, 20.0, 100.0)  # chosen: across the range of a 150 N m-class clutch (issue 21)
SINE, STEP = "sine:amp=4,offset=20,freq=2.5", "step:amp=20,offset=10,t0=0.3"
VERDICT_SKIP_S = 0.5
# measured single-core cost of one plant in a batch (13 Dec 2026, load ~4), for picking the executor:
# identified and tuned on itself (identification ~1.5 s, most of it the two-lag fits), and its
# closed-loop runs alone
PLANT_IDENTIFIED_S, PLANT_RUNS_S = 1.7, 0.2
MAX_BATCH = 25  # plants a batch: enough to spread each tick's kernel call, logs of ~50 MB
# memory: ~3.8 kB a plant for its perturbed config and jobs (tracemalloc, 200 plants), ~4 kB for each
# of its two result rows and their table; plus one batch's logs on every worker
PLANT_BYTES, BATCH_BYTES = 12e3, 1e8


def estimate(kw: dict):
    """Memory and single-core time of `plants` plants (registry.Estimate), before any is drawn."""
    from mract.experiments.registry import Estimate

    n = kw["plants"]
    return Estimate("--plants", n, PLANT_BYTES * n + BATCH_BYTES, (4 + n) * PLANT_IDENTIFIED_S + n * PLANT_RUNS_S)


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


def demand_key(d: float) -> str:
    return f"{d:g}Nm"


def _plant_runs(act, models, gains) -> list:
    """The closed-loop runs of one plant: (duration_s, controller, keep), keep(result) -> the numbers
    its metrics need, so a batch holds few results at a time."""
    from mract.control.torque import make_controller, saturated_fractions, tracking_metrics
    from mract.experiments.bode import response_point, response_runs
    from mract.experiments.verdicts import spectral_line_db
    from mract.sim.layout import M_TORQUE
    from mract.sim.signals import parse_reference

    sine, step = parse_reference(SINE), parse_reference(STEP)
    ctrl = lambda ref: make_controller("mract", models, ref, act.motor.speed_rpm, gains=gains)  # noqa: E731

    def const(d):
        return lambda t: np.full_like(np.asarray(t, float), d)

    def keep_const(d):
        def keep(res):
            y = res.meas[res.t_tick >= VERDICT_SKIP_S, M_TORQUE]
            line_db, line_hz = spectral_line_db(y, 1.0 / res.dt_ctrl)
            k = demand_key(d)
            return {("torque_std_Nm", k): float(np.std(y)), ("line_db", k): line_db, ("line_hz", k): line_hz,
                    ("rail_fraction", k): saturated_fractions(act, res, VERDICT_SKIP_S)["voltage_saturated_fraction"]}
        return keep

    def keep_step(res):
        after = res.log["t_s"] >= 0.3
        return {"step_overshoot_Nm": float(np.max(res.log["t_total_Nm"][after] - step(res.log["t_s"][after])))}

    def keep_bode(k, ref, c, f, dur, span):
        return lambda res: {("bode", k): response_point(act, res, ref, c, f, dur, span)[:2]}

    runs = [(1.5, ctrl(const(d)), keep_const(d)) for d in DEMANDS_NM]
    runs += [(3.0, ctrl(sine), lambda res: {"rmse_2p5hz_Nm": tracking_metrics(act, res, sine, 1.0)["rmse_Nm"]}),
             (1.3, ctrl(step), keep_step)]
    for k, (f, (ref, c, dur, span)) in enumerate(zip(BANDWIDTH_FREQS_HZ, response_runs(
            act, models, "mract", BANDWIDTH_FREQS_HZ, 2.0, gains=gains))):
        runs.append((dur, c, keep_bode(k, ref, c, f, dur, span)))
    return runs


def _margins_on(models, gains, torque_Nm: float) -> tuple[float, float]:
    """(phase margin deg, gain margin dB) of mract's PI with `gains` on the loop identified in `models`
    at torque_Nm (`mract.control.tuning.evaluate`)."""
    from mract.control.tuning import evaluate, loop_model

    pm, gm, _ = evaluate(loop_model(models, torque_Nm), gains.kp_A_per_V, gains.ti_s, gains.hall_filter_s)
    return float(pm), float(gm)


def _plant_metrics(act, gains, kept: dict, margins: tuple[float, float], nominal_margins) -> dict:
    """One plant's row: the verdict at every demand (`verdicts.stability_verdict`), its worst over the
    demands, the tracking figures and the margins of the controller that runs on it."""
    from mract.control.linear_response import bandwidth_hz
    from mract.experiments.bode import response_curve
    from mract.experiments.verdicts import stability_verdict

    points = [kept[("bode", k)] for k in range(len(BANDWIDTH_FREQS_HZ))]
    db, _ = response_curve([p[0] for p in points], [p[1] for p in points])
    row: dict = {}
    for d in DEMANDS_NM:
        k = demand_key(d)
        v = stability_verdict(kept[("rail_fraction", k)], kept[("line_db", k)], kept[("torque_std_Nm", k)],
                              act.sensors.torque_noise_Nm)
        row.update({f"stable_{k}": v["stable"], f"rail_fraction_{k}": kept[("rail_fraction", k)],
                    f"line_db_{k}": kept[("line_db", k)], f"line_hz_{k}": kept[("line_hz", k)],
                    f"torque_std_{k}": kept[("torque_std_Nm", k)]})
    keys = [demand_key(d) for d in DEMANDS_NM]
    bw = bandwidth_hz(BANDWIDTH_FREQS_HZ, db)
    row.update({"torque_std_Nm": max(row[f"torque_std_{k}"] for k in keys),
                "stable": all(row[f"stable_{k}"] for k in keys),
                "rail_fraction": max(row[f"rail_fraction_{k}"] for k in keys),
                "line_db": max(row[f"line_db_{k}"] for k in keys),
                "voltage_saturated_fraction": row[f"rail_fraction_{demand_key(20.0)}"] if 20.0 in DEMANDS_NM
                else max(row[f"rail_fraction_{k}"] for k in keys),
                "rmse_2p5hz_Nm": kept["rmse_2p5hz_Nm"], "step_overshoot_Nm": max(kept["step_overshoot_Nm"], 0.0),
                "bandwidth_2nm_hz": bw, "bandwidth_above_f_max": not math.isfinite(bw),
                "crossover_hz": gains.crossover_hz, "phase_margin_deg": margins[0], "gain_margin_db": margins[1]})
    if nominal_margins is not None:
        row["nominal_gains_phase_margin_deg"], row["nominal_gains_gain_margin_db"] = nominal_margins
    return row


def evaluate_batch(jobs: list, batched: bool = True) -> list[dict]:
    """The metrics of a batch of plants, each job (config, models or None, gains or None[, nominal]);
    None: identify and tune on that plant. nominal, optional: (models, gains) of a controller whose
    margins on this plant's identified model the row also carries (`nominal_gains_*`: the
    `mismatch` margins). A job with models given (the controller tuned elsewhere) gets the margins of
    its gains on the loop of those models. batched: the closed-loop runs of all plants of the batch
    that last equally long advance together (`mract.sim.batch_loop`); False: one `simulate` per run.
    Both give the same numbers bit for bit."""
    from mract.control.tuning import tune_mract
    from mract.sim.batch_loop import ClosedLoopRun, simulate_closed_loop
    from mract.sim.loop import simulate
    from mract.sysid.bench import identify_bench

    plants, runs = [], []
    for j, (act, models, gains, *rest) in enumerate(jobs):
        nominal_margins = None
        if models is None:
            models = identify_bench(act, arx=False)
            gains = tune_mract(models)
            margins = (gains.phase_margin_deg, gains.gain_margin_db)
            if rest and rest[0] is not None:
                n_models, n_gains = rest[0]
                nominal_margins = _margins_on(models, n_gains, 0.125 * n_models.torque_ceiling_Nm)
        else:
            margins = (gains.phase_margin_deg, gains.gain_margin_db)
        plants.append((act, gains, margins, nominal_margins))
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
    return [_plant_metrics(act, gains, k, m, nm) for (act, gains, m, nm), k in zip(plants, kept)]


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
          reference={}, smoke_kwargs={"plants": 1, "designed_config": "mra-150"}, estimate=estimate)
def run(config_ref: str | Path | None, out: Path, plants: int = 200, seed: int = 7, designed_config=None,
        scheduler: str | None = None) -> dict:
    from mract.report.console import progress

    plan = batch_plan(config_ref, out, plants, seed, designed_config)
    with progress("robustness batches") as bar:
        return plan.run(scheduler, bar)


def batch_plan(config_ref: str | Path | None, out: Path, plants: int = 200, seed: int = 7, designed_config=None):
    """The experiment as a `BatchPlan`: one job per plant and case, evaluated in batches of
    MAX_BATCH plants (`evaluate_batch`); `run` and `mract sweep` execute it."""
    from mract.control.tuning import tune_mract
    from mract.design.distributed import BatchPlan
    from mract.sysid.bench import identify_bench

    if not (isinstance(plants, int) and plants >= 1):
        from mract.errors import InputError

        raise InputError("robustness.plants", plants, "an integer >= 1")
    from mract.errors import check_memory

    check_memory("--plants", plants, PLANT_BYTES * plants + BATCH_BYTES)  # `mract sweep` skips the registry
    out = Path(out)
    base = config.load(config_ref or "mra-150")
    designed = _designed_config(out, designed_config)
    nominal = identify_bench(base, arx=False)
    nominal_gains = tune_mract(nominal)
    plan = perturbation_plan(plants, seed)
    variants = [perturbed_config(base, f) for f in plan]
    jobs = [(base, None, None), (designed, None, None)] + [(a, None, None, (nominal, nominal_gains)) for a in variants] \
        + [(a, nominal, nominal_gains) for a in variants]
    work_s = (4 + plants) * PLANT_IDENTIFIED_S + plants * PLANT_RUNS_S  # 2 more: the Hall-bandwidth check

    def finish(results: list, executor: str) -> dict:
        by_case = {"reference": results[:1], "designed": results[1:2], "perturbed": results[2:2 + plants],
                   "mismatch": results[2 + plants:]}
        # the mismatch plants run the nominal gains: their margins on each plant's identified model come
        # from the perturbed job that identified that plant
        for r_p, r_m in zip(by_case["perturbed"], by_case["mismatch"]):
            r_m["phase_margin_deg"] = r_p.pop("nominal_gains_phase_margin_deg")
            r_m["gain_margin_db"] = r_p.pop("nominal_gains_gain_margin_db")
        metrics: dict = {"stable_fraction": {}, "rail_fraction_max": {}, "spectral_line_max_db": {},
                         "rmse_2p5hz_worst_Nm": {}, "rmse_2p5hz_median_Nm": {},
                         "step_overshoot_worst_Nm": {}, "bandwidth_2nm_hz": {}, "bandwidth_2nm_above_f_max": {},
                         "torque_std_worst_Nm": {}, "phase_margin_min_deg": {}, "gain_margin_min_db": {}}
        for case, rs in by_case.items():
            metrics["stable_fraction"][case] = float(np.mean([r["stable"] for r in rs]))
            metrics["rail_fraction_max"][case] = float(np.max([r["rail_fraction"] for r in rs]))
            metrics["spectral_line_max_db"][case] = float(np.max([r["line_db"] for r in rs]))
            rm = [r["rmse_2p5hz_Nm"] for r in rs]
            metrics["rmse_2p5hz_worst_Nm"][case] = float(np.max(rm))
            metrics["rmse_2p5hz_median_Nm"][case] = float(np.median(rm))
            metrics["step_overshoot_worst_Nm"][case] = float(np.max([r["step_overshoot_Nm"] for r in rs]))
            # above the highest frequency measured on every plant: null, flagged (never Infinity in JSON)
            bw = float(np.min([r["bandwidth_2nm_hz"] for r in rs]))
            metrics["bandwidth_2nm_hz"][case] = bw if math.isfinite(bw) else None
            metrics["bandwidth_2nm_above_f_max"][case] = not math.isfinite(bw)
            metrics["torque_std_worst_Nm"][case] = float(np.max([r["torque_std_Nm"] for r in rs]))
            metrics["phase_margin_min_deg"][case] = float(np.min([r["phase_margin_deg"] for r in rs]))
            metrics["gain_margin_min_db"][case] = float(np.min([r["gain_margin_db"] for r in rs]))
        metrics.update({"plants": plants, "seed": seed, "spread": SPREAD, "perturbed": list(PERTURBED),
                        "demands_Nm": list(DEMANDS_NM), "rail_fraction_limit": RAIL_FRACTION_MAX,
                        "spectral_line_limit_db": LINE_DB_MAX,
                        "torque_noise_Nm": base.sensors.torque_noise_Nm, "executor": executor,
                        "designed_coil": {"inductance_H": designed.coil.inductance_H,
                                          "resistance_ohm": designed.coil.resistance_ohm}})
        # the tuned loop's sensitivity to the Hall sensor's bandwidth (+-50 %; control.sensitivity)
        from mract.control.sensitivity import hall_bandwidth_sensitivity

        metrics["hall_bandwidth_sensitivity"] = hall_bandwidth_sensitivity(base, nominal, nominal_gains)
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
    for j, (key, label) in enumerate((("torque_std_Nm", "torque std, worst demand [N m]"),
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
