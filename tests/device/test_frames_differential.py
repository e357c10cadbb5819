"""Differential fuzzing of the protocol receiver: the C implementation (firmware/protocol/mract_proto.c,
through firmware/fuzz/diff_shim.c as a shared library) against the host's Python decoder
(`mract.device.frames.Decoder`) on the same seeded random byte streams, valid frames of every type
mangled by bit flips, insertions, deletions, truncations, replays and stray delimiters/escapes. Both
must accept the same frames (type, sequence number, payload) and count the same rejections. The
negative control: a receiver built with its `n > len + 6` check removed differs on the same streams."""

import ctypes
import random
import shutil
import struct
import subprocess
from pathlib import Path

import pytest

from mract.device import frames as F

ROOT = Path(__file__).resolve().parents[2]
PROTO = ROOT / "firmware" / "protocol"
pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs a host C compiler")
STREAMS = 4000


def _build(tmp: Path, mutate: tuple[str, str] | None = None) -> ctypes.CDLL:
    src = (PROTO / "mract_proto.c").read_text()
    if mutate is not None:
        assert src.count(mutate[0]) == 1
        src = src.replace(*mutate)
    (tmp / "mract_proto.c").write_text(src)
    so = tmp / "libdiff.so"
    subprocess.run(["cc", "-O1", "-shared", "-fPIC", f"-I{PROTO}", str(tmp / "mract_proto.c"),
                    str(ROOT / "firmware" / "fuzz" / "diff_shim.c"), "-o", str(so)], check=True, capture_output=True)
    lib = ctypes.CDLL(str(so))
    lib.mp_diff_feed.restype = ctypes.c_long
    lib.mp_diff_feed.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_int, ctypes.c_char_p, ctypes.c_size_t,
                                 ctypes.POINTER(ctypes.c_uint32)]
    return lib


def _c_feed(lib, data: bytes, replay: bool):
    out = ctypes.create_string_buffer(len(data) * 2 + 64)
    counts = (ctypes.c_uint32 * 5)()
    n = lib.mp_diff_feed(data, len(data), int(replay), out, len(out), counts)
    assert n >= 0
    raw, frames, at = out.raw[:n], [], 0
    while at < n:
        t, seq, ln = raw[at], raw[at + 1] | raw[at + 2] << 8, raw[at + 3]
        frames.append((t, seq, raw[at + 4:at + 4 + ln]))
        at += 4 + ln
    return frames, tuple(counts)


def _py_feed(data: bytes, replay: bool):
    dec = F.Decoder(check_replay=replay)
    got = dec.feed(data)
    c = dec.counts
    return [(f.type, f.seq, bytes(f.payload)) for f in got], (c["ok"], c["crc"], c["truncated"], c["malformed"],
                                                               c["replayed"])


TYPES = (F.PING, F.PARAM, F.COMMIT, F.COMMAND, F.SAMPLE, F.ACK, F.OUTPUT, F.TELEMETRY, F.STATS, F.ACTUATORS, 0x42)


def _frame(rng: random.Random, seq: int) -> bytes:
    t = rng.choice(TYPES)
    n = rng.choice((0, 1, 4, 5, 8, 14, 16, 20, 22, 24, rng.randrange(0, 70)))
    payload = bytes(rng.choice((0x7E, 0x7D, 0, 0xFF, rng.randrange(256))) for _ in range(n))
    if n > 64:  # encode refuses it: build it by hand
        body = struct.pack("<BBH", n & 0xFF, t, seq) + payload
        return bytes((F.FLAG,)) + F.escape(body + struct.pack("<H", F.crc16(body))) + bytes((F.FLAG,))
    body = struct.pack("<BBH", n, t, seq) + payload
    return bytes((F.FLAG,)) + F.escape(body + struct.pack("<H", F.crc16(body))) + bytes((F.FLAG,))


def _stream(rng: random.Random) -> bytes:
    seq, parts = rng.randrange(0, 1 << 16), []
    for _ in range(rng.randrange(1, 6)):
        seq = (seq + rng.choice((1, 1, 1, 0, -1, 2, 0x8000))) & 0xFFFF
        parts.append(_frame(rng, seq))
        if rng.random() < 0.2:
            parts.append(parts[-1])  # a replay
    data = bytearray(b"".join(parts))
    for _ in range(rng.randrange(0, 4)):
        op, i = rng.randrange(6), rng.randrange(len(data) + 1)
        if op == 0 and i < len(data):
            data[i] ^= 1 << rng.randrange(8)
        elif op == 1:
            data.insert(i, rng.choice((F.FLAG, F.ESC, rng.randrange(256))))
        elif op == 2 and i < len(data):
            del data[i]
        elif op == 3:
            data = data[:i]
        elif op == 4:
            data[i:i] = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 80)))
        else:
            data[i:i] = bytes((F.FLAG,))
    return bytes(data)


@pytest.fixture(scope="module")
def streams():
    rng = random.Random(18)
    return [(_stream(rng), rng.random() < 0.8) for _ in range(STREAMS)]


def test_c_receiver_equals_the_python_decoder(tmp_path, streams):
    lib = _build(tmp_path)
    accepted = rejected = 0
    for data, replay in streams:
        c, py = _c_feed(lib, data, replay), _py_feed(data, replay)
        assert c == py, (data.hex(), replay, c, py)
        accepted += py[1][0]
        rejected += sum(py[1][1:])
    assert accepted > 500 and rejected > 1000  # both sides of the checks were exercised


def test_a_broken_receiver_is_caught(tmp_path, streams):
    """Negative control: the `n > len + 6` (body too long) check removed from the C receiver."""
    lib = _build(tmp_path, ("    if (n > len + 6u) return rx->cnt.malformed++, 0;\n", ""))
    assert any(_c_feed(lib, d, r) != _py_feed(d, r) for d, r in streams)
