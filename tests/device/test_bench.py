"""`mract bench`, the transports, controller.toml and the device options of the CLI."""

import shutil

import pandas as pd
import pytest
from typer.testing import CliRunner

from mract.cli import app
from mract.device import controller_file
from mract.device.transport import open_transport
from mract.errors import InputError
from mract.experiments import firmware

needs_qemu = pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None or shutil.which("qemu-system-arm") is None,
                                reason="needs the firmware toolchain")
runner = CliRunner()


@pytest.fixture(scope="module")
def elf():
    return firmware.build_targets(firmware.ROOT / "build" / "targets")["qemu"]


@needs_qemu
def test_bench_uploads_and_records_telemetry(elf, tmp_path):
    out = tmp_path / "b"
    res = runner.invoke(app, ["bench", "--device", f"qemu:{elf}", "--duration", "0.2", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "lock-step" in res.output and "device_frames_rejected: 0" in res.output
    t = pd.read_parquet(out / "telemetry.parquet")
    assert len(t) == 100 and set(t["state"]) == {1}
    assert t["step_insns"].min() > 0 and t["i_cmd_q"].abs().max() > 0
    # the saved controller.toml uploads again and gives the same run, bit for bit
    out2 = tmp_path / "b2"
    res = runner.invoke(app, ["bench", "--device", f"qemu:{elf}", "--duration", "0.2", "--out", str(out2),
                              "--controller", str(out / "controller.toml")])
    assert res.exit_code == 0, res.output
    t2 = pd.read_parquet(out2 / "telemetry.parquet")
    assert t2["i_cmd_q"].tolist() == t["i_cmd_q"].tolist()


@needs_qemu
def test_lockstep_bench_refuses_a_chain_without_a_plant(elf, tmp_path):
    from mract.fx.oracle import CoilParams

    p = tmp_path / "coil.toml"
    p.write_text(controller_file.dumps("coil", CoilParams(*range(1, 12))))
    assert controller_file.load(p)[1] == list(range(1, 12))
    res = runner.invoke(app, ["bench", "--device", f"qemu:{elf}", "--controller", str(p), "--out", str(tmp_path)])
    assert isinstance(res.exception, InputError) and res.exception.field == "controller.chain"
    res = runner.invoke(app, ["bench", "--device", f"qemu:{elf}", "--chain", "paper-z", "--out", str(tmp_path)])
    assert isinstance(res.exception, InputError) and res.exception.field == "--chain"
    res = runner.invoke(app, ["bench", "--device", f"qemu:{elf}", "--controller", str(p), "--chain", "paper-a",
                              "--out", str(tmp_path)])  # the file's chain and --chain disagree
    assert isinstance(res.exception, InputError) and res.exception.field == "--chain"


@needs_qemu
def test_lockstep_bench_closes_the_mract_chain_in_qemu(elf, tmp_path):
    """mract's chain (maps and all) compiled for ARM closes the loop on the virtual torque bench;
    its saved controller.toml (the maps flattened) uploads again and gives the same run."""
    args = ["bench", "--device", f"qemu:{elf}", "--chain", "mract", "--config", "dasa-hall", "--duration", "0.1",
            "--reference", "sine:amp=1,offset=4,freq=2"]
    res = runner.invoke(app, args + ["--out", str(tmp_path / "a")])
    assert res.exit_code == 0, res.output
    assert "chain: mract" in res.output and "device_frames_rejected: 0" in res.output
    t = pd.read_parquet(tmp_path / "a" / "telemetry.parquet")
    assert len(t) == 50 and set(t["state"]) == {1} and t["step_insns"].min() > 0
    assert 0 < t["i_cmd_q"].iloc[10:].abs().max() < 32768  # past the start-up: tracking, off the 2 A limit
    res = runner.invoke(app, args[:-4] + ["--duration", "0.1", "--reference", "sine:amp=1,offset=4,freq=2",
                                          "--out", str(tmp_path / "b"), "--controller",
                                          str(tmp_path / "a" / "controller.toml")])
    assert res.exit_code == 0, res.output
    t2 = pd.read_parquet(tmp_path / "b" / "telemetry.parquet")
    assert t2["i_cmd_q"].tolist() == t["i_cmd_q"].tolist()


@needs_qemu
def test_lockstep_bench_closes_paper_c_chain_in_qemu(elf, tmp_path):
    """Paper C's chain (velocity PI, allocation, both coil loops, eq. 15) on the antagonistic joint."""
    res = runner.invoke(app, ["bench", "--device", f"qemu:{elf}", "--chain", "paper-c", "--duration", "0.1",
                              "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "chain: paper-c" in res.output and "device_frames_rejected: 0" in res.output
    t = pd.read_parquet(tmp_path / "telemetry.parquet")
    assert len(t) == 100 and set(t["state"]) == {1} and t["step_insns"].min() > 0
    assert t["velocity_rad_s"].iloc[-1] > 0.03  # the joint follows the +0.06 rad/s half-period
    assert (t["duty0_q"].abs() <= 16384).all() and t["i0_ref_q"].max() > t["i1_ref_q"].max()


@needs_qemu
def test_hall_tracking_with_the_controller_in_qemu(elf, tmp_path):
    from mract.experiments.hall_tracking import run

    m = run(None, tmp_path, duration_s=1.0, references={"sine-1hz": "sine:amp=2,offset=5,freq=1"},
            device=f"qemu:{elf}")
    r = m["rmse_Nm"]["sine-1hz"]
    assert set(r) == {"hall-pid", "c-fixed"} and m["device"].startswith("qemu:")
    assert abs(r["c-fixed"] / r["hall-pid"] - 1.0) <= 0.05


@pytest.mark.parametrize("url", ["udp://x:1", "tcp://localhost", "tcp://localhost:notaport", "serial://?baud=9"])
def test_bad_device_urls(url):
    with pytest.raises(InputError):
        open_transport(url)


def test_cli_errors_are_one_line(tmp_path):
    res = runner.invoke(app, ["experiment", "bode", "--device", "tcp://127.0.0.1:1"])
    assert isinstance(res.exception, InputError) and res.exception.field == "--device"
    res = runner.invoke(app, ["bench", "--device", "tcp://127.0.0.1:1", "--duration", "0", "--out", str(tmp_path)])
    assert isinstance(res.exception, InputError) and res.exception.field == "--duration"


GOOD = """chain = "paper-a"
[params]
adc_bits = 12
code0 = 410
u_gain = 70395
u_shift = 11
poly_odd = 0
poly_c = [651, 25876, 87250, -112925, 78903]
poly_f = [13, 13, 11, 11, 12]
arx_na = 2
arx_nb = 2
arx_nk = 1
arx_a = [-10525, 4716, 0, 0]
arx_b = [82269, 42969, 0, 0]
arx_f = 17
y_init = 325
u_init = 325
kp = 1
kp_f = 1
ki = 1
ki_f = 1
kd = 0
kd_f = 0
ad = 0
i_min = 0
i_max = 16384
"""


def test_controller_file_round_trip(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(GOOD + "[clutch]\n" + "".join(f"{k} = 1\n" for k in controller_file.CLUTCH_FIELDS))
    chain, words, clutch = controller_file.load(p)
    assert chain == "paper-a" and len(words) == 38 and words[5:10] == [651, 25876, 87250, -112925, 78903]
    assert clutch == [1] * len(controller_file.CLUTCH_FIELDS)


@pytest.mark.parametrize("text,field", [
    (GOOD.replace('"paper-a"', '"paper-z"'), "controller.chain"),
    (GOOD.replace("kp = 1\n", ""), "params.kp"),
    (GOOD.replace("kp = 1", "kp = 1.5"), "params.kp"),
    (GOOD.replace("kp = 1", "kp = 4294967296"), "params.kp"),
    (GOOD.replace("poly_c = [651, 25876, 87250, -112925, 78903]", "poly_c = [1, 2]"), "params.poly_c"),
    (GOOD + "bogus = 3\n", "params.bogus"),
    (GOOD + "[clutch]\noverspeed = 1\n", "clutch.collision_torque"),
    ("chain = ", "controller"),
])
def test_bad_controller_files(tmp_path, text, field):
    p = tmp_path / "c.toml"
    p.write_text(text)
    with pytest.raises(InputError) as e:
        controller_file.load(p)
    assert e.value.field == field
