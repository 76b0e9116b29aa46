"""The direction of imports is the architecture: the core never imports the server or agent.

The core (recording, simulate, mocap, gait, params, cli) must install and import with the
scientific stack alone, because the capture agent ships it to patients' PCs.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CORE = ROOT / "backend" / "telegait"
AGENT = ROOT / "capture-agent" / "telegait_agent"

FORBIDDEN_IN_CORE = ("telegait.server", "telegait_agent", "fastapi", "sqlalchemy", "alembic")
FORBIDDEN_IN_AGENT = ("telegait.server", "fastapi", "sqlalchemy", "alembic")


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def offending(paths: list[Path], forbidden: tuple[str, ...]) -> list[str]:
    found = []
    for path in paths:
        for name in imported_modules(path):
            if any(name == f or name.startswith(f + ".") for f in forbidden):
                found.append(f"{path} imports {name}")
    return found


def core_files() -> list[Path]:
    return [p for p in CORE.rglob("*.py") if "server" not in p.relative_to(CORE).parts]


def test_core_imports_neither_server_nor_agent() -> None:
    assert core_files(), "no core modules found: the test would pass vacuously"
    assert offending(core_files(), FORBIDDEN_IN_CORE) == []


def test_agent_does_not_import_the_server() -> None:
    files = list(AGENT.rglob("*.py"))
    assert files
    assert offending(files, FORBIDDEN_IN_AGENT) == []


def test_the_checker_sees_a_forbidden_import(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text("from sqlalchemy.orm import Session\nimport numpy\n")
    assert imported_modules(bad) == {"sqlalchemy.orm", "numpy"}
    assert offending([bad], FORBIDDEN_IN_CORE) == [f"{bad} imports sqlalchemy.orm"]
