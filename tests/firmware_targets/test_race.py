"""Race freedom of the application (firmware/targets/app/app.c): the host test fires the control tick
(the TIM2 interrupt on the STM32) between the state check and the write of every command path and
shows that the fault latched by that tick survives; the same test built without the critical
sections (APP_NO_CRITICAL) is the negative control and must lose the latch."""

import re
import shutil
import subprocess

import pytest

from mract.experiments import firmware

BUILD = firmware.ROOT / "build" / "targets"
LATCH_PATHS = {"engage", "disengage", "disengage+demag", "demagnetize", "clear-fault"}
pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a host C compiler")


def _run(target: str, exe: str) -> subprocess.CompletedProcess:
    firmware._make(firmware.TARGETS, BUILD, target)
    return subprocess.run([str(BUILD / exe)], capture_output=True, text=True)


def test_fault_latch_survives_a_tick_inside_every_command():
    res = _run("host-test", "test_app")
    assert res.returncode == 0, res.stdout + res.stderr
    m = re.search(r"race checks: (\d+)/(\d+) passed", res.stdout)
    assert m and m.group(1) == m.group(2) and int(m.group(2)) == 7, res.stdout


def test_without_critical_sections_the_latch_is_lost():
    """Negative control: every path whose write can overwrite the tick's trip loses it."""
    res = _run("host-test-racy", "test_app_racy")
    assert res.returncode != 0
    lost = set(re.findall(r"RACE FAIL path (\S+): the fault latch was lost", res.stdout))
    assert lost == LATCH_PATHS, res.stdout
    assert "app checks: " in res.stdout and re.search(r"app checks: (\d+)/\1 passed", res.stdout)
