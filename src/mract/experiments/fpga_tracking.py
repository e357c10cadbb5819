"""`fpga-tracking`: paper A's tracking experiment with the Verilog controller in the loop.

The `hall-tracking` references (square, 1 Hz and 5 Hz sines, 2-5 Hz multi-sine) on the
`dasa-hall` bench at 500 Hz, tracked three ways: the float `hall-pid` (paper A configuration 1),
its fixed-point chain in C (`c-fixed`, software in the loop) and the same chain as RTL: the
`fx_core` Verilog simulated by Icarus under cocotb, closed on the virtual plant tick by tick
(`hdl/tb/core_loop/`, see `docs/fpga.md`), in two builds: the synthesized
`ctrl_unit` with FIXED_FORMATS = 1 (the board's controller, its block written word by word:
`rtl`, `fixed1`) and `fx_core` with the formats as inputs (FIXED = 0: `rtl_fixed0`, `fixed0`).
`rtl_over_float_rmse` is keyed by build, then by reference; `builds` picks the builds that run (the
quick mode: `fixed1` only; the other is then null, and `rtl_builds_skipped` says so). All three start
from the same identified bench models (`sysid.bench.identify_bench`: sensor records only) and are
scored as `hall-tracking` scores them (`control.torque.tracking_metrics`: RMSE against the torque sensor after `skip_s`). The RTL's
outputs are also compared with the Python integer oracle on every tick (`rtl_oracle_mismatches`).
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np

from mract import config
from mract.control.torque import run_tracking
from mract.errors import InputError
from mract.experiments.hall_tracking import SKIP_S
from mract.experiments.registry import register
from mract.report import figures
from mract.report.metrics import write_metrics
from mract.sim.signals import PAPER_A_REFERENCES as REFERENCES
from mract.sim.signals import parse_reference
from mract.sysid.bench import identify_bench

DURATION_S = 4.0
TOLERANCE = 0.05  # the target: RTL RMSE within 5 % of the float controller's
# the two builds in the loop: the synthesized controller (the board's) and the core with formats as inputs
BUILDS = {"fixed1": ("ctrl_unit", {"FIXED_FORMATS": 1}), "fixed0": ("fx_core", {"FIXED": 0})}
RTL_LABEL = {"fixed1": "rtl", "fixed0": "rtl-fixed0"}


@register("fpga-tracking", default_config="dasa-hall", paper="A",
          quick_kwargs={"duration_s": 1.0, "references": {"sine-1hz": REFERENCES["sine-1hz"]},
                        "with_c": False, "builds": ("fixed1",)},
          summary="Fig. 7 references with the Verilog core (cocotb + Icarus) in the loop, beside float and C",
          reference={"rtl_over_float_rmse": "FPGA controller as accurate as the float one (target within 5 %)"},
          config_kind="actuator",
          smoke_kwargs={"duration_s": 0.6, "references": {"sine-1hz": REFERENCES["sine-1hz"]}, "with_c": False})
def run(config_ref: str | Path | None, out: Path, duration_s: float = DURATION_S, references: dict | None = None,
        with_c: bool = True, builds: tuple = tuple(BUILDS)) -> dict:
    from mract.fpga import sim

    if not duration_s > SKIP_S:
        raise InputError("duration_s", duration_s, f"> skip_s = {SKIP_S} s")
    config_name = str(config_ref or "dasa-hall")
    act = config.load(config_name)
    models = identify_bench(act)
    refs = dict(references or REFERENCES)
    for b in builds:
        if b not in BUILDS:
            raise InputError("builds", b, "a subset of " + ", ".join(BUILDS))
    floats = {c: {} for c in (("hall-pid", "c-fixed") if with_c else ("hall-pid",))}
    traces = {}
    for key, text in refs.items():
        ref = parse_reference(text)
        for c in floats:
            res, m = run_tracking(act, models, c, ref, duration_s, skip_s=SKIP_S)
            floats[c][key] = m
            traces[(key, c)] = (res.t_tick, ref(res.t_tick), res.meas[:, 3].copy(), res.i_cmd[:, 0].copy())

    (out / "bench_models.pkl").write_bytes(pickle.dumps(models))
    rtl = {}
    for build, (top, params) in BUILDS.items():
        if build not in builds:  # the quick mode runs the board's build only
            rtl[build] = {"skipped": f"not run (builds = {', '.join(builds)})"}
            continue
        job = {"config": config_name, "models": str(out / "bench_models.pkl"), "references": refs,
               "duration_s": duration_s, "skip_s": SKIP_S, "out": str(out), "tag": f"_{build}"}
        (out / "rtl_job.json").write_text(json.dumps(job, indent=2))
        sim.run(top, sim.MODULES[top], "core_loop.tb_core_loop", parameters=params,
                env={"MRACT_FPGA_JOB": str(out / "rtl_job.json")})
        rtl[build] = json.loads((out / f"rtl_results_{build}.json").read_text())
        (out / f"rtl_results_{build}.json").unlink()
        if "skipped" in rtl[build]:
            continue
        for key in refs:
            z = np.load(out / f"rtl_{build}_{key}.npz")
            traces[(key, RTL_LABEL[build])] = (z["t"], z["ref"], z["torque"], z["i_cmd"])
            (out / f"rtl_{build}_{key}.npz").unlink()
    for name in ("bench_models.pkl", "rtl_job.json"):    # the job's scratch files
        (out / name).unlink()

    # "rtl" is the synthesized build (ctrl_unit, FIXED_FORMATS = 1), "rtl_fixed0" the core with the
    # formats as inputs; a build whose formats cannot hold this bench's block is reported as skipped
    ran = [b for b in BUILDS if "skipped" not in rtl[b]]
    col = {"fixed1": "rtl", "fixed0": "rtl_fixed0"}
    rmse = {k: {**{col[b]: rtl[b][k]["rmse_Nm"] for b in ran}, "float": floats["hall-pid"][k]["rmse_Nm"]}
            for k in refs}
    if with_c:
        for k in refs:
            rmse[k]["c"] = floats["c-fixed"][k]["rmse_Nm"]
    ratio = {b: {k: rtl[b][k]["rmse_Nm"] / rmse[k]["float"] for k in refs} if b in ran else None for b in BUILDS}
    metrics = {
        "references": refs,
        "rmse_Nm": rmse,
        "rtl_over_float_rmse": ratio,
        "rtl_builds_skipped": {b: rtl[b]["skipped"] for b in BUILDS if b not in ran},
        "rtl_within_5pct_of_float": bool(all(abs(r - 1.0) <= TOLERANCE for b in ran for r in ratio[b].values())),
        "rtl_oracle_mismatches": sum(len(rtl[b][k]["mismatches"]) for b in ran for k in refs),
        "rtl_oracle_mismatches_by_build": {b: sum(len(rtl[b][k]["mismatches"]) for k in refs) for b in ran},
        "rtl_ticks": sum(rtl[b][k]["ticks"] for b in ran for k in refs),
        "rtl_builds": {b: f"{top} {params}" for b, (top, params) in BUILDS.items()},
        "rmse_true_Nm": {k: {**{col[b]: rtl[b][k]["rmse_true_Nm"] for b in ran},
                             "float": floats["hall-pid"][k]["rmse_true_Nm"]} for k in refs},
        "max_current_A": {**{col[b]: max(rtl[b][k]["max_current_A"] for k in refs) for b in ran},
                          "float": max(floats["hall-pid"][k]["max_current_A"] for k in refs)},
        "duration_s": duration_s, "skip_s": SKIP_S, "control_rate_Hz": 1.0 / models.dt,
        "simulator": "Icarus Verilog 11 + cocotb 2.1",
    }
    _save(traces, out / "fpga_tracking.parquet")
    _plot(traces, refs, rmse, out / "fpga_tracking.png")
    return write_metrics(out, metrics)


LABELS = {"hall-pid": "float", "c-fixed": "c", "rtl": "rtl", "rtl-fixed0": "rtl_fixed0"}


def _save(traces, path):
    import pandas as pd

    rows = [pd.DataFrame({"reference": key, "controller": c, "t_s": t, "ref_Nm": r, "torque_meas_Nm": y,
                          "i_cmd_A": i}) for (key, c), (t, r, y, i) in traces.items()]
    pd.concat(rows).to_parquet(path, index=False)


def _plot(traces, refs, rmse, path):
    fig, axes = figures.subplots(len(refs), 1, size=(9.0, 2.4 * len(refs)))
    for ax, key in zip(axes[:, 0], refs):
        t, r, _, _ = traces[(key, "hall-pid")]
        w = t <= min(t[-1], 2.5)
        ax.plot(t[w], r[w], "k", lw=1.0, label="desired")
        for c in ("hall-pid", "c-fixed", "rtl", "rtl-fixed0"):
            if (key, c) not in traces:
                continue
            tc, _, y, _ = traces[(key, c)]
            wc = tc <= min(tc[-1], 2.5)
            ls = "--" if c.startswith("rtl") else "-"
            ax.plot(tc[wc], y[wc], ls, lw=0.8, label=f"{LABELS[c]} (RMSE {rmse[key][LABELS[c]]:.3f})")
        ax.set_title(key)
        ax.set_ylabel("torque [N m]")
        ax.legend(loc="upper right", ncol=2)
    axes[-1, 0].set_xlabel("time [s]")
    figures.save(fig, path)
