"""`design-mra` end to end: paper B's problem on the reference spec, against the issue's acceptance bands."""

from __future__ import annotations

import json
import math

import pytest

from mract import config as cfg
from mract.experiments.registry import get


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("design-mra")
    metrics = get("design-mra").run(None, out)
    return out, metrics


def test_optimum_is_near_paper_b(run):
    _, m = run
    assert m["r_i_mm"] == pytest.approx(35.7, abs=3.0)
    assert m["r_c_mm"] == pytest.approx(19.5, abs=3.0)
    assert m["turns"] == pytest.approx(268, rel=0.25)
    assert m["current_A"] == pytest.approx(2.0, abs=0.3)
    assert m["max_torque_Nm"] == pytest.approx(153.7, rel=0.10)
    assert m["constraints_satisfied_no_slip"] is True  # under paper B's no-slip assumption
    assert m["B_fluid_T"] <= 1.2 and m["fluid_temp_C"] <= 130.0 and m["current_A"] <= m["I_max_A"]
    assert m["coil_temp_C"] <= 155.0 + 1e-6


def test_fea_agrees_with_the_circuit_at_the_design_current_and_past_the_knee(run):
    out, m = run
    assert m["fea_rel_error_at_design_current"] <= 0.02  # the target
    assert m["fea_max_rel_error"] <= 0.02 and m["fea_max_rel_error_to_knee"] <= m["fea_max_rel_error"]
    assert 0.5 < m["fea_knee_current_A"] < m["current_A"]
    cur = json.loads((out / "design.json").read_text())["fea"]["currents_A"]
    assert sum(c > m["fea_knee_current_A"] + 1e-6 for c in cur) >= 3  # design current and above the knee
    assert max(cur) == pytest.approx(3.0)


def test_slip_heat_the_paper_b_assumption_hides(run):
    """The reference spec has no [duty]: designed without slip heat, checked at 3 rpm under full torque."""
    _, m = run
    assert m["slip_duty"].startswith("check")
    assert m["slip_power_W"] == pytest.approx(m["max_torque_Nm"] * 3.0 * 2 * math.pi / 60, rel=1e-9)
    assert m["slip_power_W"] == pytest.approx(49.0, abs=1.5)  # the sanity figure
    assert m["fluid_temp_no_slip_C"] == pytest.approx(m["fluid_temp_C"]) and m["fluid_temp_no_slip_C"] <= 130.0
    assert m["fluid_temp_with_slip_C"] > 130.0 + 50.0  # far past the fluid's limit
    # slip heat is in the constraints by default: the paper's optimum fails them, the slip-aware GA's passes
    assert m["constraints_satisfied"] is False and "t_m <= t_m_max" in m["violated_with_slip"]
    hot = m["with_slip_optimum"]
    assert hot["constraints_satisfied"] is True and hot["fluid_temp_C"] <= 130.0 + 1e-6
    assert hot["max_torque_Nm"] < m["max_torque_Nm"]  # the heat costs torque


def test_outputs_and_config(run):
    out, m = run
    on_disk = json.loads((out / "metrics.json").read_text())
    assert on_disk["turns"] == m["turns"]
    for name in ("torque_vs_current", "temperatures_vs_current", "convergence", "pareto", "fea_check"):
        assert (out / f"{name}.png").stat().st_size > 1000
    assert json.loads((out / "design.json").read_text())["history"]
    act = cfg.load(out / "actuator.toml")
    assert act.name == "mra-150-design"
    assert act.clutch.r_inner_m == pytest.approx(m["r_i_mm"] / 1e3)
    assert act.coil.current_limit_A == pytest.approx(m["current_A"])
    base = cfg.load("mra-150")
    assert act.mechanics == base.mechanics and act.control == base.control and act.sensors == base.sensors
