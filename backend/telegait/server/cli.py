"""Server commands: ``serve``, ``worker``, ``db upgrade|downgrade|current``, ``reprocess``,
``create-clinic``. Registered into ``telegait`` with :func:`register` when the extra
``server`` is installed; also runnable as ``python -m telegait.server.cli``.
"""

from __future__ import annotations

import enum
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from telegait.config import get_settings
from telegait.server.core.config import resolve

server_app = typer.Typer(help="The TeleGait processing service.", no_args_is_help=True,
                         add_completion=False, pretty_exceptions_enable=False)  # fmt: skip
db_app = typer.Typer(help="Create, upgrade or inspect the service database.",
                     no_args_is_help=True)  # fmt: skip
server_app.add_typer(db_app, name="db")


def register(app: typer.Typer) -> None:
    """Add the server commands to the core ``telegait`` app."""
    for command in server_app.registered_commands:
        app.registered_commands.append(command)
    app.add_typer(db_app, name="db")


def _url() -> str:
    return resolve(get_settings()).database_url


@db_app.command("upgrade")
def db_upgrade(revision: str = "head") -> None:
    """Create the database or upgrade it to ``revision``.

    Example: ``TELEGAIT_SERVER__DATABASE_URL=postgresql+psycopg://... telegait db upgrade``
    """
    from telegait.server.core import migrate

    migrate.upgrade(_url(), revision)
    typer.echo(f"database at revision {migrate.current(_url())}")


@db_app.command("downgrade")
def db_downgrade(revision: str = typer.Argument(..., help="Target revision, or 'base'")) -> None:
    """Downgrade the database to ``revision``.

    Example: ``telegait db downgrade base``
    """
    from telegait.server.core import migrate

    migrate.downgrade(_url(), revision)
    typer.echo(f"database at revision {migrate.current(_url())}")


@db_app.command("current")
def db_current() -> None:
    """Print the database's revision and the code's head.

    Example: ``telegait db current``
    """
    from telegait.server.core import migrate

    typer.echo(f"current: {migrate.current(_url())}\nhead: {migrate.head()}")


@server_app.command("worker")
def worker(threads: Annotated[int, typer.Option(min=1, max=32)] = 1) -> None:
    """Run a worker process: consume jobs from the configured queue until stopped.

    Example: ``TELEGAIT_SERVER__QUEUE_URL=redis://queue:6379/0 telegait worker``
    """
    from telegait.server.core.context import ServerContext
    from telegait.server.jobs.worker import run_worker

    logging.basicConfig(level=get_settings().log_level,
                        format="%(asctime)s %(process)d %(name)s %(message)s")  # fmt: skip
    run_worker(ServerContext.from_settings(), threads=threads)


class Loop(enum.StrEnum):
    auto = "auto"  # uvloop where installed (with the server's dependencies, not on Windows)
    uvloop = "uvloop"
    asyncio = "asyncio"


class Http(enum.StrEnum):
    auto = "auto"  # httptools where installed (with the server's dependencies)
    httptools = "httptools"
    h11 = "h11"


def _exit_on_signal(signum: int, _frame: object) -> None:
    raise SystemExit(128 + signum)


@server_app.command("serve")
def serve(
    host: str = "127.0.0.1",
    port: Annotated[int, typer.Option(min=1, max=65535)] = 8000,
    workers: Annotated[int | None, typer.Option(min=0, max=64,
                                                help="Worker processes")] = None,
    api_processes: Annotated[int, typer.Option(min=1, max=64, help=(
        "API processes (uvicorn workers) sharing the port; each has its own database pool "
        "and its own per-device rate limit"))] = 1,
    migrate_db: Annotated[bool, typer.Option("--migrate/--no-migrate",
                                             help="Upgrade an embedded SQLite database")] = True,
    loop: Annotated[Loop, typer.Option(help=(
        "Event loop: uvloop (in C, installed with the server), or asyncio (the standard "
        "library's, to compare)"))] = Loop.auto,
    http: Annotated[Http, typer.Option(help=(
        "HTTP parser: httptools (in C, installed with the server), or h11 (pure Python, to "
        "compare)"))] = Http.auto,
) -> None:  # fmt: skip
    """Start the API and N local worker processes (embedded mode: nothing else needed).

    With ``--api-processes N`` the reads use N cores. That is safe with the embedded SQLite
    (WAL, busy timeout: writers wait for each other, as the worker processes already do), but
    its single writer then serialises every request's audit event; PostgreSQL scales better.

    Example: ``telegait serve --port 8000 --workers 2 --api-processes 2``
    """
    import uvicorn

    from telegait.server.core import migrate
    from telegait.server.main import create_app

    config = resolve(get_settings())
    if migrate_db and config.database_url.startswith("sqlite"):
        migrate.upgrade(config.database_url)
    n = config.settings.workers if workers is None else workers
    # uvicorn re-raises the SIGTERM it shut down on once it has restored the handler it found:
    # with the default handler the process would die there, before the workers are stopped.
    signal.signal(signal.SIGTERM, _exit_on_signal)
    procs = [subprocess.Popen([sys.executable, "-m", "telegait.server.cli", "worker"],
                              env=os.environ.copy()) for _ in range(n)]  # fmt: skip
    typer.echo(f"TeleGait API on http://{host}:{port}/docs ({api_processes} API processes) "
               f"with {n} worker processes")  # fmt: skip
    # no access log (at "warning" it was never printed, but its fields were formatted per request)
    options = {"host": host, "port": port, "log_level": "warning", "access_log": False,
               "loop": loop.value, "http": http.value}  # fmt: skip
    try:
        if api_processes == 1:
            uvicorn.run(create_app(), **options)
        else:  # each uvicorn worker builds its own app (and engine) from the environment
            uvicorn.run("telegait.server.main:create_app", factory=True,
                        workers=api_processes, **options)  # fmt: skip
    finally:
        for p in procs:
            p.send_signal(signal.SIGINT)
        deadline = time.monotonic() + 10
        for p in procs:
            try:
                p.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()


@server_app.command("reprocess")
def reprocess(
    all_sessions: Annotated[
        bool, typer.Option("--all", help="Re-run even up-to-date ones")
    ] = False,
) -> None:
    """Queue the analysis of every session without a result of the installed pipeline.

    Example: ``telegait reprocess``
    """
    from telegait.server.analyses import service as analyses_service
    from telegait.server.core.context import ServerContext
    from telegait.server.core.db import session_scope

    ctx = ServerContext.from_settings()
    with session_scope(ctx.sessionmaker) as session:
        version, n = analyses_service.reprocess(session=session, ctx=ctx, clinic_id=None,
                                                patient_id=None, only_outdated=not all_sessions,
                                                actor=None)  # fmt: skip
    typer.echo(f"queued {n} sessions for pipeline {version}")


@server_app.command("create-clinic")
def create_clinic(
    name: str,
    admin_email: Annotated[str, typer.Option()],
    admin_password: Annotated[str, typer.Option(envvar="TELEGAIT_ADMIN_PASSWORD")],
) -> None:
    """Create a clinic with its first admin user.

    Example: ``telegait create-clinic "Gait Lab" --admin-email a@lab.org --admin-password ...``
    """
    from telegait.server.accounts import service as accounts_service
    from telegait.server.core.context import ServerContext
    from telegait.server.core.db import session_scope

    ctx = ServerContext.from_settings()
    with session_scope(ctx.sessionmaker) as session:
        clinic = accounts_service.create_clinic(session=session, name=name)
        user = accounts_service.create_user(session=session, clinic_id=clinic.id,
                                            email=admin_email, name="Administrator",
                                            role="admin", password=admin_password)  # fmt: skip
        typer.echo(f"clinic {clinic.id}\nadmin {user.id} <{user.email}>")


@server_app.command("demo-upload")
def demo_upload(
    url: Annotated[str, typer.Option(help="The running service")] = "http://127.0.0.1:8000",
    email: Annotated[str, typer.Option(help="A clinician of the demo clinic")] = ...,
    password: Annotated[str, typer.Option(envvar="TELEGAIT_DEMO_PASSWORD")] = ...,
    out: Annotated[Path | None, typer.Option(help="`telegait demo`'s folder")] = None,
    seed: Annotated[int | None, typer.Option(help="Seed of `telegait demo`'s recordings")] = None,
    gait: Annotated[str, typer.Option(help="normal or hemiparetic, as `telegait demo`")] = "normal",
    timeout_s: Annotated[float, typer.Option(min=1)] = 900.0,
) -> None:
    """Upload the demo's simulated calibration and session to the running service as a paired
    capture agent, wait for the analysis and print where to see the report.

    The recordings are `telegait demo`'s (rendered first if missing), in ``--out`` or
    TELEGAIT_DATA_DIR; the options are the same as that command's.

    Example: ``telegait demo-upload --email demo@telegait.test --password ...``
    """
    from typing import get_args

    from telegait.cli.demo_cmd import Gait, demo_recordings
    from telegait.server.demo_upload import DemoUploadError
    from telegait.server.demo_upload import demo_upload as run

    if gait not in get_args(Gait):
        raise typer.BadParameter(" or ".join(get_args(Gait)), param_hint="--gait")
    settings = get_settings()
    calibration, session = demo_recordings(
        out or settings.data_dir, settings.simulator.seed if seed is None else seed, gait
    )
    try:
        done = run(url, email=email, password=password, calibration=calibration,
                   session=session, timeout_s=timeout_s, echo=typer.echo)  # fmt: skip
    except DemoUploadError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None
    typer.echo(f"\nsession analysed ({done.status}); the report on the dashboard:\n"
               f"  {done.report_url}\n  (JSON: {done.api_url})\n"
               f"login {email} with the demo password")  # fmt: skip


if __name__ == "__main__":
    server_app()
