"""A tiny test-only experiment for sweep tests (importable on Dask workers via PYTHONPATH).

It reads the variant's actuator config and reports closed-form numbers from it, so a sweep over
coil.resistance_ohm or clutch.r_outer_m has an exactly known answer.
"""

from __future__ import annotations

from pathlib import Path

from mract import config
from mract.experiments.registry import register
from mract.physics.clutch import yield_torque_coefficient
from mract.report.metrics import write_metrics

NAME = "test-sweep-probe"


@register(NAME, default_config="mra-150", paper="test", summary="closed-form probe of a config (tests only)")
def run(config_ref, out: Path) -> dict:
    act = config.load(config_ref or "mra-150")
    c = act.clutch
    metrics = {
        "resistance_ohm": act.coil.resistance_ohm,
        "power_at_limit_W": act.coil.resistance_ohm * act.coil.current_limit_A**2,
        "yield_coefficient_m3": yield_torque_coefficient(c.faces, c.r_inner_m, c.r_outer_m),
    }
    return write_metrics(Path(out), metrics)
