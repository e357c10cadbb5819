"""`mract bench`: a device behind the bench protocol, from the host.

Uploads a `controller.toml` (or derives the `--chain`'s block from its float controller on the
virtual plant and saves it), then:
- a lock-step device (the QEMU firmware: it answers SAMPLE) closes the loop on the virtual plant,
  one SAMPLE/OUTPUT per control tick (firmware in the loop): paper-a and mract on the identified
  torque bench, paper-c on the antagonistic joint;
- a free-running device (the STM32 board: it refuses SAMPLE) is given the reference with COMMAND
  set-reference and streams TELEMETRY.
Either way every tick's record goes to `telemetry.parquet`, with a live progress line on stderr.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Optional

import typer


def register(app: typer.Typer) -> None:
    @app.command("bench")
    def bench(device: str = typer.Option(..., "--device", help="tcp://HOST:PORT, serial:///dev/X?baud=N, "
                                         "/dev/X or qemu:PATH.elf"),
              controller: Optional[Path] = typer.Option(None, "--controller",
                                                        help="controller.toml to upload: integer blocks (chain = ...), or "
                                                        "`mract tune`'s gains, converted (default: derived)"),
              chain: Optional[str] = typer.Option(None, "--chain", help="paper-a | mract | paper-c: the chain whose "
                                                  "block is derived (default: the controller.toml's, else paper-a)"),
              config: Optional[str] = typer.Option(None, "--config", help="virtual plant (default per chain: "
                                                   "dasa-hall, mra-150, antagonistic-joint)"),
              reference: Optional[str] = typer.Option(None, "--reference", help="torque reference, N m (paper-c: "
                                                      "joint velocity, rad/s); default per chain"),
              duration: float = typer.Option(2.0, "--duration", help="seconds of control"),
              out: Path = typer.Option(Path("out/bench"), "--out", help="output directory")):
        """Upload a controller to a device and run it; telemetry to OUT/telemetry.parquet."""
        from mract.device.session import run_bench

        summary = run_bench(device, controller, config, reference, duration, out, progress=_progress, chain=chain)
        sys.stderr.write("\n")
        for k, v in summary.items():
            typer.echo(f"{k}: {v}")


_last = [0.0]


def _progress(done: int, total: int, rejected: int, state: str) -> None:
    now = time.monotonic()
    if done < total and now - _last[0] < 0.2:
        return
    _last[0] = now
    sys.stderr.write(f"\rtick {done}/{total} ({100.0 * done / max(total, 1):5.1f} %)  state {state:<13} "
                     f"frames rejected {rejected}")
    sys.stderr.flush()
