"""Synthesis of the controller RTL: yosys for the Spartan-3E (XC3S500E) and an open timing proxy.

`make syn` (= `python -m mract.fpga.synth`) regenerates `hdl/syn/report.json`:

* `synth_xilinx -family xc3se -nowidelut` of `ctrl_unit` (parameter registers + core, fraction
  counts fixed at synthesis time: the board build, the top-level figures), of `ctrl_unit` with
  the fraction counts as registers, and of `fx_core` alone (every field an input);
  LUTs are the LUT1..LUT4 rows summed plus the LUTs the distributed-RAM cells occupy (yosys's
  own LC estimate assumes 6-input LUTs; the Spartan-3E has 4-input ones), flip-flops every FD*
  cell, MULT18X18* and RAMB16* counted;
* yosys `synth_ice40` + nextpnr-ice40 (iCE40HX8K, CT256) place and route of `ctrl_unit` (the
  board build, range checks included): no open place-and-route exists for the Spartan-3E, so the achieved Fmax on the iCE40 (a slower
  4-LUT fabric, multipliers in logic) is reported as a proxy, `fmax_mhz_ice40`;
* `board_s3e`: the whole board top (SPI drivers, UART, protocol, core): `luts_board`, `ffs_board`,
  `bram_board` and `board_percent` of the XC3S500E (target <= 40 % of each);
* `latency_cycles`: clk edges per control update, measured by the core's cocotb test on the
  dasa-hall block's orders (na = nb = 2) and the worst case (na = nb = 4, from the formula the test
  asserts on every vector).

`sources_sha1` hashes the RTL, so a stale report is recognized (`fpga` experiment).
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from mract.fpga.sim import HDL, MODULES, rtl

SYN = HDL / "syn"
REPORT = SYN / "report.json"
XC3S500E = {"luts": 9312, "ffs": 9312, "mult18x18": 20, "bram": 20}
TOP = "ctrl_unit"
# issue 19: ctrl_unit <= 1,100 LUTs, the whole board <= 40 % of the XC3S500E (LUTs, FFs, block RAM)
TARGETS = {"latency_cycles": 32, "luts": 1100, "mult18x18": 4, "board_percent": 40.0}


SYNTHESIZED = ("ctrl_unit", "board_s3e")


def sources_sha1() -> str:
    """Hash of the RTL files the report was made from (every file of the synthesized designs)."""
    h = hashlib.sha1()
    for p in sorted({f for top in SYNTHESIZED for f in rtl(*MODULES[top])}):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def _run(cmd: list[str], cwd: Path, log: Path) -> None:
    with open(log, "w") as f:
        proc = subprocess.run(cmd, cwd=cwd, stdout=f, stderr=subprocess.STDOUT)
    if proc.returncode != 0:
        raise RuntimeError(f"{cmd[0]} failed ({proc.returncode}), see {log}:\n"
                           + "\n".join(log.read_text(errors="replace").splitlines()[-20:]))


def _chparam(top: str, params: dict) -> str:
    return f"chparam {' '.join(f'-set {k} {v}' for k, v in params.items())} {top}; " if params else ""


def xilinx_stats(top: str, work: Path, params: dict | None = None, tag: str = "") -> dict:
    """Resource counts of `top` after synth_xilinx -family xc3se -nowidelut (LUT1..LUT4 only: with
    wide-LUT muxes yosys feeds every MUXF5 tree leaf through a LUT1, which inflates the count)."""
    files = " ".join(str(p) for p in rtl(*MODULES[top]))
    name = top + tag
    stat = work / f"{name}_xc3se_stat.txt"
    # flattened, so that constant fraction counts propagate into every shifter
    script = (f"read_verilog {files}; {_chparam(top, params or {})}"
              f"synth_xilinx -family xc3se -nowidelut -flatten -top {top}; tee -q -o {stat} stat")
    _run(["yosys", "-q", "-p", script], work, work / f"{name}_xc3se.log")
    cells = _cells(stat.read_text())
    luts = {k: v for k, v in cells.items() if k in ("LUT1", "LUT2", "LUT3", "LUT4")}
    lutram = sum(n * cells.get(k, 0) for k, n in LUTRAM_LUTS.items())
    return {
        "luts": sum(luts.values()) + lutram,
        "luts_by_size": luts,
        "lutram_luts": lutram,
        "ffs": sum(v for k, v in cells.items() if k.startswith("FD")),
        "mult18x18": sum(v for k, v in cells.items() if k.startswith("MULT18X18")),
        "bram": sum(v for k, v in cells.items() if k.startswith("RAMB16")),
        "cells": cells,
    }


def _cells(stat_text: str) -> dict:
    """Cell counts from yosys's text `stat` of a flattened design (0.23's `stat -json` is not valid JSON)."""
    cells, inside = {}, False
    for line in stat_text.splitlines():
        if "Number of cells:" in line:
            inside = True
            continue
        if inside:
            parts = line.split()
            if len(parts) == 2 and parts[1].isdigit():
                cells[parts[0]] = cells.get(parts[0], 0) + int(parts[1])
            elif parts:
                break
    if not cells:
        raise RuntimeError("no cell counts in yosys stat output")
    return cells


# distributed RAM occupies LUTs too: the LUTs each Spartan-3E LUT-RAM primitive takes (UG331)
LUTRAM_LUTS = {"RAM16X1S": 1, "RAM16X1D": 2, "RAM32X1S": 2, "RAM64X1S": 4}

ICE40_PARAMS: dict = {}   # the board build as it is (it fits the HX8K with room to spare)


def ice40_fmax(top: str, work: Path, freq_mhz: float = 50.0, seed: int = 1) -> dict:
    """Achieved Fmax (MHz) of `top` placed and routed on an iCE40HX8K by nextpnr."""
    files = " ".join(str(p) for p in rtl(*MODULES[top]))
    js, rep = work / f"{top}_ice40.json", work / f"{top}_nextpnr.json"
    _run(["yosys", "-q", "-p", f"read_verilog {files}; {_chparam(top, ICE40_PARAMS)}synth_ice40 -top {top} -json {js}"],
         work, work / f"{top}_ice40_yosys.log")
    _run(["nextpnr-ice40", "--hx8k", "--package", "ct256", "--json", str(js), "--freq", str(freq_mhz),
          "--seed", str(seed), "--timing-allow-fail", "--report", str(rep)], work, work / f"{top}_nextpnr.log")
    r = json.loads(rep.read_text())
    clk = r["fmax"]
    name = next(iter(clk))
    util = {k: v for k, v in r.get("utilization", {}).items() if v.get("used", 0)}
    return {"fmax_mhz": float(clk[name]["achieved"]), "clock": name, "device": "iCE40HX8K-CT256",
            "seed": seed, "parameters": ICE40_PARAMS, "utilization": util}


def measured_latency() -> dict:
    """Latency in clk edges per update, from the core's cocotb run on the golden vectors."""
    from mract.fpga import sim

    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "latency.json"
        sim.run("fx_core", MODULES["fx_core"], "fx_core.tb_fx_core", testcase="golden_vectors",
                env={"MRACT_HDL_LATENCY_JSON": str(out)})
        return json.loads(out.read_text())


def synthesize(report: Path = REPORT) -> dict:
    for tool in ("yosys", "nextpnr-ice40"):
        if shutil.which(tool) is None:
            raise RuntimeError(f"{tool} not found (scripts/install-system-deps.sh installs it)")
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        unit = xilinx_stats(TOP, work)
        runtime = xilinx_stats(TOP, work, {"FIXED_FORMATS": 0}, tag="_runtime_formats")
        core = xilinx_stats("fx_core", work)
        board = xilinx_stats("board_s3e", work)
        ice = ice40_fmax(TOP, work)
    lat = measured_latency()
    worst = max(lat.values())
    out = {
        "top": TOP,
        "device": "XC3S500E (Spartan-3E Starter Kit), yosys synth_xilinx -family xc3se",
        "latency_cycles": lat["na2_nb2"],
        "latency_cycles_by_order": lat,
        "latency_cycles_worst": worst,
        "luts": unit["luts"], "ffs": unit["ffs"], "mult18x18": unit["mult18x18"], "bram": unit["bram"],
        "fmax_mhz_ice40": round(ice["fmax_mhz"], 2),
        "xc3s500e_capacity": XC3S500E,
        "luts_percent": round(100.0 * unit["luts"] / XC3S500E["luts"], 2),
        # the whole board top (SPI drivers, UART, protocol with replies and SAMPLE, power-on reset, core)
        "luts_board": board["luts"], "ffs_board": board["ffs"], "bram_board": board["bram"],
        "mult18x18_board": board["mult18x18"],
        "board_percent": {k: round(100.0 * board[k] / XC3S500E[k], 2) for k in ("luts", "ffs", "bram", "mult18x18")},
        "targets": {"latency_cycles_max": 32, "luts_max": TARGETS["luts"], "mult18x18_max": 4,
                    "board_percent_max": TARGETS["board_percent"]},
        "meets": {"latency_cycles": worst <= 32, "luts": unit["luts"] <= TARGETS["luts"],
                  "mult18x18": unit["mult18x18"] <= 4,
                  "board_percent": all(100.0 * board[k] / XC3S500E[k] <= TARGETS["board_percent"]
                                       for k in ("luts", "ffs", "bram", "mult18x18"))},
        "designs": {TOP: unit, TOP + " FIXED_FORMATS=0": runtime, "fx_core (formats as inputs)": core,
                    "board_s3e (whole board top)": board},
        "ice40": ice,
        "sources_sha1": sources_sha1(),
    }
    report.parent.mkdir(parents=True, exist_ok=True)
    report.write_text(json.dumps(out, indent=2, sort_keys=True) + "\n")
    return out


def main() -> int:
    out = synthesize()
    keys = ("latency_cycles", "luts", "ffs", "mult18x18", "bram", "fmax_mhz_ice40", "luts_board", "ffs_board",
            "bram_board", "board_percent")
    print(json.dumps({k: out[k] for k in keys}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
