"""The ``telegait-agent`` command: thin over the library, one function per command.

``main(argv, env=...)`` returns an exit status (:class:`ExitStatus`) instead of exiting, and
takes the environment (agent folder, stdin/stdout) so tests run the CLI in-process.
"""

from __future__ import annotations

import logging
import random
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated

import typer

from telegait.recording import RecordingError
from telegait_agent import recorder, service, spool, uploader
from telegait_agent.config import load_credentials, save_credentials
from telegait_agent.errors import AgentError, DiskFullError, NotPairedError, TokenRevokedError
from telegait_agent.ui import AgentEnv, ExitStatus, setup_logging

log = logging.getLogger("telegait_agent.cli")
# typer may vendor its own click: take its UsageError from the class it exposes.
UsageError = typer.BadParameter.__mro__[1]

app = typer.Typer(
    name="telegait-agent",
    help="TeleGait at home: pair with your clinic, set up the camera, record your walks and "
    "send them safely. Only infrared and depth images are recorded, never colour video.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


class Exit(Exception):
    def __init__(self, status: ExitStatus) -> None:
        self.status = status


def env_of(ctx: typer.Context) -> AgentEnv:
    return ctx.find_root().obj


@app.callback()
def _root(
    ctx: typer.Context,
    home: Annotated[Path | None, typer.Option(help="The agent's folder (default: the user "
                                              "config folder, or $TELEGAIT_AGENT_HOME).")] = None,
    json_output: Annotated[bool, typer.Option("--json", help="Machine-readable output.")] = False,
) -> None:  # fmt: skip
    env: AgentEnv = ctx.obj
    if home is not None:
        env.home = home
    env.json_output = json_output
    setup_logging(env.paths)


@app.command()
def pair(
    ctx: typer.Context,
    code: Annotated[str, typer.Argument(help="The pairing code your clinic gave you.")],
    server: Annotated[str, typer.Option(help="The clinic's service address.")],
    name: Annotated[str | None, typer.Option(help="A name for this computer.")] = None,
) -> None:
    """Connect this computer to your clinic with the code they gave you.

    Example: ``telegait-agent pair 4F7K-9Q2M --server https://clinic.example.org``
    """
    env = env_of(ctx)
    if not server.startswith(("http://", "https://")):
        raise typer.BadParameter("the address must start with https:// (or http://)", ctx,
                                 param_hint="--server")  # fmt: skip
    creds = service.pair(server, code, device_name=name)
    save_credentials(env.paths, creds)
    log.info("paired as device %s with %s", creds.device_id, creds.server_url)
    env.result({"device_id": creds.device_id, "patient_id": creds.patient_id,
                "server_url": creds.server_url},
               "This computer is now connected to your clinic.")  # fmt: skip


def _status_data(env: AgentEnv) -> dict:
    sp = spool.Spool(env.paths)
    recorder.recover_unfinished(env.paths, sp)
    try:
        creds = load_credentials(env.paths)
        paired = {"server_url": creds.server_url, "device_id": creds.device_id}
    except AgentError:
        paired = None
    waiting = [
        {
            "uid": e.uid,
            "kind": e.meta.kind,
            "size_bytes": e.meta.size_bytes,
            "recorded_at": e.meta.recorded_at,
            "attempts": e.meta.attempts,
            "reason": e.meta.last_error or "not sent yet",
        }
        for e in sp.entries()
    ]
    rejected = [{"uid": e.uid, "kind": e.meta.kind, "reason": e.meta.rejected_reason,
                 "path": str(e.recording)} for e in sp.rejected()]  # fmt: skip
    return {"paired": paired, "waiting": waiting, "rejected": rejected,
            "uploaded": len(sp.uploaded_uids())}  # fmt: skip


@app.command()
def status(ctx: typer.Context) -> None:
    """Show what is waiting to be sent, and why.

    Example: ``telegait-agent status``
    """
    env = env_of(ctx)
    data = _status_data(env)
    lines = [
        "Connected to your clinic."
        if data["paired"]
        else "Not connected to a clinic yet (run: telegait-agent pair CODE --server URL)."
    ]
    if not data["waiting"]:
        lines.append("Nothing is waiting to be sent.")
    for w in data["waiting"]:
        what = "scene set-up" if w["kind"] == "calibration" else "walking session"
        lines.append(f"Waiting: {what} of {w['recorded_at']} ({w['size_bytes'] / 1e6:.1f} MB) "
                     f"- {w['reason']}")  # fmt: skip
    for r in data["rejected"]:
        lines.append(f"Kept for support (the clinic refused it): {r['path']} - {r['reason']}")
    lines.append(f"Sent so far: {data['uploaded']} recording(s).")
    env.result(data, "\n".join(lines))


@app.command()
def sync(
    ctx: typer.Context,
    watch: Annotated[bool, typer.Option(help="Keep running in the background and send new "
                                        "recordings as they appear.")] = False,
    interval_s: Annotated[float, typer.Option("--interval", min=0.1,
                                              help="Seconds between checks with --watch.")] = 60,
    max_runtime_s: Annotated[float | None, typer.Option("--max-runtime", min=0.1,
                                                        help="Stop after this many seconds.")
                             ] = None,
    deadline_s: Annotated[float, typer.Option("--deadline", min=0.1,
                                              help="Seconds to keep retrying one recording.")
                          ] = 120,
    backoff_base_s: Annotated[float, typer.Option("--backoff-base", min=0.001,
                                                  help="First retry delay (seconds).")] = 1.0,
    backoff_cap_s: Annotated[float, typer.Option("--backoff-cap", min=0.001,
                                                 help="Longest retry delay (seconds).")] = 60.0,
) -> None:  # fmt: skip
    """Send the recordings waiting on this computer to your clinic (resumes where it stopped).

    Example: ``telegait-agent sync`` or, in the background, ``telegait-agent sync --watch``
    """
    env = env_of(ctx)
    creds = load_credentials(env.paths)
    sp = spool.Spool(env.paths)
    recorder.recover_unfinished(env.paths, sp)
    up = uploader.Uploader(creds)
    started = time.monotonic()
    total = uploader.SyncReport([], [], [])
    kwargs = {"backoff": uploader.Backoff(backoff_base_s, backoff_cap_s), "rng": random.Random()}
    try:
        while True:
            budget = deadline_s
            if max_runtime_s is not None:
                budget = min(budget, max(0.1, max_runtime_s - (time.monotonic() - started)))
            with env.progress("Sending", bytes_=True) as bar:
                report = uploader.sync(up, sp, deadline_s=budget, on_progress=bar, **kwargs)
            total.uploaded += report.uploaded
            total.rejected += report.rejected
            total.waiting = report.waiting
            out_of_time = max_runtime_s is not None and time.monotonic() - started >= max_runtime_s
            if not watch or out_of_time:
                break
            time.sleep(min(interval_s, max(0.0, (max_runtime_s or 1e9) -
                                               (time.monotonic() - started))))  # fmt: skip
    finally:
        up.close()
    lines = [f"Sent {len(total.uploaded)} recording(s) to your clinic."]
    lines += [
        f"Your clinic could not accept a recording ({reason}). It is kept on this "
        "computer for support; please tell your clinic."
        for _, reason in total.rejected
    ]
    if total.waiting:
        lines.append(
            f"{len(total.waiting)} recording(s) are still waiting (the connection is "
            "not working right now). They are safe and will be sent later."
        )
    env.result({"uploaded": total.uploaded,
                "rejected": [{"uid": u, "reason": r} for u, r in total.rejected],
                "waiting": [{"uid": u, "reason": r} for u, r in total.waiting]},
               "\n".join(lines))  # fmt: skip
    if total.rejected:
        raise Exit(ExitStatus.REJECTED)
    if total.waiting:
        raise Exit(ExitStatus.WAITING)


def _register_more() -> None:
    from telegait_agent import commands

    commands.register(app, env_of, Exit)


_register_more()


def main(argv: Sequence[str] | None = None, *, env: AgentEnv | None = None) -> int:
    """Run the command line; return the exit status."""
    args = list(sys.argv[1:] if argv is None else argv)
    env = env or AgentEnv(interactive=sys.stdin.isatty())
    command = typer.main.get_command(app)
    try:
        command.main(args=args, prog_name="telegait-agent", obj=env, standalone_mode=False)
    except UsageError as exc:
        env.stderr.write(f"usage error: {exc.format_message()}\n")
        return ExitStatus.USAGE
    except typer.Exit as exc:
        return exc.exit_code
    except typer.Abort:
        return ExitStatus.FAILURE
    except Exit as exc:
        return exc.status
    except NotPairedError as exc:
        env.error(str(exc))
        return ExitStatus.NOT_PAIRED
    except TokenRevokedError as exc:
        log.warning("device token revoked")
        env.error(str(exc))
        return ExitStatus.TOKEN_REVOKED
    except DiskFullError as exc:
        env.error(str(exc))
        return ExitStatus.FAILURE
    except (AgentError, RecordingError, FileExistsError) as exc:
        log.exception("command failed")
        env.error(str(exc))
        return ExitStatus.FAILURE
    return ExitStatus.OK
