"""`robustness` on a handful of plants: every case stable, the designed clutch within issue 7's figures."""

import json

import pytest

from mract import config
from mract.errors import InputError
from mract.experiments import registry
from mract.experiments.robustness import CASES, perturbation_plan, perturbed_config


def test_perturbations_are_seeded_and_within_30_percent():
    a, b = perturbation_plan(5, 3), perturbation_plan(5, 3)
    assert a == b and a != perturbation_plan(5, 4)
    assert all(0.7 <= f <= 1.3 for row in a for f in row.values())
    base = config.load("mra-150")
    v = perturbed_config(base, {**{k: 1.0 for k in a[0]}, "yield": 1.2, "hysteresis": 1.3})
    from mract.sim.plant import yield_coefficient

    assert yield_coefficient(v) == pytest.approx(1.2 * yield_coefficient(base), rel=1e-9)
    assert 1 - v.field.hysteresis_alpha == pytest.approx(1.3 * (1 - base.field.hysteresis_alpha))


def test_robustness_few_plants(tmp_path):
    out = tmp_path / "robustness"
    m = registry.get("robustness").run(None, out, plants=2)
    assert json.loads((out / "metrics.json").read_text()).keys() == m.keys()
    assert (out / "robustness.png").exists() and (out / "robustness.csv").exists()
    for key in ("stable_fraction", "rmse_2p5hz_worst_Nm", "rmse_2p5hz_median_Nm", "step_overshoot_worst_Nm",
                "bandwidth_2nm_hz"):
        assert set(m[key]) == set(CASES)
    for case in ("reference", "designed", "perturbed"):
        assert m["stable_fraction"][case] == 1.0, case
        assert m["phase_margin_min_deg"][case] >= 45.0 and m["gain_margin_min_db"][case] >= 6.0
    assert m["rmse_2p5hz_worst_Nm"]["perturbed"] <= 0.5
    # issue 7 on the designed clutch (0.27 H coil): no limit cycle, 2.5 Hz RMSE <= 0.3 N m, >= 30 Hz at 2 N m
    assert m["designed_coil"]["inductance_H"] > 0.2
    assert m["torque_std_worst_Nm"]["designed"] <= 3 * m["torque_noise_Nm"]
    assert m["rmse_2p5hz_worst_Nm"]["designed"] <= 0.3
    assert m["bandwidth_2nm_hz"]["designed"] >= 30.0
    with pytest.raises(InputError):
        registry.get("robustness").run(None, out, plants=0)


def test_batched_plants_equal_the_one_run_path():
    """The batch (closed-loop runs of all plants stepped together) gives every metric bit for bit."""
    from mract.control.tuning import tune_mract
    from mract.experiments.robustness import evaluate_batch, evaluate_unbatched
    from mract.sysid.bench import identify_bench

    base = config.load("mra-150")
    nominal = identify_bench(base, arx=False)
    gains = tune_mract(nominal)
    plants = [perturbed_config(base, f) for f in perturbation_plan(3, 11)]
    # one plant identified and tuned inside the batch, two driven by the nominal controller
    jobs = [(plants[0], None, None)] + [(a, nominal, gains) for a in plants[1:]]
    batched = evaluate_batch(jobs)
    assert batched == evaluate_unbatched(jobs)
    assert len({r["rmse_2p5hz_Nm"] for r in batched}) == 3  # three different plants, three results
