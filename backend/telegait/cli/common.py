"""What every command shares: exit statuses, error output and progress bars."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from enum import IntEnum

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

err_console = Console(stderr=True, soft_wrap=True)


class ExitStatus(IntEnum):
    OK = 0
    FAILURE = 1
    USAGE = 2


def fail(message: str) -> int:
    """Print a one-line reason to stderr and return the failure status."""
    err_console.print(f"[bold red]error:[/] {message}", highlight=False)
    return ExitStatus.FAILURE


def echo(message: str) -> None:
    typer.echo(message)


@contextmanager
def progress(description: str) -> Iterator[Callable[[int, int], None]]:
    """A progress bar on stderr; yields an ``on_progress(done, total)`` callback."""
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=err_console,
        transient=True,
    ) as bar:
        task = bar.add_task(description, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update
