"""Run the QEMU firmware build (`firmware/targets/qemu`) as a device on a local TCP port.

QEMU 7.2's `netduinoplus2` board with USART1 on a chardev server socket (`wait=on`: the guest starts
only once the host is connected, so nothing is lost), `-icount shift=0` (one instruction per virtual
nanosecond: deterministic step counts) and semihosting for SYS_EXIT. `sleep=off` by default: an idle
guest's virtual clock jumps to its next timer deadline; `realtime_idle=True` (`sleep=on`) lets it run
at real time while idle instead, so a guest timer can measure a host that stopped sending (the
SAMPLE watchdog of the fault injection); step counts are the same either way.
"""

from __future__ import annotations

import shutil
import socket
import subprocess
from contextlib import contextmanager
from pathlib import Path

from mract.errors import InputError

QEMU = "qemu-system-arm"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def command(elf: Path, port: int, realtime_idle: bool = False) -> list[str]:
    return [QEMU, "-M", "netduinoplus2", "-nographic", "-monitor", "none", "-kernel", str(elf),
            "-icount", "shift=0,sleep=" + ("on" if realtime_idle else "off"), "-semihosting-config", "enable=on,target=native",
            "-chardev", f"socket,id=u1,host=127.0.0.1,port={port},server=on,wait=on,nodelay=on", "-serial", "chardev:u1"]


@contextmanager
def running(elf: Path, realtime_idle: bool = False):
    """Start QEMU on `elf`; yields its device URL (tcp://127.0.0.1:PORT); stops it on exit."""
    elf = Path(elf)
    if not elf.is_file():
        raise InputError("firmware", str(elf), "a built ELF (make -C firmware/targets qemu)")
    if shutil.which(QEMU) is None:
        raise InputError("qemu", QEMU, "qemu-system-arm on PATH (scripts/install-system-deps.sh)")
    port = free_port()
    proc = subprocess.Popen(command(elf, port, realtime_idle), stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT)
    try:
        yield f"tcp://127.0.0.1:{port}", proc
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if proc.stdout:
            proc.stdout.close()
