"""Printing metrics on the terminal (rich)."""

from __future__ import annotations

import json

from rich.console import Console
from rich.table import Table
from rich.text import Text

console = Console(stderr=False)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (dict, list)):
        text = json.dumps(v, default=float)
        return text if len(text) < 90 else text[:87] + "..."
    return str(v)


def print_metrics(name: str, metrics: dict) -> None:
    # Text, not str: rich parses strings as markup and would drop a literal "[duty]" from a value
    table = Table(title=Text(name), show_header=True)
    table.add_column("metric")
    table.add_column("value")
    for key in sorted(metrics):
        table.add_row(Text(key), Text(_fmt(metrics[key])))
    console.print(table)


def print_table(title: str, rows: list[tuple[str, str]], warnings: list[str] = ()) -> None:
    """A two-column (quantity, value) table on the terminal, then each warning on stderr."""
    import sys

    table = Table(title=Text(title))
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for k, v in rows:
        table.add_row(Text(k), Text(v))
    console.print(table)
    for w in warnings:
        print(f"warning: {w}", file=sys.stderr)


_TIMED: list = []  # the running `timed_progress` bars' stop functions


def timed_progress(description: str, estimate_s: float):
    """A progress bar over an estimated time (for a run past a minute that has no bar of its own): it
    fills with the elapsed time against the estimate, held below the end until the run returns, and
    gives way as soon as the run starts its own `progress` bar."""
    import threading
    import time
    from contextlib import contextmanager

    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    @contextmanager
    def ctx():
        done = threading.Event()
        prog = Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f} %"),
                        TimeElapsedColumn(), TextColumn(f"of ~{estimate_s:.0f} s estimated"), transient=True,
                        console=console)
        task = prog.add_task(description, total=float(estimate_s))
        start = time.perf_counter()

        def tick():
            while not done.wait(0.5):
                prog.update(task, completed=min(time.perf_counter() - start, 0.99 * estimate_s))

        def stop():
            if not done.is_set():
                done.set()
                prog.stop()

        prog.start()
        worker = threading.Thread(target=tick, daemon=True)
        worker.start()
        _TIMED.append(stop)
        try:
            yield
        finally:
            stop()
            worker.join()
            if stop in _TIMED:
                _TIMED.remove(stop)

    return ctx()


def progress(description: str):
    """A rich progress bar; use as `with progress("runs") as bar: ... bar(done, total)`."""
    from contextlib import contextmanager

    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    @contextmanager
    def ctx():
        for stop in list(_TIMED):  # the experiment's own bar replaces the estimated-time one
            stop()
        with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                      TimeRemainingColumn(), transient=True) as prog:
            task = prog.add_task(description, total=None)

            def update(done: int, total: int) -> None:
                prog.update(task, completed=done, total=total)

            yield update

    return ctx()
