"""Big runs (issue 21): memory and time estimated before a run starts; past the memory a one-line
error (exit 2 on the command line), past a minute an estimate line."""

import time

import pytest

from mract.errors import InputError
from mract.experiments import registry
from mract.experiments.registry import Estimate, preflight


@pytest.mark.parametrize("name, kw, field", [("velocity-bound", {"runs": 10**9}, "--runs"),
                                             ("robustness", {"plants": 10**8}, "--plants"),
                                             ("cobot-velocity-bound", {"runs": 10**12}, "--runs")])
def test_a_run_past_the_memory_is_refused_before_it_starts(tmp_path, name, kw, field):
    start = time.perf_counter()
    with pytest.raises(InputError) as err:
        registry.get(name).run(None, tmp_path, **kw)
    assert err.value.field == field and "fit in memory" in str(err.value)
    assert time.perf_counter() - start < 2.0  # refused up front, not after drawing the runs


def test_an_estimate_line_past_a_minute(capsys):
    assert not preflight("x", Estimate("--runs", 10, 1e3, 5.0))
    assert capsys.readouterr().out == ""
    assert preflight("x", Estimate("--runs", 5_000_000, 2**30, 7000.0))
    line = capsys.readouterr().out
    assert "x: estimated 1.94 h on one core" in line and "--runs = 5000000" in line
    est = registry.get("velocity-bound").estimate({"runs": 5_000_000, "seed": 1})
    assert est.work_s > 60.0 and est.n_bytes > 1e9


def test_counts_in_exponent_notation():
    from mract.cli import _count

    assert _count("--runs", "1e9") == 10**9 and _count("--plants", "200") == 200
    for bad in ("2.5", "0", "x", "inf"):
        with pytest.raises(InputError):
            _count("--runs", bad)


def test_long_durations_are_estimated_and_refused_past_the_memory(tmp_path):
    est = registry.get("step-100s").estimate({"duration_s": 100.0, "controllers": None, "controller_config": None,
                                              "device": None})
    assert est.work_s > 10.0 and est.field == "--duration"
    with pytest.raises(InputError) as err:  # 10 kHz logs of a year: refused before anything runs
        registry.get("safe-energy").run(None, tmp_path, duration_s=3.2e7)
    assert err.value.field == "--duration"


def test_robustness_prints_its_estimate(capsys):
    est = registry.get("robustness").estimate({"plants": 100_000, "seed": 7, "designed_config": None,
                                               "scheduler": None})
    assert preflight("robustness", est) and "--plants = 100000" in capsys.readouterr().out


def _kwargs(exp, quick: bool) -> dict:
    import inspect

    defaults = {k: p.default for k, p in inspect.signature(exp.run.__wrapped__).parameters.items()
                if p.default is not inspect.Parameter.empty}
    return {**defaults, **(exp.quick_kwargs if quick else {})}


def _mract_experiments() -> dict:
    """The registry without the probes other test modules register (tests/design's sweep probe, ...):
    those are test scaffolding, and which of them are loaded depends on the order the suite runs in."""
    return {name: exp for name, exp in registry.load_all().items()
            if getattr(exp.run, "__wrapped__", exp.run).__module__.startswith("mract.")}


def test_every_experiment_estimates_its_memory_and_time():
    """Every registered experiment has an estimate (its own cost model or a measured cost), for its full
    and its quick run; a probe experiment without one is what this test catches."""
    import math

    reg = _mract_experiments()
    assert len(reg) >= 18
    for name, exp in reg.items():
        for quick in (False, True):
            est = registry.estimate_of(exp, _kwargs(exp, quick))
            assert isinstance(est, Estimate), name
            assert math.isfinite(est.n_bytes) and est.n_bytes > 0 and math.isfinite(est.work_s) and est.work_s > 0, name
    for name, cost in registry.MEASURED_COSTS.items():  # measured costs belong to fixed-size experiments
        assert name in reg and reg[name].estimate is None and cost.measured_on and cost.quick_s <= cost.full_s, name
    probe = registry.Experiment("probe-no-estimate", lambda c, o: {}, "none", "-", "probe")
    assert registry.estimate_of(probe, {}) is None


def test_every_experiment_refuses_a_run_past_the_memory(monkeypatch, tmp_path, capsys):
    """With (pretend) 1 MiB of memory left, every experiment on the command line stops before it starts:
    one line on stderr naming the field, exit 2, nothing written."""
    import sys

    from mract import cli, errors

    monkeypatch.setattr(errors, "available_memory_bytes", lambda: 2**20)
    monkeypatch.setattr(errors, "ALWAYS_FITS_BYTES", 0)
    for name in sorted(_mract_experiments()):
        out = tmp_path / name
        monkeypatch.setattr(sys, "argv", ["mract", "experiment", name, "--out", str(out)])
        start = time.perf_counter()
        with pytest.raises(SystemExit) as exc:
            cli.main()
        err = capsys.readouterr().err
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert exc.value.code == 2 and len(lines) == 1 and "fit in memory" in lines[0], (name, err)
        assert not out.exists() and time.perf_counter() - start < 2.0, name


def test_a_long_run_without_its_own_bar_gets_one_over_the_estimate(monkeypatch, tmp_path, capsys):
    """Past a minute: the estimate line, then a progress bar (the time-based one, which gives way to the
    experiment's own `console.progress` bar)."""
    from mract.report import console as con

    shown = []
    real = con.timed_progress

    def spy(desc, est_s):
        shown.append((desc, est_s))
        return real(desc, est_s)

    monkeypatch.setattr(con, "timed_progress", spy)
    monkeypatch.setitem(registry.MEASURED_COSTS, "probe-long", registry.MeasuredCost(90.0, 90.0, 1e6, "probe"))

    @registry.register("probe-long", default_config="none", paper="-", summary="probe", config_kind="none")
    def probe(config, out):
        with con.progress("own") as bar:
            bar(1, 1)
        return {"ok": 1}

    try:
        assert registry.REGISTRY["probe-long"].run(None, tmp_path) == {"ok": 1}
    finally:
        registry.REGISTRY.pop("probe-long")
    assert "probe-long: estimated 1.5 min on one core" in capsys.readouterr().out
    assert shown == [("probe-long", 90.0)] and con._TIMED == []
