"""What the commands share: the injected environment, plain messages, --json, progress bars."""

from __future__ import annotations

import json
import logging
import logging.handlers
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from typing import Any, TextIO

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, DownloadColumn, MofNCompleteColumn, Progress, TextColumn

from telegait_agent.config import AgentPaths, default_root


class ExitStatus(IntEnum):
    OK = 0
    FAILURE = 1
    USAGE = 2
    NOT_PAIRED = 3
    TOKEN_REVOKED = 4
    REJECTED = 5
    WAITING = 6  # something is still queued (network down): try again later
    QUALITY = 7  # the session did not pass the quality checks


@dataclass
class AgentEnv:
    """Everything a command touches outside itself; tests build their own."""

    home: Path | None = None
    stdout: TextIO = field(default_factory=lambda: sys.stdout)
    stderr: TextIO = field(default_factory=lambda: sys.stderr)
    stdin: TextIO = field(default_factory=lambda: sys.stdin)
    json_output: bool = False
    interactive: bool = False

    @property
    def paths(self) -> AgentPaths:
        return AgentPaths(self.home or default_root()).ensure()

    def console(self) -> Console:
        return Console(file=self.stdout, soft_wrap=True, highlight=False)

    def say(self, message: str) -> None:
        """A plain sentence for the patient (nothing in --json mode)."""
        if not self.json_output:
            self.console().print(message, markup=False)

    def result(self, data: dict[str, Any], message: str | None = None) -> None:
        """The command's outcome: JSON with --json, else ``message``."""
        if self.json_output:
            self.stdout.write(json.dumps(data, default=str) + "\n")
        elif message:
            self.say(message)

    def error(self, message: str) -> None:
        if self.json_output:
            self.stdout.write(json.dumps({"error": message}) + "\n")
        else:
            Console(file=self.stderr, soft_wrap=True, highlight=False).print(
                f"[bold red]Problem:[/] {escape(message)}"
            )

    def ask_yes(self, question: str) -> bool:
        """Ask a yes/no question; without an interactive terminal the answer is no."""
        if not self.interactive or self.json_output:
            return False
        self.stdout.write(f"{question} [y/N] ")
        self.stdout.flush()
        return self.stdin.readline().strip().lower() in ("y", "yes")

    @contextmanager
    def progress(self, description: str, *, bytes_: bool = False
                 ) -> Iterator[Callable[[int, int], None]]:  # fmt: skip
        """A progress bar on stderr; yields ``update(done, total)`` (a no-op with --json)."""
        if self.json_output:
            yield lambda done, total: None
            return
        console = Console(file=self.stderr)
        unit = DownloadColumn() if bytes_ else MofNCompleteColumn()
        with Progress(TextColumn("{task.description}"), BarColumn(), unit, console=console,
                      transient=True) as bar:  # fmt: skip
            task = bar.add_task(description, total=None)
            yield lambda done, total: bar.update(task, completed=done, total=total)


def setup_logging(paths: AgentPaths) -> None:
    """A rotating log file for support (``agent.log`` in the agent's folder)."""
    logger = logging.getLogger("telegait_agent")
    logger.setLevel(logging.DEBUG)
    target = str(paths.log)
    if any(getattr(h, "baseFilename", None) == target for h in logger.handlers):
        return
    for h in list(logger.handlers):
        logger.removeHandler(h)
        h.close()
    handler = logging.handlers.RotatingFileHandler(target, maxBytes=1 << 20, backupCount=3)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s %(message)s"))
    logger.addHandler(handler)
