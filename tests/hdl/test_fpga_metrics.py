"""hdl/syn/report.json is current for the RTL and the `fpga` experiment reports it."""

import json

from mract.experiments import registry
from mract.fpga import synth

KEYS = ("latency_cycles", "luts", "ffs", "mult18x18", "bram", "fmax_mhz_ice40")


def test_checked_in_report_matches_the_rtl():
    rep = json.loads(synth.REPORT.read_text())
    assert rep["sources_sha1"] == synth.sources_sha1(), "RTL changed since the report: run `make syn`"
    assert all(isinstance(rep[k], (int, float)) for k in KEYS)
    d = rep["designs"][synth.TOP]
    assert rep["luts"] == sum(d["luts_by_size"].values()) + d["lutram_luts"]
    assert set(d["luts_by_size"]) <= {"LUT1", "LUT2", "LUT3", "LUT4"}
    # the core's coefficients sit in one block RAM, its microprogram in two; <= 4 MULT18X18
    assert rep["mult18x18"] <= 4
    # issue 19: <= 2 us from the sample entering the core to the DAC code, at 50 MHz
    assert rep["latency_us"] == round((rep["latency_cycles_worst"] + synth.DAC_CLKS) / 50.0, 3) <= 2.0
    # every clock domain meets its frequency on nextpnr-ice40 (the whole board) and, by the
    # logic-depth estimate, on the XC3S500E (-4)
    assert set(rep["timing"]) == set(rep["xc3s500e_path_ns_est"]) == set(synth.DOMAINS)
    for dom, t in rep["timing"].items():
        assert t["fmax_mhz_ice40"] >= t["target_mhz"] == synth.DOMAINS[dom]["target_mhz"]
        assert rep["xc3s500e_path_ns_est"][dom] <= 1000.0 / t["target_mhz"]
    assert rep["fmax_mhz_ice40"] == min(t["fmax_mhz_ice40"] for t in rep["timing"].values())
    assert rep["ice40"]["top"] == "board_s3e"
    assert rep["luts"] <= 1100 and all(rep["meets"].values())      # issue 19's targets
    assert rep["bram"] == 3
    b = rep["designs"]["board_s3e (whole board top)"]
    assert (rep["luts_board"], rep["ffs_board"], rep["bram_board"]) == (b["luts"], b["ffs"], b["bram"])
    assert all(v <= 40.0 for v in rep["board_percent"].values())
    assert rep["fmax_mhz_ice40"] > 0


def test_checked_in_verification_is_current():
    from mract.fpga import formal, verify

    ver = json.loads(verify.VERIFY.read_text())
    assert ver["sources_sha1"] == verify.sources_sha1(), "RTL / testbench / checks changed: run `make syn`"
    assert ver["hangs"] == 0 and ver["hang_probe_commits"] >= 1000
    assert sorted(ver["formal_properties_proved"]) == sorted(formal.CHECKS)


def test_fpga_experiment_writes_the_metrics(tmp_path):
    m = registry.get("fpga").run(None, tmp_path)
    assert all(k in m for k in KEYS)
    assert m["hangs"] == 0 and "core_init_keeps_done" in m["formal_properties_proved"]
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["latency_cycles"] == m["latency_cycles"]
    assert (tmp_path / "fpga_resources.png").is_file() and (tmp_path / "fpga_resources.csv").is_file()
