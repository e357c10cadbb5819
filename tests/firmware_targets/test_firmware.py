"""The firmware targets: the application's host test, the ARM builds, and the `firmware` experiment
(fuzzing, every golden vector in QEMU, firmware in the loop with injected bad frames)."""

import json
import shutil
import subprocess

import pytest

from mract.experiments import firmware

pytestmark = pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None or shutil.which("qemu-system-arm") is None
                                or shutil.which("clang") is None, reason="needs the firmware toolchain")
BUILD = firmware.ROOT / "build" / "targets"


def test_application_state_machine_on_the_host():
    """clutch states, demagnetization sequence, fault reactions, parameter staging, bad frames (ASan+UBSan)."""
    out = firmware._make(firmware.TARGETS, BUILD, "host-test")
    res = subprocess.run([str(BUILD / "test_app")], capture_output=True, text=True)
    assert res.returncode == 0, out + res.stdout + res.stderr
    assert "app checks:" in res.stdout and "FAIL" not in res.stdout


@pytest.fixture(scope="module")
def metrics(tmp_path_factory):
    out = tmp_path_factory.mktemp("firmware")
    # every vector case, its first 20 rows (`mract experiment firmware` runs them all)
    m = firmware.run(None, out, duration_s=1.0, fuzz_s=10, max_vector_steps=20,
                     references={"sine-1hz": firmware.REFERENCES["sine-1hz"]})
    return out, m


def test_arm_build_fits_the_targets(metrics):
    _, m = metrics
    assert 0 < m["flash_bytes"] <= 32 * 1024
    assert 0 < m["ram_bytes"] <= 8 * 1024
    assert m["ram_bytes"] >= 2048  # the reserved stack is counted


def test_every_vector_bit_for_bit_in_qemu(metrics):
    _, m = metrics
    q = m["vectors_qemu"]
    assert set(q["by_chain"]) == {"paper-a", "mract", "paper-c", "coil"}
    assert q["total"] > 1000 and q["matched"] == q["total"], m["vector_mismatches"]
    assert m["vectors_total"] > q["total"] and m["vectors_matched"] == m["vectors_total"]  # the C host build


def test_injected_frames_are_rejected_counted_and_never_acted_on(metrics):
    _, m = metrics
    assert sum(m["frames_injected"].values()) >= 20
    assert m["frames_rejected_by_kind"] == m["frames_injected"]
    assert m["frames_rejected"] == sum(m["frames_injected"].values())
    assert m["outputs_match_oracle_under_injection"] is True
    assert m["host_frames_rejected"] == 0


def test_firmware_in_the_loop_tracks_like_the_float_controller(metrics):
    _, m = metrics
    (ratio,) = m["qemu_over_float_rmse"].values()
    assert abs(ratio - 1.0) <= 0.05
    for chain in ("paper-a", "mract", "paper-c"):  # real counts (-icount shift=0); targets in the report
        assert 100 < m["instructions_per_step"][chain] < 5000
    assert m["closed_loop_diff_vs_float"]["torque_Nm"] < 0.2
    assert m["max_abs_diff_vs_float"] <= m["estimate_bound_Nm"]


def test_mract_and_paper_c_chains_in_the_loop_sil_and_qemu(metrics):
    """The other two chains close their plants in QEMU exactly as the host build does (SIL), and
    track like their float controllers."""
    _, m = metrics
    fil = m["fil_chains"]
    assert set(fil) == {"mract", "paper-c"}
    for chain, f in fil.items():
        assert f["sil_equals_qemu"] is True, chain
        assert abs(f["qemu_over_float_rmse"] - 1.0) <= 0.05 and f["qemu_over_float_rmse"] == f["sil_over_float_rmse"]
        assert m["instructions_per_step"][chain] >= f["instructions_per_step"] > 100
    assert m["instructions_per_step"]["mract"] <= 1500
    assert m["instructions_per_step"]["paper-a"] <= 500  # issue 18 item 7 (every row: 453, docs/fixed-point.md)


def test_fuzz_ran_and_outputs_are_written(metrics):
    out, m = metrics
    assert m["fuzz_execs"] > 1000 and m["fuzz_app_execs"] > 100
    saved = json.loads((out / "metrics.json").read_text())
    assert saved["vectors_qemu"] == m["vectors_qemu"]
    assert (out / "firmware_fil.parquet").stat().st_size > 0 and (out / "firmware_fil.png").stat().st_size > 0


def test_stm32_image_boots_from_its_vector_table():
    """Initial SP at the top of the reserved stack in SRAM, reset and the two used interrupts (TIM2 =
    IRQ 28, USART1 = IRQ 37) pointing at their handlers (Thumb bit set), everything else at the
    default handler."""
    elf = firmware.build_targets(BUILD)["stm32f4"]
    syms = {}
    for line in subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout.splitlines():
        parts = line.split()
        if len(parts) == 3:
            syms[parts[2]] = int(parts[0], 16)
    dump = subprocess.run(["arm-none-eabi-objcopy", "-O", "binary", "-j", ".isr_vector", str(elf), "/dev/stdout"],
                          capture_output=True, check=True).stdout
    words = [int.from_bytes(dump[i:i + 4], "little") for i in range(0, len(dump), 4)]
    assert len(words) == 16 + 82
    assert words[0] == syms["_estack"] and 0x20000000 < words[0] <= 0x20020000
    assert words[1] == syms["Reset_Handler"] | 1
    assert words[16 + 28] == syms["TIM2_IRQHandler"] | 1 and words[16 + 37] == syms["USART1_IRQHandler"] | 1
    others = set(words[2:16] + words[16:16 + 28] + words[16 + 29:16 + 37] + words[16 + 38:])
    assert others == {syms["Default_Handler"] | 1}


def test_control_code_never_sees_registers():
    """Only the targets' HAL files include the register definitions; the application, protocol and
    library sources go through hal.h."""
    fw = firmware.ROOT / "firmware"
    sources = [p for d in ("targets/app", "protocol", "src", "include") for p in (fw / d).glob("*.[ch]")]
    assert len(sources) > 8
    for p in sources:
        text = p.read_text()
        assert "stm32f4_regs.h" not in text and "0x4001" not in text and "0x4002" not in text, p.name


FAULTS_INJECTED = {"over-current", "hall-out-of-range", "hall-stuck", "encoder-jump", "sample-lost", "driver-fault",
                   "hard-fault", "hung-adc"}


def test_every_injected_fault_reaches_the_safe_state_within_two_ticks(metrics):
    """Issue 18 item 4: each fault, injected into the QEMU firmware (the hung ADC on the host's
    register layer), ends in FAULT with the outputs off within 2 ticks; the negative control (the
    same over-current with the firmware's limit out of reach) is reported missed."""
    _, m = metrics
    assert set(m["fault_reactions"]) == FAULTS_INJECTED
    for name, r in m["fault_reactions"].items():
        assert r["safe_state"] is True and 0 <= r["ticks_to_safe_state"] <= 2, (name, r)
    assert m["fault_reactions"]["hung-adc"]["where"].startswith("host")
    assert m["faults_missed"] == 0
    assert m["fault_injection_negative_control"]["reported_missed"] is True


def test_properties_proved_are_reported(metrics):
    _, m = metrics
    assert set(m["properties_proved"]) == {"paper_c_motor_cmd_bounded", "paper_c_over_iff_energy",
                                           "coil_duty_within_clamp", "mract_i_cmd_within_limits",
                                           "paper_a_i_cmd_within_limits", "mract_lead_dv_bounded"}
    assert m["properties_not_proved"] == []


def test_dv_steps_stay_within_0_05_A_of_float(metrics):
    """Issue 18 item 7 (the negative control, the old codes-per-second lead at 1.3-3.1 A, is in
    tests/fx/test_fixed_point_mract.py)."""
    _, m = metrics
    d = m["dv_step_max_diff_A"]
    assert set(d) == {"20->60", "20->120", "120->20"} and all(0 <= v <= 0.05 for v in d.values()), d

