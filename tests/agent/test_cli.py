"""The command line itself: help with an example, documented commands, usage errors, progress."""

from __future__ import annotations

from pathlib import Path

import pytest
import typer

from telegait_agent.cli import app
from telegait_agent.ui import ExitStatus

DOCS = Path(__file__).resolve().parents[2] / "docs" / "agent.md"
COMMANDS = sorted(c.name for c in typer.main.get_command(app).commands.values())


def test_the_agent_has_all_its_commands():
    assert COMMANDS == sorted(["calibrate", "import", "pair", "progress", "record",
                               "simulate", "status", "sync"])  # fmt: skip


@pytest.mark.parametrize("name", COMMANDS)
def test_every_command_has_help_with_an_example_and_is_documented(name):
    command = typer.main.get_command(app).commands[name]
    assert "Example:" in (command.help or "")
    assert f"`{name}" in DOCS.read_text()


def test_usage_errors_exit_2_with_a_one_line_reason(agent):
    status, _out, err = agent.run("pair", "CODE", "--server", "clinic.example.org")
    assert status == ExitStatus.USAGE
    assert len(err.strip().splitlines()) == 1 and "https://" in err
    assert agent.run("no-such-command")[0] == ExitStatus.USAGE


def test_commands_needing_a_pairing_say_how_to_pair(agent):
    status, _out, err = agent.run("sync")
    assert status == ExitStatus.NOT_PAIRED and "pairing code" in err


def test_progress_counts_sessions_sent_against_the_prescription(service, paired_agent, tmp_path):
    from tests.agent.conftest import spool_copy, write_noise_recording

    spool_copy(paired_agent, write_noise_recording(tmp_path / "a.tgr"))
    assert paired_agent.run("sync")[0] == ExitStatus.OK
    status, data = paired_agent.json("progress")
    assert status == ExitStatus.OK, data
    assert data["sessions_this_week"] == 1
    assert data["sessions_per_week"] >= 1
    status, out, _err = paired_agent.run("progress")
    assert f"sent 1 of the {data['sessions_per_week']} sessions" in out


def test_progress_shows_the_patients_own_analysed_results(analysing_service, agent, tmp_path):
    import time

    from tests.agent.conftest import pair_agent, spool_copy, write_noise_recording

    paired_agent = pair_agent(agent, analysing_service)
    spool_copy(paired_agent, write_noise_recording(tmp_path / "a.tgr"))
    assert paired_agent.run("sync")[0] == ExitStatus.OK
    deadline = time.monotonic() + 90
    while True:
        status, data = paired_agent.json("progress")
        assert status == ExitStatus.OK, data
        if data["results"] or time.monotonic() > deadline:
            break
        time.sleep(1.0)
    assert len(data["results"]) == 1, "the worker did not analyse the uploaded session"
    assert data["results"][0]["status"] in ("ok", "insufficient", "failed")
    status, out, _err = paired_agent.run("progress")
    assert "not available from the clinic yet" not in out


def test_the_agent_loads_without_any_server_module():
    import subprocess
    import sys

    code = ("import sys, pkgutil, importlib, telegait_agent\n"
            "for m in pkgutil.walk_packages(telegait_agent.__path__, 'telegait_agent.'):\n"
            "    if m.name not in ('telegait_agent.__main__', 'telegait_agent.sources.kinect'):\n"
            "        importlib.import_module(m.name)\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in "
            "('fastapi', 'sqlalchemy', 'alembic', 'uvicorn') or m.startswith('telegait.server')]\n"
            "print(len(sys.modules), bad)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    n, bad = out.stdout.split(" ", 1)
    assert int(n) > 100 and bad.strip() == "[]"
