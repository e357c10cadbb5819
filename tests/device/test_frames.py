"""The Python frame codec: explicit expectations per vector case, round trips, and the C codec on the
same checked-in vectors."""

import shutil
import struct
import subprocess
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mract.device import frames as F
from mract.device import vectors

ROOT = Path(__file__).resolve().parents[2]

# case -> (ok, crc, truncated, malformed, replayed), stated from docs/protocol.md, not from the decoder
EXPECTED = {
    "all-types": (11, 0, 0, 0, 0),
    "empty-frames-ignored": (1, 0, 0, 0, 0),
    "noise-before-first-frame": (1, 0, 1, 0, 0),
    "bad-crc": (1, 1, 0, 0, 0),
    "payload-bit-flip": (1, 1, 0, 0, 0),
    "truncated-then-good": (1, 0, 1, 0, 0),
    "truncated-header": (1, 0, 1, 0, 0),
    "len-longer-than-body": (0, 0, 1, 0, 0),
    "len-shorter-than-body": (0, 0, 0, 1, 0),
    "len-over-64": (0, 0, 0, 1, 0),
    "unknown-type": (1, 0, 0, 1, 0),
    "wrong-length-for-type": (1, 0, 0, 1, 0),
    "overrun-no-delimiter": (1, 0, 0, 1, 0),
    "escape-before-delimiter": (1, 0, 0, 1, 0),
    "replayed": (3, 0, 0, 0, 2),
    "seq-zero-is-old": (1, 0, 0, 0, 1),
    "seq-window-and-wrap": (5, 0, 0, 0, 1),
    "ping-not-sequence-checked": (4, 0, 0, 0, 1),
    "replay-check-off": (3, 0, 0, 0, 0),
    "variable-length-body-too-long": (1, 0, 0, 1, 0),
}


def test_crc_check_value():
    assert F.crc16(b"123456789") == 0x29B1


@pytest.mark.parametrize("name,replay,wire", vectors._cases(), ids=[c[0] for c in vectors._cases()])
def test_decoder_counts_every_case(name, replay, wire):
    dec = F.Decoder(check_replay=replay)
    got = dec.feed(wire)
    c = dec.counts
    assert (c["ok"], c["crc"], c["truncated"], c["malformed"], c["replayed"]) == EXPECTED[name]
    assert len(got) == c["ok"]


def test_byte_at_a_time_equals_whole_stream():
    wire = b"".join(w for _, _, w in vectors._cases())
    a, b = F.Decoder(), F.Decoder()
    whole = a.feed(wire)
    single = [f for i in range(len(wire)) for f in b.feed(wire[i:i + 1])]
    assert whole == single and a.counts == b.counts


def test_rejected_frames_are_not_delivered():
    good = F.encode(F.COMMAND, 1, F.command_payload(F.CMD_ENGAGE))
    corrupt = bytearray(F.encode(F.COMMAND, 2, F.command_payload(F.CMD_DEMAG)))
    corrupt[6] ^= 0xFF
    dec = F.Decoder()
    got = dec.feed(good + bytes(corrupt) + good)  # the second `good` is a replay
    assert [f.payload[0] for f in got] == [F.CMD_ENGAGE]
    assert dec.rejected == 2


@settings(max_examples=200, deadline=None)
@given(st.sampled_from([(F.SAMPLE, 4, 4), (F.PARAM, 2, 6), (F.OUTPUT, 14, 4)]), st.integers(1, 10),
       st.integers(0, 0xFFFF), st.binary(min_size=64, max_size=64))
def test_round_trip_any_bytes(kind, n, seq, blob):
    ftype, base, unit = kind
    payload = blob[:base + unit * n]
    if ftype == F.PARAM:
        payload = bytes((0, n)) + payload[2:]
    dec = F.Decoder(check_replay=False)
    (frame,) = dec.feed(F.encode(ftype, seq, payload))
    assert (frame.type, frame.seq, frame.payload) == (ftype, seq, payload)


def test_encoder_refuses_bad_payloads():
    with pytest.raises(ValueError):
        F.encode(F.COMMAND, 1, b"\x01")
    with pytest.raises(ValueError):
        F.encode(0x42, 1, b"")


def test_checked_in_vectors_are_current():
    assert vectors.PATH.read_text() == vectors.generate()


def test_payload_helpers():
    out = struct.pack("<IBBhhI", 7, 1, 0, -3, 4, 99) + struct.pack("<2i", -1, 2)
    o = F.parse_output(out)
    assert (o.tick, o.state, o.duty, o.step_insns, o.outputs) == (7, 1, (-3, 4), 99, (-1, 2))
    assert F.parse_ack(struct.pack("<HBB", 5, F.COMMIT, 16)) == (5, F.COMMIT, 16)


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")
def test_c_codec_matches_vectors(tmp_path):
    """The C encoder and receiver (with ASan + UBSan) on the same vectors."""
    src = ROOT / "firmware" / "protocol"
    exe = tmp_path / "test_frames"
    subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-fsanitize=address,undefined",
                    "-fno-sanitize-recover=all", "-g", str(src / "mract_proto.c"), str(src / "test_frames.c"),
                    "-o", str(exe)], check=True)
    res = subprocess.run([str(exe)], stdin=vectors.PATH.open("rb"), capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    n = len(vectors._messages()) + len(vectors._cases())
    assert f"frame vectors: {n}/{n} matched" in res.stdout
