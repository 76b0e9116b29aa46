"""The local spool: finished recordings waiting for upload, safe across crashes.

Each entry is a folder ``spool/<recording uid>/`` holding ``recording.tgr`` and
``meta.json``. An entry appears atomically (built under a temporary name, then renamed), so
a crash leaves either no entry or a complete one. The uid is the recording id inside every
part, so the same recording added twice is one entry and, once the service confirmed it
(``uploaded.jsonl``), it is never added or sent again. An entry is deleted only by
:meth:`Spool.confirm`, which the uploader calls after the service confirmed every part's
checksum and assembled the recording. Recordings the service refuses move to
``rejected/<uid>/`` with the reason, kept for support.
"""

from __future__ import annotations

import datetime as dt
import errno
import json
import os
import shutil
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

from telegait.recording import iter_parts
from telegait_agent.config import AgentPaths
from telegait_agent.errors import AgentError, DiskFullError

RECORDING = "recording.tgr"
META = "meta.json"


def _now() -> str:
    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@dataclass
class EntryMeta:
    uid: str
    kind: str
    size_bytes: int
    n_parts: int
    added_at: str = field(default_factory=_now)
    recorded_at: str | None = None
    source: str = ""
    attempts: int = 0
    last_error: str | None = None
    last_attempt_at: str | None = None
    rejected_reason: str | None = None


@dataclass(frozen=True)
class SpoolEntry:
    path: Path
    meta: EntryMeta

    @property
    def recording(self) -> Path:
        return self.path / RECORDING

    @property
    def uid(self) -> str:
        return self.meta.uid


def _write_meta(folder: Path, meta: EntryMeta) -> None:
    tmp = folder / (META + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(asdict(meta), f, indent=2)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, folder / META)


def _read_meta(folder: Path) -> EntryMeta:
    return EntryMeta(**json.loads((folder / META).read_text(encoding="utf-8")))


class Spool:
    def __init__(self, paths: AgentPaths) -> None:
        self.paths = paths.ensure()

    def uploaded_uids(self) -> set[str]:
        try:
            lines = self.paths.uploaded.read_text(encoding="utf-8").splitlines()
        except FileNotFoundError:
            return set()
        uids = set()
        for line in lines:
            try:
                uids.add(json.loads(line)["uid"])
            except (json.JSONDecodeError, KeyError, TypeError):
                continue  # a line cut by a power loss
        return uids

    def add(self, recording: Path, *, kind: str | None = None, source: str = "",
            recorded_at: str | None = None, move: bool = True) -> SpoolEntry:  # fmt: skip
        """Queue a finished recording; every part is verified first.

        ``move`` moves the file (same file system) instead of copying it. Returns the entry
        (the existing one if this recording is already waiting).

        Raises
        ------
        RecordingError
            If the file is not a complete, intact recording.
        AgentError
            If the service already has this recording.
        """
        parts = list(_part_summaries(recording))
        uid = parts[0][2]
        header_kind = _header_kind(recording)
        if uid in self.uploaded_uids():
            raise AgentError(f"recording {uid} was already uploaded; it is not sent twice")
        final = self.paths.spool / uid
        if final.exists():
            return self.entry(uid)
        tmp = self.paths.spool / f".adding-{uid}"
        shutil.rmtree(tmp, ignore_errors=True)
        meta = EntryMeta(uid=uid, kind=kind or header_kind, size_bytes=recording.stat().st_size,
                         n_parts=len(parts), source=source,
                         recorded_at=recorded_at or _mtime_iso(recording))  # fmt: skip
        try:
            tmp.mkdir(mode=0o700)
            if move:
                try:
                    os.replace(recording, tmp / RECORDING)
                except OSError as exc:
                    if exc.errno != errno.EXDEV:
                        raise
                    shutil.copyfile(recording, tmp / RECORDING)
                    recording.unlink()
            else:
                shutil.copyfile(recording, tmp / RECORDING)
            with open(tmp / RECORDING, "rb") as f:
                os.fsync(f.fileno())
            _write_meta(tmp, meta)
            os.replace(tmp, final)
            _fsync_dir(self.paths.spool)
        except OSError as exc:
            if tmp.exists() and (tmp / RECORDING).exists() and move and not recording.exists():
                os.replace(tmp / RECORDING, recording)  # give the file back
            shutil.rmtree(tmp, ignore_errors=True)
            if exc.errno == errno.ENOSPC:
                raise DiskFullError(f"while queueing {recording.name} for upload") from None
            raise
        return SpoolEntry(final, meta)

    def entry(self, uid: str) -> SpoolEntry:
        folder = self.paths.spool / uid
        return SpoolEntry(folder, _read_meta(folder))

    def entries(self) -> list[SpoolEntry]:
        """Waiting entries, oldest first (half-built ``.adding-*`` folders are removed)."""
        found = []
        for folder in sorted(self.paths.spool.iterdir()):
            if folder.name.startswith(".adding-"):
                shutil.rmtree(folder, ignore_errors=True)
                continue
            if folder.is_dir() and (folder / META).exists():
                found.append(SpoolEntry(folder, _read_meta(folder)))
        return sorted(found, key=lambda e: (e.meta.added_at, e.uid))

    def rejected(self) -> list[SpoolEntry]:
        return [SpoolEntry(f, _read_meta(f)) for f in sorted(self.paths.rejected.iterdir())
                if (f / META).exists()]  # fmt: skip

    def note_attempt(self, entry: SpoolEntry, error: str | None) -> None:
        entry.meta.attempts += 1
        entry.meta.last_error = error
        entry.meta.last_attempt_at = _now()
        if entry.path.exists():
            _write_meta(entry.path, entry.meta)

    def confirm(self, entry: SpoolEntry, server_recording_id: str) -> None:
        """The service confirmed the whole recording: note it, then delete the local copy."""
        line = json.dumps(
            {
                "uid": entry.uid,
                "kind": entry.meta.kind,
                "recorded_at": entry.meta.recorded_at,
                "server_recording_id": server_recording_id,
                "uploaded_at": _now(),
            }
        )
        with open(self.paths.uploaded, "a", encoding="utf-8") as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())
        shutil.rmtree(entry.path)

    def forget(self, entry: SpoolEntry) -> None:
        """Delete an entry already in ``uploaded.jsonl`` (killed between noting and deleting)."""
        if entry.uid not in self.uploaded_uids():
            raise AgentError(f"recording {entry.uid} is not confirmed; it is not deleted")
        shutil.rmtree(entry.path)

    def reject(self, entry: SpoolEntry, reason: str) -> Path:
        """Keep a refused recording for support, out of the upload queue."""
        entry.meta.rejected_reason = reason
        _write_meta(entry.path, entry.meta)
        dest = self.paths.rejected / entry.uid
        shutil.rmtree(dest, ignore_errors=True)
        os.replace(entry.path, dest)
        return dest

    def uploaded(self) -> Iterator[dict]:
        try:
            lines = self.paths.uploaded.read_text(encoding="utf-8").splitlines()
        except FileNotFoundError:
            return
        for line in lines:
            try:
                yield json.loads(line)
            except json.JSONDecodeError:
                continue


def _part_summaries(recording: Path) -> Iterator[tuple[str, int, str]]:
    for p in iter_parts(recording):
        yield p.kind, p.index, p.recording_id


def _header_kind(recording: Path) -> str:
    from telegait.recording import open_recording

    with open_recording(recording) as rec:
        return rec.header.kind


def _mtime_iso(path: Path) -> str:
    return dt.datetime.fromtimestamp(path.stat().st_mtime, dt.UTC).isoformat(timespec="seconds")
