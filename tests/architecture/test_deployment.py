"""docker-compose.yml is a valid Compose file with the services the issue names.

Checked with Debian's ``docker-compose`` (``./dev.sh test`` installs it); no Docker engine is
needed to validate a Compose file.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def compose_config(env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    tool = shutil.which("docker-compose")
    assert tool, "docker-compose is not installed (./dev.sh test installs it)"
    return subprocess.run(
        [tool, "-f", str(ROOT / "docker-compose.yml"), "config"],
        capture_output=True, text=True, env=env, check=False, timeout=60,
    )  # fmt: skip


def test_compose_file_validates_and_runs_the_whole_service() -> None:
    result = compose_config(os.environ | {"TELEGAIT_SECRET_KEY": "test-only"})
    assert result.returncode == 0, result.stderr
    for service in ("postgres:", "redis:", "minio:", "api:", "worker-1:", "worker-2:"):
        assert f"\n  {service}" in result.stdout


def test_compose_refuses_to_start_without_a_secret_key() -> None:
    result = compose_config({k: v for k, v in os.environ.items() if k != "TELEGAIT_SECRET_KEY"})
    assert result.returncode != 0
    assert "TELEGAIT_SECRET_KEY" in result.stderr
