"""`mract vectors generate`: write the golden vectors of the fixed-point chains."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from mract.errors import InputError

vectors_app = typer.Typer(help="Golden vectors of the fixed-point controller chains (docs/fixed-point.md).")


@vectors_app.command("generate")
def generate_command(out: Path = typer.Option(Path("vectors"), "--out", help="output directory"),
                     chain: Optional[str] = typer.Option(None, "--chain", help="one chain (default: all)")):
    """Regenerate vectors/<chain>.txt from the Python oracle (closed-loop runs and edge cases)."""
    from mract.fx.vectors import CHAINS
    from mract.vectors.generate import generate

    if chain is not None and chain not in CHAINS:
        raise InputError("--chain", chain, "one of " + ", ".join(CHAINS))
    written = generate(out, [chain] if chain else None)
    typer.echo(json.dumps({k: str(v) for k, v in written.items()}))


def register(app: typer.Typer) -> None:
    app.add_typer(vectors_app, name="vectors")
