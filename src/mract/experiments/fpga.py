"""`fpga`: resources, latency and timing of paper A's Verilog controller (`hdl/syn/report.json`).

The figures come from `make syn` (`mract.fpga.synth`): yosys `synth_xilinx -family xc3se` for the
Spartan-3E Starter Kit's XC3S500E (LUT1..LUT4 summed, flip-flops, MULT18X18, block RAM), the
core's cocotb-measured latency per control update at 50 MHz (`latency_us`: the worst case to the DAC
code), and per clock domain (`timing`) the Fmax nextpnr-ice40 reaches on the whole board on an
iCE40HX8K as an open timing proxy (no open place-and-route exists for the Spartan-3E) beside a
logic-depth estimate for the XC3S500E (-4) from DS312 delays (`xc3s500e_path_ns_est`). The
checked-in report is used when it was made from the current RTL (`sources_sha1`); otherwise the
synthesis is rerun here (minutes). The hang probe and the formal checks (`hang_probe_commits`,
`hangs`, `formal_properties_proved`) come from `hdl/syn/verify.json` (`mract.fpga.verify`, also
run by `make syn`), rerun here the same way when stale.
"""

from __future__ import annotations

import json
from pathlib import Path

from mract.experiments.registry import register
from mract.report import figures
from mract.report.metrics import write_metrics

KEYS = ("latency_cycles", "luts", "ffs", "mult18x18", "bram", "fmax_mhz_ice40")


def current_report() -> dict:
    from mract.fpga import synth

    if synth.REPORT.is_file():
        rep = json.loads(synth.REPORT.read_text())
        if rep.get("sources_sha1") == synth.sources_sha1():
            return rep
    return synth.synthesize()


@register("fpga", default_config="dasa-hall", paper="A",
          summary="Verilog controller on the XC3S500E: LUTs, FFs, MULT18X18, BRAM, latency, iCE40 Fmax proxy",
          reference={"latency_us": "500 Hz loop on a 50 MHz Spartan-3E (targets: <= 2 us to the DAC code, "
                                   "every domain's fmax >= its frequency, ctrl_unit <= 1,100 LUTs, "
                                   "<= 4 of 20 MULT18X18, the board <= 40 % of the XC3S500E)"},
          config_kind="none")
def run(config_ref: str | Path | None, out: Path) -> dict:
    from mract.fpga import verify

    rep = current_report()
    ver = verify.current()
    cap = rep["xc3s500e_capacity"]
    metrics = {k: rep[k] for k in KEYS}
    metrics.update({k: rep[k] for k in ("luts_board", "ffs_board", "bram_board", "board_percent", "latency_us",
                                        "timing", "xc3s500e_path_ns_est")})
    metrics.update({k: ver[k] for k in ("hang_probe_commits", "hangs", "hang_probe", "formal_properties_proved",
                                        "formal_properties_failed")})
    metrics.update(latency_cycles_worst=rep["latency_cycles_worst"], latency_us_at_50MHz=rep["latency_cycles"] / 50.0,
                   luts_percent=rep["luts_percent"], targets=rep["targets"], meets=rep["meets"],
                   capacity=cap, device=rep["device"], ice40_device=rep["ice40"]["device"],
                   designs={k: {f: v[f] for f in ("luts", "ffs", "mult18x18", "bram")} for k, v in rep["designs"].items()})
    (out / "report.json").write_text(json.dumps(rep, indent=2, sort_keys=True) + "\n")
    (out / "verify.json").write_text(json.dumps(ver, indent=2, sort_keys=True) + "\n")
    _save(rep, out / "fpga_resources.csv")
    _plot(rep, out / "fpga_resources.png")
    return write_metrics(out, metrics)


def _save(rep, path):
    import pandas as pd

    rows = [{"design": name, **{f: d[f] for f in ("luts", "ffs", "mult18x18", "bram")}} for name, d in rep["designs"].items()]
    pd.DataFrame(rows).to_csv(path, index=False)


def _plot(rep, path):
    cap = rep["xc3s500e_capacity"]
    fig, axes = figures.subplots(1, 1, size=(7.0, 3.0))
    ax = axes[0, 0]
    names = list(rep["designs"])
    kinds = ("luts", "ffs", "mult18x18", "bram")
    for k, name in enumerate(names):
        vals = [100.0 * rep["designs"][name][f] / cap[f] for f in kinds]
        ax.bar([x + 0.25 * k for x in range(len(kinds))], vals, width=0.25, label=name)
    ax.axhline(40.0, color="k", lw=0.8, ls="--", label="board target 40 %")
    ax.set_xticks([x + 0.25 for x in range(len(kinds))], kinds)
    ax.set_ylabel("% of XC3S500E")
    ax.legend(loc="upper right")
    figures.save(fig, path)
