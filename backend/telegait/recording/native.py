"""Read, verify, split and assemble native ``.tgr`` recordings.

Opening reads only the header and the trailer. Frames are decoded one chunk at a time,
and every chunk is checked against its own checksum and the trailer's index before use,
so iterating holds one chunk in memory whatever the recording's length.
"""

from __future__ import annotations

import bisect
import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from types import TracebackType

import numpy as np
from numpy.typing import NDArray

from telegait.recording.errors import (
    ChecksumMismatchError,
    CorruptPartError,
    IncompleteRecordingError,
    InvalidHeaderError,
    NotARecordingError,
    RecordingError,
)
from telegait.recording.header import Frame, Phase, RecordingHeader
from telegait.recording.parts import (
    DIGEST_BYTES,
    MAX_FRAMES_PER_CHUNK,
    PREFIX_BYTES,
    TAGS,
    TRAILER_TAIL_BYTES,
    ChunkBody,
    ChunkEntry,
    Part,
    Trailer,
    build_part,
    decode_chunk_body,
    decode_header_body,
    decode_trailer_body,
    encode_trailer_body,
    parse_part,
    read_part,
    trailer_part_length,
)

NATIVE_MAGIC = TAGS["header"]


def is_native_file(path: str | Path) -> bool:
    """Whether ``path`` is a file starting with the native format's magic bytes."""
    path = Path(path)
    if not path.is_file():
        return False
    with open(path, "rb") as f:
        return f.read(len(NATIVE_MAGIC)) == NATIVE_MAGIC


def _with_phases(header: RecordingHeader, phases: tuple[Phase, ...], n_frames: int, where: str):
    late = [p.name for p in phases if p.end_frame >= n_frames]
    if late:
        raise InvalidHeaderError(f"{where}: phases {late} end after the last frame {n_frames - 1}")
    try:
        return RecordingHeader.model_validate({**header.model_dump(), "phases": phases})
    except ValueError as exc:
        raise InvalidHeaderError(f"{where}: phases are invalid: {exc}") from None


class NativeRecording:
    """A native recording opened for reading (use :func:`open_recording`).

    Attributes
    ----------
    header : RecordingHeader
        With the phases as finally marked (from the trailer).
    n_frames : int
    timestamps_us : ndarray of shape (n_frames,), int64
    recording_id : str
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file = open(self.path, "rb")
        self._cached: tuple[int, ChunkBody] | None = None
        try:
            self._load()
        except BaseException:
            self._file.close()
            raise

    def _load(self) -> None:
        where = str(self.path)
        size = os.fstat(self._file.fileno()).st_size
        if self._file.read(len(NATIVE_MAGIC)) != NATIVE_MAGIC:
            raise NotARecordingError(f"{where} is not a TeleGait recording (no .tgr magic bytes)")
        self._file.seek(0)
        header_part = read_part(self._file, f"{where}: header")
        if header_part is None or header_part.kind != "header":
            raise CorruptPartError(f"{where}: the file does not start with a header part")
        header, _ = decode_header_body(header_part.body)
        self.recording_id = header_part.recording_id
        header_end = len(header_part.data)
        tail_bytes = TRAILER_TAIL_BYTES + DIGEST_BYTES
        self._file.seek(max(size - tail_bytes, 0))
        trailer_len = trailer_part_length(self._file.read(tail_bytes))
        if trailer_len is None:
            raise IncompleteRecordingError(
                f"{where} has no trailer: the recorder stopped before closing it or the "
                "file was cut short; re-copy it, or keep its complete chunks with "
                "recover_recording()"
            )
        trailer_start = size - trailer_len
        if trailer_start < header_end:
            raise CorruptPartError(f"{where}: the trailer overlaps the header")
        self._file.seek(trailer_start)
        trailer_part = read_part(self._file, f"{where}: trailer")
        if trailer_part is None or trailer_part.kind != "trailer":
            raise CorruptPartError(f"{where}: no trailer part where the file's end points")
        if trailer_part.recording_id != self.recording_id:
            raise CorruptPartError(f"{where}: the trailer belongs to another recording")
        trailer = decode_trailer_body(trailer_part.body, f"{where}: trailer")
        _check_index(trailer, header_end, trailer_start, where)
        self.header = _with_phases(header, trailer.phases, trailer.n_frames, where)
        self._trailer = trailer
        self._chunk_starts = [c.first_frame for c in trailer.chunks]

    @property
    def n_frames(self) -> int:
        return self._trailer.n_frames

    @property
    def n_chunks(self) -> int:
        return len(self._trailer.chunks)

    @property
    def timestamps_us(self) -> NDArray[np.int64]:
        return self._trailer.timestamps_us.copy()

    def _chunk(self, k: int) -> ChunkBody:
        if self._cached is not None and self._cached[0] == k:
            return self._cached[1]
        entry = self._trailer.chunks[k]
        where = f"{self.path}: chunk {k}"
        self._file.seek(entry.offset)
        part = parse_part(self._file.read(entry.length), where)
        _check_chunk_part(part, entry, k, self.recording_id, where)
        after_us = int(self._trailer.timestamps_us[entry.first_frame - 1]) if k else -1
        camera = self.header.camera
        body = decode_chunk_body(
            part.body, height=camera.height, width=camera.width, after_us=after_us, where=where
        )
        expected_us = self._trailer.timestamps_us[
            entry.first_frame : entry.first_frame + entry.n_frames
        ]
        if body.first_frame != entry.first_frame or not np.array_equal(
            body.timestamps_us, expected_us
        ):
            raise CorruptPartError(f"{where}: frames or timestamps differ from the trailer's index")
        self._cached = (k, body)
        return body

    def read_frame(self, index: int) -> Frame:
        """Decode frame ``index`` (0 <= index < n_frames), reading only its chunk."""
        if not 0 <= index < self.n_frames:
            raise IndexError(f"frame {index} is outside 0..{self.n_frames - 1}")
        k = bisect.bisect_right(self._chunk_starts, index) - 1
        body = self._chunk(k)
        j = index - body.first_frame
        ir, depth_mm = body.planes(j)
        return Frame(index, int(body.timestamps_us[j]), ir, depth_mm)

    def iter_frames(self, start: int = 0, stop: int | None = None) -> Iterator[Frame]:
        """Yield frames ``start`` to ``stop - 1`` in order, one chunk in memory at a time."""
        stop = self.n_frames if stop is None else min(stop, self.n_frames)
        for index in range(max(start, 0), stop):
            yield self.read_frame(index)

    def verify(self, on_progress: Callable[[int, int], None] | None = None) -> None:
        """Check every chunk's checksum and structure without decoding its images."""
        for k in range(self.n_chunks):
            self._chunk(k)
            if on_progress is not None:
                on_progress(k + 1, self.n_chunks)

    def close(self) -> None:
        self._cached = None
        self._file.close()

    def __enter__(self) -> NativeRecording:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _check_index(trailer: Trailer, header_end: int, trailer_start: int, where: str) -> None:
    offset, first = header_end, 0
    for k, c in enumerate(trailer.chunks):
        if (
            c.offset != offset
            or c.first_frame != first
            or not 1 <= c.n_frames <= MAX_FRAMES_PER_CHUNK
        ):
            raise CorruptPartError(f"{where}: trailer index entry {k} is inconsistent")
        if c.length < PREFIX_BYTES + DIGEST_BYTES:
            raise CorruptPartError(f"{where}: trailer index entry {k} has an impossible length")
        offset += c.length
        first += c.n_frames
    if offset != trailer_start or first != trailer.n_frames:
        raise CorruptPartError(
            f"{where}: the trailer's index covers {first} frames up to byte {offset}, but the "
            f"file has {trailer.n_frames} frames and its trailer starts at byte {trailer_start}"
        )


def _check_chunk_part(part: Part, entry: ChunkEntry, k: int, recording_id: str, where: str) -> None:
    if part.kind != "chunk" or part.index != k:
        raise CorruptPartError(f"{where}: expected chunk {k}, found {part.kind} {part.index}")
    if part.recording_id != recording_id:
        raise CorruptPartError(f"{where}: the chunk belongs to another recording")
    if part.sha256 != entry.sha256:
        raise ChecksumMismatchError(f"{where}: checksum differs from the trailer's index")


class _PartSequence:
    """Checks that parts arrive as header, chunks 0..n-1, trailer, all of one recording."""

    def __init__(self, where: str) -> None:
        self.where = where
        self.header: RecordingHeader | None = None
        self.recording_id: str | None = None
        self.entries: list[ChunkEntry] = []
        self.offset = 0
        self.n_frames = 0
        self.last_us = -1
        self.trailer: Trailer | None = None

    def add(self, part: Part) -> None:
        where = f"{self.where}: {part.kind} {part.index}"
        if self.trailer is not None:
            raise CorruptPartError(f"{where} comes after the trailer")
        if self.header is None:
            if part.kind != "header":
                raise CorruptPartError(f"{where}: a recording starts with its header part")
            self.header, _ = decode_header_body(part.body)
            self.recording_id = part.recording_id
        elif part.recording_id != self.recording_id:
            raise CorruptPartError(f"{where} belongs to another recording")
        elif part.kind == "chunk":
            self._add_chunk(part, where)
        elif part.kind == "trailer":
            self._add_trailer(part, where)
        else:
            raise CorruptPartError(f"{where}: a second header part")
        self.offset += len(part.data)

    def _add_chunk(self, part: Part, where: str) -> None:
        if part.index != len(self.entries):
            raise CorruptPartError(f"{where}: expected chunk {len(self.entries)}")
        camera = self._header(where).camera
        body = decode_chunk_body(
            part.body, height=camera.height, width=camera.width, after_us=self.last_us, where=where
        )
        if body.first_frame != self.n_frames:
            raise CorruptPartError(
                f"{where} starts at frame {body.first_frame}, not {self.n_frames}"
            )
        self.entries.append(
            ChunkEntry(self.offset, len(part.data), self.n_frames, body.n_frames, part.sha256)
        )
        self.n_frames += body.n_frames
        self.last_us = int(body.timestamps_us[-1])

    def _add_trailer(self, part: Part, where: str) -> None:
        trailer = decode_trailer_body(part.body, where)
        if trailer.chunks != tuple(self.entries):
            raise ChecksumMismatchError(
                f"{where}: the trailer's chunk index does not match the chunks received"
            )
        _with_phases(self._header(where), trailer.phases, trailer.n_frames, where)
        self.trailer = trailer

    def _header(self, where: str) -> RecordingHeader:
        if self.header is None:
            raise CorruptPartError(f"{where}: a part before the header")
        return self.header

    def finish(self) -> None:
        if self.header is None:
            raise IncompleteRecordingError(f"{self.where}: no header part")
        if self.trailer is None:
            raise IncompleteRecordingError(
                f"{self.where}: no trailer after {len(self.entries)} chunks: the recording "
                "is incomplete; keep its complete chunks with recover_recording()"
            )


def iter_parts(path: str | Path) -> Iterator[Part]:
    """Yield a native file's parts in order, each verified, as the uploader sends them.

    Raises
    ------
    IncompleteRecordingError
        After the last complete part, if the file has no trailer.
    """
    if not is_native_file(path):
        raise NotARecordingError(f"{path} is not a TeleGait recording (no .tgr magic bytes)")
    sequence = _PartSequence(str(path))
    with open(path, "rb") as f:
        while (part := read_part(f, f"{path} at byte {f.tell()}")) is not None:
            sequence.add(part)
            yield part
    sequence.finish()


def assemble_parts(parts: Iterable[Part | bytes], dest: str | Path) -> Path:
    """Verify parts received separately and write them as one recording at ``dest``.

    Parts must come in file order (header, chunks by index, trailer). ``dest`` appears
    only once everything checked out.
    """
    dest = Path(dest)
    sequence = _PartSequence(str(dest))
    partial = dest.with_name(dest.name + ".partial")
    try:
        with open(partial, "xb") as f:
            for i, item in enumerate(parts):
                part = item if isinstance(item, Part) else parse_part(item, f"part {i}")
                sequence.add(part)
                f.write(part.data)
        sequence.finish()
        os.replace(partial, dest)
    finally:
        partial.unlink(missing_ok=True)
    return dest


def recover_recording(
    src: str | Path, dest: str | Path, *, phases: Iterable[Phase] | None = None
) -> int:
    """Write the intact start of ``src`` (header and complete chunks) as a valid recording.

    Reading stops at the first truncated, corrupt or out-of-order part, or at the trailer.

    Parameters
    ----------
    src : path
        A native file, typically left without a trailer by a crash or power cut.
    dest : path
        Where to write the recovered recording (must not exist).
    phases : iterable of Phase, optional
        Phases to store; by default the source trailer's (if intact) or its header's,
        keeping those that end within the recovered frames.

    Returns
    -------
    int
        The number of frames recovered.
    """
    sequence = _PartSequence(str(src))
    kept: list[Part] = []
    if not is_native_file(src):
        raise NotARecordingError(f"{src} is not a TeleGait recording (no .tgr magic bytes)")
    with open(src, "rb") as f:
        while True:
            try:
                part = read_part(f, f"{src} at byte {f.tell()}")
                if part is None:
                    break
                sequence.add(part)
            except RecordingError:
                if sequence.header is None:
                    raise
                break
            if part.kind == "trailer":
                break
            kept.append(part)
    header = sequence._header(str(src))
    if phases is None:
        found = sequence.trailer.phases if sequence.trailer is not None else header.phases
        phases = [p for p in found if p.end_frame < sequence.n_frames]
    trailer = Trailer(
        tuple(sorted(phases, key=lambda p: p.start_frame)),
        tuple(sequence.entries),
        _chunk_timestamps(kept, header),
    )
    _with_phases(header, trailer.phases, trailer.n_frames, str(dest))
    recording_id = bytes.fromhex(sequence.recording_id or "")
    with open(dest, "xb") as out:
        for part in kept:
            out.write(part.data)
        out.write(build_part("trailer", 0, recording_id, encode_trailer_body(trailer)).data)
    return trailer.n_frames


def _chunk_timestamps(parts: list[Part], header: RecordingHeader) -> NDArray[np.int64]:
    stamps = [np.zeros(0, dtype=np.int64)]
    for part in parts[1:]:
        body = decode_chunk_body(
            part.body,
            height=header.camera.height,
            width=header.camera.width,
            after_us=-1,
            where="recovered chunk",
        )
        stamps.append(body.timestamps_us)
    return np.concatenate(stamps)
