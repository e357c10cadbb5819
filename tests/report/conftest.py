"""A small report built through `reproduce_all` from synthetic experiments (fast: no simulation).

The experiments stand in for real ones under real names (bode, torque-velocity, real-data-id), so
the summary tables fill in; their data have the shapes experiments write: long-format Parquet with a
controller column, a frequency axis, a time series, nested metrics, and one failed experiment.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from mract.experiments.registry import REGISTRY, Experiment, load_all
from mract.report.metrics import write_metrics


def _bode(config, out: Path, freqs=(0.5, 1.0, 2.0, 5.0, 10.0, 20.0)):
    rows = []
    for ctrl, bw in (("model-reference-ff", 3.3), ("mract", 40.0)):
        for f in freqs:
            rows.append({"controller": ctrl, "amplitude_Nm": 2.0, "freq_hz": f,
                         "gain_db": float(-10 * np.log10(1 + (f / bw) ** 2)), "phase_deg": float(-np.degrees(np.arctan(f / bw)))})
    pd.DataFrame(rows).to_parquet(out / "bode.parquet", index=False)
    return write_metrics(out, {"bandwidth_hz": {"model-reference-ff": {"2": 3.3}, "mract": {"2": 40.0, "10": 35.0}},
                               "freqs_hz": list(freqs)})


def _torque_velocity(config, out: Path):
    t = np.linspace(0.0, 2.0, 4001)
    v = 40.0 * np.sin(2 * np.pi * 0.5 * t)
    pd.DataFrame({"t_s": t, "qd_deg_s": v, "torque_Nm": 15.0 * np.tanh((6.0 - v) / 0.5)}).to_parquet(
        out / "torque_velocity.parquet", index=False)
    (out / "notes.txt").write_text("synthetic\n")
    return write_metrics(out, {"switch_velocity_deg_s": 6.0, "torque_active_Nm": 15.0, "torque_braking_Nm": -15.0,
                               "per_run": [{"run": 0, "ok": True}, {"run": 1, "ok": True}]})


def _broken(config, out: Path):
    raise RuntimeError("synthetic failure")


FAKE = {
    "bode": (_bode, "B", {"bandwidth_hz": "3.2 Hz at 2 N m"}, {"freqs": (0.5, 2.0, 10.0)}),
    "torque-velocity": (_torque_velocity, "C", {"switch_velocity_deg_s": "6"}, {}),
    "real-data-id": (_broken, "-", {}, {}),
}


def build_report(out: Path, full: bool = False) -> Path:
    from mract.reproduce import reproduce_all

    load_all()
    saved = {name: REGISTRY.get(name) for name in FAKE}
    try:
        for name, (fn, paper, ref, quick) in FAKE.items():
            def run(config, o, _fn=fn, **kw):
                o = Path(o).resolve()
                o.mkdir(parents=True, exist_ok=True)
                return _fn(config, o, **kw)
            run.__wrapped__ = fn
            REGISTRY[name] = Experiment(name, run, "none", paper, f"synthetic {name}", ref, "none", {}, quick)
        with pytest.raises(SystemExit, match="real-data-id"):  # the failed one is reported, then the exit says so
            reproduce_all(out, list(FAKE), full=full)
    finally:
        for name, exp in saved.items():
            if exp is None:
                REGISTRY.pop(name, None)
            else:
                REGISTRY[name] = exp
    return out / "report.html"


@pytest.fixture(scope="session")
def report_builder():
    return build_report


@pytest.fixture(scope="session")
def synthetic_report(tmp_path_factory) -> Path:
    return build_report(tmp_path_factory.mktemp("report"))

