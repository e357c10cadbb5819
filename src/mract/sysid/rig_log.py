"""Recorded sensor logs: the rig path of `mract tune --log FILE`.

The bench identification (`mract.sysid.bench.identify_bench`) is a fixed program of open-loop runs
(a rest record, the current staircase, the current steps for the lags and the creep, the coil on its
rail, the current loop's step). A rig runs that program and records, per run ("segment", numbered
from 0 in program order) and per control tick, the columns

    segment     int, the run's index in the program
    t_s         s, time since the run's start (0, dt, 2 dt, ...; one control rate for the whole file)
    i0_cmd_A    A, the current commanded to clutch 0 (the program's, replayed as checked)
    i1_cmd_A    A, to clutch 1 (0 on a one-clutch bench)
    q_enc_rad   rad, the output encoder
    hall0_V     V, Hall sensor of clutch 0 (as its ADC reads it; all 0: no Hall sensor)
    hall1_V     V, of clutch 1
    torque_meas_Nm  N m, the torque sensor
    i0_meas_A   A, the current monitor of clutch 0
    i1_meas_A   A, of clutch 1

in a CSV or Parquet file (`RIG_LOG_COLUMNS`, the order is free). `ReplayBench` serves the file's
segments to the identification in order and refuses a segment whose length or commanded currents
are not the program's (a log recorded for another program, or edited). `RecordingBench` wraps any
bench and writes what it recorded in this format (`mract tune CONFIG --record FILE`), so the virtual
bench produces a log a rig log can be checked against. The amplifier's ratings (supply voltage,
rated current) are datasheet values and come from the actuator config, not from the log.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mract.errors import InputError
from mract.sysid.bench import RIG_CHANNELS, SensorLog

RIG_LOG_COLUMNS = ("segment", "t_s", "i0_cmd_A", "i1_cmd_A") + tuple(RIG_CHANNELS)
COMMAND_TOL_A = 1e-6  # a recorded command may differ from the program's by float formatting only


def _commands(currents, t: np.ndarray) -> np.ndarray:
    if callable(currents):
        return np.asarray(currents(t), float).reshape(t.size, 2)
    return np.c_[np.full(t.size, float(currents)), np.zeros(t.size)]


class RecordingBench:
    """A bench that keeps every `SensorLog` it returns; `save(path)` writes them as a rig log."""

    def __init__(self, bench):
        self._bench = bench
        self.dt = bench.dt
        self.supply_voltage_V = bench.supply_voltage_V
        self.current_limit_A = bench.current_limit_A
        self.has_hall = bench.has_hall
        self.logs: list[SensorLog] = []

    def run(self, duration_s: float, currents, seed: int | None = None) -> SensorLog:
        log = self._bench.run(duration_s, currents, seed=seed)
        self.logs.append(log)
        return log

    def save(self, path: str | Path) -> Path:
        import pandas as pd

        frames = []
        for k, log in enumerate(self.logs):
            cols = {"segment": np.full(log.t_s.size, k), "t_s": log.t_s, "i0_cmd_A": log.i_cmd_A[:, 0],
                    "i1_cmd_A": log.i_cmd_A[:, 1]}
            cols.update({name: log.meas[:, j] for j, name in enumerate(RIG_CHANNELS)})
            frames.append(pd.DataFrame(cols))
        frame = pd.concat(frames, ignore_index=True)
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix == ".parquet":
            frame.to_parquet(path, index=False)
        else:
            frame.to_csv(path, index=False, float_format="%.17g")
        return path


def read_rig_log(path: str | Path):
    """The file's columns as a DataFrame, validated (InputError naming the column or the file)."""
    import pandas as pd

    p = Path(path)
    if not p.is_file():
        raise InputError("--log", str(path), "an existing CSV or Parquet sensor log (docs/control.md, 'Rig logs')")
    try:
        frame = pd.read_parquet(p) if p.suffix == ".parquet" else pd.read_csv(p)
    except Exception as exc:  # noqa: BLE001 - any reader failure is the file's problem, said in one line
        raise InputError("--log", str(path), f"a readable CSV or Parquet file ({type(exc).__name__})") from None
    missing = [c for c in RIG_LOG_COLUMNS if c not in frame.columns]
    if missing:
        raise InputError("--log columns", ", ".join(missing), "the columns " + ", ".join(RIG_LOG_COLUMNS))
    values = frame[list(RIG_LOG_COLUMNS)].to_numpy(float)
    if not np.all(np.isfinite(values)):
        raise InputError("--log", str(path), "finite numbers in every column")
    return frame


class ReplayBench:
    """A recorded rig log as a Bench: `run` returns the next segment (see the module docstring)."""

    def __init__(self, path: str | Path, supply_voltage_V: float, current_limit_A: float):
        frame = read_rig_log(path)
        self.path = str(path)
        seg = frame["segment"].to_numpy()
        if np.any(np.diff(seg) < 0) or seg[0] != 0:
            raise InputError("--log segment", int(seg[0]), "segments numbered 0, 1, 2, ... in file order")
        self._segments = []
        dts = []
        for k in range(int(seg[-1]) + 1):
            rows = frame[seg == k]
            if rows.empty:
                raise InputError("--log segment", k, "every segment from 0 to the last present")
            t = rows["t_s"].to_numpy(float)
            if t.size > 1:
                dts.append(np.diff(t))
            meas = rows[list(RIG_CHANNELS)].to_numpy(float)
            i_cmd = rows[["i0_cmd_A", "i1_cmd_A"]].to_numpy(float)
            self._segments.append((t, i_cmd, meas))
        steps = np.concatenate(dts) if dts else np.array([])
        if steps.size == 0 or not (np.all(steps > 0) and np.ptp(steps) <= 1e-6 * np.mean(steps)):
            raise InputError("--log t_s", self.path, "uniform time steps within each segment (one control rate)")
        dt = float(np.mean(steps))
        rate = round(1.0 / dt)  # a whole control rate (1 kHz) is taken exactly, as the controller runs it
        self.dt = 1.0 / rate if rate > 0 and abs(1.0 / dt - rate) <= 1e-6 * rate else dt
        self.supply_voltage_V = float(supply_voltage_V)
        self.current_limit_A = float(current_limit_A)
        hall = np.concatenate([m[:, RIG_CHANNELS.index("hall0_V")] for _, _, m in self._segments])
        self.has_hall = bool(np.any(hall != 0.0))
        self._next = 0

    @property
    def segments_left(self) -> int:
        return len(self._segments) - self._next

    def run(self, duration_s: float, currents, seed: int | None = None) -> SensorLog:
        k = self._next
        if k >= len(self._segments):
            raise InputError("--log", self.path, f"at least {k + 1} segments (the identification program's runs)")
        t, i_cmd, meas = self._segments[k]
        n = max(1, int(round(duration_s / self.dt)))
        if t.size != n:
            raise InputError(f"--log segment {k}", f"{t.size} samples",
                             f"{n} samples: the program's run {k} lasts {duration_s:g} s at {self.dt:g} s")
        want = _commands(currents, t)
        err = float(np.max(np.abs(want - i_cmd)))
        if not err <= COMMAND_TOL_A or not math.isfinite(err):
            raise InputError(f"--log segment {k}", f"commands off by {err:.3g} A",
                             "the identification program's commanded currents (recorded for this program)")
        self._next += 1
        return SensorLog(t.copy(), i_cmd.copy(), meas.copy(), self.dt)
