"""Logic-depth timing estimate of a yosys `synth_xilinx -family xc3se` netlist for the XC3S500E (-4).

No open place-and-route exists for the Spartan-3E, so this is not a timing engine: it walks the
mapped netlist (yosys `write_json`) from every register output to every register input and sums
the cells' delays from DS312 (Spartan-3E data sheet, module 3, speed grade -4) plus a fixed delay
per net (`NET_NS`, 0.6 ns, the issue's figure for routing on this fabric; the dedicated carry chain
and the slice's own LUT -> carry / XOR connections count none, and a LUT whose only load is a
flip-flop's D sits in that flip-flop's slice: TAS, the setup from the LUT's inputs, replaces the
LUT's TILO, the net and the setup). Clock-to-out starts a path, setup
ends it; I/O pins are not endpoints (the UCF has no OFFSET constraints). The result is the longest
register-to-register delay, the figure that must stay within the clock period.

DS312 tabulates the slice's LUT, flip-flop, distributed RAM, block RAM and multiplier timing; it
has no carry-chain rows, so the MUXCY / XORCY delays below are stated assumptions (of the order
the Spartan-3 generation's speed files give), and so marked in `DELAYS_NS`.
"""

from __future__ import annotations

import json
from pathlib import Path

NET_NS = 0.6

# ns, speed grade -4. "ds312": a DS312 table value; "assumed": not in DS312 (see the module text)
DELAYS_NS = {
    "TCKO": (0.60, "ds312", "flip-flop clock to XQ/YQ"),
    "TAS": (0.52, "ds312", "flip-flop setup from the F/G inputs, through the slice's LUT"),
    "TILO": (0.76, "ds312", "LUT F/G inputs to X/Y (also INV, and a distributed RAM read)"),
    "TBCKO": (2.82, "ds312", "block RAM clock to DO"),
    "TBSETUP": (0.38, "ds312", "block RAM address / data / enable setup"),
    "TMULT": (4.88, "ds312", "MULT18X18 combinational A/B to P (36-bit product)"),
    "TSHCKO": (1.65, "ds312", "distributed RAM clock to output (after a write)"),
    "TF5F6": (0.50, "ds312", "F5MUX / FiMUX stage of a RAM64X1S read, each"),
    "TCY_S": (0.45, "assumed", "MUXCY select / DI to O"),
    "TCY_CI": (0.09, "assumed", "MUXCY CI to O, per bit"),
    "TXOR": (0.70, "assumed", "XORCY CI / LI to O"),
}


def d(name: str) -> float:
    return DELAYS_NS[name][0]


# combinational arcs: cell type -> delay from any input to any output
COMB = {"LUT1": "TILO", "LUT2": "TILO", "LUT3": "TILO", "LUT4": "TILO", "INV": "TILO", "MULT18X18": "TMULT"}
SEQ_PREFIX = ("FD", "RAMB16")          # register-like: outputs start paths, inputs end them
LOCAL_SINKS = {("MUXCY", "CI"), ("MUXCY", "S"), ("XORCY", "CI"), ("XORCY", "LI")}   # no routing delay
IGNORE = {"BUFG", "IBUF", "OBUF", "GND", "VCC"}


class StaError(RuntimeError):
    """The netlist has a cell this estimate does not know, or a combinational loop."""


def estimate(netlist: Path, top: str) -> dict:
    """Longest register-to-register delay (ns) of `top` in a yosys JSON netlist, with its path."""
    mod = json.loads(Path(netlist).read_text())["modules"][top]
    cells = mod["cells"]
    driver: dict = {}                  # net bit -> (cell, output port)
    sinks: dict = {}                   # cell -> [(port, bit)] of its inputs
    for name, c in cells.items():
        dirs = c.get("port_directions", {})
        for port, bits in c["connections"].items():
            for b in bits:
                if isinstance(b, str):
                    continue           # constant
                if dirs.get(port) == "output":
                    driver[b] = (name, port)
                else:
                    sinks.setdefault(name, []).append((port, b))
    fanout: dict = {}
    for name, ins in sinks.items():
        for _, b in ins:
            fanout[b] = fanout.get(b, 0) + 1
    memo: dict = {}
    onpath: set = set()

    def out_arrival(cell: str, port: str) -> tuple[float, list]:
        """Arrival time at an output of `cell`, and the path to it."""
        key = (cell, port)
        if key in memo:
            return memo[key]
        t = cells[cell]["type"]
        if t in IGNORE:
            res = (float("-inf"), [])                   # pins: no path starts here
        elif t.startswith("FD"):
            res = (d("TCKO"), [cell])
        elif t.startswith("RAMB16"):
            res = (d("TBCKO"), [cell])
        elif t in ("RAM16X1S", "RAM64X1S"):
            # the read is a LUT on the address; a write changes the output TSHCKO after the clock
            extra = d("TILO") + (2 * d("TF5F6") if t == "RAM64X1S" else 0.0)
            res = max(((d("TSHCKO"), [cell]),) + tuple(
                (a + extra, p + [cell]) for a, p in
                (in_arrival(cell, prt, b) for prt, b in sinks.get(cell, []) if prt.startswith("A"))),
                key=lambda x: x[0])
        elif t in COMB or t in ("MUXCY", "XORCY"):
            if key in onpath:
                raise StaError(f"combinational loop through {cell}")
            onpath.add(key)
            best = (float("-inf"), [])
            for prt, b in sinks.get(cell, []):
                if t == "MUXCY":
                    dl = d("TCY_CI") if prt == "CI" else d("TCY_S")
                elif t == "XORCY":
                    dl = d("TXOR")
                else:
                    dl = d(COMB[t])
                a, p = in_arrival(cell, prt, b)
                if a + dl > best[0]:
                    best = (a + dl, p + [cell])
            onpath.discard(key)
            res = best
        else:
            raise StaError(f"no delay for cell type {t} ({cell})")
        memo[key] = res
        return res

    def in_arrival(cell: str, port: str, bit) -> tuple[float, list]:
        if bit not in driver:
            return (float("-inf"), [])                 # undriven / constant
        src, sport = driver[bit]
        a, p = out_arrival(src, sport)
        local = (cells[cell]["type"], port) in LOCAL_SINKS
        return (a + (0.0 if local else NET_NS), p)

    worst = (0.0, [], "")
    for name, c in cells.items():
        t = c["type"]
        if t.startswith(SEQ_PREFIX) or t in ("RAM16X1S", "RAM64X1S"):
            setup = d("TBSETUP") if t.startswith("RAMB16") else d("TAS")
            for prt, b in sinks.get(name, []):
                if prt in ("C", "CLK", "CLKA", "CLKB", "WCLK"):
                    continue
                if t in ("RAM16X1S", "RAM64X1S") and prt.startswith("A"):
                    pass                               # the write address is an endpoint too
                a, p = in_arrival(name, prt, b)
                st = setup
                if t.startswith("FD"):
                    src = driver.get(b)
                    if prt == "D" and src and cells[src[0]]["type"] in COMB and cells[src[0]]["type"] != "MULT18X18" \
                            and fanout.get(b) == 1:
                        a, st = a - NET_NS - d("TILO"), d("TAS")          # the LUT in the FF's slice
                if a + st > worst[0]:
                    worst = (a + st, p + [name], prt)
    ns, path, port = worst
    return {"path_ns": round(ns, 2), "net_ns": NET_NS, "speed_grade": -4,
            "levels": sum(1 for c in path if cells[c]["type"] in COMB),
            "carry_cells": sum(1 for c in path if cells[c]["type"] in ("MUXCY", "XORCY")),
            "path": [f"{c} ({cells[c]['type']})" for c in path] + [f"-> {port}"],
            "delays_ns": {k: v[0] for k, v in DELAYS_NS.items()},
            "assumed": sorted(k for k, v in DELAYS_NS.items() if v[1] == "assumed")}
