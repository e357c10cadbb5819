"""The package layers of docs/design.md, as pyproject.toml's import-linter contracts state them.

The contract runs on the source tree as it is, and on copies of it with one import added the wrong
way (a lower layer reaching up, lazily inside a function, and a cycle between two sibling modules):
those must break it, or the contract would keep nothing."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")


def lint(tree: Path) -> subprocess.CompletedProcess:
    """lint-imports with pyproject.toml's contracts over the `mract` package under tree/src."""
    return subprocess.run([str(LINT), "--no-cache", str(ROOT / "pyproject.toml")], cwd=tree,
                          env={"PYTHONPATH": str(tree / "src"), "PATH": "/usr/bin:/bin"},
                          capture_output=True, text=True, timeout=120)


def test_layers_and_no_cycles_kept():
    res = lint(ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "2 kept, 0 broken" in res.stdout


@pytest.mark.parametrize("module, added, broken", [
    # the simulator writing an experiment's metrics: sim is beneath experiments (a lazy import counts)
    ("sim/loop.py", "\n\ndef _wrong():\n    from mract.experiments.registry import get\n", "mract's layers run one way"),
    # the fixed-point package reaching into the float controllers
    ("fx/oracle.py", "\nfrom mract.control import torque  # noqa\n", "mract's layers run one way"),
    # two modules of one package importing each other
    ("sysid/arx.py", "\n\ndef _wrong():\n    from mract.sysid import bench\n", "no import cycles"),
])
def test_an_import_the_wrong_way_breaks_the_contract(tmp_path, module, added, broken):
    shutil.copytree(ROOT / "src" / "mract", tmp_path / "src" / "mract",
                    ignore=shutil.ignore_patterns("__pycache__"))
    path = tmp_path / "src" / "mract" / module
    path.write_text(path.read_text() + added)
    res = lint(tmp_path)
    assert res.returncode != 0
    assert f"{broken}" in res.stdout and "BROKEN" in res.stdout, res.stdout
