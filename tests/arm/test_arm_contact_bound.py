"""The contact bound (kinetic energy + the clutches' push through the contact + the quasi-static clamp)
never falls below simulated contacts: 200 collaborative poses x every body region, free and clamped.
The former kinetic-only bound is the negative control: the same sample exceeds it."""

import numpy as np
import pytest

from mract.arm import safety
from mract.arm.contact_validation import sample_contacts, summary
from mract.arm.model import ArmModel, load_arm


@pytest.fixture(scope="module")
def arm():
    return ArmModel(load_arm("cobot-5dof"))


@pytest.fixture(scope="module")
def rows(arm):
    return sample_contacts(arm, None, 200, seed=11)


def test_simulated_contacts_stay_within_the_bound(arm, rows):
    assert len(rows) == 200 * len(arm.cfg.regions)
    s = summary(rows)
    assert s["transferred_energy_over_bound_max"] <= 1.0
    assert s["peak_force_over_bound_max"] <= 1.0
    assert 0.0 < s["bound_tightness_median"] < 1.0
    assert {r["region"] for r in rows} == set(arm.cfg.regions) and {r["clamped"] for r in rows} == {True, False}
    assert all(r["lcp_cap_hits"] == 0 for r in rows)


def test_kinetic_only_bound_is_exceeded(rows):
    # negative control: without the clutch work the old check is beaten by the clutch's push
    s = summary(rows)
    assert s["kinetic_only_bound_exceeded_fraction"] > 0.2
    assert s["transferred_energy_over_kinetic_only_bound_max"] > 5.0


def test_bound_without_the_push_is_caught(arm, rows, monkeypatch):
    # mutant: drop the push (P = 0) from the bound; the same contacts then exceed it
    monkeypatch.setattr(safety, "push_torques", lambda model, i, w: np.full(model.n, -1e9))
    region = arm.cfg.regions["chest"]
    q = np.array([-0.3, 0.8, 0.6, 0.3, 0.0])
    f0, _, _ = safety.contact_bound(arm, region, safety.pose_terms(arm, q), [0.0, 1.0, 0.0], 0.5, 10.0)
    monkeypatch.undo()
    f1, _, p = safety.contact_bound(arm, region, safety.pose_terms(arm, q), [0.0, 1.0, 0.0], 0.5, 10.0)
    assert p[0] > 0 and f1[0] > f0[0] + p[0]


def test_region_check_refuses_an_unholdable_or_clamping_cap(arm):
    q = np.array([[-0.3, 0.8, 0.6, 0.3, 0.0]])
    normal = [[0.0, 1.0, 0.0]]
    ok = safety.region_check(arm, "hand", q, normal, 0.5)
    assert ok["feasible"] and 100.0 < ok["motor_speed_rpm"] < 1000.0
    weak = safety.region_check(arm, "hand", q, normal, 0.05)  # 2.2 N m cannot hold the shoulder up
    assert not weak["feasible"] and "weight" in weak["binding_reason"]
    strong = safety.region_check(arm, "hand", q, normal, 1.0)  # 99 N m pushes too hard
    assert not strong["feasible"] and strong["motor_speed_rpm"] == 0.0
    clamped = safety.region_check(arm, "hand", q, normal, 0.5, clamped=True)
    assert clamped["motor_speed_rpm"] < ok["motor_speed_rpm"]
