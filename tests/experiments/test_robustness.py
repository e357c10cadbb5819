"""`robustness` on a handful of plants: every case stable, the designed clutch within issue 7's figures."""

import json

import pandas as pd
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
    for key in ("stable_fraction", "rail_fraction_max", "rmse_2p5hz_worst_Nm", "rmse_2p5hz_median_Nm",
                "step_overshoot_worst_Nm", "bandwidth_2nm_hz", "phase_margin_min_deg"):
        assert set(m[key]) == set(CASES)
    assert m["demands_Nm"] == [2.0, 20.0, 100.0]
    for case in ("reference", "designed", "perturbed"):
        assert m["stable_fraction"][case] == 1.0, case
        assert m["rail_fraction_max"][case] < 0.01, case
        assert m["phase_margin_min_deg"][case] >= 45.0 and m["gain_margin_min_db"][case] >= 6.0
    # the mismatch margins are the nominal gains on each plant's identified model, not the design's copy
    rows = pd.read_csv(out / "robustness.csv")
    mis, per = rows[rows.case == "mismatch"], rows[rows.case == "perturbed"]
    assert (mis.phase_margin_deg.to_numpy() != per.phase_margin_deg.to_numpy()).all()
    assert len(set(mis.phase_margin_deg)) == 2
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


def test_a_chattering_controller_is_judged_unstable():
    """Negative control: the same rule without its noise budget tunes a crossover whose Hall noise keeps
    the coil on its rail; the torque sensor's std stays under 3x its noise, the verdict still says unstable."""
    import math

    from mract.control.tuning import tune_mract
    from mract.experiments.robustness import evaluate_batch
    from mract.sysid.bench import identify_bench

    base = config.load("mra-150")
    nominal = identify_bench(base, arx=False)
    chatter = tune_mract(nominal, noise_share=math.inf)
    assert chatter.crossover_hz > tune_mract(nominal).crossover_hz
    good, bad = evaluate_batch([(base, nominal, tune_mract(nominal)), (base, nominal, chatter)])
    assert good["stable"] and good["rail_fraction"] < 0.01
    assert not bad["stable"] and bad["rail_fraction"] > 0.05
    assert bad["torque_std_Nm"] < 3 * base.sensors.torque_noise_Nm  # the old verdict would have passed it
