"""Golden vectors: the checked-in files are what `mract vectors generate` writes, byte for byte,
and the oracle replays every case of them; the format rejects malformed files."""

from pathlib import Path

import pytest

from mract.errors import InputError
from mract.fx import oracle as fx
from mract.fx import vectors as vfmt
from mract.fx.vectors import CHAINS
from mract.vectors.generate import generate

VECTORS = Path(__file__).resolve().parents[2] / "vectors"


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    return generate(tmp_path_factory.mktemp("vectors"))


@pytest.mark.parametrize("chain", sorted(CHAINS))
def test_regenerated_vectors_are_byte_identical(regenerated, chain):
    assert regenerated[chain].read_bytes() == (VECTORS / f"{chain}.txt").read_bytes()


def test_paper_a_vectors_cover_the_edges():
    vf = vfmt.read(VECTORS / "paper-a.txt")
    names = {c.name for c in vf.cases}
    assert {"closed-loop-square", "closed-loop-sine-5hz", "saturate-high-windup", "saturate-low-windup", "rails",
            "gains-max", "formats-min", "formats-max", "arx-order-max"} <= names
    bad = [c for c in vf.cases if c.init != fx.OK]
    assert {c.init for c in bad} == {fx.E_RANGE, fx.E_FORMAT, fx.E_ORDER, fx.E_LIMITS}
    assert all(not c.rows for c in bad)
    outs = [o for c in vf.cases for _, o in c.rows]
    i_cmd = [o[2] for o in outs]
    # both current limits are reached, and the static map saturates at the reference range's ends
    high = next(c for c in vf.cases if c.name == "saturate-high-windup")
    low = next(c for c in vf.cases if c.name == "saturate-low-windup")
    assert max(o[2] for _, o in high.rows) == high.params["i_max"]
    assert min(o[2] for _, o in low.rows) == low.params["i_min"]
    assert len(outs) > 2000 and len(set(i_cmd)) > 500


def test_oracle_replays_the_checked_in_vectors():
    vf = vfmt.read(VECTORS / "paper-a.txt")
    for case in vf.cases:
        p = fx.PaperAParams(**case.params)
        assert fx.validate_paper_a(p)[0] == case.init
        if case.init == fx.OK:
            c = fx.PaperAFx(p)
            assert [c.row(*i) for i, _ in case.rows] == [o for _, o in case.rows], case.name


def test_malformed_vector_files_are_input_errors(tmp_path):
    with pytest.raises(InputError):
        vfmt.loads("chain paper-a\ninputs a\noutputs b\ncase x\nstep 1 2 3\nend\n")
    with pytest.raises(InputError):
        vfmt.loads("chain paper-a\ncase x\n")
    with pytest.raises(InputError):
        vfmt.loads("bogus 1\n")
    with pytest.raises(InputError):
        vfmt.read(tmp_path / "missing.txt")


@pytest.mark.parametrize("args, field", [
    (["vectors", "generate", "--chain", "bogus"], "--chain"),
    (["experiment", "hall-tracking", "--controller", "bogus"], "--controller"),
    (["experiment", "model-validation", "--controller", "c-fixed"], "--controller"),
])
def test_bad_cli_input_is_one_line_exit_2(args, field, monkeypatch, capsys, tmp_path):
    import sys

    from mract import cli

    monkeypatch.setattr(sys, "argv", ["mract", *args, "--out", str(tmp_path)])
    with pytest.raises(SystemExit) as ex:
        cli.main()
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert ex.value.code == 2 and len(lines) == 1 and field in lines[0], err
