"""The golden-vector text format (docs/fixed-point.md, "Golden vectors").

One file per chain, plain ASCII, one record per line, integers in decimal, fields split by single
spaces, so a C test reads it with fgets + strtol::

    # comment
    chain paper-a
    inputs hall_code t_ref
    outputs t_s t_hat i_cmd integ d
    case NAME
    param FIELD V1 [V2 ...]          (every field of the parameter block, in block order)
    init CODE                        (what init returns: 0, or a negative error code)
    step IN1 IN2 ... OUT1 OUT2 ...   (one control update after init, state carried over)
    end

A case with a non-zero init has no step lines.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mract.errors import InputError

CHAINS = ("paper-a", "paper-c", "coil", "mract")  # one file vectors/<chain>.txt each, in this order


@dataclass
class Case:
    name: str
    params: dict  # field -> int or list of int, in block order
    init: int
    rows: list = field(default_factory=list)  # (inputs tuple, outputs tuple)


@dataclass
class VectorFile:
    chain: str
    inputs: tuple
    outputs: tuple
    cases: list


def _ints(v) -> str:
    return " ".join(str(int(x)) for x in v) if isinstance(v, (list, tuple)) else str(int(v))


def dumps(vf: VectorFile, header: str = "") -> str:
    out = [f"# {line}".rstrip() for line in header.splitlines()]
    out += [f"chain {vf.chain}", "inputs " + " ".join(vf.inputs), "outputs " + " ".join(vf.outputs)]
    for c in vf.cases:
        out.append(f"case {c.name}")
        out += [f"param {k} {_ints(v)}" for k, v in c.params.items()]
        out.append(f"init {c.init}")
        out += ["step " + _ints(list(i) + list(o)) for i, o in c.rows]
        out.append("end")
    return "\n".join(out) + "\n"


def loads(text: str, source: str = "vectors") -> VectorFile:
    chain, ins, outs, cases, cur = None, (), (), [], None
    for n, line in enumerate(text.splitlines(), 1):
        if not line or line.startswith("#"):
            continue
        key, _, rest = line.partition(" ")
        try:
            if key == "chain":
                chain = rest
            elif key == "inputs":
                ins = tuple(rest.split())
            elif key == "outputs":
                outs = tuple(rest.split())
            elif key == "case":
                cur = Case(rest, {}, 0)
            elif key == "param":
                name, *vals = rest.split()
                v = [int(x) for x in vals]
                cur.params[name] = v if len(v) > 1 else v[0]
            elif key == "init":
                cur.init = int(rest)
            elif key == "step":
                v = [int(x) for x in rest.split()]
                if len(v) != len(ins) + len(outs):
                    raise ValueError(f"{len(v)} numbers")
                cur.rows.append((tuple(v[:len(ins)]), tuple(v[len(ins):])))
            elif key == "end":
                cases.append(cur)
                cur = None
            else:
                raise ValueError(f"unknown record {key!r}")
        except (ValueError, AttributeError) as exc:
            raise InputError(f"{source}:{n}", line[:60], f"a record of the vector format ({exc})") from None
    if chain is None or cur is not None:
        raise InputError(source, "incomplete file", "a chain line and every case closed by end")
    return VectorFile(chain, ins, outs, cases)


def read(path: Path) -> VectorFile:
    path = Path(path)
    if not path.is_file():
        raise InputError("vectors", str(path), "an existing vector file")
    return loads(path.read_text(), str(path))
