"""`mract identify arx|hysteresis` on generated logs; bad input -> one line, exit 2."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from mract.cli import app
from mract.errors import InputError
from mract.physics.hysteresis import bouc_wen_response, preisach_response

runner = CliRunner()
MRACT = Path(sys.executable).with_name("mract")


@pytest.fixture(scope="module")
def arx_csv(tmp_path_factory):
    """A 500 Hz log of y(t) = 1.5 y(t-1) - 0.7 y(t-2) + u(t-1) + 0.5 u(t-2) + e(t), sigma_e = 0.05."""
    rng = np.random.default_rng(11)
    n = 3000
    u = rng.standard_normal(n)
    e = 0.05 * rng.standard_normal(n)
    y = np.zeros(n)
    for t in range(2, n):
        y[t] = 1.5 * y[t - 1] - 0.7 * y[t - 2] + u[t - 1] + 0.5 * u[t - 2] + e[t]
    p = tmp_path_factory.mktemp("cli") / "log.csv"
    pd.DataFrame({"t": np.arange(n) / 500.0, "T_s": u, "T_meas": y}).to_csv(p, index=False)
    return p


def test_identify_arx_json_recovers_system(arx_csv):
    res = runner.invoke(app, ["identify", "arx", str(arx_csv), "--input", "T_s", "--output", "T_meas",
                              "--na", "2", "--nb", "2", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    # N = 3000, sigma_e = 0.05: standard errors are ~0.002-0.004 (see test_sysid_arx); 0.02 is > 4 of them
    assert np.allclose(out["a"], [-1.5, 0.7], atol=0.02) and np.allclose(out["b"], [1.0, 0.5], atol=0.02)
    assert out["nk"] == 1 and out["dt"] == pytest.approx(0.002)
    assert out["rmse_one_step"] == pytest.approx(0.05, rel=0.1)
    assert out["rmse_free_run"] > out["rmse_one_step"] and out["stable"]


def test_identify_arx_selects_order_and_prints_table(arx_csv):
    res = runner.invoke(app, ["identify", "arx", str(arx_csv), "--input", "T_s", "--output", "T_meas",
                              "--select", "bic", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert (out["na"], out["nb"]) == (2, 2) and out["selection"]["criterion"] == "bic"
    assert len(out["selection"]["candidates"]) == 16
    res = runner.invoke(app, ["identify", "arx", str(arx_csv), "--input", "T_s", "--output", "T_meas",
                              "--select", "validation"])
    assert res.exit_code == 0, res.output
    assert "RMSE free-run" in res.output and "a2" in res.output and "validation" in res.output


def test_identify_hysteresis_json(tmp_path):
    t = np.linspace(0, 4, 1500)
    x = 3.5 * np.exp(-t / 2.5) * np.sin(2 * np.pi * 1.5 * t)
    p = tmp_path / "loops.parquet"
    pd.DataFrame({"time_s": t, "i_A": x, "B_bw": 1.8 * bouc_wen_response(x, 0.3, 1.0, 2.0, 0.5, 1.5),
                  "B_pr": 0.7 * preisach_response(x, 3.0, 8, 0.5)}).to_parquet(p)
    res = runner.invoke(app, ["identify", "hysteresis", str(p), "--model", "bouc-wen", "--input", "i_A",
                              "--output", "B_bw", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert out["model"] == "bouc-wen" and out["rmse"] < 1e-3
    assert out["params"]["alpha"] == pytest.approx(0.3, rel=0.02)
    res = runner.invoke(app, ["identify", "hysteresis", str(p), "--model", "preisach", "--input", "i_A",
                              "--output", "B_pr", "--cells", "8", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert out["params"]["span"] == pytest.approx(3.0, rel=0.01) and out["rmse"] < 1e-3
    res = runner.invoke(app, ["identify", "hysteresis", str(p), "--model", "preisach", "--input", "i_A",
                              "--output", "B_pr", "--cells", "8"])
    assert res.exit_code == 0 and "span" in res.output and "RMSE" in res.output


def test_bad_column_raises_input_error_naming_option(arx_csv):
    res = runner.invoke(app, ["identify", "arx", str(arx_csv), "--input", "current", "--output", "T_meas"])
    assert isinstance(res.exception, InputError)
    assert res.exception.field == "--input" and "t, T_s, T_meas" in res.exception.allowed
    res = runner.invoke(app, ["identify", "arx", str(arx_csv), "--input", "T_s", "--output", "T_meas",
                              "--na", "2", "--select", "aic"])
    assert isinstance(res.exception, InputError) and res.exception.field == "--select"


def test_cli_error_is_one_line_and_exit_2(arx_csv):
    proc = subprocess.run([str(MRACT), "identify", "arx", str(arx_csv), "--input", "current", "--output", "T_meas"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --input: got 'current'")
    assert "T_s" in lines[0] and proc.stdout == ""


def test_resample_flag(arx_csv, tmp_path):
    df = pd.read_csv(arx_csv).sample(frac=1.0, random_state=0)  # rows shuffled
    p = tmp_path / "shuffled.csv"
    df.to_csv(p, index=False)
    args = ["identify", "arx", str(p), "--input", "T_s", "--output", "T_meas", "--na", "2", "--nb", "2", "--json"]
    res = runner.invoke(app, args)
    assert isinstance(res.exception, InputError) and res.exception.field.startswith("data.t[row")
    res = runner.invoke(app, args + ["--resample"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert out["resampled"] and np.allclose(out["a"], [-1.5, 0.7], atol=0.02)
