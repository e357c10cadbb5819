"""`controller.toml` for `mract bench`: the integer parameter blocks a device is given.

    chain = "paper-a"            # the controller chain (docs/protocol.md's chain ids)
    [params]                     # its block, field names and order of docs/fixed-point.md
    adc_bits = 12
    poly_c = [651, 25876, 87250, -112925, 78903]
    ...
    [clutch]                     # optional: the clutch state machine's block (firmware/targets/app/clutch.h)
    overspeed = 2147483647
    ...

`mract bench` writes one (derived from the identified virtual bench) when none is given, so the
file that was uploaded is always in the run's folder.
"""

from __future__ import annotations

import tomllib
from dataclasses import fields
from pathlib import Path

from mract.errors import InputError

# firmware/targets/app/clutch.h, enum clutch_param (the block's word order) and clutch_default_params
CLUTCH_FIELDS = ("overspeed", "collision_torque", "collision_ticks", "isense_zero", "overcurrent", "demag_amp",
                 "demag_decay_q15", "demag_half_ticks", "demag_min", "demag_trigger", "duty_per_a", "isense_gain")
INT32 = (-(2 ** 31), 2 ** 31 - 1)


def chain_fields(chain: str) -> list[tuple[str, int]]:
    """(field, word count) of a chain's block, in order (the C struct's words; the mract chain's
    maps flattened as `<map>_n`, `<map>_y`, `<map>_x`, `<map>_s`, `<map>_s_f`)."""
    from mract.fx.oracle import MAP_MAX, CoilParams, FxMap, MractParams, PaperAParams, PaperCParams

    blocks = {"paper-a": PaperAParams, "mract": MractParams, "paper-c": PaperCParams, "coil": CoilParams}
    if chain not in blocks:
        raise InputError("controller.chain", chain, "one of " + ", ".join(blocks))
    sizes = {"poly_c": 5, "poly_f": 5, "arx_a": 4, "arx_b": 4}
    per_map = {"n": 1, "y": MAP_MAX, "x": MAP_MAX, "s": MAP_MAX - 1, "s_f": MAP_MAX - 1}
    out = []
    for f in fields(blocks[chain]):
        if f.type in (FxMap, "FxMap"):
            out += [(f"{f.name}_{g.name}", per_map[g.name]) for g in fields(FxMap)]
        else:
            out.append((f.name, sizes.get(f.name, 1)))
    return out


def _word(field: str, v) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not INT32[0] <= v <= INT32[1]:
        raise InputError(field, v, "an int32 integer")
    return v


def _words(table: dict, layout: list[tuple[str, int]], where: str) -> list[int]:
    unknown = sorted(set(table) - {n for n, _ in layout})
    if unknown:
        raise InputError(f"{where}.{unknown[0]}", table[unknown[0]], "one of " + ", ".join(n for n, _ in layout))
    words = []
    for name, n in layout:
        if name not in table:
            raise InputError(f"{where}.{name}", None, "a value (every field of the block is required)")
        v = table[name]
        if n == 1:
            words.append(_word(f"{where}.{name}", v))
        elif not isinstance(v, list) or len(v) != n:
            raise InputError(f"{where}.{name}", v, f"a list of {n} integers")
        else:
            words += [_word(f"{where}.{name}", x) for x in v]
    return words


def load(path: str | Path) -> tuple[str, list[int], list[int] | None]:
    """(chain, its block's words, the clutch block's words or None)."""
    p = Path(path)
    try:
        doc = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise InputError("controller", str(p), "an existing controller.toml") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError("controller", str(p), f"valid TOML ({exc})") from None
    extra = sorted(set(doc) - {"chain", "params", "clutch"})
    if extra:
        raise InputError(f"controller.{extra[0]}", doc[extra[0]], "chain, [params], [clutch]")
    chain = doc.get("chain")
    layout = chain_fields(chain)
    if not isinstance(doc.get("params"), dict):
        raise InputError("controller.params", doc.get("params"), "a [params] table")
    words = _words(doc["params"], layout, "params")
    clutch = None
    if "clutch" in doc:
        if not isinstance(doc["clutch"], dict):
            raise InputError("controller.clutch", doc["clutch"], "a [clutch] table")
        clutch = _words(doc["clutch"], [(n, 1) for n in CLUTCH_FIELDS], "clutch")
    return chain, words, clutch


def dumps(chain: str, params, header: str = "") -> str:
    """A controller.toml for a parameter dataclass (e.g. fx.oracle.PaperAParams; MractParams'
    maps as their flattened fields)."""
    lines = [f"# {s}" for s in header.splitlines()] + [f'chain = "{chain}"', "", "[params]"]
    for name, v in params.to_dict().items():  # field order; the mract chain's maps flattened
        text = "[" + ", ".join(str(int(x)) for x in v) + "]" if isinstance(v, (list, tuple)) else str(int(v))
        lines.append(f"{name} = {text}")
    return "\n".join(lines) + "\n"
