"""The agent installs with the core alone: no server dependency reaches a patient's PC."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SERVER_ONLY = {"fastapi", "uvicorn", "sqlalchemy", "alembic", "psycopg", "huey", "argon2-cffi"}


def test_a_fresh_install_of_the_agent_resolves_no_server_package(tmp_path: Path) -> None:
    report = tmp_path / "report.json"
    subprocess.run(
        [
            sys.executable, "-m", "pip", "install", "--dry-run", "--ignore-installed",
            "--quiet", "--report", str(report), str(ROOT / "backend"), str(ROOT / "capture-agent"),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )  # fmt: skip
    names = {item["metadata"]["name"].lower() for item in json.loads(report.read_text())["install"]}
    assert {"telegait", "telegait-agent", "numpy", "opencv-python-headless"} <= names
    assert names & SERVER_ONLY == set()
