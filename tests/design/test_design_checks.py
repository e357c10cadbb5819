"""Checks that can fail: every constraint binds, slip heat reaches the GA, solvers report failure,
and `mract fea-check` works as the README writes it (the spec's optimum by default)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from mract.design import fea, optimize, problem, report
from mract.design import geometry as geo
from mract.design import spec as spec_mod
from mract.design.distributed import InProcess
from mract.errors import InputError, SolverError
from mract.physics import magnetics, thermal

RPM = 2 * math.pi / 60


@pytest.fixture(scope="module")
def base(small_spec):
    return optimize.optimize(small_spec, InProcess()).best


# ------------------------------------------------------------------ constraints bind


def _tightened(spec, ev):
    """Each physical limit set 10-20 % inside the untightened optimum's value, and how to read that
    value back off an evaluation (from the physics, not from the constraints dict)."""
    amb = spec.thermal.ambient_C
    return [
        ("constraints.fluid_B_max_T", 0.9 * ev.circuit.b_max_T, lambda e: e.circuit.b_max_T),
        ("constraints.core_B_max_T", 0.9 * ev.circuit.b_core_T, lambda e: e.circuit.b_core_T),
        ("constraints.coil_temp_max_C", amb + 0.8 * (ev.temps.coil_C - amb), lambda e: e.temps.coil_C),
        ("constraints.fluid_temp_max_C", amb + 0.8 * (ev.temps.fluid_C - amb), lambda e: e.temps.fluid_C),
    ]


@pytest.mark.parametrize("which", range(4))
def test_tightening_a_limit_moves_the_optimum_inside_it(small_spec, base, which):
    key, limit, value_of = _tightened(small_spec, base)[which]
    assert value_of(base) > limit  # the untightened optimum breaks the new limit ...
    best = optimize.optimize(small_spec.replace(**{key: limit}), InProcess()).best
    assert best.feasible and value_of(best) <= limit * (1 + 1e-9)  # ... the new one keeps it


def test_every_constraint_can_be_violated(ref_spec, monkeypatch):
    """One design per constraint that breaks it (dropping any constraint from the problem fails here)."""
    c = ref_spec.constraints
    cases = {
        "B_fluid <= B_max": (0.0367, 0.0201, 279, 1.95, {"constraints.fluid_B_max_T": 0.6}),
        "B_core <= B_core_max": (0.0367, 0.0201, 279, 1.95, {"constraints.core_B_max_T": 1.4}),
        "I <= I_max": (0.0367, 0.0201, 279, 2.5, {}),
        "t_m <= t_m_max": (0.0367, 0.0201, 279, 1.95, {"constraints.fluid_temp_max_C": 100.0}),
        "r_ho < r_c": (0.03, 0.0045, 50, 1.0, {}),
        "r_c + l_a = r_i": (0.025, 0.02, 900, 1.0, {}),
        "r_i < r_o": (0.0455, 0.02, 100, 1.0, {}),
        "wire fits the window height": (0.04, 0.02, 30, 1.0, {"geometry.stator_disks": 1, "geometry.gap_m": 1e-5,
                                                               "geometry.disk_thickness_m": 1e-4}),
    }
    assert set(cases) | {"solvers converged"} == set(problem.CONSTRAINT_NAMES)
    for name, (r_i, r_c, n, i, changes) in cases.items():
        ev = problem.evaluate(ref_spec.replace(**changes) if changes else ref_spec, r_i, r_c, n, i)
        assert ev.constraints[name] > 0 and not ev.feasible, name
    assert c.fluid_B_max_T == 1.2  # the replace() calls above changed copies only

    def fail(*args, **kwargs):
        raise SolverError("thermal steady state (Newton)", 60, 1.0)

    monkeypatch.setattr(problem.thermal, "steady", fail)
    ev = problem.evaluate(ref_spec, 0.0367, 0.0201, 279, 1.95)
    assert not ev.converged and not ev.feasible and ev.constraints["solvers converged"] > 0 and ev.torque_Nm == 0.0


# ------------------------------------------------------------------ slip heat


def test_slip_heat_enters_the_fluid_node(ref_spec):
    g = geo.build(ref_spec.geometry, 0.0367, 0.0201, 279)
    net = thermal.network_for(g, ref_spec.thermal)
    cold, hot = thermal.steady(net, 1.95), thermal.steady(net, 1.95, 49.0)
    assert hot.fluid_C > cold.fluid_C + 100.0 and hot.coil_C > cold.coil_C
    loss = net.surface_loss(hot.fluid_C, net.area_mantle_m2)[0] + net.surface_loss(hot.cap_C, net.area_cap_m2)[0]
    assert loss == pytest.approx(hot.power_W + 49.0, rel=1e-9)  # coil loss + slip heat leave the surfaces
    # the slip heat leaves the coil less room: I_max falls, and the coil sits at its limit there
    i_hot, _ = thermal.max_current(net, 155.0, 10.0)
    assert i_hot < thermal.max_current(net, 155.0)[0]
    assert thermal.steady(net, i_hot, 10.0).coil_C == pytest.approx(155.0, abs=1e-6)
    assert thermal.max_current(net, 155.0, 200.0)[0] == 0.0  # slip heat alone holds the coil past 155 C
    temps = np.full(3, net.ambient_C)
    for _ in range(1000):
        temps = thermal.step(net, temps, 1.95, 120.0, 49.0)
    np.testing.assert_allclose(temps, [hot.coil_C, hot.fluid_C, hot.cap_C], atol=0.05)


def test_steady_state_of_a_hot_coil_is_where_the_transient_settles(ref_spec):
    """At ambient this coil's resistance feedback outruns its conduction, so Newton's first step points
    below ambient: the steady state must still be the one the transient reaches (~760 C), neither a
    root below absolute zero nor a false runaway (inf)."""
    g = geo.build(ref_spec.geometry, 0.025, 0.0186, 563)
    net = thermal.network_for(g, ref_spec.thermal)
    f, jac, _ = thermal._heat_flows(net, np.full(3, net.ambient_C), 2.6)
    assert np.linalg.solve(jac, -f)[0] < 0  # the case this test is about
    hot = thermal.steady(net, 2.6)
    temps = np.full(3, net.ambient_C)
    for _ in range(3000):
        temps = thermal.step(net, temps, 2.6, 500.0)
    np.testing.assert_allclose([hot.coil_C, hot.fluid_C, hot.cap_C], temps, atol=0.05)
    assert 500.0 < hot.coil_C < 1000.0 and hot.power_W == pytest.approx(2.6**2 * net.resistance(hot.coil_C))


def test_the_ga_respects_the_duty(small_spec, base):
    # a [duty] that does not slip keeps paper B's assumption and its optimum exactly
    still = optimize.optimize(small_spec.replace(duty={"slip_speed_rpm": 0.0, "torque_fraction": 1.0}), InProcess())
    assert (still.best.r_i_m, still.best.r_c_m, still.best.turns, still.best.current_A) == \
           (base.r_i_m, base.r_c_m, base.turns, base.current_A)
    rpm = 60.0 / (base.torque_Nm * RPM)  # a slip speed at which the no-slip optimum dissipates 60 W
    spec = small_spec.replace(duty={"slip_speed_rpm": rpm, "torque_fraction": 1.0})
    slip = spec.duty.slip_power_W(base.torque_Nm)
    assert slip == pytest.approx(60.0)
    # the no-slip optimum would overheat its fluid under this duty ...
    assert thermal.steady(base.network, base.current_A, slip).fluid_C > small_spec.constraints.fluid_temp_max_C
    best = optimize.optimize(spec, InProcess()).best
    # ... the duty's optimum does not, recomputed here from its own torque
    own = thermal.steady(best.network, best.current_A, best.torque_Nm * rpm * RPM)
    assert best.feasible and best.slip_power_W == pytest.approx(best.torque_Nm * rpm * RPM)
    assert own.fluid_C <= small_spec.constraints.fluid_temp_max_C + 1e-9 and own.fluid_C == best.temps.fluid_C
    m = report.slip_metrics(spec, best)  # what `mract design` reports for a spec with a [duty]
    assert m["slip_duty"] == "spec [duty]" and m["slip_power_W"] == best.slip_power_W
    assert m["fluid_temp_with_slip_C"] == best.temps.fluid_C > m["fluid_temp_no_slip_C"]
    # intermittent slip: a quarter of the time slipping is a quarter of the mean heat
    part = small_spec.replace(duty={"slip_speed_rpm": rpm, "torque_fraction": 1.0, "duty_cycle": 0.25})
    assert part.duty.slip_power_W(base.torque_Nm) == pytest.approx(15.0)
    with pytest.raises(InputError):
        small_spec.replace(duty={"slip_speed_rpm": rpm, "torque_fraction": 1.0, "duty_cycle": 1.5})


# ------------------------------------------------------------------ solvers report failure


def test_solvers_raise_instead_of_returning_their_last_iterate(ref_spec, small_spec):
    g = geo.build(ref_spec.geometry, 0.0367, 0.0201, 279)
    p = problem.circuit_params(ref_spec, g)
    with pytest.raises(SolverError, match="magnetic circuit"):
        magnetics.solve(p, g.turns, 2.5, max_iterations=2)
    with pytest.raises(SolverError, match="magnetic circuit"):
        magnetics.solve(p, g.turns, 2.5, compiled=False, max_iterations=2)
    assert magnetics.solve(p, g.turns, 2.5).b_mean_T > 0.5  # converges with its default budget
    net = thermal.network_for(g, ref_spec.thermal)
    with pytest.raises(SolverError, match="thermal"):
        thermal.steady(net, 1.95, max_iter=2)
    with pytest.raises(SolverError, match="thermal mantle and cap"):
        thermal.max_current(net, 155.0, max_iter=1)
    small = geo.build(small_spec.geometry, 0.034, 0.018, 150)
    with pytest.raises(SolverError, match="FEA Newton"):
        fea.MagnetostaticModel(small, size_m=2e-3).solve(3.0, max_iter=1)


# ------------------------------------------------------------------ fea-check as the README writes it


def test_fea_check_defaults_to_the_spec_optimum(tmp_path, small_spec, base):
    from mract.cli import app

    spec_file = tmp_path / "small-spec.toml"
    spec_file.write_text(spec_mod.dumps(small_spec.replace(**{"fea.current_points": 3})))
    r = CliRunner().invoke(app, ["fea-check", str(spec_file), "--out", str(tmp_path / "fea")])
    assert r.exit_code == 0, r.output
    m = json.loads((tmp_path / "fea" / "metrics.json").read_text())
    assert (m["r_i_mm"], m["r_c_mm"], m["turns"], m["current_A"]) == pytest.approx(
        (1e3 * base.r_i_m, 1e3 * base.r_c_m, base.turns, base.current_A))
    assert m["design"].startswith("GA optimum")
    cmp = json.loads((tmp_path / "fea" / "fea_check.json").read_text())
    cur, rel = np.array(cmp["currents_A"]), np.array(cmp["rel_error"])
    # the comparison reaches the top of the current range and includes the design current
    assert cur.max() == pytest.approx(small_spec.variables.current_max_A) and np.any(abs(cur - base.current_A) < 1e-6)
    assert m["fea_max_rel_error"] == pytest.approx(rel.max()) and rel.max() >= m["fea_max_rel_error_to_knee"]
    assert m["fea_rel_error_at_design_current"] == pytest.approx(rel[np.argmin(abs(cur - base.current_A))])
    assert m["fea_max_rel_error"] < 0.10
    r = CliRunner().invoke(app, ["fea-check", str(spec_file), "--r-i-mm", "35", "--out", str(tmp_path / "x")])
    assert r.exit_code != 0 and "--r-c-mm" in str(r.exception)


def test_fea_check_reads_a_written_design(tmp_path, small_spec, base):
    from mract.cli import app

    spec_file = tmp_path / "small-spec.toml"
    spec_file.write_text(spec_mod.dumps(small_spec.replace(**{"fea.current_points": 3})))
    act = report.actuator_config(small_spec, base, report.fit_field(small_spec, base))
    (tmp_path / "actuator.toml").write_text(report.config_text(act, small_spec))
    r = CliRunner().invoke(app, ["fea-check", str(spec_file), "--design", str(tmp_path / "actuator.toml"),
                                 "--out", str(tmp_path / "fea")])
    assert r.exit_code == 0, r.output
    m = json.loads((tmp_path / "fea" / "metrics.json").read_text())
    assert m["design"].endswith("actuator.toml") and m["turns"] == base.turns
    assert (m["r_i_mm"], m["current_A"]) == pytest.approx((1e3 * base.r_i_m, base.current_A))
