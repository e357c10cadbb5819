"""Identification and reference signals, and the one reference grammar used by the CLI and experiments.

Every signal is a function of a time array ``t`` (seconds) that returns a float array of the same
shape. Randomness comes only from a seeded ``numpy.random.Generator``, so a signal is a pure
function of ``(t, parameters)``.

Paper A (Hall-sensor linearization, ``000_5da9eaf06bc4ebbb.txt``) identifies its ARX model (eq. 6)
with two signals, reproduced here exactly as its footnotes state them:

* multi-sine, footnote 1: ``i(t) = sum_k mu_k cos(omega_k t)``, "the average of 10 sinusoids with
  different frequencies selected uniformly within the range of 2 Hz to 5 Hz". Here
  ``mu_k = amp / n`` (the average), ``f_k ~ U(fmin, fmax)`` and phases ``phi_k ~ U(0, 2 pi)`` drawn
  from ``numpy.random.default_rng(seed)``: ``offset + (amp / n) sum_k cos(2 pi f_k t + phi_k)``.
* swept-sine, footnote 2: ``i(k) = A sin(1/2 (2 pi (f2 - f1) / n) k^2 + 2 pi f1 k)`` in samples with
  normalized frequencies; in seconds that is the linear sweep
  ``offset + amp sin(2 pi (fmin t + (fmax - fmin) t^2 / (2 T)))`` whose instantaneous frequency
  rises from ``fmin`` at ``t = 0`` to ``fmax`` at ``t = T`` (the duration), 2-5 Hz by default.

Grammar (see ``docs/sysid.md``): ``kind:key=value,key=value`` e.g. ``sine:amp=4,offset=20,freq=2.5``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from mract.errors import InputError

# Paper A's four tracking references on the dasa-hall bench (hall-tracking, the fixed-point vectors, the
# firmware and FPGA runs). Chosen here: paper A does not state amplitudes; 3..7 N m on the 10 N m clutch.
PAPER_A_REFERENCES = {
    "square": "square:amp=2,offset=5,freq=0.5",
    "sine-1hz": "sine:amp=2,offset=5,freq=1",
    "sine-5hz": "sine:amp=2,offset=5,freq=5",
    "multisine": "multisine:amp=2,offset=5,seed=3",
}

# --------------------------------------------------------------------------------------------------
# signal functions


def _t(t) -> np.ndarray:
    return np.asarray(t, dtype=float)


def step(t, amp: float = 1.0, t0: float = 0.0, offset: float = 0.0) -> np.ndarray:
    """Step: ``offset`` before ``t0``, ``offset + amp`` from ``t0`` on."""
    t = _t(t)
    return offset + amp * (t >= t0).astype(float)


def square(t, amp: float = 1.0, offset: float = 0.0, freq: float = 1.0) -> np.ndarray:
    """Square wave ``offset + amp`` for the first half of each period ``1/freq``, ``offset - amp`` after."""
    t = _t(t)
    frac = np.mod(t * freq, 1.0)
    return offset + amp * np.where(frac < 0.5, 1.0, -1.0)


def sine(t, amp: float = 1.0, offset: float = 0.0, freq: float = 1.0, phase: float = 0.0) -> np.ndarray:
    """Sine ``offset + amp sin(2 pi freq t + phase)``."""
    t = _t(t)
    return offset + amp * np.sin(2.0 * math.pi * freq * t + phase)


def multisine_components(n: int = 10, fmin: float = 2.0, fmax: float = 5.0, seed: int = 0):
    """Frequencies (Hz, uniform in [fmin, fmax]) and phases (rad, uniform in [0, 2 pi)) of the multi-sine.

    Both come from ``numpy.random.default_rng(seed)``: frequencies first, then phases.
    """
    rng = np.random.default_rng(seed)
    freqs = rng.uniform(fmin, fmax, size=n)
    phases = rng.uniform(0.0, 2.0 * math.pi, size=n)
    return freqs, phases


def multisine(t, amp: float = 1.0, offset: float = 0.0, n: int = 10, fmin: float = 2.0, fmax: float = 5.0,
              seed: int = 0) -> np.ndarray:
    """Paper A footnote 1: the average of ``n`` cosines, ``offset + (amp/n) sum_k cos(2 pi f_k t + phi_k)``.

    ``f_k`` uniform in ``[fmin, fmax]`` (2-5 Hz in paper A), phases uniform; both seeded. Its peak
    never exceeds ``amp`` (each term is at most ``amp/n``).
    """
    t = _t(t)
    freqs, phases = multisine_components(n, fmin, fmax, seed)
    arg = 2.0 * math.pi * np.multiply.outer(t, freqs) + phases
    return offset + amp * np.cos(arg).mean(axis=-1)


def _linear_sweep_phase(t: np.ndarray, f0: float, f1: float, duration: float) -> np.ndarray:
    """Phase (rad) of a linear sweep f0 -> f1 over [0, duration]; frequency stays at f1 after it."""
    tc = np.clip(t, None, duration)
    phase = 2.0 * math.pi * (f0 * tc + (f1 - f0) * tc * tc / (2.0 * duration))
    return phase + 2.0 * math.pi * f1 * np.maximum(t - duration, 0.0)


def sweptsine(t, amp: float = 1.0, offset: float = 0.0, fmin: float = 2.0, fmax: float = 5.0,
              duration: float | None = None) -> np.ndarray:
    """Paper A footnote 2: ``offset + amp sin(2 pi (fmin t + (fmax - fmin) t^2 / (2 T)))``.

    A linear sweep from ``fmin`` to ``fmax`` (2-5 Hz in paper A) over ``T = duration`` seconds
    (default: up to the last time in ``t``); after ``T`` it stays at ``fmax`` with continuous phase.
    """
    t = _t(t)
    T = float(duration) if duration is not None else float(np.max(t)) if t.size else 1.0
    if T <= 0.0:
        T = 1.0
    return offset + amp * np.sin(_linear_sweep_phase(t, fmin, fmax, T))


def chirp(t, amp: float = 1.0, offset: float = 0.0, f0: float = 0.1, f1: float = 10.0, duration: float = 10.0,
          method: str = "linear") -> np.ndarray:
    """Chirp ``offset + amp sin(phi(t))`` from ``f0`` to ``f1`` over ``duration``; constant ``f1`` after.

    ``method="linear"``: ``phi = 2 pi (f0 t + (f1 - f0) t^2 / (2 T))``.
    ``method="log"`` (exponential sweep): ``phi = 2 pi f0 T (k^(t/T) - 1) / ln k`` with ``k = f1/f0``.
    """
    t = _t(t)
    if method == "linear":
        phase = _linear_sweep_phase(t, f0, f1, duration)
    elif method == "log":
        k = f1 / f0
        tc = np.clip(t, None, duration)
        if abs(math.log(k)) < 1e-12:
            phase = 2.0 * math.pi * f0 * tc
        else:
            phase = 2.0 * math.pi * f0 * duration * (np.power(k, tc / duration) - 1.0) / math.log(k)
        phase = phase + 2.0 * math.pi * f1 * np.maximum(t - duration, 0.0)
    else:
        raise InputError("chirp.method", method, "linear or log")
    return offset + amp * np.sin(phase)


# maximal-length LFSR feedback taps (bit positions, 1-based), Xilinx XAPP052 table
_LFSR_TAPS = {2: (2, 1), 3: (3, 2), 4: (4, 3), 5: (5, 3), 6: (6, 5), 7: (7, 6), 8: (8, 6, 5, 4), 9: (9, 5),
              10: (10, 7), 11: (11, 9), 12: (12, 6, 4, 1), 13: (13, 4, 3, 1), 14: (14, 5, 3, 1), 15: (15, 14),
              16: (16, 15, 13, 4)}


def lfsr_sequence(bits: int, seed: int = 1) -> np.ndarray:
    """One period (``2**bits - 1`` chips) of a maximal-length LFSR sequence of 0/1 values.

    Fibonacci LFSR with the XAPP052 taps; ``seed`` picks the (nonzero) start state, i.e. the shift.
    """
    taps = _LFSR_TAPS[bits]
    length = (1 << bits) - 1
    state = seed % length + 1  # 1 .. 2**bits - 1, never the all-zero lock-up state
    out = np.empty(length, dtype=np.int8)
    for k in range(length):
        out[k] = state & 1
        fb = 0
        for tap in taps:
            fb ^= (state >> (bits - tap)) & 1
        state = (state >> 1) | (fb << (bits - 1))
    return out


def prbs(t, amp: float = 1.0, offset: float = 0.0, period: float = 0.01, seed: int = 0,
         bits: int | None = None) -> np.ndarray:
    """Pseudo-random binary sequence ``offset +- amp``, each chip held for ``period`` seconds.

    With ``bits`` (2-16): a maximal-length LFSR sequence, repeating every ``(2**bits - 1) period``
    seconds, start state from ``seed``. Without: independent fair chips from
    ``default_rng(seed).random`` (the chip at ``t`` is the same whatever the length of ``t``).
    Chip ``k`` covers ``[k period, (k+1) period)``; ``t`` must be >= 0.
    """
    t = _t(t)
    if t.size == 0:
        return np.empty_like(t)
    if np.min(t) < 0.0:
        raise InputError("prbs.t", float(np.min(t)), "times >= 0")
    idx = np.floor(t / period + 1e-9).astype(np.int64)
    if bits is not None:
        chips = lfsr_sequence(int(bits), int(seed))
        values = chips[idx % chips.size].astype(float)
    else:
        chips = np.random.default_rng(seed).random(int(idx.max()) + 1) < 0.5
        values = chips[idx].astype(float)
    return offset + amp * (2.0 * values - 1.0)


# --------------------------------------------------------------------------------------------------
# the reference grammar


@dataclass(frozen=True)
class _Key:
    kind: str  # "float" | "int" | "str"
    default: object
    check: Callable[[object, dict], str | None] | None = None  # -> None if ok, else the "allowed" text
    allowed: str = "a finite number"
    doc: str = ""


def _pos(allowed="a number > 0"):
    return lambda v, p: None if v > 0 else allowed


def _nonneg_int(v, p):
    return None if v >= 0 else "an integer >= 0"


def _fmax_check(lo_key):
    def check(v, p):
        lo = p.get(lo_key)
        if v <= 0:
            return "a number > 0"
        if lo is not None and v <= lo:
            return f"a number > {lo_key} ({_fmt(lo)})"
        return None
    return check


_NUM = "a finite number"

_SPECS: dict[str, dict[str, _Key]] = {
    "step": {
        "amp": _Key("float", 1.0, doc="step height"),
        "t0": _Key("float", 0.0, doc="step time, s"),
        "offset": _Key("float", 0.0, doc="value before the step"),
    },
    "square": {
        "amp": _Key("float", 1.0, doc="half peak-to-peak"),
        "offset": _Key("float", 0.0),
        "freq": _Key("float", 1.0, _pos(), "a number > 0", "Hz"),
    },
    "sine": {
        "amp": _Key("float", 1.0),
        "offset": _Key("float", 0.0),
        "freq": _Key("float", 1.0, _pos(), "a number > 0", "Hz"),
        "phase": _Key("float", 0.0, doc="rad"),
    },
    "multisine": {
        "n": _Key("int", 10, lambda v, p: None if v >= 1 else "an integer >= 1", "an integer >= 1",
                  "number of sinusoids"),
        "fmin": _Key("float", 2.0, _pos(), "a number > 0", "Hz"),
        "fmax": _Key("float", 5.0, _fmax_check("fmin"), "a number > fmin", "Hz"),
        "amp": _Key("float", 1.0, doc="peak bound; each term has amp/n"),
        "offset": _Key("float", 0.0),
        "seed": _Key("int", 0, _nonneg_int, "an integer >= 0"),
    },
    "sweptsine": {
        "amp": _Key("float", 1.0),
        "offset": _Key("float", 0.0),
        "fmin": _Key("float", 2.0, _pos(), "a number > 0", "Hz"),
        "fmax": _Key("float", 5.0, _fmax_check("fmin"), "a number > fmin", "Hz"),
        "duration": _Key("float", 10.0, _pos(), "a number > 0", "s"),
    },
    "prbs": {
        "amp": _Key("float", 1.0),
        "offset": _Key("float", 0.0),
        "period": _Key("float", 0.01, _pos(), "a number > 0", "chip length, s"),
        "seed": _Key("int", 0, _nonneg_int, "an integer >= 0"),
        "bits": _Key("int", None, lambda v, p: None if 2 <= v <= 16 else "an integer in 2..16",
                     "an integer in 2..16", "LFSR length; omit for seeded random chips"),
    },
    "chirp": {
        "amp": _Key("float", 1.0),
        "offset": _Key("float", 0.0),
        "f0": _Key("float", 0.1, _pos(), "a number > 0", "start frequency, Hz"),
        "f1": _Key("float", 10.0, _pos(), "a number > 0", "end frequency, Hz"),
        "duration": _Key("float", 10.0, _pos(), "a number > 0", "s"),
        "method": _Key("str", "linear", lambda v, p: None if v in ("linear", "log") else "linear or log",
                       "linear or log"),
    },
}

_FUNCS: dict[str, Callable[..., np.ndarray]] = {
    "step": step, "square": square, "sine": sine, "multisine": multisine, "sweptsine": sweptsine,
    "prbs": prbs, "chirp": chirp,
}

KINDS = tuple(sorted(_SPECS))


def _fmt(v) -> str:
    """Shortest text that parses back to exactly ``v`` (``4.0`` -> ``4``)."""
    if isinstance(v, str):
        return v
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(int(v))
    r = repr(float(v))
    return r[:-2] if r.endswith(".0") else r


@dataclass(frozen=True, eq=True)
class Reference:
    """A parsed reference signal: ``name`` (the kind), ``params`` (every key, defaults filled in).

    ``ref(t)`` evaluates it; ``str(ref)`` gives the canonical grammar text, which
    ``parse_reference`` turns back into an equal ``Reference``.
    """

    name: str
    params: dict = field(default_factory=dict)

    def __call__(self, t) -> np.ndarray:
        kwargs = {k: v for k, v in self.params.items() if v is not None}
        return _FUNCS[self.name](t, **kwargs)

    def __hash__(self) -> int:
        return hash((self.name, tuple(sorted(self.params.items()))))

    def __str__(self) -> str:
        parts = [f"{k}={_fmt(v)}" for k, v in self.params.items() if v is not None]
        return self.name + (":" + ",".join(parts) if parts else "")

    def describe(self) -> str:
        """One line for humans, e.g. ``sine: amp=4, offset=20, freq=2.5 Hz, phase=0 rad``."""
        spec = _SPECS[self.name]
        parts = []
        for k, v in self.params.items():
            if v is None:
                continue
            unit = spec[k].doc if spec[k].doc in ("Hz", "s", "rad") else ""
            parts.append(f"{k}={_fmt(v)}" + (f" {unit}" if unit else ""))
        if self.name == "multisine":
            parts.append("(paper A footnote 1: average of n cosines)")
        elif self.name == "sweptsine":
            parts.append("(paper A footnote 2: linear sweep)")
        return f"{self.name}: " + ", ".join(parts)


def _parse_value(text: str, key: _Key, fieldname: str):
    if key.kind == "str":
        return text
    if key.kind == "int":
        try:
            f = float(text)
        except ValueError:
            raise InputError(fieldname, text, key.allowed if "integer" in key.allowed else "an integer") from None
        if not math.isfinite(f) or f != int(f):
            raise InputError(fieldname, text, key.allowed if "integer" in key.allowed else "an integer")
        return int(f)
    try:
        v = float(text)
    except ValueError:
        raise InputError(fieldname, text, key.allowed) from None
    if not math.isfinite(v):
        raise InputError(fieldname, text, key.allowed)
    return v


def parse_reference(text: str, field: str = "reference") -> Reference:
    """Parse ``kind[:key=value,...]`` into a ``Reference``; every fault is an ``InputError``.

    ``field`` prefixes the error field names (``reference.freq``), so a config can pass its own key.
    Kinds and keys: see ``KINDS`` and ``reference_help()``.
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError(field, text, "kind[:key=value,...] with kind one of " + ", ".join(KINDS))
    kind, _, rest = text.strip().partition(":")
    kind = kind.strip().lower()
    if kind not in _SPECS:
        raise InputError(field, kind, "one of " + ", ".join(KINDS))
    spec = _SPECS[kind]
    given: dict[str, str] = {}
    if rest.strip():
        for part in rest.split(","):
            k, eq, v = part.partition("=")
            k, v = k.strip(), v.strip()
            if not eq or not k or not v:
                raise InputError(field, part.strip(), f"key=value pairs separated by commas, e.g. {kind}:"
                                 + ",".join(f"{kk}=..." for kk in list(spec)[:2]))
            if k not in spec:
                raise InputError(f"{field}.{k}", v, f"keys of {kind}: " + ", ".join(spec))
            if k in given:
                raise InputError(f"{field}.{k}", v, "each key once")
            given[k] = v
    params: dict = {}
    for k, key in spec.items():
        params[k] = _parse_value(given[k], key, f"{field}.{k}") if k in given else key.default
    for k, key in spec.items():
        v = params[k]
        if v is not None and key.check is not None:
            msg = key.check(v, params)
            if msg is not None:
                raise InputError(f"{field}.{k}", given.get(k, _fmt(v)), msg)
    return Reference(kind, params)


def reference_help() -> str:
    """The grammar as text: one line per kind with its keys and defaults."""
    lines = []
    for kind, spec in _SPECS.items():
        keys = ", ".join(f"{k}={_fmt(key.default) if key.default is not None else '(none)'}" for k, key in spec.items())
        lines.append(f"{kind}: {keys}")
    return "\n".join(lines)
