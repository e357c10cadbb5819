"""cobot-velocity-bound on a few seeded runs: both bounds hold, stuck sets are exact, files are written."""

import json

from mract.experiments import registry


def test_cobot_velocity_bound_short(tmp_path):
    out = tmp_path / "cvb"
    m = registry.get("cobot-velocity-bound").run(None, out, runs=6, seed=7, fault_runs_per_case=4)
    assert json.loads((out / "metrics.json").read_text()).keys() == m.keys()
    assert m["runs"] == 6
    assert m["bound_violations"] == 0
    assert m["energy_bound_violations"] == 0
    assert m["complementarity_residual_max"] <= 1e-9
    assert m["lcp_solves"] > 0  # the runs do exercise the stuck-set solver
    assert m["lcp_cap_hits"] == 0
    assert 0.0 < m["bound_tightness_p90"] <= 1.0 + 0.05
    assert m["monitor_torque_flags"] == 0 and m["running_max_bound_violations"] == 0
    # the bound known before the run holds, loosely
    assert m["apriori_bound_violations"] == 0 and 0.0 < m["apriori_bound_tightness_max"] < 1.0
    # negative controls: every faulty run flagged, no nominal one
    assert m["weak_plant_detected"] is True and m["stuck_clutch_detected"] is True and m["beta_error_detected"] is True
    assert m["monitor_false_alarm_fraction"] == 0.0
    assert m["collision_runs"] == 2
    assert list(out.glob("*.png")) and list(out.glob("*.gif")) and list(out.glob("*.parquet"))
