"""A guided recording: the static trial, then the walk, written as frames arrive.

The recorder writes the native format with :class:`telegait.recording.RecordingWriter`
into the agent's ``work/`` folder (a chunk is on disk every second), marks the phases, and
keeps the phases marked so far in a side file so that :func:`recover_unfinished` can rescue
the recording after a crash or power cut. The guidance (``guide``) is plain sentences.

A live source (the Kinect) is phased by time: ``static_s`` standing still, then walking
until the quality monitor counted the prescribed passes (or ``max_walk_s``). A replay or
the simulator brings its own phases.
"""

from __future__ import annotations

import datetime as dt
import errno
import json
import logging
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None  # type: ignore[assignment]

from telegait.recording import (
    Frame,
    Phase,
    RecordingError,
    RecordingHeader,
    RecordingWriter,
)
from telegait.recording import recover_recording as _recover
from telegait_agent.config import AgentPaths
from telegait_agent.errors import AgentError, DiskFullError
from telegait_agent.sources.base import FrameSource
from telegait_agent.spool import Spool

log = logging.getLogger("telegait_agent.recorder")
PRIVACY = ("Only infrared and depth images are recorded: the camera's colour video is never "
           "switched on, so no photo or video of you or your home is made.")  # fmt: skip
GUIDE = {
    "calibration": "Place the four floor markers one by one, then step out of view.",
    "static": "Stand still on the mark, facing the camera's side, arms relaxed.",
    "walk": "Now walk at your usual pace to the end line and back, {n} time(s).",
    "done": "Thank you, you can stop now.",
}


@dataclass(frozen=True)
class Plan:
    n_passes: int = 3
    static_s: float = 3.0
    max_walk_s: float = 120.0
    min_free_bytes: int = 2 << 30  # a session is ~0.5-1 GB


@dataclass(frozen=True)
class RecordResult:
    path: Path
    n_frames: int
    recorded_at: str


def _sidecar(path: Path) -> Path:
    return path.with_name(path.name + ".phases.json")


def check_free_space(folder: Path, need_bytes: int) -> None:
    import shutil

    if shutil.disk_usage(folder).free < need_bytes:
        raise DiskFullError(f"less than {need_bytes / 1e9:.1f} GB free in {folder}")


def record(
    source: FrameSource,
    paths: AgentPaths,
    plan: Plan,
    observe: Callable[[Frame, str | None], None],
    *,
    kind: str = "session",
    done: Callable[[], bool] = lambda: False,
    static_ok: Callable[[], bool] = lambda: True,
    guide: Callable[[str], None] = lambda message: None,
    on_progress: Callable[[int, int], None] | None = None,
    patient: dict | None = None,
) -> RecordResult:
    """Record from ``source`` into ``paths.work``; returns the closed file.

    ``observe(frame, phase)`` sees every frame (the live checks); ``done()`` ends a live
    walk (e.g. the prescribed passes were counted); ``static_ok()`` is asked when the
    static trial ends (are the markers visible?).
    """
    paths.ensure()
    check_free_space(paths.work, plan.min_free_bytes)
    started = dt.datetime.now(dt.UTC)
    dest = paths.work / f"{kind}-{started:%Y%m%dT%H%M%S%f}.tgr"
    header = RecordingHeader(kind=kind, device=source.device, camera=source.camera,
                             fps=source.fps, patient=patient or {})  # fmt: skip
    scripted = source.scripted_phases
    total = source.n_frames or 0
    marked: list[dict] = []
    guide(PRIVACY)
    try:
        with _writing(dest), RecordingWriter(dest, header) as writer:
            phase = None
            phase_start = 0
            for frame in source.frames():
                wanted = _phase_at(frame.index, frame.timestamp_us, scripted, plan, kind, done)
                if wanted == "stop":
                    break
                if wanted != phase:
                    if phase is not None:
                        writer.end_phase()
                        marked.append({"name": phase, "start_frame": phase_start,
                                       "end_frame": frame.index - 1})  # fmt: skip
                        _sidecar(dest).write_text(json.dumps(marked))
                        if phase == "static" and not static_ok():
                            guide("Some stickers are not visible to the camera; the check at "
                                  "the end will say which problem to fix.")  # fmt: skip
                    if wanted is not None:
                        writer.start_phase(wanted)  # type: ignore[arg-type]
                        guide(GUIDE[wanted].format(n=plan.n_passes))
                    phase, phase_start = wanted, frame.index
                writer.write_frame(frame.timestamp_us, frame.ir, frame.depth_mm)
                observe(frame, phase)
                if on_progress:
                    on_progress(frame.index + 1, total)
            if phase is not None:
                writer.end_phase()
            n_frames = writer.n_frames
    except OSError as exc:
        if exc.errno == errno.ENOSPC:
            log.error("disk full while recording %s", dest)
            raise DiskFullError("while recording; the part recorded so far is kept") from None
        raise
    _sidecar(dest).unlink(missing_ok=True)
    if n_frames == 0:
        dest.unlink(missing_ok=True)
        raise AgentError("The camera sent no images; nothing was recorded.")
    guide(GUIDE["done"])
    return RecordResult(dest, n_frames, started.isoformat(timespec="seconds"))


def _phase_at(index: int, timestamp_us: int, scripted: tuple[Phase, ...] | None, plan: Plan,
              kind: str, done: Callable[[], bool]) -> str | None:  # fmt: skip
    if scripted is not None:
        for p in scripted:
            if p.start_frame <= index <= p.end_frame:
                return p.name
        return None
    t_s = timestamp_us / 1e6
    if kind == "calibration":
        return "stop" if t_s > plan.max_walk_s or (done() and index % 15 == 0) else "calibration"
    if t_s < plan.static_s:
        return "static"
    if t_s > plan.static_s + plan.max_walk_s:
        return "stop"
    if index % 15 == 0 and done():
        return "stop"
    return "walk"


@contextmanager
def _writing(path: Path) -> Iterator[None]:
    """Hold an exclusive lock beside ``path`` while it is written (see ``_being_written``)."""
    lock = path.with_name(path.name + ".lock")
    with open(lock, "w") as f:
        if fcntl is not None:
            fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            lock.unlink(missing_ok=True)


def _being_written(path: Path) -> bool:
    lock = path.with_name(path.name + ".lock")
    if not lock.exists():
        return False
    if fcntl is None:  # no flock (Windows): trust a lock younger than a minute
        return time.time() - lock.stat().st_mtime < 60
    with open(lock) as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return True
        fcntl.flock(f, fcntl.LOCK_UN)
    return False


def recover_unfinished(paths: AgentPaths, spool: Spool) -> list[str]:
    """Rescue recordings left unfinished in ``work/`` (crash, power cut) into the spool.

    Returns the spooled uids. A file that cannot be rescued is left where it is.
    """
    rescued = []
    for src in sorted(paths.work.glob("*.tgr")):
        if src.name.endswith(".recovered.tgr") or _being_written(src):
            continue
        try:
            entry = spool.add(src, source="record", move=True)
            rescued.append(entry.uid)
            continue
        except RecordingError:  # no trailer, a cut or damaged last part: rescue the rest
            pass
        except Exception as exc:  # any failure: keep the file for support, try the next
            log.warning("cannot queue %s: %s", src, exc)
            continue
        phases = None
        if _sidecar(src).exists():
            phases = [Phase(**p) for p in json.loads(_sidecar(src).read_text())]
        dest = src.with_name(src.stem + ".recovered.tgr")
        dest.unlink(missing_ok=True)
        try:
            try:
                n = _recover(src, dest, phases=phases)
            except RecordingError:  # a marked phase ends after the last intact chunk
                dest.unlink(missing_ok=True)
                n = _recover(src, dest)
        except Exception as exc:  # any failure: keep the file for support, try the next
            log.warning("cannot recover %s: %s", src, exc)
            dest.unlink(missing_ok=True)
            continue
        if n == 0:
            dest.unlink()
            continue
        entry = spool.add(dest, source="recovered", move=True)
        log.info("recovered %d frames of %s as %s", n, src.name, entry.uid)
        src.unlink()
        _sidecar(src).unlink(missing_ok=True)
        rescued.append(entry.uid)
    return rescued
