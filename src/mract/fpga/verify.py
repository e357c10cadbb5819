"""The `fpga` experiment's verification figures: the hang probe and the formal checks.

`python -m mract.fpga.verify` (also run by `make syn`) writes `hdl/syn/verify.json`:

* `hang_probe_commits`: COMMITs the board (`board_s3e`, under Icarus) took at chosen clock phases
  of an ADC-driven update (every clk from 2 before its start to 2 after its done, then BOARD_N at
  random phases), plus the `init` pulses at random phases (CORE_N) the board build's controller
  (`ctrl_unit`, FIXED_FORMATS = 1) took in its own loop, the cheap path; after each: ACK, STATS,
  every update's done within the bound and equal to the oracle, and SAMPLE -> OUTPUT at the end.
  `hangs`: how many of them hung (the probes stop at the first).
* `formal_properties_proved`: the names of the checks of `mract.fpga.formal` that passed, with
  `formal_properties_failed` for the others.

`sources_sha1` hashes everything the figures depend on (RTL, formal tops, the probes' testbenches and
what they import, the checks), so
a stale file is recognized and the experiment reruns it (minutes).
"""

from __future__ import annotations

import hashlib
import json
import sys
import tempfile
from pathlib import Path

from mract.fpga import formal, sim

VERIFY = sim.HDL / "syn" / "verify.json"
BOARD_N = 200           # random-phase COMMITs on the board after the sweep
CORE_N = 1000           # random-phase inits on ctrl_unit
BOARD_PARAMS = {"TICK_DIV": 700, "TICK_W": 10, "CLKS_PER_BIT": 4}


def sources_sha1() -> str:
    h = hashlib.sha1()
    tb = [sim.TB / f for f in ("board_s3e/tb_board_hang.py", "board_s3e/tb_board_s3e.py", "ctrl_unit/tb_ctrl_unit.py",
                               "common.py", "fxparams.py")]
    files = sorted(sim.RTL.glob("*.v")) + sorted(formal.FORMAL.glob("*.v")) + tb + sorted((sim.TB / "bfm").glob("*.py"))
    files += [Path(formal.__file__), Path(__file__)]
    for p in files:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def hang_probe(board_n: int = BOARD_N, core_n: int = CORE_N) -> dict:
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "hang.json"
        hangs = 0
        try:
            sim.run("board_s3e", sim.MODULES["board_s3e"], "board_s3e.tb_board_hang", parameters=BOARD_PARAMS,
                    env={"MRACT_HANG_N": str(board_n), "MRACT_HANG_OUT": str(out)})
        except sim.SimulationError:
            hangs += 1
        board = json.loads(out.read_text()) if out.is_file() else {"hang_probe_commits": 0, "hangs": 1}
        hangs = max(hangs, board["hangs"])
        try:
            sim.run("ctrl_unit", sim.MODULES["ctrl_unit"], "ctrl_unit.tb_ctrl_unit",
                    parameters={"FIXED_FORMATS": 1}, testcase="init_at_random_phases",
                    env={"MRACT_HANG_N": str(core_n)})
            core = core_n
        except sim.SimulationError:
            hangs, core = hangs + 1, 0
    return {"hang_probe_commits": board["hang_probe_commits"] + core, "hangs": hangs,
            "hang_probe": {"board_commits": board["hang_probe_commits"],
                           "board_phases_swept": board.get("phases_swept"), "core_inits": core,
                           "board_parameters": BOARD_PARAMS}}


def verify(path: Path = VERIFY) -> dict:
    results = formal.prove_all()
    out = hang_probe()
    out.update(formal_properties_proved=[n for n, r in results.items() if r.proved],
               formal_properties_failed=[n for n, r in results.items() if not r.proved],
               formal_seconds={n: round(r.seconds, 1) for n, r in results.items()},
               formal_what={n: formal.CHECKS[n].what for n in results},
               sources_sha1=sources_sha1())
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2, sort_keys=True) + "\n")
    return out


def current() -> dict:
    """verify.json when it matches the sources, else a fresh run (minutes)."""
    if VERIFY.is_file():
        rep = json.loads(VERIFY.read_text())
        if rep.get("sources_sha1") == sources_sha1():
            return rep
    return verify()


def main() -> int:
    out = verify()
    print(json.dumps({k: out[k] for k in ("hang_probe_commits", "hangs", "formal_properties_proved",
                                          "formal_properties_failed")}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
