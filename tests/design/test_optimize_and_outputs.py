"""The GA, the written actuator config, the spec loader, sweeps and the CLI."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
import sweep_helpers  # noqa: F401  (registers the test-only experiment)
from typer.testing import CliRunner

from mract import config as cfg
from mract import sweep
from mract.design import optimize, problem, report
from mract.design import spec as spec_mod
from mract.design.distributed import InProcess, chunks, executor_for
from mract.errors import InputError
from mract.sim.plant import static_torque


@pytest.fixture(scope="module")
def small_result(small_spec):
    return optimize.optimize(small_spec, InProcess())


def test_ga_is_seeded_and_reproducible(small_spec, small_result):
    again = optimize.optimize(small_spec, InProcess())
    assert again.history == small_result.history
    assert (again.best.r_i_m, again.best.r_c_m, again.best.turns, again.best.current_A) == \
           (small_result.best.r_i_m, small_result.best.r_c_m, small_result.best.turns, small_result.best.current_A)
    other = optimize.optimize(small_spec.replace(**{"optimizer.seed": 7}), InProcess())
    assert other.history != small_result.history


def test_ga_optimum_is_feasible_and_on_the_geometric_equality(small_spec, small_result):
    best = small_result.best
    assert best.feasible
    assert all(v <= 1e-9 for v in best.constraints.values())
    g = best.geometry
    assert g.r_i - g.r_c - g.l_a == pytest.approx(0.0, abs=1.01e-4)  # rounding of r_i up to 0.1 mm at most
    assert small_result.evaluations == small_spec.optimizer.population * small_spec.optimizer.generations
    torques = [row[1] for row in small_result.history]
    assert np.all(np.diff(torques) >= -1e-9)  # elitist GA: the best feasible torque never drops


def test_chunked_batches_match_a_single_batch(small_spec):
    rng = np.random.default_rng(3)
    rows = np.column_stack([rng.uniform(0.02, 0.04, 9), rng.uniform(0.008, 0.02, 9),
                            rng.integers(50, 400, 9), rng.uniform(0.5, 3.0, 9)])
    f_all, g_all = problem.batch_fitness(small_spec, rows)
    parts = [problem.batch_fitness(small_spec, c) for c in chunks(rows, 4)]
    np.testing.assert_array_equal(np.vstack([p[0] for p in parts]), f_all)
    np.testing.assert_array_equal(np.vstack([p[1] for p in parts]), g_all)
    assert [len(c) for c in chunks(rows, 4)] == [2, 2, 3, 2]


def test_unbuildable_design_is_infeasible_not_an_error(ref_spec):
    ev = problem.evaluate(ref_spec, 0.02, 0.0039, 500, 2.0)  # core inside the wiring bore, coil past r_i
    assert not ev.feasible and ev.torque_Nm == 0.0
    assert ev.constraints["r_ho < r_c"] > 0 and ev.constraints["r_c + l_a = r_i"] > 0
    thin = problem.evaluate(ref_spec, 0.02, 0.0045, 500, 2.0)  # buildable but too thin a core wall
    assert not thin.feasible and thin.constraints["r_ho < r_c"] > 0 and thin.torque_Nm > 0


def test_multi_objective_mode_returns_a_pareto_set(small_spec):
    res = optimize.optimize(small_spec.replace(**{"optimizer.mode": "multi"}), InProcess())
    assert len(res.pareto) >= 3
    pts = np.array([[-e.torque_Nm, e.geometry.mass_kg, e.time_constant_s] for e in res.pareto])
    for i, p in enumerate(pts):  # no member dominates another
        dominated = np.all(pts <= p, axis=1) & np.any(pts < p, axis=1)
        assert not dominated.any(), i


def test_written_config_reproduces_the_design_torque(tmp_path, small_spec, small_result):
    fit = report.fit_field(small_spec, small_result.best)
    act = report.actuator_config(small_spec, small_result.best, fit)
    path = tmp_path / "actuator.toml"
    path.write_text(report.config_text(act, small_spec))
    back = cfg.load(path)
    g = small_result.best.geometry
    assert back.clutch.faces == g.gaps and back.clutch.r_inner_m == pytest.approx(g.r_i)
    assert back.clutch.r_outer_m == pytest.approx(g.r_o) and back.clutch.gap_m == pytest.approx(g.fixed.gap_m)
    assert back.coil.current_limit_A == pytest.approx(small_result.best.current_A)
    assert "thermal" in back.extra and "design" in back.extra
    currents = np.linspace(0.3, 1.0, 5) * small_result.best.current_A
    design = report.torque_curve(small_spec, small_result.best, currents)
    simulated = static_torque(back, currents) - back.clutch.drag_torque_Nm
    np.testing.assert_allclose(simulated, design, rtol=0.05)
    assert fit.max_rel_error < 0.05


def test_spec_errors_name_the_field(ref_spec, tmp_path):
    text = spec_mod.dumps(ref_spec)
    back = spec_mod.from_dict(tomllib.loads(text), source=ref_spec.source)
    assert back == ref_spec and back.duty is None  # the TOML round trip loses nothing
    with_duty = ref_spec.replace(duty={"slip_speed_rpm": 3.0, "torque_fraction": 0.5})
    assert spec_mod.from_dict(tomllib.loads(spec_mod.dumps(with_duty)), source=with_duty.source) == with_duty
    assert with_duty.duty.slip_power_W(100.0) == pytest.approx(0.5 * 100.0 * 3.0 * 2 * np.pi / 60)
    for bad, field in (({"slip_speed_rpm": 3.0, "torque_fraction": 1.5}, "duty.torque_fraction"),
                       ({"slip_speed_rpm": -1.0, "torque_fraction": 0.5}, "duty.slip_speed_rpm"),
                       ({"slip_speed_rpm": 3.0}, "duty.torque_fraction"),
                       ({"slip_rpm": 3.0, "torque_fraction": 0.5}, "duty.slip_rpm")):
        with pytest.raises(InputError, match=field):
            ref_spec.replace(duty=bad)
    with pytest.raises(InputError, match="a spec section"):
        spec_mod.from_dict({**tomllib.loads(text), "dutty": {"slip_speed_rpm": 3.0}})
    with pytest.raises(InputError, match="geometry.gap_m"):
        ref_spec.replace(**{"geometry.gap_m": -1.0})
    with pytest.raises(InputError, match="optimizer.mode"):
        ref_spec.replace(**{"optimizer.mode": "best"})
    with pytest.raises(InputError, match="geometry.colour"):
        ref_spec.replace(**{"geometry.colour": 1.0})
    with pytest.raises(InputError, match="variables.r_i_max_m"):
        ref_spec.replace(**{"variables.r_i_max_m": 0.05})  # past r_o
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("[thermal]", "[thermal]\nemissivity_x = 2"))
    with pytest.raises(InputError, match="thermal.emissivity_x"):
        spec_mod.load(bad)


def test_sweep_parameter_syntax():
    assert sweep.parse_param("coil.resistance_ohm=3,4,5").values == (3, 4, 5)
    assert sweep.parse_param("clutch.gap_m=1e-4:3e-4:3").values == pytest.approx((1e-4, 2e-4, 3e-4))
    assert sweep.parse_param("coil.resistance_ohm~normal(4, 0.2)").dist == ("normal", 4.0, 0.2)
    for bad in ("resistance=3", "coil.resistance_ohm", "coil.r~gauss(1,2)", "coil.r~uniform(3,1)"):
        with pytest.raises(InputError, match="--param"):
            sweep.parse_param(bad)
    grid = sweep.plan([sweep.parse_param("a.b=1,2"), sweep.parse_param("c.d=x,y")])
    assert grid == [{"a.b": 1, "c.d": "x"}, {"a.b": 1, "c.d": "y"}, {"a.b": 2, "c.d": "x"}, {"a.b": 2, "c.d": "y"}]
    mc = sweep.plan([sweep.parse_param("a.b~uniform(0,1)")], samples=4, seed=2)
    assert mc == sweep.plan([sweep.parse_param("a.b~uniform(0,1)")], samples=4, seed=2) and len(mc) == 4
    with pytest.raises(InputError, match="--samples"):
        sweep.plan([sweep.parse_param("a.b~uniform(0,1)")])


def test_sweep_runs_an_experiment_over_config_values(tmp_path):
    plan = sweep.plan([sweep.parse_param("coil.resistance_ohm=3,4.5")])
    rows = sweep.run_sweep(sweep_helpers.NAME, "mra-150", plan, ["power_at_limit_W", "resistance_ohm"], tmp_path,
                           InProcess(), progress=False)
    limit = cfg.load("mra-150").coil.current_limit_A
    assert [r["resistance_ohm"] for r in rows] == [3.0, 4.5]
    assert rows[1]["power_at_limit_W"] == pytest.approx(4.5 * limit**2)
    assert (tmp_path / "sweep.csv").exists() and (tmp_path / "variant-001" / "variant.toml").exists()
    with pytest.raises(InputError, match="clutch.nope"):
        sweep.run_sweep(sweep_helpers.NAME, "mra-150", [{"clutch.nope": 1}], ["resistance_ohm"], tmp_path, InProcess())
    with pytest.raises(InputError, match="--metric"):
        sweep.run_sweep(sweep_helpers.NAME, "mra-150", plan[:1], ["no_such_metric"], tmp_path, InProcess(),
                        progress=False)


def test_cli_sweep(tmp_path):
    out = tmp_path / "sweep"
    r = CliRunner().invoke(_cli(), ["sweep", sweep_helpers.NAME, "--config", "mra-150", "--param",
                                    "coil.resistance_ohm~uniform(3,5)", "--samples", "3", "--seed", "5",
                                    "--metric", "resistance_ohm", "--out", str(out), "--scheduler", "in-process"])
    assert r.exit_code == 0, r.output
    data = json.loads((out / "sweep.json").read_text())
    values = [row["resistance_ohm"] for row in data["rows"]]
    assert len(values) == 3 and all(3 <= v <= 5 for v in values)
    assert data["summary"]["resistance_ohm"]["mean"] == pytest.approx(np.mean(values))
    assert (out / "sweep.png").exists()


def test_executor_choice():
    with executor_for(None, work_s=0.1) as ex:
        assert ex.name == "in-process"
    with pytest.raises(InputError, match="--scheduler"):
        with executor_for("udp://nowhere"):
            pass


def _cli():
    from mract.cli import app

    return app


def test_cli_design_writes_a_loadable_config(tmp_path, small_spec):
    spec_file = tmp_path / "small-spec.toml"
    spec_file.write_text(spec_mod.dumps(small_spec))
    out = tmp_path / "design"
    r = CliRunner().invoke(_cli(), ["design", str(spec_file), "--out", str(out), "--scheduler", "in-process",
                                    "--no-pareto", "--no-fea"])
    assert r.exit_code == 0, r.output
    act = cfg.load(out / "actuator.toml")
    metrics = json.loads((out / "metrics.json").read_text())
    assert act.clutch.r_inner_m == pytest.approx(metrics["r_i_mm"] / 1e3)
    assert metrics["constraints_satisfied"] is True
    for png in ("torque_vs_current", "temperatures_vs_current", "convergence", "pareto"):
        assert (out / f"{png}.png").stat().st_size > 1000
    assert "paper B" in (out / "report.md").read_text()
    # the written config drives the simulator unchanged
    r = CliRunner().invoke(_cli(), ["simulate", str(out / "actuator.toml"), "--duration", "0.05",
                                    "--current", str(act.coil.current_limit_A), "--out", str(tmp_path / "sim")])
    assert r.exit_code == 0, r.output
    sim = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    assert sim["max_current_A"] == pytest.approx(act.coil.current_limit_A, rel=0.02)


def test_cli_bad_input_is_one_line_exit_2(tmp_path):
    import subprocess
    import sys

    spec_file = tmp_path / "bad-spec.toml"
    spec_file.write_text(spec_mod.dumps(spec_mod.load("mra-150-spec")).replace("gap_m = 0.0001", "gap_m = -0.1"))
    proc = subprocess.run([sys.executable, "-m", "mract.cli", "design", str(spec_file), "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "geometry.gap_m" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "mract.cli", "sweep", "design-mra", "--param", "coil.x", "--metric",
                           "turns", "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "--param" in proc.stderr and proc.stderr.strip().count("\n") == 0


def test_fea_check_command(tmp_path, small_spec, small_result):
    spec_file = tmp_path / "small-spec.toml"
    spec_file.write_text(spec_mod.dumps(small_spec.replace(**{"fea.current_points": 3})))
    b = small_result.best
    r = CliRunner().invoke(_cli(), ["fea-check", str(spec_file), "--r-i-mm", f"{b.r_i_m * 1e3:.3f}",
                                    "--r-c-mm", f"{b.r_c_m * 1e3:.3f}", "--turns", str(b.turns),
                                    "--current", f"{b.current_A:.3f}", "--out", str(tmp_path / "fea")])
    assert r.exit_code == 0, r.output
    m = json.loads((tmp_path / "fea" / "metrics.json").read_text())
    assert m["fea_max_rel_error"] < 0.10
    assert (tmp_path / "fea" / "fea_check.png").exists()
