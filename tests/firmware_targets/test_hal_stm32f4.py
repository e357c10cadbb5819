"""The STM32F407 register layer (firmware/targets/stm32f4/hal_stm32f4.c) on the host: compiled
unchanged against a fake register block (stm32f4/test_hal.c, ASan + UBSan), with the real
application, chains and library behind it. No board and no QEMU needed (QEMU lacks RCC and TIM1)."""

import shutil
import subprocess

import pytest

from mract.experiments import firmware

BUILD = firmware.ROOT / "build" / "targets"


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a host C compiler")
def test_register_layer_on_a_fake_register_block():
    """Clock tree, pins, 20 kHz TIM1 PWM, encoder, ADC injected sequences, USART1 and NVIC setup; the
    duty -> PH/EN mapping (PH first); sensor reads; and the clutch state machine (engaged, the
    demagnetization's decaying alternating current, over-speed, collision, driver fault) driven
    from TIM2's interrupt and read back from TIM1's compare registers and the PH pins."""
    out = firmware._make(firmware.TARGETS, BUILD, "hal-test")
    res = subprocess.run([str(BUILD / "test_hal")], capture_output=True, text=True)
    assert res.returncode == 0, out + res.stdout + res.stderr
    assert "hal checks:" in res.stdout and "FAIL" not in res.stdout
    passed, total = res.stdout.split("hal checks: ")[1].split()[0].split("/")
    assert passed == total and int(total) >= 60
