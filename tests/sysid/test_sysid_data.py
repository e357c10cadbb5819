"""Loading logged data: validation errors name column and row; resample=True repairs what it can."""

import numpy as np
import pandas as pd
import pytest

from mract.errors import InputError
from mract.sysid.data import load_logged


def _write(tmp_path, df, name="log.csv"):
    p = tmp_path / name
    if name.endswith(".csv"):
        df.to_csv(p, index=False)
    else:
        df.to_parquet(p, index=False)
    return p


def _frame(n=50, dt=0.002, tname="t"):
    t = np.arange(n) * dt
    return pd.DataFrame({tname: t, "u": np.sin(t * 30), "y": 2 * t + 1})


@pytest.mark.parametrize("name", ["log.csv", "log.parquet"])
def test_loads_csv_and_parquet(tmp_path, name):
    p = _write(tmp_path, _frame(), name)
    d = load_logged(p)
    assert d.dt == pytest.approx(0.002) and len(d) == 50 and set(d.columns) == {"u", "y"}
    assert np.allclose(d["y"], 2 * d.t + 1) and not d.resampled


def test_time_column_names(tmp_path):
    p = _write(tmp_path, _frame(tname="time_s"))
    assert load_logged(p).time_column == "time_s"
    df = _frame().rename(columns={"t": "clock"})
    p = _write(tmp_path, df, "c.csv")
    with pytest.raises(InputError) as exc:
        load_logged(p)
    assert exc.value.field == "--time" and "clock" in exc.value.allowed
    assert load_logged(p, time="clock").time_column == "clock"
    with pytest.raises(InputError) as exc:
        load_logged(p, time="tt")
    assert exc.value.value == "tt" and "clock, u, y" in exc.value.allowed


def test_missing_column_names_the_option(tmp_path):
    p = _write(tmp_path, _frame())
    with pytest.raises(InputError) as exc:
        load_logged(p, columns={"--input": "current", "--output": "y"})
    e = exc.value
    assert e.field == "--input" and e.value == "current" and "t, u, y" in e.allowed


def test_nan_reports_column_and_row(tmp_path):
    df = _frame()
    df.loc[7, "u"] = np.nan
    p = _write(tmp_path, df)
    with pytest.raises(InputError) as exc:
        load_logged(p)
    assert exc.value.field == "data.u[row 7]" and "resample" in exc.value.allowed
    # not asked for -> not checked
    assert len(load_logged(p, columns=["y"])) == 50


def test_text_cell_reports_row(tmp_path):
    p = tmp_path / "x.csv"
    p.write_text("t,u\n0,1\n0.1,oops\n0.2,3\n")
    with pytest.raises(InputError) as exc:
        load_logged(p)
    assert exc.value.field == "data.u[row 1]" and exc.value.value == "oops"


def test_unsorted_gap_nonuniform_duplicate(tmp_path):
    df = _frame()
    df.loc[[10, 11], "t"] = df.loc[[11, 10], "t"].to_numpy()
    with pytest.raises(InputError, match="increasing") as exc:
        load_logged(_write(tmp_path, df, "a.csv"))
    assert exc.value.field == "data.t[row 11]"

    df = _frame().drop(index=[20, 21]).reset_index(drop=True)
    with pytest.raises(InputError, match="gap") as exc:
        load_logged(_write(tmp_path, df, "b.csv"))
    assert exc.value.field == "data.t[row 20]"

    df = _frame()
    df.loc[30:, "t"] += 0.0005
    with pytest.raises(InputError, match="non-uniform") as exc:
        load_logged(_write(tmp_path, df, "c.csv"))
    assert exc.value.field == "data.t[row 30]"

    df = _frame()
    df.loc[5, "t"] = df.loc[4, "t"]
    for resample in (False, True):
        with pytest.raises(InputError):
            load_logged(_write(tmp_path, df, "d.csv"), resample=resample)


def test_resample_sorts_fills_and_regrids(tmp_path):
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.001, 0.003, 400))
    y = 3 * t - 1  # linear -> interpolation is exact
    u = np.cos(t)
    df = pd.DataFrame({"t": t, "u": u, "y": y})
    df.loc[17, "y"] = np.nan
    df.loc[3, "t"] = np.nan
    df = df.sample(frac=1.0, random_state=1)  # shuffled rows
    p = _write(tmp_path, df)
    with pytest.raises(InputError):
        load_logged(p)
    d = load_logged(p, resample=True)
    assert d.resampled
    steps = np.diff(d.t)
    assert np.allclose(steps, steps[0])
    assert d.dt == pytest.approx(np.median(np.diff(np.delete(t, 3))))  # row 3 had no time: dropped
    assert np.allclose(d["y"], 3 * d.t - 1)
    assert np.all(np.isfinite(d["u"])) and d.t[0] >= t[0] - 1e-12 and d.t[-1] <= t[-1] + 1e-12


def test_file_errors(tmp_path):
    with pytest.raises(InputError, match="csv or .parquet"):
        load_logged(tmp_path / "log.txt")
    with pytest.raises(InputError, match="existing"):
        load_logged(tmp_path / "missing.csv")
    p = tmp_path / "one.csv"
    p.write_text("t,u\n0,1\n")
    with pytest.raises(InputError, match="2 data rows"):
        load_logged(p)
