"""Signals and the reference grammar (paper A footnotes 1-2 for multi-sine and swept-sine)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mract.errors import InputError
from mract.sim import signals as sg
from mract.sim.signals import KINDS, Reference, parse_reference


def test_multisine_has_ten_components_in_band_and_is_seeded():
    freqs, phases = sg.multisine_components(10, 2.0, 5.0, seed=3)
    assert freqs.shape == (10,) and phases.shape == (10,)
    assert np.all((freqs >= 2.0) & (freqs <= 5.0))
    assert np.all((phases >= 0) & (phases < 2 * math.pi))
    f2, p2 = sg.multisine_components(10, 2.0, 5.0, seed=3)
    assert np.array_equal(freqs, f2) and np.array_equal(phases, p2)
    f3, _ = sg.multisine_components(10, 2.0, 5.0, seed=4)
    assert not np.array_equal(freqs, f3)

    fs, T = 100.0, 400.0
    t = np.arange(int(fs * T)) / fs
    s = sg.multisine(t, amp=3.0, offset=1.0, n=10, fmin=2.0, fmax=5.0, seed=3)
    assert np.array_equal(s, sg.multisine(t, amp=3.0, offset=1.0, seed=3))  # defaults: n=10, 2-5 Hz
    # average of 10 cosines: the peak deviation never exceeds amp
    assert np.max(np.abs(s - 1.0)) <= 3.0 + 1e-12
    # independent check via the spectrum: the power sits in 2-5 Hz, in 10 separated lines
    spec = np.abs(np.fft.rfft((s - 1.0) * np.hanning(t.size))) ** 2
    f = np.fft.rfftfreq(t.size, 1 / fs)
    band = (f >= 1.95) & (f <= 5.05)
    assert spec[band].sum() / spec.sum() > 0.999
    order = np.sort(freqs)
    assert np.min(np.diff(order)) > 4 / T  # lines resolvable at this record length for seed 3
    for fk in freqs:
        near = np.abs(f - fk) < 2 / T
        assert spec[near].max() > 0.2 * spec.max()  # each of the 10 lines is present


def test_sweptsine_sweeps_2_to_5_hz():
    fs, T = 1000.0, 20.0
    t = np.arange(int(fs * T)) / fs
    s = sg.sweptsine(t, amp=2.0, offset=0.0, fmin=2.0, fmax=5.0, duration=T)
    assert np.max(np.abs(s)) <= 2.0 + 1e-12
    # instantaneous frequency from the zero crossings: half a period between neighbours
    zc = t[np.flatnonzero(np.diff(np.signbit(s)))]
    f_inst = 0.5 / np.diff(zc)
    mid = 0.5 * (zc[1:] + zc[:-1])
    expected = 2.0 + 3.0 * mid / T
    assert np.max(np.abs(f_inst - expected)) < 0.05
    assert f_inst[0] < 2.1 and f_inst[-1] > 4.9  # covers the band, from the first to the last half-period


def test_chirp_linear_and_log_frequency_laws():
    fs, T = 2000.0, 10.0
    t = np.arange(int(fs * T)) / fs
    laws = {"linear": lambda tm: 1.0 + 19.0 * tm / T, "log": lambda tm: 20.0 ** (tm / T)}
    for method, law in laws.items():
        s = sg.chirp(t, amp=1.5, f0=1.0, f1=20.0, duration=T, method=method)
        assert np.max(np.abs(s)) <= 1.5 + 1e-12
        zc = t[np.flatnonzero(np.diff(np.signbit(s)))]
        f_inst = 0.5 / np.diff(zc)
        mid = 0.5 * (zc[1:] + zc[:-1])
        assert np.max(np.abs(f_inst / law(mid) - 1.0)) < 0.03, method
        assert f_inst[-1] > 19.0
    with pytest.raises(InputError):
        sg.chirp(t, method="cubic")


def test_step_square_sine():
    t = np.array([0.0, 0.2, 0.49, 0.5, 0.99, 1.0, 1.2])
    assert np.array_equal(sg.step(t, amp=2, t0=0.5, offset=1), [1, 1, 1, 3, 3, 3, 3])
    assert np.array_equal(sg.square(t, amp=2, offset=1, freq=1), [3, 3, 3, -1, -1, 3, 3])
    assert sg.sine(np.array([0.25]), amp=4, offset=20, freq=1)[0] == pytest.approx(24)


@pytest.mark.parametrize("bits", range(2, 11))
def test_prbs_lfsr_is_maximal_length(bits):
    seq = sg.lfsr_sequence(bits, seed=5)
    L = (1 << bits) - 1
    assert seq.size == L and seq.sum() == 1 << (bits - 1)  # m-sequence: 2^(b-1) ones
    for p in range(1, L):
        if L % p == 0:
            assert not np.array_equal(seq, np.roll(seq, p))


def test_prbs_holds_chips_and_is_seeded():
    period = 0.05
    t = np.arange(0, 10, 0.01)
    s = sg.prbs(t, amp=2.0, offset=1.0, period=period, seed=7)
    assert set(np.unique(s)) <= {-1.0, 3.0}
    chips = s.reshape(-1, 5)  # 5 samples per chip
    assert np.all(chips == chips[:, :1])
    # the chip at t does not depend on how long t is
    assert np.array_equal(sg.prbs(t[:300], amp=2.0, offset=1.0, period=period, seed=7), s[:300])
    assert not np.array_equal(sg.prbs(t, amp=2.0, offset=1.0, period=period, seed=8), s)
    m = sg.prbs(t, period=0.01, bits=5)
    assert np.array_equal(m[:31], m[31:62])  # LFSR repeats every 2^5 - 1 chips
    with pytest.raises(InputError):
        sg.prbs(np.array([-1.0, 0.0]))


def test_grammar_examples_and_call():
    r = parse_reference("sine:amp=4,offset=20,freq=2.5")
    assert r.name == "sine" and r.params["amp"] == 4 and r.params["freq"] == 2.5 and r.params["phase"] == 0
    t = np.linspace(0, 1, 11)
    assert np.array_equal(r(t), sg.sine(t, amp=4, offset=20, freq=2.5))
    assert "2.5 Hz" in r.describe()
    m = parse_reference("multisine:n=10,fmin=2,fmax=5,amp=3,offset=0,seed=1")
    assert np.array_equal(m(t), sg.multisine(t, amp=3, offset=0, n=10, fmin=2, fmax=5, seed=1))
    assert "footnote 1" in m.describe()
    assert parse_reference("step:amp=2,t0=0.5")(np.array([0.4, 0.6])).tolist() == [0, 2]
    assert parse_reference("prbs:amp=1,offset=0,period=0.1,seed=2,bits=7").params["bits"] == 7
    assert parse_reference("prbs").params["bits"] is None
    assert parse_reference("sweptsine:amp=1,offset=0,fmin=2,fmax=5,duration=8").params["duration"] == 8
    assert parse_reference(" Chirp : method=log , f0=0.5 ").params["method"] == "log"


_values = st.floats(min_value=0.01, max_value=1e4, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(KINDS), data=st.data())
def test_grammar_round_trip(kind, data):
    spec = sg._SPECS[kind]
    parts = []
    for key, k in spec.items():
        if not data.draw(st.booleans()):
            continue
        if k.kind == "str":
            v = data.draw(st.sampled_from(["linear", "log"]))
        elif k.kind == "int":
            v = str(data.draw(st.integers(min_value=2, max_value=16)))
        elif key == "fmax":
            v = repr(data.draw(st.floats(min_value=6.0, max_value=50.0)))
        elif key in ("fmin",):
            v = repr(data.draw(st.floats(min_value=0.1, max_value=4.9)))  # below the default fmax
        else:
            v = repr(data.draw(_values))
        parts.append(f"{key}={v}")
    text = kind + (":" + ",".join(parts) if parts else "")
    r = parse_reference(text)
    again = parse_reference(str(r))
    assert again == r and hash(again) == hash(r)
    t = np.linspace(0, 2, 50)
    assert np.array_equal(again(t), r(t), equal_nan=True)


@pytest.mark.parametrize("text, field, value, allowed_part", [
    ("triangle:amp=1", "reference", "triangle", "sine"),
    ("sine:fr=1", "reference.fr", "1", "keys of sine: amp, offset, freq, phase"),
    ("sine:freq=abc", "reference.freq", "abc", "a number > 0"),
    ("sine:freq=-2", "reference.freq", "-2", "a number > 0"),
    ("sine:amp=nan", "reference.amp", "nan", "finite"),
    ("sine:amp", "reference", "amp", "key=value"),
    ("sine:amp=1,amp=2", "reference.amp", "2", "each key once"),
    ("multisine:n=2.5", "reference.n", "2.5", "integer"),
    ("multisine:fmin=6", "reference.fmax", "5", "> fmin"),
    ("prbs:bits=40", "reference.bits", "40", "2..16"),
    ("chirp:method=cubic", "reference.method", "cubic", "linear or log"),
    ("", "reference", "", "kind"),
])
def test_grammar_errors_name_field_value_allowed(text, field, value, allowed_part):
    with pytest.raises(InputError) as exc:
        parse_reference(text)
    e = exc.value
    assert e.field == field and e.value == value and allowed_part in e.allowed
    assert "\n" not in str(e)


def test_grammar_field_prefix():
    with pytest.raises(InputError) as exc:
        parse_reference("sine:freq=x", field="experiment.reference")
    assert exc.value.field == "experiment.reference.freq"


def test_reference_is_a_value():
    a = parse_reference("square:amp=1,freq=2")
    b = Reference("square", {"amp": 1.0, "offset": 0.0, "freq": 2.0})
    assert a == b and str(a) == "square:amp=1,offset=0,freq=2"
