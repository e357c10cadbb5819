"""Logged input-output data for identification: CSV or Parquet with named columns, validated once.

The time column is ``t`` or ``time_s`` unless named. Identification needs uniformly sampled data, so
NaNs, unsorted or repeated times, gaps and non-uniform steps are rejected with an ``InputError``
naming the column and row (row = 0-based data row, header excluded). With ``resample=True`` the
rows are instead sorted by time, repeated times are still rejected (two samples for one instant is
ambiguous), rows without a time are dropped, and each column is linearly interpolated from its
finite samples onto the uniform grid ``t0 + k dt`` with ``dt`` = median time step, over the span
where every column has data.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from mract.errors import InputError

TIME_NAMES = ("t", "time_s")
SUFFIXES = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}


@dataclass(frozen=True)
class LoggedData:
    """Uniformly sampled columns: ``t`` (s), ``columns`` name -> array, step ``dt`` (s)."""

    t: np.ndarray
    columns: dict = field(default_factory=dict)
    dt: float = 0.0
    time_column: str = "t"
    source: str = ""
    resampled: bool = False

    def __getitem__(self, name: str) -> np.ndarray:
        return self.column(name)

    def column(self, name: str, field_name: str = "data.column") -> np.ndarray:
        if name not in self.columns:
            raise InputError(field_name, name, "one of the columns " + ", ".join(self.columns))
        return self.columns[name]

    def __len__(self) -> int:
        return int(self.t.size)


def read_table(path: str | Path) -> pd.DataFrame:
    """Read a CSV or Parquet file into a DataFrame; a missing file or other suffix is an InputError."""
    p = Path(path)
    kind = SUFFIXES.get(p.suffix.lower())
    if kind is None:
        raise InputError("data", str(path), "a .csv or .parquet file")
    if not p.is_file():
        raise InputError("data", str(path), "an existing .csv or .parquet file")
    try:
        df = pd.read_csv(p) if kind == "csv" else pd.read_parquet(p)
    except Exception as exc:  # parser errors, corrupt parquet: one line naming the file
        raise InputError("data", str(path), f"a readable {kind} file ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
    df.columns = [str(c).strip() for c in df.columns]
    if df.shape[0] < 2:
        raise InputError("data", str(path), "at least 2 data rows")
    return df


def _numeric(df: pd.DataFrame, col: str) -> np.ndarray:
    s = pd.to_numeric(df[col], errors="coerce")
    bad = s.isna() & df[col].notna()
    if bad.any():
        row = int(np.flatnonzero(bad.to_numpy())[0])
        raise InputError(f"data.{col}[row {row}]", df[col].iloc[row], "a number")
    a = s.to_numpy(dtype=float)
    inf = ~np.isfinite(a) & ~np.isnan(a)
    if inf.any():
        row = int(np.flatnonzero(inf)[0])
        raise InputError(f"data.{col}[row {row}]", a[row], "a finite number")
    return a


def _columns_arg(columns, available: list[str], time_col: str) -> dict[str, str]:
    """Normalize ``columns`` to {column: field name used in errors}."""
    if columns is None:
        return {c: "data.column" for c in available if c != time_col}
    if isinstance(columns, Mapping):
        pairs = {str(col): str(fld) for fld, col in columns.items()}
    else:
        pairs = {str(col): "data.column" for col in columns}
    for col, fld in pairs.items():
        if col not in available:
            raise InputError(fld, col, "one of the columns " + ", ".join(available))
    return pairs


def load_logged(path: str | Path, columns: Mapping[str, str] | Sequence[str] | None = None,
                time: str | None = None, resample: bool = False, rtol: float = 1e-3,
                time_field: str = "--time") -> LoggedData:
    """Load and validate logged data.

    ``columns``: the columns to load, either a list of names or a mapping ``{field: column}`` whose
    keys name the option in errors (``{"--input": "i_A"}`` -> ``--input: got 'i_A'; allowed: one of
    the columns ...``); default all columns. ``time``: the time column (default ``t``, else
    ``time_s``). A step counts as non-uniform when it differs from the median step by more than
    ``rtol`` times the median; a step over 1.5 medians is reported as a gap.
    """
    df = read_table(path)
    available = list(df.columns)
    if time is None:
        time_col = next((c for c in TIME_NAMES if c in available), None)
        if time_col is None:
            raise InputError(time_field, None, "a time column named t or time_s, or name one; columns: "
                             + ", ".join(available))
    else:
        if time not in available:
            raise InputError(time_field, time, "one of the columns " + ", ".join(available))
        time_col = time
    pairs = _columns_arg(columns, available, time_col)
    if time_col in pairs:
        raise InputError(pairs[time_col], time_col, "a data column other than the time column " + time_col)
    t = _numeric(df, time_col)
    data = {col: _numeric(df, col) for col in pairs}
    src = str(path)
    if resample:
        return _resampled(t, data, time_col, src)
    for name, a in [(time_col, t), *data.items()]:
        nan = np.isnan(a)
        if nan.any():
            row = int(np.flatnonzero(nan)[0])
            raise InputError(f"data.{name}[row {row}]", "NaN",
                             "finite numbers (or resample=True / --resample to interpolate)")
    dts = np.diff(t)
    if np.any(dts < 0):
        row = int(np.flatnonzero(dts < 0)[0]) + 1
        raise InputError(f"data.{time_col}[row {row}]", float(t[row]),
                         f"increasing times (previous row {float(t[row - 1])!r}; or --resample to sort)")
    if np.any(dts == 0):
        row = int(np.flatnonzero(dts == 0)[0]) + 1
        raise InputError(f"data.{time_col}[row {row}]", float(t[row]), "increasing times, no repeats")
    dt = float(np.median(dts))
    dev = np.abs(dts - dt) > rtol * dt
    if dev.any():
        row = int(np.flatnonzero(dev)[0]) + 1
        what = "gap" if dts[row - 1] > 1.5 * dt else "non-uniform step"
        raise InputError(f"data.{time_col}[row {row}]", float(t[row]),
                         f"uniform steps of {dt:.6g} s (this {what} is {float(dts[row - 1]):.6g} s; "
                         "or --resample to interpolate)")
    return LoggedData(t=t, columns=data, dt=dt, time_column=time_col, source=src, resampled=False)


def _resampled(t: np.ndarray, data: dict[str, np.ndarray], time_col: str, src: str) -> LoggedData:
    keep = ~np.isnan(t)
    if keep.sum() < 2:
        raise InputError(f"data.{time_col}", "all NaN", "at least 2 finite times")
    order = np.argsort(t[keep], kind="stable")
    t = t[keep][order]
    data = {k: v[keep][order] for k, v in data.items()}
    dts = np.diff(t)
    if np.any(dts == 0):
        i = int(np.flatnonzero(dts == 0)[0]) + 1
        raise InputError(f"data.{time_col}", float(t[i]), "distinct times (a repeated time stamp is ambiguous, "
                         "even with --resample)")
    dt = float(np.median(dts))
    lo, hi = float(t[0]), float(t[-1])
    for k, v in data.items():
        fin = np.isfinite(v)
        if fin.sum() < 2:
            raise InputError(f"data.{k}", "NaN", "at least 2 finite values to interpolate")
        lo = max(lo, float(t[fin][0]))
        hi = min(hi, float(t[fin][-1]))
    n = int(np.floor((hi - lo) / dt + 1e-9)) + 1
    if n < 2:
        raise InputError("data", src, "an overlap of at least 2 samples where every column has data")
    grid = lo + dt * np.arange(n)
    out = {}
    for k, v in data.items():
        fin = np.isfinite(v)
        out[k] = np.interp(grid, t[fin], v[fin])
    return LoggedData(t=grid, columns=out, dt=dt, time_column=time_col, source=src, resampled=True)
