"""A device behind the bench protocol, seen from the host: `DeviceBench`.

One request, one reply, in order (the protocol's devices answer every host frame): `upload` writes a
parameter block with PARAM frames and COMMITs it, `command` sends a COMMAND, `step` sends one SAMPLE
and returns the device's OUTPUT (firmware in the loop, lock-step), `telemetry` collects streamed
TELEMETRY frames. Replies are decoded with replay checking on, so the host too acts only on fresh,
intact frames.
"""

from __future__ import annotations

import time
from contextlib import ExitStack, contextmanager
from pathlib import Path

from mract.device import frames as F
from mract.errors import InputError

ACK_STATUS = {0: "ok", 1: "unknown chain", 2: "index out of range", 3: "not allowed in this state",
              4: "unknown command"}


class DeviceError(RuntimeError):
    """The device refused a request or did not answer."""


def status_text(status: int) -> str:
    if status >= 16:
        return f"parameter block rejected, error {status - 16}"
    return ACK_STATUS.get(status, f"status {status}")


class DeviceBench:
    def __init__(self, transport, timeout_s: float = 5.0):
        self.t = transport
        self.timeout_s = timeout_s
        self.rx = F.Decoder(check_replay=True)
        self.seq = 0
        self.pending: list[F.Frame] = []
        self.telemetry_frames: list[dict] = []
        self.actuators: dict | None = None  # the last ACTUATORS frame (lock-step, paper-c)

    # ---------------------------------------------------------------------------------------------
    # framing

    def send(self, ftype: int, payload: bytes = b"") -> int:
        self.seq = (self.seq + 1) & 0xFFFF
        self.t.write(F.encode(ftype, self.seq, payload))
        return self.seq

    def send_raw(self, data: bytes) -> None:
        """Bytes as they are (fault injection: corrupt, truncated or replayed frames)."""
        self.t.write(data)

    def receive(self, want: int | tuple, timeout_s: float | None = None) -> F.Frame:
        """The next accepted frame of type `want` (or of any type in it); TELEMETRY met on the way
        is kept in `telemetry_frames`."""
        wanted = want if isinstance(want, tuple) else (want,)
        deadline = time.monotonic() + (self.timeout_s if timeout_s is None else timeout_s)
        while True:
            while self.pending:
                f = self.pending.pop(0)
                if f.type == F.TELEMETRY:
                    self.telemetry_frames.append(F.parse_telemetry(f.payload))
                elif f.type == F.ACTUATORS:
                    self.actuators = F.parse_actuators(f.payload)
                elif f.type in wanted:
                    return f
            left = deadline - time.monotonic()
            if left <= 0:
                names = "/".join(F.TYPE_NAMES[w] for w in wanted)
                raise DeviceError(f"no {names} from the device within {self.timeout_s:g} s")
            self.pending.extend(self.rx.feed(self.t.read(min(left, 0.5))))

    def _ack(self, seq: int, what: str) -> int:
        f = self.receive(F.ACK)
        acked, _, status = F.parse_ack(f.payload)
        if acked != seq:
            raise DeviceError(f"{what}: ACK for seq {acked}, expected {seq}")
        return status

    # ---------------------------------------------------------------------------------------------
    # requests

    def connect(self, retry_s: float = 0.2) -> dict:
        """Wait for the device's boot STATS, or PING one that is already running; learn its counters
        and continue its sequence where it stands. A PING sent before the device's UART is up is
        lost, hence the retries."""
        deadline = time.monotonic() + self.timeout_s
        while True:
            try:
                stats = F.parse_stats(self.receive(F.STATS, timeout_s=retry_s).payload)
                break
            except DeviceError:
                if time.monotonic() > deadline:
                    raise
                self.t.write(F.encode(F.PING, 0))
        self.seq = stats["last_accepted"]
        return stats

    def stats(self) -> dict:
        self.send(F.COMMAND, F.command_payload(F.CMD_STATS))
        return F.parse_stats(self.receive(F.STATS).payload)

    def command(self, code: int, arg: int = 0, *, check: bool = True) -> int:
        status = self._ack(self.send(F.COMMAND, F.command_payload(code, arg)), f"command {code}")
        if check and status:
            raise DeviceError(f"command {code}: {status_text(status)}")
        return status

    def upload(self, chain: int, words: list[int]) -> None:
        """Write a whole parameter block (index = position) and commit it; raises on rejection."""
        for i in range(0, len(words), 10):
            items = [(i + k, int(v)) for k, v in enumerate(words[i:i + 10])]
            status = self._ack(self.send(F.PARAM, F.param_payload(chain, items)), "PARAM")
            if status:
                raise DeviceError(f"PARAM chain {chain} words {i}..: {status_text(status)}")
        status = self._ack(self.send(F.COMMIT, bytes((chain,))), "COMMIT")
        if status:
            raise DeviceError(f"COMMIT chain {chain}: {status_text(status)}")

    def step(self, tick: int, inputs) -> F.Output:
        """One lock-step control tick: SAMPLE out, OUTPUT back."""
        if not 1 <= len(inputs) <= 12:
            raise InputError("sample inputs", len(inputs), "1..12 words: the chain's input vector")
        seq = self.send(F.SAMPLE, F.sample_payload(tick, inputs))
        f = self.receive((F.OUTPUT, F.ACK))
        if f.type == F.ACK:
            acked, _, status = F.parse_ack(f.payload)
            raise DeviceError(f"SAMPLE (seq {seq}, {len(inputs)} words) refused: {status_text(status)}"
                              + ("" if acked == seq else f" (ACK for seq {acked})"))
        return F.parse_output(f.payload)

    def lockstep(self) -> bool:
        """Whether the device runs in lock-step (answers SAMPLE with OUTPUT) or refuses it (ACK):
        probed with a one-word sample, which a disengaged clutch ignores (a lock-step device whose
        chain wants more words answers status 2, a free-running one status 3)."""
        self.send(F.SAMPLE, F.sample_payload(0, [0]))
        f = self.receive((F.OUTPUT, F.ACK))
        return f.type == F.OUTPUT or F.parse_ack(f.payload)[2] == 2

    def disengage(self, max_ticks: int = 100000) -> None:
        """Disengage the clutch and, if it demagnetizes (after high current), feed a lock-step device
        all-zero samples until it is done: nothing is running when this returns."""
        self.command(F.CMD_DISENGAGE, check=False)
        stats = self.stats()
        for tick in range(max_ticks):
            if stats["state"] != 2:
                return
            stats["state"] = self.step(tick, [0] * F.CHAIN_INPUTS[stats["chain"]]).state
        raise DeviceError(f"still demagnetizing after {max_ticks} ticks")

    def halt(self) -> None:
        """QEMU: end the emulation (no reply: the device is gone)."""
        self.send(F.COMMAND, F.command_payload(F.CMD_HALT))

    def close(self) -> None:
        self.t.close()


@contextmanager
def open_device(url: str, timeout_s: float = 5.0):
    """A connected DeviceBench for `url`: tcp://HOST:PORT, serial:///dev/X?baud=N, /dev/X, or
    qemu:PATH.elf (starts the QEMU firmware build on a free port, stops it afterwards)."""
    from mract.device import qemu
    from mract.device.transport import open_transport

    with ExitStack() as stack:
        if url.startswith("qemu:"):
            url, _ = stack.enter_context(qemu.running(Path(url[len("qemu:"):])))
        bench = DeviceBench(open_transport(url), timeout_s=timeout_s)
        stack.callback(bench.close)
        bench.connect()
        yield bench
