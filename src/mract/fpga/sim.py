"""Build and run the Verilog of `hdl/rtl/` under cocotb 2.1 with Icarus Verilog.

One entry point, `run`, used by the pytest suites in `tests/hdl/` and by the `fpga-tracking`
experiment: it compiles the named RTL files (cached per top level and parameter set under
`build/hdl/`), runs the cocotb test module from `hdl/tb/` and raises if any cocotb test failed.
Icarus needs a timescale for cocotb's timers: 1 ns / 1 ps, fine enough for the SPI timing checks.
Verilator is used for lint only (`lint`): Debian's 5.006 is older than the 5.036 cocotb 2.1 needs.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
HDL = ROOT / "hdl"
RTL = HDL / "rtl"
TB = HDL / "tb"
BUILD = ROOT / "build" / "hdl"
TIMESCALE = ("1ns", "1ps")


# every RTL module and the files it needs (itself first); the lint test walks this table
MODULES = {
    "strobe": ["strobe"],
    "spi_master": ["spi_master"],
    "amp_ltc6912": ["amp_ltc6912", "spi_master"],
    "dac_ltc2624": ["dac_ltc2624", "spi_master"],
    "adc_ltc1407a": ["adc_ltc1407a", "spi_master"],
    "uart_tx": ["uart_tx"],
    "uart_rx": ["uart_rx"],
    "fx_rshr": ["fx_rshr"],
    "fx_sat": ["fx_sat"],
    "fx_core": ["fx_core", "fx_rshr", "fx_sat"],
    "fx_regs": ["fx_regs", "fx_check"],
    "fx_check": ["fx_check"],
    "crc16": ["crc16"],
    "proto_tx": ["proto_tx", "crc16"],
    "proto_rx": ["proto_rx", "crc16"],
    "board_s3e": ["board_s3e", "strobe", "amp_ltc6912", "adc_ltc1407a", "dac_ltc2624", "spi_master", "uart_rx",
                  "proto_rx", "crc16", "ctrl_unit", "fx_regs", "fx_check", "fx_core",
                  "fx_rshr", "fx_sat", "reply_tx", "proto_tx", "uart_tx"],
    "reply_tx": ["reply_tx", "proto_tx", "crc16", "uart_tx"],
    "ctrl_unit": ["ctrl_unit", "fx_regs", "fx_check", "fx_core", "fx_rshr", "fx_sat"],
}


class SimulationError(RuntimeError):
    """A cocotb test failed or the simulator could not run."""


def rtl(*names: str) -> list[Path]:
    """Paths of RTL files by module name (`hdl/rtl/<name>.v`)."""
    return [RTL / f"{n}.v" for n in names]


def build_key(toplevel: str, sources: list[str], parameters: dict, defines: dict) -> str:
    """The build's cache key: the top level, parameters, defines and the CONTENTS of every source
    file (a file edited back and forth, copied or touched maps to the build of what it holds)."""
    h = hashlib.sha1(json.dumps([toplevel, sorted(sources), parameters, defines], sort_keys=True).encode())
    for path in rtl(*sorted(sources)):
        h.update(path.name.encode() + b"\0" + hashlib.sha1(path.read_bytes()).digest())
    return h.hexdigest()[:12]


def run(toplevel: str, sources: list[str], test_module: str, *, parameters: dict | None = None,
        env: dict | None = None, testcase: str | list | None = None, seed: int = 1,
        defines: dict | None = None) -> Path:
    """Compile `sources` (module names) with `toplevel` on top, run cocotb module `test_module`
    (importable from `hdl/tb/`), return the results XML; SimulationError if a test failed.
    `defines`: Verilog macros (the mutants of the negative controls, e.g. MRACT_MUTANT_INIT_ABORTS)."""
    from cocotb_tools.check_results import get_results
    from cocotb_tools.runner import get_runner

    parameters = dict(parameters or {})
    defines = dict(defines or {})
    key = build_key(toplevel, sources, parameters, defines)
    build_dir = BUILD / f"{toplevel}-{key}"
    for p in (str(TB), str(ROOT / "src")):
        if p not in sys.path:
            sys.path.insert(0, p)
    runner = get_runner("icarus")
    runner.build(sources=rtl(*sources), hdl_toplevel=toplevel, parameters=parameters, defines=defines,
                 build_dir=build_dir,
                 timescale=TIMESCALE, build_args=["-Wall", "-Wno-timescale"], log_file=build_dir / "build.log")
    cases = "+".join([testcase] if isinstance(testcase, str) else testcase) if testcase else "all"
    test_dir = build_dir / f"run-{test_module.rsplit('.', 1)[-1]}-{cases}"
    try:
        results = runner.test(test_module=test_module, hdl_toplevel=toplevel, build_dir=build_dir,
                              test_dir=test_dir, testcase=testcase, seed=seed, extra_env=dict(env or {}),
                              timescale=TIMESCALE, log_file=test_dir / "sim.log")
    except SystemExit as exc:  # the runner exits when a test fails under pytest
        raise SimulationError(f"{test_module}: cocotb failed ({exc.code}); log: {test_dir / 'sim.log'}\n"
                              + _tail(test_dir / "sim.log")) from None
    n_tests, n_failed = get_results(results)
    if n_failed or n_tests == 0:
        raise SimulationError(f"{test_module}: {n_failed} of {n_tests} cocotb tests failed; log: "
                              f"{test_dir / 'sim.log'}\n" + _tail(test_dir / "sim.log"))
    return results


def _tail(path: Path, n: int = 40) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return ""


def lint(sources: list[str], toplevel: str) -> str:
    """Verilator `--lint-only -Wall` on the RTL files; returns its output (empty when clean)."""
    exe = shutil.which("verilator")
    if exe is None:
        raise SimulationError("verilator not found (scripts/install-system-deps.sh installs it)")
    cmd = [exe, "--lint-only", "-Wall", "--top-module", toplevel, *map(str, rtl(*sources))]
    proc = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ})
    out = (proc.stdout + proc.stderr).strip()
    if proc.returncode != 0 and not out:
        out = f"verilator exited {proc.returncode}"
    return out
