"""The three boundary equalities of the fixed-point spec (issue 18 item 6) have golden vectors that
can fail: the map inverse's `y_k <= w` at a breakpoint, the hysteresis `dv > dv_th` at equality and
paper-c's `over` (`E_k > lambda_max`) at equality. Each mutant of the Python oracle (`<=` -> `<`,
`>` -> `>=`, `>` -> `>=`) replays its boundary case wrong, and the oracle as it is replays it right.
The C library's same mutants are killed by the same vectors in scripts/mutation.py's C run
(docs/testing.md)."""

import inspect
import sys
import types
from pathlib import Path

import pytest

from mract.fx import oracle as fx
from mract.fx import vectors as vfmt

VECTORS = Path(__file__).resolve().parents[2] / "vectors"
MUTANTS = {  # name: (source line as written, mutated, vector file, boundary case)
    "map-inverse <= -> <": ("            if self.y[j] <= w:", "            if self.y[j] < w:", "mract", "map-breakpoints"),
    "hysteresis > -> >=": ("            if self.dv > p.dv_th:", "            if self.dv >= p.dv_th:", "mract",
                           "hysteresis-at-threshold"),
    "hysteresis falling < -> <=": ("            elif self.dv < -p.dv_th:", "            elif self.dv <= -p.dv_th:",
                                   "mract", "hysteresis-at-threshold-falling"),
    "over > -> >=": ("int(e_k > p.lambda_max)", "int(e_k >= p.lambda_max)", "paper-c", "over-at-equality"),
}


def _oracle(src: str):
    mod = types.ModuleType("fixed_point_mutant")
    sys.modules[mod.__name__] = mod  # dataclasses look their module up
    try:
        exec(compile(src, "fixed_point_mutant.py", "exec"), mod.__dict__)
    finally:
        del sys.modules[mod.__name__]
    return mod


def _replays(mod, chain: str, name: str) -> bool:
    case = next(c for c in vfmt.read(VECTORS / f"{chain}.txt").cases if c.name == name)
    if chain == "mract":
        ctrl = mod.MractFx(mod.MractParams.from_dict(case.params))
    else:
        ctrl = mod.PaperCFx(mod.PaperCParams(**case.params))
    return [tuple(ctrl.row(*i)) for i, _ in case.rows] == [tuple(o) for _, o in case.rows]


SOURCE = inspect.getsource(fx)


@pytest.mark.parametrize("mutant", sorted(MUTANTS))
def test_boundary_vector_kills_the_oracle_mutant(mutant):
    line, mutated, chain, case = MUTANTS[mutant]
    assert SOURCE.count(line) == 1, f"the oracle's line changed: {line!r}"
    assert _replays(_oracle(SOURCE), chain, case)  # the oracle as it is
    assert not _replays(_oracle(SOURCE.replace(line, mutated)), chain, case)


def test_boundary_cases_sit_on_their_equalities():
    pc = {c.name: c for c in vfmt.read(VECTORS / "paper-c.txt").cases}
    eq = pc["over-at-equality"]
    assert any(o[7] == eq.params["lambda_max"] and o[8] == 0 for _, o in eq.rows)
    assert all(o[8] == (o[7] > pc["over-one-below"].params["lambda_max"]) for _, o in pc["over-one-below"].rows)
    m = {c.name: c for c in vfmt.read(VECTORS / "mract.txt").cases}
    ys = set(m["map-breakpoints"].params["t_of_h_y"])
    assert len(m["map-breakpoints"].rows) > 20 and all(i[1] in ys for i, _ in m["map-breakpoints"].rows)
