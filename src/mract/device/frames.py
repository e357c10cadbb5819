"""The bench protocol's frames (docs/protocol.md): encoder, streaming decoder, CRC, replay check.

Wire format: ``0x7E | escape(LEN TYPE SEQ PAYLOAD CRC) | 0x7E``, CRC-16/CCITT-FALSE over LEN..PAYLOAD,
little-endian fields. `Decoder` is the same state machine as `firmware/protocol/mract_proto.c`: both
are checked on `vectors/frames/frames.json`.
"""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass, field

FLAG, ESC, ESC_XOR = 0x7E, 0x7D, 0x20
MAX_PAYLOAD = 64
MAX_BODY = MAX_PAYLOAD + 6

# message types
PING, PARAM, COMMIT, COMMAND, SAMPLE = 0x01, 0x02, 0x03, 0x04, 0x05
ACK, OUTPUT, TELEMETRY, STATS, ACTUATORS = 0x81, 0x82, 0x83, 0x84, 0x85
TYPE_NAMES = {PING: "PING", PARAM: "PARAM", COMMIT: "COMMIT", COMMAND: "COMMAND", SAMPLE: "SAMPLE",
              ACK: "ACK", OUTPUT: "OUTPUT", TELEMETRY: "TELEMETRY", STATS: "STATS", ACTUATORS: "ACTUATORS"}

# COMMAND codes
CMD_ENGAGE, CMD_DISENGAGE, CMD_DEMAG, CMD_CLEAR_FAULT, CMD_SET_REF, CMD_STATS, CMD_STREAM, CMD_HALT, CMD_SET_AUX = range(1, 10)
CMD_TEST_CRASH = 10  # test builds only (the QEMU image): a HardFault
CHAINS = {"paper-a": 0, "mract": 1, "paper-c": 2, "clutch": 3, "coil": 4}
CHAIN_INPUTS = {0: 2, 1: 2, 2: 5, 4: 2}  # words of a SAMPLE per chain id (docs/protocol.md)
STATES = ("disengaged", "engaged", "demagnetizing", "fault")
FAULTS = ("none", "over-speed", "collision", "over-current", "driver", "watchdog", "clock", "adc", "crash",
          "hall-range", "hall-stuck", "encoder", "sample-lost")
REJECT_KINDS = ("crc", "truncated", "malformed", "replayed")


def payload_ok(ftype: int, n: int) -> bool:
    """Whether a payload of n bytes is allowed for message type `ftype` (protocol.md's table)."""
    if ftype == PING:
        return n == 0
    if ftype == PARAM:
        return n >= 8 and (n - 2) % 6 == 0 and (n - 2) // 6 <= 10
    if ftype == COMMIT:
        return n == 1
    if ftype == COMMAND:
        return n == 5
    if ftype == SAMPLE:
        return n >= 8 and n % 4 == 0 and (n - 4) // 4 <= 12
    if ftype == ACK:
        return n == 4
    if ftype == OUTPUT:
        return n >= 14 and (n - 14) % 4 == 0 and (n - 14) // 4 <= 12
    if ftype == TELEMETRY:
        return n == 22
    if ftype == STATS:
        return n == 24
    if ftype == ACTUATORS:
        return n == 20
    return False


def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final XOR). binascii's
    crc_hqx is this CRC (MSB first, poly 0x1021, the init as given, no final XOR) in C: the Python
    bit loop it replaces cost 0.14 ms per frame, 5 % of a lock-step tick under QEMU."""
    return binascii.crc_hqx(data, crc)


def escape(body: bytes) -> bytes:
    out = bytearray()
    for b in body:
        if b in (FLAG, ESC):
            out += bytes((ESC, b ^ ESC_XOR))
        else:
            out.append(b)
    return bytes(out)


def encode(ftype: int, seq: int, payload: bytes = b"") -> bytes:
    """One frame on the wire, delimiters included. Refuses what the decoder would reject."""
    if len(payload) > MAX_PAYLOAD or not payload_ok(ftype, len(payload)):
        raise ValueError(f"payload of {len(payload)} bytes is not allowed for type 0x{ftype:02x}")
    head = struct.pack("<BBH", len(payload), ftype, seq & 0xFFFF) + payload
    return bytes((FLAG,)) + escape(head + struct.pack("<H", crc16(head))) + bytes((FLAG,))


def seq_newer(seq: int, last: int) -> bool:
    """Replay window: accepted only if (seq - last) mod 2^16 is in 1..32767."""
    return 1 <= ((seq - last) & 0xFFFF) <= 0x7FFF


@dataclass(frozen=True)
class Frame:
    type: int
    seq: int
    payload: bytes


@dataclass
class Decoder:
    """Streaming receiver: feed bytes, get accepted frames; rejections are counted by kind."""

    check_replay: bool = True
    last_seq: int = 0
    counts: dict = field(default_factory=lambda: {k: 0 for k in ("ok",) + REJECT_KINDS})
    _buf: bytearray = field(default_factory=bytearray)
    _esc: bool = False
    _drop: bool = False  # discarding until the next delimiter (overrun or bad escape)

    @property
    def rejected(self) -> int:
        return sum(self.counts[k] for k in REJECT_KINDS)

    def feed(self, data: bytes) -> list[Frame]:
        frames = []
        for b in data:
            if b == FLAG:
                if self._esc and not self._drop:
                    self.counts["malformed"] += 1
                elif self._buf and not self._drop:
                    f = self._close(bytes(self._buf))
                    if f is not None:
                        frames.append(f)
                self._buf.clear()
                self._esc = self._drop = False
            elif self._drop:
                continue
            elif self._esc:
                self._esc = False
                self._push(b ^ ESC_XOR)
            elif b == ESC:
                self._esc = True
            else:
                self._push(b)
        return frames

    def _push(self, b: int) -> None:
        if len(self._buf) >= MAX_BODY:
            self.counts["malformed"] += 1
            self._drop = True
            self._buf.clear()
        else:
            self._buf.append(b)

    def _close(self, body: bytes) -> Frame | None:
        n = len(body)
        if n < 6:
            return self._reject("truncated")
        length, ftype, seq = struct.unpack_from("<BBH", body)
        if length > MAX_PAYLOAD:
            return self._reject("malformed")
        if n < length + 6:
            return self._reject("truncated")
        if n > length + 6:
            return self._reject("malformed")
        (crc,) = struct.unpack_from("<H", body, n - 2)
        if crc16(body[:-2]) != crc:
            return self._reject("crc")
        if not payload_ok(ftype, length):
            return self._reject("malformed")
        if self.check_replay and ftype != PING:
            if not seq_newer(seq, self.last_seq):
                return self._reject("replayed")
            self.last_seq = seq
        self.counts["ok"] += 1
        return Frame(ftype, seq, body[4:-2])

    def _reject(self, kind: str) -> None:
        self.counts[kind] += 1
        return None


# --------------------------------------------------------------------------------------------------
# payloads (protocol.md's message table)


def param_payload(chain: int, items: list[tuple[int, int]]) -> bytes:
    return struct.pack("<BB", chain, len(items)) + b"".join(struct.pack("<Hi", i, v) for i, v in items)


def command_payload(code: int, arg: int = 0) -> bytes:
    return struct.pack("<Bi", code, arg)


def sample_payload(tick: int, inputs) -> bytes:
    return struct.pack(f"<I{len(inputs)}i", tick & 0xFFFFFFFF, *[int(v) for v in inputs])


@dataclass(frozen=True)
class Output:
    tick: int
    state: int
    fault: int
    duty: tuple[int, int]
    step_insns: int
    outputs: tuple[int, ...]


def parse_output(payload: bytes) -> Output:
    tick, state, fault, d0, d1, insns = struct.unpack_from("<IBBhhI", payload)
    n = (len(payload) - 14) // 4
    return Output(tick, state, fault, (d0, d1), insns, struct.unpack_from(f"<{n}i", payload, 14))


def parse_ack(payload: bytes) -> tuple[int, int, int]:
    """(acknowledged seq, its type, status)."""
    return struct.unpack("<HBB", payload)


def parse_stats(payload: bytes) -> dict:
    ok, crc, trunc, mal, rep, last, chain, state = struct.unpack("<5IHBB", payload)
    return {"ok": ok, "crc": crc, "truncated": trunc, "malformed": mal, "replayed": rep, "last_accepted": last,
            "chain": None if chain == 255 else chain, "state": state}


def parse_actuators(payload: bytes) -> dict:
    """ACTUATORS (lock-step, paper-c chain): what the application applied this tick: the motor speed
    set-point (Q15.16 rad/s, the BLDC driver's input; eq. 15), both clutch current commands (Q3.14 A)
    and whether the energy limit's reaction was on (`over`: both clutches braking)."""
    tick, motor, i0, i1, over = struct.unpack("<Iiii B3x", payload)
    return {"tick": tick, "motor_q16": motor, "i_q14": (i0, i1), "over": over}


def parse_telemetry(payload: bytes) -> dict:
    tick, state, fault, d0, d1, h0, h1, c0, c1, out0 = struct.unpack("<IBBhh4Hi", payload)
    return {"tick": tick, "state": state, "fault": fault, "duty0": d0, "duty1": d1, "hall0": h0, "hall1": h1,
            "isense0": c0, "isense1": c1, "out0": out0}
