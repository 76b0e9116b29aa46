"""The ``telegait`` command: a thin layer over the library, one module per command group.

``main(argv)`` returns an exit status instead of exiting, so tests run the CLI in-process.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Sequence

import typer

from telegait.cli import demo_cmd, gait_cmds, recording_cmds, simulate_cmds
from telegait.cli.common import ExitStatus, fail
from telegait.mocap.camera import CameraParameterError
from telegait.recording import RecordingError

app = typer.Typer(
    name="telegait",
    help="TeleGait: home gait analysis with one Kinect v2 and retro-reflective markers.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
recording_cmds.register(app)
gait_cmds.register(app)
demo_cmd.register(app)
app.add_typer(simulate_cmds.app, name="simulate")


def _register_server_commands(app: typer.Typer) -> None:
    """Add ``serve``, ``worker``, ``db`` ... when the ``server`` extra is installed.

    The core never imports the server (the capture agent ships the core alone), so the
    server's commands are found at run time instead.
    """
    if importlib.util.find_spec("fastapi") is None:
        return
    importlib.import_module("telegait.server.cli").register(app)


_register_server_commands(app)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit status (0 ok, 1 failure, 2 usage error)."""
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        # Standalone mode prints usage errors and --help itself and exits through SystemExit.
        app(args=args, prog_name="telegait", standalone_mode=True)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else ExitStatus.FAILURE
    except (RecordingError, CameraParameterError, FileExistsError, ValueError) as exc:
        return fail(str(exc))
    return ExitStatus.OK
