"""Shared fixtures for the design tests: the reference spec and a small, fast variant of it."""

from __future__ import annotations

import pytest

from mract.design import spec as spec_mod


@pytest.fixture(scope="session")
def ref_spec():
    return spec_mod.load("mra-150-spec")


@pytest.fixture(scope="session")
def small_spec(ref_spec):
    """Fewer disks and a coarse FEA mesh: the same physics at a fraction of the cost."""
    return ref_spec.replace(**{"geometry.stator_disks": 6, "geometry.gap_m": 3e-4, "fea.mesh_size_m": 2e-3,
                               "optimizer.population": 16, "optimizer.generations": 6})
