import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mract.physics import clutch, fluid


def test_mrf132dg_fit_matches_reference_points():
    # REFERENCE.md: ~44 kPa at 0.8 T and ~49 kPa at 1.0 T
    assert fluid.yield_stress_mrf132dg(0.8) == pytest.approx(44.0e3, rel=0.02)
    assert fluid.yield_stress_mrf132dg(1.0) == pytest.approx(49.1e3, rel=0.01)
    assert fluid.yield_stress_mrf132dg(-0.8) == fluid.yield_stress_mrf132dg(0.8)


def test_fit_saturates_instead_of_dipping():
    b = np.linspace(0.0, 2.0, 400)
    assert np.all(np.diff(fluid.yield_stress_mrf132dg(b)) >= 0.0)
    assert fluid.yield_stress_mrf132dg(1.5) == pytest.approx(50.095e3, rel=1e-3)


def test_linear_fit_is_paper_a_slope_and_close_below_saturation():
    assert fluid.yield_stress_linear(0.5) == pytest.approx(28.0675e3)
    # paper A's straight line is the same fluid below saturation: within 25 % around 0.8 T
    assert fluid.yield_stress_linear(0.8) == pytest.approx(fluid.yield_stress_mrf132dg(0.8), rel=0.25)


def test_field_for_yield_stress_inverts():
    for b in (0.1, 0.5, 0.9, 1.15):
        tau = fluid.yield_stress_mrf132dg(b)
        assert fluid.field_for_yield_stress(tau) == pytest.approx(b, abs=1e-9)


def test_viscosity_and_derating_trends():
    assert fluid.viscosity(40.0) == pytest.approx(0.092)
    assert fluid.viscosity(80.0) < fluid.viscosity(40.0)
    assert fluid.yield_derating(25.0) == 1.0
    assert fluid.yield_derating(125.0) == pytest.approx(0.85)


def test_bingham_torque_closed_form():
    # uniform field: the integral 2 pi N int tau r^2 dr equals (2/3) pi N tau (ro^3 - ri^3)
    n, ri, ro, tau = 6, 0.02, 0.05, 30e3
    k = clutch.yield_torque_coefficient(n, ri, ro)
    assert k * tau == pytest.approx(clutch.yield_torque_profile(lambda b: b * 0 + tau, lambda r: r, n, ri, ro))
    assert k == pytest.approx(2 / 3 * math.pi * n * (ro**3 - ri**3))
    # paper A eq. 3-5 writes k = 4 c N pi (R2^3 - R1^3)/3 for N two-faced disks: the same with 2N faces
    c = 56.135e3
    assert clutch.yield_torque_coefficient(2 * 3, ri, ro) * c == pytest.approx(4 * c * 3 * math.pi * (ro**3 - ri**3) / 3)


def test_radial_profile_integral_analytic():
    # linear fluid and B(r) = a + b r: T = 2 pi N c [a (ro^3-ri^3)/3 + b (ro^4-ri^4)/4]
    n, ri, ro, a, b, c = 4, 0.015, 0.03, 0.2, 20.0, 56.135e3
    expected = 2 * math.pi * n * c * (a * (ro**3 - ri**3) / 3 + b * (ro**4 - ri**4) / 4)
    got = clutch.yield_torque_profile(lambda x: fluid.yield_stress_linear(x, c), lambda r: a + b * r, n, ri, ro)
    assert got == pytest.approx(expected, rel=1e-12)


def test_viscous_term_closed_form():
    eta, n, ri, ro, h, slip = 0.1, 2, 0.02, 0.04, 1e-3, 3.0
    kb = clutch.viscous_coefficient(eta, n, ri, ro, h)
    assert kb == pytest.approx(math.pi * eta * n * (ro**4 - ri**4) / (2 * h))
    assert clutch.bingham_torque(0.0, eta, slip, n, ri, ro, h) == pytest.approx(kb * slip)


@given(t_m=st.floats(0, 200), k_b=st.floats(0, 5), slip=st.floats(-50, 50), demand=st.floats(-400, 400))
def test_slip_law_is_passive_and_bounded(t_m, k_b, slip, demand):
    r = clutch.clutch_torque(t_m, k_b, slip, demand)
    assert r.torque * slip >= 0.0  # never delivers energy in its slip frame
    if slip == 0.0:
        assert abs(r.torque) <= t_m
        assert (r.mode == clutch.STUCK) == (abs(demand) <= t_m)
    else:
        assert r.mode == (clutch.FORWARD if slip > 0 else clutch.BACKWARD)


def test_smoothed_law_is_an_option_without_stuck_state():
    t = clutch.smooth_clutch_torque(10.0, 0.0, np.array([-1.0, 0.0, 1.0]))
    assert t[1] == 0.0 and t[0] == pytest.approx(-10.0) and t[2] == pytest.approx(10.0)
