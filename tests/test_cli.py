"""The CLI as a user runs it: real subprocesses, exit codes, one-line errors."""

import json
import subprocess
import sys

import pytest

MRACT = [sys.executable, "-m", "mract.cli"]


def run(*args, cwd=None):
    return subprocess.run([*MRACT, *args], capture_output=True, text=True, cwd=cwd, timeout=600)


@pytest.mark.parametrize("args,field", [
    (["simulate", "antagonistic-joint", "--duration", "-1"], "duration"),
    (["simulate", "no-such", "--duration", "1"], "config"),
    (["simulate", "antagonistic-joint", "--duration", "1", "--torque", "sine:amp=x"], "--torque.amp"),
    (["simulate", "antagonistic-joint", "--duration", "1", "--motor-rpm", "9000"], "motor_rpm"),
    (["experiment", "no-such-experiment"], "experiment"),
    (["reproduce", "--only", "nope", "--out", "x"], "--only"),
    (["reproduce", "--only", "torque-velocity", "--jobs", "0", "--out", "x"], "--jobs"),
    (["experiment", "torque-velocity", "--config", "mra-150-spec"], "design spec"),
    # a directory where a config file belongs (cwd is a fresh tmp dir)
    (["simulate", ".", "--duration", "1"], "not a directory"),
    # a log that cannot fit in memory is refused before anything is allocated
    (["simulate", "antagonistic-joint", "--duration", "1e9"], "fit in memory"),
    # experiment options: malformed, or given to an experiment that does not take them
    (["experiment", "bode", "--amplitudes", "2,x"], "--amplitudes"),
    (["experiment", "bode", "--amplitudes", "0,2"], "--amplitudes"),
    (["experiment", "safe-energy", "--runs", "3"], "--runs"),
    (["experiment", "torque-velocity", "--plants", "3"], "--plants"),
    (["experiment", "safe-energy", "--duration", "0"], "--duration"),
    (["experiment", "bode", "--duration", "1"], "--duration"),
])
def test_bad_input_is_one_line_exit_2(args, field, tmp_path):
    r = run(*args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and field in lines[0] and "Traceback" not in r.stderr


def test_bad_config_file_names_the_field(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text('name = "x"\n[coil]\nresistance_ohm = -3\n')
    r = run("simulate", str(cfg), "--duration", "0.1")
    assert r.returncode == 2
    assert r.stderr.strip() == "error: coil.resistance_ohm: got -3.0; allowed: > 0"


def test_simulate_writes_data_metrics_and_figure(tmp_path):
    out = tmp_path / "sim"
    r = run("simulate", "antagonistic-joint", "--duration", "0.5", "--current", "0.2;0", "--torque", "10",
            "--out", str(out))
    assert r.returncode == 0, r.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["rows"] == 500 and metrics["max_current_A"] == pytest.approx(0.2, rel=0.01)
    assert (out / "simulation.parquet").stat().st_size > 0 and (out / "simulation.png").stat().st_size > 0


def test_simulate_imposed_motion(tmp_path):
    out = tmp_path / "sim"
    r = run("simulate", "antagonistic-joint", "--duration", "1", "--current", "0.2", "--motion",
            "sine:amp=0.35,freq=0.32", "--out", str(out))
    assert r.returncode == 0, r.stderr
    import pandas as pd

    frame = pd.read_parquet(out / "simulation.parquet")
    assert frame["c0_t_c_Nm"].max() > 14 and frame["c0_t_c_Nm"].min() < -14


def test_reproduce_one_experiment_writes_report(tmp_path):
    r = run("reproduce", "--only", "torque-velocity", "--out", str(tmp_path / "rep"))
    assert r.returncode == 0, r.stderr
    report = (tmp_path / "rep" / "report.md").read_text()
    assert "torque-velocity" in report and "torque_velocity.png" in report
    metrics = json.loads((tmp_path / "rep" / "metrics.json").read_text())
    assert abs(metrics["torque-velocity"]["switch_velocity_deg_s"] - 6.0) < 0.3


def test_reproduce_two_at_a_time_gives_the_same_metrics(tmp_path):
    """--jobs 2: each experiment in its own worker process (spawned, with the compile lock), the
    metrics the same as one after the other in this process."""
    from mract.reproduce import reproduce_all

    names = "torque-velocity,model-validation"
    r = run("reproduce", "--only", names, "--jobs", "2", "--out", str(tmp_path / "rep"))
    assert r.returncode == 0, r.stderr
    assert "2 at a time" in r.stdout
    side_by_side = json.loads((tmp_path / "rep" / "metrics.json").read_text())
    reproduce_all(tmp_path / "one", names.split(","), jobs=1)
    assert side_by_side == json.loads((tmp_path / "one" / "metrics.json").read_text())


def test_typo_tables_and_directories_are_input_errors(tmp_path):
    """The InputError that main() prints as one line (exit 2, see above), raised in-process."""
    from typer.testing import CliRunner

    from mract.cli import app
    from mract.errors import InputError

    cfg = tmp_path / "typo.toml"
    cfg.write_text('name = "x"\n[clutchh]\nfaces = 4\n')
    for args, field in ((["simulate", str(cfg), "--duration", "0.1"], "clutchh"),
                        (["design", str(tmp_path), "--out", str(tmp_path / "o")], "spec"),
                        (["fea-check", str(tmp_path), "--out", str(tmp_path / "o")], "spec"),
                        (["identify", "arx", str(tmp_path), "--input", "u", "--output", "y"], "data")):
        r = CliRunner().invoke(app, args)
        assert isinstance(r.exception, InputError) and r.exception.field == field, (args, r.exception)


def _commands(group, path=()):
    import click

    for name, cmd in group.commands.items():
        if isinstance(cmd, click.Group):
            yield from _commands(cmd, (*path, name))
        else:
            yield (*path, name), cmd


def test_help_keeps_bracketed_words():
    """Help text is rich markup: a literal [thermal] must be escaped or rich swallows it."""
    import re

    import typer
    from typer.testing import CliRunner

    from mract.cli import app

    checked = 0
    for path, cmd in _commands(typer.main.get_command(app)):
        texts = [cmd.help or ""] + [getattr(p, "help", None) or "" for p in cmd.params]
        words = {w for t in texts for w in re.findall(r"\[([A-Za-z_][\w.\-]*)\]", t)}
        if not words:
            continue
        out = CliRunner().invoke(app, [*path, "--help"], terminal_width=200).output
        for w in words:
            assert f"[{w}]" in out, (path, w)
            checked += 1
    assert checked >= 2  # at least fea-check's [design] and simulate's [thermal]


def test_metric_tables_keep_bracketed_words():
    from mract.report import console

    with console.console.capture() as cap:
        console.print_metrics("design [x]", {"slip_duty": "spec [duty]", "rows": 3})
    out = cap.get()
    assert "spec [duty]" in out and "design [x]" in out


def test_experiment_duration_option_reaches_the_experiment(tmp_path):
    """--duration sets an experiment's duration_s (safe-energy's full 120 s on a device is
    `--device qemu:ELF --duration 120`); here 1 s with the paper-C chain in SIL."""
    out = tmp_path / "se"
    r = run("experiment", "safe-energy", "--duration", "1", "--controller", "c-fixed", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "metrics.json").read_text())["duration_s"] == 1.0
