"""Every command explains itself: a help text that ends with an example."""

from __future__ import annotations

from typing import Any

import pytest
import typer.main

from telegait.cli import app, main


def leaf_commands(command: Any, prefix: str = "") -> list[tuple[str, Any]]:
    # typer ships its own copy of click, so groups are recognised by their sub-commands.
    if hasattr(command, "commands"):
        found = []
        for name, sub in command.commands.items():
            found += leaf_commands(sub, f"{prefix} {name}".strip())
        return found
    return [(prefix, command)]


COMMANDS = leaf_commands(typer.main.get_command(app))


def test_the_command_tree_is_not_empty() -> None:
    names = {name for name, _ in COMMANDS}
    assert {"import", "export", "info", "simulate session", "simulate calibration"} <= names


@pytest.mark.parametrize(("name", "command"), COMMANDS, ids=[n for n, _ in COMMANDS])
def test_command_help_ends_with_an_example(name: str, command: Any) -> None:
    help_text = (command.help or "").strip()
    assert help_text, f"`telegait {name}` has no help"
    last = help_text.splitlines()[-1].strip()
    assert last.startswith("Example:") and f"telegait {name}" in last, (
        f"`telegait {name}` help must end with 'Example: ... telegait {name} ...'"
    )


def test_help_runs_in_process(capsys) -> None:
    assert main(["simulate", "session", "--help"]) == 0
    assert "Example: telegait simulate session" in capsys.readouterr().out
