"""Axisymmetric FEA: Newton converges, the mesh is fine enough, and the circuit agrees with it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mract.design import fea, geometry as geo, problem
from mract.physics import magnetics


@pytest.fixture(scope="module")
def case(small_spec):
    g = geo.build(small_spec.geometry, 0.034, 0.018, 150)
    return small_spec, g, problem.circuit_params(small_spec, g)


def test_zero_current_gives_zero_field(case):
    _, g, _ = case
    res = fea.MagnetostaticModel(g, size_m=2e-3).solve(0.0)
    assert res.b_gap_mean_T == 0.0 and np.all(res.psi == 0.0)


def test_fea_flux_balance_and_circuit_agreement(case):
    spec, g, p = case
    model = fea.MagnetostaticModel(g, size_m=2e-3)
    for current in (0.5, 1.5, 3.0):
        r = model.solve(current)
        c = magnetics.solve(p, g.turns, current)
        assert r.newton_iterations < 40
        assert r.b_gap_mean_T == pytest.approx(c.b_mean_T, rel=0.10)
        # every gap of the stack carries nearly the same flux (the disks are thin and highly permeable)
        assert np.ptp(r.b_gap_each_T) < 0.05 * r.b_gap_mean_T
        assert r.b_core_T * g.core_area_m2 > r.b_gap_mean_T * g.fluid_area_m2  # core also carries the leakage
        # the flux linkage gives the circuit's inductance within 10 %
        assert r.flux_linkage_Wb / current == pytest.approx(g.turns * c.flux_core_Wb / current, rel=0.10)


def test_mesh_refinement_changes_little(case):
    _, g, _ = case
    coarse = fea.MagnetostaticModel(g, size_m=2e-3).solve(1.5).b_gap_mean_T
    fine = fea.MagnetostaticModel(g, size_m=1e-3).solve(1.5).b_gap_mean_T
    assert fine == pytest.approx(coarse, rel=0.03)


def test_linear_limit_matches_gap_reluctance(case):
    """Far below saturation almost all MMF drops across the fluid: B ~ mu0 mu_f n I / (N g)."""
    _, g, _ = case
    r = fea.MagnetostaticModel(g, size_m=2e-3).solve(0.05)
    expected = 4e-7 * math.pi * 5.0 * g.turns * 0.05 / (g.gaps * g.fixed.gap_m)
    assert r.b_gap_mean_T == pytest.approx(expected, rel=0.05)
