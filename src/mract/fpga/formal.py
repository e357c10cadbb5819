"""Formal checks of the RTL (`make test` runs them through tests/hdl/test_formal.py).

Two kinds, both on yosys:

* **Equivalence with the spec** (`sat -prove`, yosys's built-in SAT solver): `fx_sat` and both
  `fx_rshr` variants (the logarithmic shifter of the formats-as-inputs core, the four-stage one of
  the board build) against docs/fixed-point.md's sat and rshr, written as plain arithmetic in
  `hdl/formal/chk_*.v`, for every operand, shift and mode.
* **Properties of sequential logic** (`yosys-smtbmc` with z3 from PyPI, `z3-solver`): the
  assertions under `ifdef FORMAL` in `fx_core.v` (on the board build, FIXED = 1, through
  `hdl/formal/fv_core.v`) and `proto_rx.v`:
  - `core_widths`: no value goes past its declared width (the adder never wraps in a clk that
    loads its result, u <= 65536, i_cmd takes y whole), for every reachable state: k-induction
    (k = 4, an operation's phases) on the bounds the program keeps in acc and on what the
    pipeline registers hold (fx_core.v), the multiplier abstracted to any
    product within |A| 2^17 (a plain BMC bit-blasts it in every clk: 12 clks took z3 40 s), plus
    BMC from reset;
  - `core_start_done`: a start is followed by a done within 13 + 91 clks from every reachable
    state: k-induction (the ranking function in fx_core.v) plus BMC from reset;
  - `core_init_keeps_done`: the same with an init while it waits (13 clks more): init never
    loses a done;
  - `rx_returns_to_idle`: proto_rx is idle after the next FLAG byte from any state (all registers
    free at the start, no reset).

Each check has mutants (MUTANTS: a text change of one RTL line, or a define) that break its
property; `check(name, mutant=...)` runs the check on the mutated RTL, which must then fail.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from mract.fpga import sim

FORMAL = sim.HDL / "formal"
INDUCTION_K = 3         # core_start_done, core_init_keeps_done (base case: 5 clks from reset)
RX_DEPTH = 3


@dataclass(frozen=True)
class Check:
    name: str
    kind: str                        # "sat" | "bmc" | "induction"
    files: tuple[str, ...]           # hdl/rtl module names, hdl/formal file stems
    top: str
    params: dict = field(default_factory=dict)
    defines: tuple[str, ...] = ()
    depth: int = 0
    base: int = 5                    # induction: the base case's BMC depth from reset
    what: str = ""


def _sat(name, top, rtl, params, what):
    return Check(name, "sat", (top, *rtl), top, params, what=what)


CHECKS = {c.name: c for c in [
    _sat("fx_sat_s56_to_s18", "chk_fx_sat", ("fx_sat",), {"IW": 56, "OW": 18}, "sat18 of a 56-bit value"),
    _sat("fx_sat_s56_to_s32", "chk_fx_sat", ("fx_sat",), {"IW": 56, "OW": 32}, "sat32 of a 56-bit value"),
    _sat("fx_sat_s56_to_s40", "chk_fx_sat", ("fx_sat",), {"IW": 56, "OW": 40}, "sat40 of a 56-bit value"),
    _sat("fx_sat_s38_to_s18", "chk_fx_sat", ("fx_sat",), {"IW": 38, "OW": 18}, "the board build's sat18"),
    _sat("fx_sat_s38_to_s32", "chk_fx_sat", ("fx_sat",), {"IW": 38, "OW": 32}, "the board build's sat32"),
    _sat("fx_sat_s19_to_s18", "chk_fx_sat", ("fx_sat",), {"IW": 19, "OW": 18}, "the dy / e subtractor's sat18"),
    _sat("fx_rshr_log_shifter", "chk_fx_rshr", ("fx_rshr",), {"W": 56, "LEFT": 1, "BIG": 0},
         "rshr, floor and no-borrow modes, every s in -16..46, 56 bits (formats as inputs)"),
    _sat("fx_rshr_four_stage", "chk_fx_rshr", ("fx_rshr",), {"W": 36, "LEFT": 0, "BIG": 10},
         "the board build's four-stage shifter (1, 2, 4, 10), every mode, 36 bits"),
    Check("core_widths", "induction", ("fv_core", "fx_core", "fx_rshr", "fx_sat"), "fv_core",
          defines=("FORMAL_WIDTHS",), depth=4, base=3, what="no value past its declared width in fx_core"),
    Check("core_start_done", "induction", ("fv_core", "fx_core", "fx_rshr", "fx_sat"), "fv_core",
          defines=("FORMAL_DONE",), depth=INDUCTION_K,
          what="start -> done within 13 + 91 clks (a fill, the longest update) from every reachable state"),
    Check("core_init_keeps_done", "induction", ("fv_core", "fx_core", "fx_rshr", "fx_sat"), "fv_core",
          defines=("FORMAL_DONE", "FORMAL_INIT"), depth=INDUCTION_K,
          what="init never loses a done (start -> done within 13 + 91 + 13 clks with an init meanwhile)"),
    Check("rx_returns_to_idle", "bmc", ("proto_rx", "crc16"), "proto_rx", defines=("FORMAL_RX",),
          depth=RX_DEPTH, what="proto_rx idle after the next FLAG byte, from any state"),
]}

# mutants: (file, text, replacement) or ("define", NAME); each breaks its check's property
MUTANTS = {
    "fx_sat_s56_to_s18": {"wraps": ("fx_sat", "assign y = fits ? x[OW-1:0] :", "assign y = 1'b1 ? x[OW-1:0] :")},
    "fx_sat_s38_to_s32": {"wraps": ("fx_sat", "assign y = fits ? x[OW-1:0] :", "assign y = 1'b1 ? x[OW-1:0] :")},
    "fx_rshr_log_shifter": {"no_sticky": ("fx_rshr", "!(negb & x[W-1] & !sticky)", "!(negb & x[W-1])")},
    "fx_rshr_four_stage": {"no_sticky": ("fx_rshr", "!(negb & x[W-1] & !sticky)", "!(negb & x[W-1])")},
    "core_widths": {"datapath_36_bits": ("fx_core", "localparam integer W = FIXED != 0 ? 38 : 56;",
                                         "localparam integer W = FIXED != 0 ? 36 : 56;")},
    "core_start_done": {"start_in_fill_lost": ("fx_core", "if (br == BR_FILL) pend <= pend | start;",
                                               "if (br == BR_FILL) pend <= pend;")},
    "core_init_keeps_done": {"init_aborts_update": ("define", "MRACT_MUTANT_INIT_ABORTS"),
                             "init_drops_pended_start": ("fx_core", "pend    <= !rst && (start || pend);",
                                                         "pend    <= !rst && start;")},
    "rx_returns_to_idle": {"flag_keeps_drop": ("proto_rx", "                n <= 7'd0; esc <= 1'b0; drop <= 1'b0;",
                                               "                n <= 7'd0; esc <= 1'b0; drop <= drop;")},
}


class FormalError(RuntimeError):
    """A tool is missing or did not run."""


@dataclass
class Result:
    name: str
    proved: bool
    seconds: float
    log: str


def _path(stem: str) -> Path:
    p = sim.RTL / f"{stem}.v"
    return p if p.is_file() else FORMAL / f"{stem}.v"


def _env():
    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    return env


def _tool(name, env):
    exe = shutil.which(name, path=env["PATH"])
    if exe is None:
        raise FormalError(f"{name} not found (yosys: scripts/install-system-deps.sh; z3: pip install z3-solver)")
    return exe


def check(name: str, mutant: str | None = None) -> Result:
    """Run one check (optionally on a mutant of the RTL); proved=False when the check fails."""
    c = CHECKS[name]
    env = _env()
    yosys = _tool("yosys", env)
    defines = list(c.defines)
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix=f"mract-formal-{name}-") as tmp:
        tmp = Path(tmp)
        files = []
        for stem in c.files:
            src = _path(stem).read_text()
            dst = tmp / f"{stem}.v"
            if mutant is not None:
                mut = MUTANTS[name][mutant]
                if mut[0] == stem:
                    if src.count(mut[1]) != 1:
                        raise FormalError(f"mutant {name}/{mutant}: the line to change is not in {stem}.v once")
                    src = src.replace(mut[1], mut[2])
            dst.write_text(src)
            files.append(dst)
        if mutant is not None and MUTANTS[name][mutant][0] == "define":
            defines.append(MUTANTS[name][mutant][1])
        dflags = " ".join(f"-D{d}" for d in defines)
        fl = " ".join(str(f) for f in files)
        chparam = " ".join(f"-set {k} {v}" for k, v in c.params.items())
        if c.kind == "sat":
            script = (f"read_verilog {dflags} {fl}\n" + (f"chparam {chparam} {c.top}\n" if chparam else "")
                      + f"prep -top {c.top}\nflatten\nsat -prove ok 1 -verify\n")
            proc = subprocess.run([yosys, "-q", "-p", script.replace("\n", "; ")], capture_output=True,
                                  text=True, env=env, cwd=tmp)
            return Result(name, proc.returncode == 0, time.monotonic() - t0, proc.stdout + proc.stderr)
        smtbmc = _tool("yosys-smtbmc", env)
        _tool("z3", env)
        smt2 = tmp / "model.smt2"
        script = (f"read_verilog -formal -DFORMAL {dflags} {fl}\n" + (f"chparam {chparam} {c.top}\n" if chparam else "")
                  + f"prep -top {c.top}\nflatten\nmemory_map\nopt -fast\nasync2sync\ndffunmap\nopt_clean\n"
                  f"write_smt2 -wires {smt2}\n")
        proc = subprocess.run([yosys, "-q", "-p", script.replace("\n", "; ")], capture_output=True, text=True,
                              env=env, cwd=tmp)
        if proc.returncode != 0:
            raise FormalError(f"{name}: yosys failed:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
        runs = [["-t", str(c.depth)]] if c.kind == "bmc" else [["-t", str(c.base)], ["-i", "-t", str(c.depth)]]
        log, ok = "", True
        for args in runs:
            p = subprocess.run([smtbmc, "-s", "z3", *args, str(smt2)], capture_output=True, text=True, env=env,
                               cwd=tmp)
            lines = [ln for ln in p.stdout.replace("\r", "\n").splitlines() if ln.startswith("##")]
            log += "\n".join(lines) + "\n"
            ok = ok and p.returncode == 0 and any("Status: PASSED" in ln for ln in lines)
            if not ok:
                break
        return Result(name, ok, time.monotonic() - t0, log)


def prove_all() -> dict[str, Result]:
    """Every check on the RTL as it is."""
    return {name: check(name) for name in CHECKS}
