"""Synthesis of the controller RTL: yosys for the Spartan-3E (XC3S500E) and an open timing proxy.

`make syn` (= `python -m mract.fpga.synth`) regenerates `hdl/syn/report.json`:

* `synth_xilinx -family xc3se -nowidelut` of `ctrl_unit` (parameter registers + core, fraction
  counts fixed at synthesis time: the board build, the top-level figures), of `ctrl_unit` with
  the fraction counts as registers, and of `fx_core` alone (every field an input);
  LUTs are the LUT1..LUT4 rows summed plus the LUTs the distributed-RAM cells occupy (yosys's
  own LC estimate assumes 6-input LUTs; the Spartan-3E has 4-input ones), flip-flops every FD*
  cell, MULT18X18* and RAMB16* counted;
* timing, per clock domain (`DOMAINS`; the board has one, `clk50`, CLK_50MHZ, which clocks
  everything, pins and core): yosys `synth_ice40` + nextpnr-ice40 place and route of the whole
  board top `board_s3e` on an iCE40HX8K (CT256; no open place-and-route exists for the Spartan-3E,
  and the iCE40 is a slower 4-LUT fabric whose multiplier is built in logic), the achieved Fmax
  per domain in `timing` (`fmax_mhz_ice40`, `target_mhz`) and the lowest of them as the top-level
  `fmax_mhz_ice40`; and a logic-depth estimate of the board's longest register-to-register path
  on the XC3S500E (-4) from DS312 delays at 0.6 ns per net (`mract.fpga.xc3s_sta`) on the
  `synth_xilinx` netlist, `xc3s500e_path_ns_est` per domain;
* `board_s3e`: the whole board top (SPI drivers, UART, protocol, core): `luts_board`, `ffs_board`,
  `bram_board` and `board_percent` of the XC3S500E (target <= 40 % of each);
* `latency_cycles`: clk edges per control update, measured by the core's cocotb test (the
  formats-as-inputs build, FIXED = 0, which runs every order; its II has a WRITE phase, 1 clk
  more than the board build's) on the dasa-hall block's orders (na = nb = 2) and the worst case
  (na = nb = 4, from the formula the test asserts on every vector); `latency_us`: the worst case plus the board's clk that registers the
  DAC code after `done`, at 50 MHz: from the sample entering the core to its output being ready
  for the DAC.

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

from mract.fpga import xc3s_sta
from mract.fpga.sim import HDL, MODULES, rtl

SYN = HDL / "syn"
REPORT = SYN / "report.json"
XC3S500E = {"luts": 9312, "ffs": 9312, "mult18x18": 20, "bram": 20}
TOP = "ctrl_unit"
# issue 19: ctrl_unit <= 1,100 LUTs, the whole board <= 40 % of the XC3S500E (LUTs, FFs, block RAM)
TARGETS = {"latency_us": 2.0, "luts": 1100, "mult18x18": 4, "board_percent": 40.0}
# clock domains of the board: name -> the top-level clock port and its frequency
DOMAINS = {"clk50": {"port": "CLK_50MHZ", "target_mhz": 50.0,
                     "clocks": "everything: SPI drivers, UART, protocol, sequencer and the core"}}
BOARD_MHZ = DOMAINS["clk50"]["target_mhz"]
DAC_CLKS = 1          # board_s3e registers the DAC code in the clk after the core's done


SYNTHESIZED = ("ctrl_unit", "board_s3e")


def sources_sha1() -> str:
    """Hash of the RTL files the report was made from (every file of the synthesized designs) and of
    the timing estimate's script."""
    h = hashlib.sha1()
    for p in sorted({f for top in SYNTHESIZED for f in rtl(*MODULES[top])}) + [Path(xc3s_sta.__file__)]:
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


def xilinx_stats(top: str, work: Path, params: dict | None = None, tag: str = "",
                 netlist: Path | None = None) -> dict:
    """Resource counts of `top` after synth_xilinx -family xc3se -nowidelut (LUT1..LUT4 only: with
    wide-LUT muxes yosys feeds every MUXF5 tree leaf through a LUT1, which inflates the count)."""
    files = " ".join(str(p) for p in rtl(*MODULES[top]))
    name = top + tag
    stat = work / f"{name}_xc3se_stat.txt"
    # flattened, so that constant fraction counts propagate into every shifter
    script = (f"read_verilog {files}; {_chparam(top, params or {})}"
              f"synth_xilinx -family xc3se -nowidelut -flatten -top {top}; tee -q -o {stat} stat"
              + (f"; write_json {netlist}" if netlist else ""))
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
    """Achieved Fmax (MHz) of `top` placed and routed on an iCE40HX8K by nextpnr, per clock."""
    files = " ".join(str(p) for p in rtl(*MODULES[top]))
    js, rep = work / f"{top}_ice40.json", work / f"{top}_nextpnr.json"
    _run(["yosys", "-q", "-p", f"read_verilog {files}; {_chparam(top, ICE40_PARAMS)}synth_ice40 -top {top} -json {js}"],
         work, work / f"{top}_ice40_yosys.log")
    _run(["nextpnr-ice40", "--hx8k", "--package", "ct256", "--json", str(js), "--freq", str(freq_mhz),
          "--seed", str(seed), "--timing-allow-fail", "--report", str(rep)], work, work / f"{top}_nextpnr.log")
    r = json.loads(rep.read_text())
    clk = r["fmax"]
    util = {k: v for k, v in r.get("utilization", {}).items() if v.get("used", 0)}
    return {"fmax_mhz_by_clock": {k: float(v["achieved"]) for k, v in clk.items()},
            "fmax_mhz": min(float(v["achieved"]) for v in clk.values()), "device": "iCE40HX8K-CT256",
            "top": top, "seed": seed, "parameters": ICE40_PARAMS, "utilization": util}


def timing(ice: dict, sta: dict) -> tuple[dict, dict]:
    """`timing` and `xc3s500e_path_ns_est`, keyed by domain, from the board's nextpnr run and the
    logic-depth estimate (one clock net per domain: nextpnr names it after its port)."""
    out, est = {}, {}
    for dom, spec in DOMAINS.items():
        clocks = [k for k in ice["fmax_mhz_by_clock"] if k.split("$")[0] == spec["port"]]
        if len(clocks) != 1:
            raise RuntimeError(f"domain {dom}: nextpnr reports clocks {sorted(ice['fmax_mhz_by_clock'])}, "
                               f"want one from port {spec['port']}")
        f = ice["fmax_mhz_by_clock"][clocks[0]]
        period = 1000.0 / spec["target_mhz"]
        out[dom] = {"target_mhz": spec["target_mhz"], "fmax_mhz_ice40": round(f, 2), "meets": f >= spec["target_mhz"],
                    "ice40_clock": clocks[0], "clocks": spec["clocks"],
                    "xc3s500e_period_ns": period, "xc3s500e_path_ns_est": sta["path_ns"],
                    "xc3s500e_meets_est": sta["path_ns"] <= period}
        est[dom] = sta["path_ns"]
    if set(ice["fmax_mhz_by_clock"]) - {c["ice40_clock"] for c in out.values()}:
        raise RuntimeError(f"nextpnr reports a clock outside DOMAINS: {sorted(ice['fmax_mhz_by_clock'])}")
    return out, est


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
        board = xilinx_stats("board_s3e", work, netlist=work / "board_xc3se.json")
        sta = xc3s_sta.estimate(work / "board_xc3se.json", "board_s3e")
        ice = ice40_fmax("board_s3e", work, freq_mhz=BOARD_MHZ)
    lat = measured_latency()
    worst = max(lat.values())
    tim, est = timing(ice, sta)
    latency_us = (worst + DAC_CLKS) / BOARD_MHZ
    out = {
        "top": TOP,
        "device": "XC3S500E (Spartan-3E Starter Kit), yosys synth_xilinx -family xc3se",
        "latency_cycles": lat["na2_nb2"],
        "latency_cycles_by_order": lat,
        "latency_cycles_worst": worst,
        "luts": unit["luts"], "ffs": unit["ffs"], "mult18x18": unit["mult18x18"], "bram": unit["bram"],
        "latency_us": round(latency_us, 3),
        "fmax_mhz_ice40": round(ice["fmax_mhz"], 2),
        "timing": tim,
        "xc3s500e_path_ns_est": est,
        "xc3s500e_path_est": sta,
        "xc3s500e_capacity": XC3S500E,
        "luts_percent": round(100.0 * unit["luts"] / XC3S500E["luts"], 2),
        # the whole board top (SPI drivers, UART, protocol with replies and SAMPLE, power-on reset, core)
        "luts_board": board["luts"], "ffs_board": board["ffs"], "bram_board": board["bram"],
        "mult18x18_board": board["mult18x18"],
        "board_percent": {k: round(100.0 * board[k] / XC3S500E[k], 2) for k in ("luts", "ffs", "bram", "mult18x18")},
        "targets": {"latency_us_max": TARGETS["latency_us"], "luts_max": TARGETS["luts"], "mult18x18_max": 4,
                    "board_percent_max": TARGETS["board_percent"],
                    "fmax_mhz_min": {d: v["target_mhz"] for d, v in DOMAINS.items()}},
        "meets": {"latency_us": latency_us <= TARGETS["latency_us"], "luts": unit["luts"] <= TARGETS["luts"],
                  "timing_ice40": all(v["meets"] for v in tim.values()),
                  "timing_xc3s500e_est": all(v["xc3s500e_meets_est"] for v in tim.values()),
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
    keys = ("latency_cycles", "latency_cycles_worst", "latency_us", "luts", "ffs", "mult18x18", "bram",
            "fmax_mhz_ice40", "timing", "xc3s500e_path_ns_est", "luts_board", "ffs_board", "bram_board",
            "board_percent", "meets")
    print(json.dumps({k: out[k] for k in keys}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
