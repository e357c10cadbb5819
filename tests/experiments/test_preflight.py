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
