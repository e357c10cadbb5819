"""`mract identify ... --split/--validate/--save`, `mract predict`, tolerant logs, --dt/--fs, residual warnings."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from mract.cli import app
from mract.errors import InputError
from mract.sysid.data import load_logged

runner = CliRunner()
DATA = Path(__file__).resolve().parents[2] / "data" / "mr-damper-labcontrol"
KEYS = {"nrmse_fit", "nrmse_validation", "fit_percent_validation", "dt", "warnings", "units"}


def _json(args):
    res = runner.invoke(app, args + ["--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.output)


def test_device_on_real_data_validate_save_predict(tmp_path):
    model = tmp_path / "lugre.json"
    out = _json(["identify", "device", str(DATA / "A-1.csv"), "--model", "lugre", "--x", "x", "--output", "F",
                 "--validate", str(DATA / "A-2.csv"), "--save", str(model)])
    assert KEYS <= out.keys() and out["units"]["x"]["si_factor"] == 1e-3 and out["dt"] == pytest.approx(0.01)
    assert out["nrmse_validation"] < 0.2 and out["validation"].endswith("A-2.csv")
    assert any("not white" in w for w in out["warnings"])
    pred = tmp_path / "pred.csv"
    summary = _json(["predict", str(model), str(DATA / "A-2.csv"), "--out", str(pred)])
    assert summary["nrmse"] == pytest.approx(out["nrmse_validation"], rel=1e-9)
    frame = pd.read_csv(pred)
    assert list(frame.columns) == ["t", "F_pred", "F"] and len(frame) == 1501


def test_split_is_held_out(tmp_path):
    out = _json(["identify", "device", str(DATA / "B-1.csv"), "--model", "dahl", "--x", "x", "--output", "F",
                 "--split", "0.6"])
    assert out["n_fit"] == 901 and out["n_validation"] == 600 and "last 40%" in out["validation"]
    res = runner.invoke(app, ["identify", "device", str(DATA / "B-1.csv"), "--x", "x", "--output", "F",
                              "--split", "1.5"])
    assert isinstance(res.exception, InputError) and res.exception.field == "--split"


@pytest.fixture(scope="module")
def coloured_csv(tmp_path_factory):
    from coloured_noise import arx32_ma1

    u, y = arx32_ma1(4000)
    p = tmp_path_factory.mktemp("ma1") / "ma1.csv"
    pd.DataFrame({"t": np.arange(u.size) * 0.001, "u": u, "y": y}).to_csv(p, index=False)
    return p


def test_arx_cli_warns_for_ols_and_armax_is_white(coloured_csv, tmp_path):
    base = ["identify", "arx", str(coloured_csv), "--input", "u", "--output", "y", "--na", "3", "--nb", "2"]
    ols = _json(base + ["--residuals", str(tmp_path / "res.png")])
    assert any("not white" in w for w in ols["warnings"]) and (tmp_path / "res.png").stat().st_size > 0
    assert KEYS <= ols.keys()
    res = runner.invoke(app, base)
    assert "warning: residuals are not white" in res.output
    armax = _json(base + ["--method", "armax", "--save", str(tmp_path / "arx.json")])
    assert not any("not white" in w for w in armax["warnings"]) and armax["residuals"]["white"]
    assert np.allclose(armax["a"], [-1.5, 0.7, -0.1], atol=0.03)
    summary = _json(["predict", str(tmp_path / "arx.json"), str(coloured_csv), "--out", str(tmp_path / "p.csv")])
    assert summary["kind"] == "arx" and summary["nrmse"] < 0.6
    # ARMAX's one-step error is its innovation (the equation error through 1/C), smaller than OLS's
    # equation error on coloured noise; the innovations' RMSE is the one the residual test looks at
    assert armax["rmse_one_step"] < ols["rmse_one_step"]


def test_iv_and_armax_without_orders_search_with_their_own_fits(coloured_csv):
    for method in ("iv", "armax"):
        out = _json(["identify", "arx", str(coloured_csv), "--input", "u", "--output", "y", "--method", method])
        assert out["method"] == method and out["selection"]["fitted_with"] == method
        assert out["selection"]["searched_with"] == method and out["na"] >= 1


def test_arx_two_inputs_with_offset(tmp_path):
    rng = np.random.default_rng(2)
    n = 2000
    v, u = rng.standard_normal(n), rng.standard_normal(n)
    y = np.zeros(n)
    for t in range(1, n):
        y[t] = 0.5 * y[t - 1] + 0.7 * v[t - 1] + 0.2 * u[t - 1] + 3.0
    p = tmp_path / "two.csv"
    pd.DataFrame({"t": np.arange(n) * 0.01, "v": v, "u": u, "y": y}).to_csv(p, index=False)
    out = _json(["identify", "arx", str(p), "--input", "v,u", "--output", "y", "--na", "1", "--nb", "1", "--offset"])
    assert np.allclose(out["b"], [[0.7], [0.2]], atol=1e-6) and out["offset"] == pytest.approx(3.0, abs=1e-6)
    assert out["nrmse_validation"] < 1e-6
    res = runner.invoke(app, ["identify", "arx", str(p), "--input", "v,u", "--output", "y"])
    assert isinstance(res.exception, InputError) and res.exception.field == "--na"  # the orders are missing


def test_tolerant_csv_blank_rows_bom_units(tmp_path):
    p = tmp_path / "log.csv"
    p.write_bytes("\ufefft [ms],i (A),F [N]\n0,1,2\n1,2,3\n2,3,4\n\n,,\n".encode("utf-8"))
    d = load_logged(p)
    assert set(d.columns) == {"i", "F"} and d.units == {"i": "A", "F": "N"} and d.dt == pytest.approx(1e-3)
    assert len(d) == 3


def test_rounded_time_column_needs_dt(tmp_path):
    fs = 6667.0  # a 0.15 ms step written to 0.1 ms
    t = np.round(np.arange(400) / fs, 4)
    p = tmp_path / "r.csv"
    pd.DataFrame({"t": t, "u": np.sin(t * 50)}).to_csv(p, index=False)
    with pytest.raises(InputError) as exc:
        load_logged(p)
    assert "steps measured 0.0001..0.0002 s" in exc.value.allowed and "--dt or --fs" in exc.value.allowed
    d = load_logged(p, fs=fs)
    assert d.dt == pytest.approx(1 / fs) and len(d) == 400
    resampled = load_logged(p, resample=True)
    assert resampled.dt == pytest.approx(1 / fs, rel=1e-3)  # the mean step, not the 0.1 ms median
    with pytest.raises(InputError) as exc:
        load_logged(p, dt=0.001)
    assert exc.value.field.startswith("data.t[row") and "wrong --dt/--fs" in exc.value.allowed
    with pytest.raises(InputError):
        load_logged(p, dt=0.001, fs=10.0)


def test_no_time_column_names_the_problem(tmp_path):
    p = tmp_path / "nt.csv"
    pd.DataFrame({"u": [1.0, 2.0, 3.0], "y": [0.0, 1.0, 0.0]}).to_csv(p, index=False)
    with pytest.raises(InputError) as exc:
        load_logged(p)
    assert exc.value.value == "no time column" and "u, y" in exc.value.allowed and "--dt/--fs" in exc.value.allowed
    d = load_logged(p, dt=0.5)
    assert np.allclose(d.t, [0.0, 0.5, 1.0])


def test_predict_errors(tmp_path):
    res = runner.invoke(app, ["predict", str(tmp_path / "none.json"), str(DATA / "A-1.csv"), "--out", "p.csv"])
    assert isinstance(res.exception, InputError) and res.exception.field == "model"
    bad = tmp_path / "bad.json"
    bad.write_text("{\"kind\": \"x\"}")
    res = runner.invoke(app, ["predict", str(bad), str(DATA / "A-1.csv"), "--out", "p.csv"])
    assert isinstance(res.exception, InputError) and res.exception.field == "model"


def test_hysteresis_save_and_predict(tmp_path):
    i = 2.0 * np.sin(np.linspace(0, 6 * np.pi, 900))
    from mract.physics.hysteresis import bouc_wen_response

    b = 0.5 * bouc_wen_response(i, 0.3, 1.0, 2.0, 0.5, 1.0)
    p = tmp_path / "h.csv"
    pd.DataFrame({"t": np.arange(i.size) * 1e-3, "i": i, "B": b}).to_csv(p, index=False)
    out = _json(["identify", "hysteresis", str(p), "--input", "i", "--output", "B", "--save", str(tmp_path / "h.json")])
    assert out["nrmse_validation"] < 0.01 and KEYS <= out.keys()
    s = _json(["predict", str(tmp_path / "h.json"), str(p), "--out", str(tmp_path / "hp.csv")])
    assert s["kind"] == "hysteresis" and s["nrmse"] < 0.01


@pytest.mark.parametrize("args,field", [
    (["identify", "device", "{A1}", "--model", "magic", "--x", "x", "--output", "F"], "--model"),
    (["identify", "device", "{A1}", "--output", "F"], "--x"),
    (["identify", "device", "{A1}", "--x", "x", "--output", "F", "--save", "m.txt"], "--save"),
    (["identify", "device", "{A1}", "--x", "x", "--output", "F", "--residuals", "r.jpg"], "--residuals"),
    (["identify", "device", "{A1}", "--x", "x", "--output", "F", "--fs", "-5"], "--fs"),
    (["identify", "arx", "{A1}", "--input", "x,x", "--output", "F"], "--input"),
    (["identify", "arx", "{A1}", "--input", "x", "--output", "F", "--na", "2", "--method", "lsq"], "--method"),
    (["identify", "actuator", "{A1}", "--base", "mra-150", "--out", "a.json"], "--out"),
    (["identify", "actuator", "{A1}", "--base", "mra-150", "--out", "a.toml"], "x"),
])
def test_bad_options_name_the_field(args, field, tmp_path):
    args = [a.replace("{A1}", str(DATA / "A-1.csv")).replace("m.txt", str(tmp_path / "m.txt")) for a in args]
    res = runner.invoke(app, args)
    assert isinstance(res.exception, InputError), res.output
    assert res.exception.field == field or (field == "x" and res.exception.field.startswith("--"))


def test_unknown_unit_and_wrong_step_for_predict(tmp_path):
    p = tmp_path / "u.csv"
    pd.DataFrame({"t": np.arange(100) * 0.01, "x [furlong]": np.sin(np.arange(100) / 5.0),
                  "F": np.cos(np.arange(100) / 5.0)}).to_csv(p, index=False)
    res = runner.invoke(app, ["identify", "device", str(p), "--x", "x", "--output", "F"])
    assert isinstance(res.exception, InputError) and res.exception.field == "--x unit"
    model = tmp_path / "m.json"
    _json(["identify", "device", str(DATA / "A-1.csv"), "--model", "bingham", "--x", "x", "--output", "F",
           "--save", str(model)])
    q = tmp_path / "fast.csv"
    d = pd.read_csv(DATA / "A-2.csv")
    d["t [s]"] = d["t [s]"] / 2
    d.to_csv(q, index=False)
    res = runner.invoke(app, ["predict", str(model), str(q), "--out", str(tmp_path / "p.csv")])
    assert isinstance(res.exception, InputError) and res.exception.field == "data"
    res = runner.invoke(app, ["predict", str(model), str(DATA / "A-2.csv"), "--out", str(tmp_path / "p.txt")])
    assert isinstance(res.exception, InputError) and res.exception.field == "--out"
