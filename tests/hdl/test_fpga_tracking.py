"""`fpga-tracking` end to end, short: the Verilog core closes the loop on dasa-hall (cocotb +
Icarus), agrees with the integer oracle on every tick, and tracks within 5 % of the float
hall-pid's RMSE. (The full 4 x 4 s run is `mract reproduce`'s.)"""

import json

import pytest

from mract.errors import InputError
from mract.experiments import registry


def test_fpga_tracking_short_run(tmp_path):
    exp = registry.get("fpga-tracking")
    m = exp.run(None, tmp_path, duration_s=1.0, references={"sine-1hz": "sine:amp=2,offset=5,freq=1"},
                with_c=False)
    assert m["rtl_oracle_mismatches"] == 0 and m["rtl_ticks"] == 2 * 500     # both builds
    assert set(m["rmse_Nm"]["sine-1hz"]) == {"rtl", "rtl_fixed0", "float"}
    assert set(m["rtl_over_float_rmse"]) == {"fixed1", "fixed0"}
    for build in ("fixed1", "fixed0"):
        assert m["rtl_over_float_rmse"][build]["sine-1hz"] <= 1.05, m["rmse_Nm"]
    assert json.loads((tmp_path / "metrics.json").read_text())["rtl_within_5pct_of_float"] is True
    assert (tmp_path / "fpga_tracking.png").is_file() and (tmp_path / "fpga_tracking.parquet").is_file()


def test_fpga_tracking_rejects_a_run_shorter_than_the_skipped_start(tmp_path):
    with pytest.raises(InputError):
        registry.get("fpga-tracking").run(None, tmp_path, duration_s=0.2)
