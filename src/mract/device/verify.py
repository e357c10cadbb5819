"""The golden vectors (`vectors/<chain>.txt`, docs/fixed-point.md) run on a device.

Each case's parameter block is uploaded and committed (the device's COMMIT status must be what the
case's `init` says: 0, or 16 + |error code|), then every step row goes as one SAMPLE and the OUTPUT's
output vector must equal the row's outputs bit for bit. A vector is one init or one step row, as the
C host tests count them.
"""

from __future__ import annotations

from pathlib import Path

from mract.device import frames as F
from mract.device.bench import DeviceBench, DeviceError
from mract.fx.vectors import read


def case_words(params: dict) -> list[int]:
    words: list[int] = []
    for v in params.values():
        words.extend(v) if isinstance(v, list) else words.append(v)
    return words


def run_vectors(dev: DeviceBench, path: Path, max_steps: int | None = None) -> dict:
    """Every case of a vector file on the device (its first `max_steps` rows each, when given).
    Returns matched/total, the first mismatches and, per case, the largest step instruction count."""
    vf = read(path)
    chain = F.CHAINS[vf.chain]
    matched = total = 0
    mismatches: list[str] = []
    insns: dict[str, int] = {}
    tick = 0
    for case in vf.cases:
        total += 1
        try:
            dev.upload(chain, case_words(case.params))
            status = 0
        except DeviceError as exc:
            status = int(str(exc).rsplit("error ", 1)[1]) + 16 if "error " in str(exc) else -1
        want = 0 if case.init == 0 else 16 - case.init
        if status == want:
            matched += 1
        else:
            mismatches.append(f"{case.name}: COMMIT status {status}, expected {want}")
        if case.init != 0 or status != 0:
            continue
        dev.command(F.CMD_ENGAGE)
        for k, (ins, outs) in enumerate(case.rows[:max_steps]):
            out = dev.step(tick, list(ins))
            tick += 1
            total += 1
            if tuple(out.outputs) == tuple(outs):
                matched += 1
                insns[case.name] = max(insns.get(case.name, 0), out.step_insns)
            elif len(mismatches) < 10:
                mismatches.append(f"{case.name} step {k}: got {out.outputs}, expected {outs}")
        dev.disengage()  # extreme commands (rails cases) end in a demagnetization
    return {"chain": vf.chain, "matched": matched, "total": total, "mismatches": mismatches,
            "step_insns": insns, "max_step_insns": max(insns.values(), default=0)}
