"""Write a native recording frame by frame, as the capture agent receives them.

The header part is written when the writer opens, a chunk part every
``frames_per_chunk`` frames (flushed and fsynced, so a power cut loses at most the frames
not yet in a chunk) and the trailer part on :meth:`RecordingWriter.close`. A file without
a trailer is reported as incomplete by the reader; :func:`recover_recording` turns its
complete chunks into a valid recording.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

import numpy as np
import pydantic
from numpy.typing import ArrayLike

from telegait.recording.codec import DEFAULT_CODEC, Codec
from telegait.recording.errors import (
    FrameShapeError,
    InvalidHeaderError,
    TimestampOrderError,
)
from telegait.recording.header import Phase, PhaseName, RecordingHeader
from telegait.recording.parts import (
    MAX_CHUNK_BODY_BYTES,
    MAX_FRAMES_PER_CHUNK,
    ChunkEntry,
    Part,
    PartKind,
    Trailer,
    build_part,
    encode_chunk_body,
    encode_header_body,
    encode_trailer_body,
)

DEFAULT_FRAMES_PER_CHUNK = 30


class RecordingWriter:
    """Write a ``.tgr`` recording; use as a context manager.

    Parameters
    ----------
    path : str or Path
        The file to create; an existing file is never overwritten (``FileExistsError``).
    header : RecordingHeader
        What is known at the start. Its ``phases`` are the starting phases; phases marked
        while recording are added to them and stored in the trailer.
    frames_per_chunk : int
        Frames per chunk, 1 to 120; 30 is one second at 30 fps.
    codec : Codec
    recording_id : bytes of length 16, optional
        Shared by all parts; random if not given.
    on_part : callable, optional
        Called with each :class:`~telegait.recording.parts.Part` once it is on disk
        (header, each chunk, then the trailer), e.g. to queue it for upload.
    fsync : bool
        Force each part to the disk before continuing.

    Examples
    --------
    >>> with RecordingWriter(path, header) as writer:  # doctest: +SKIP
    ...     writer.start_phase("walk")
    ...     writer.write_frame(0, ir, depth_mm)
    """

    def __init__(
        self,
        path: str | Path,
        header: RecordingHeader,
        *,
        frames_per_chunk: int = DEFAULT_FRAMES_PER_CHUNK,
        codec: Codec = DEFAULT_CODEC,
        recording_id: bytes | None = None,
        on_part: Callable[[Part], None] | None = None,
        fsync: bool = True,
    ) -> None:
        if not isinstance(header, RecordingHeader):
            raise TypeError(f"header must be a RecordingHeader, got {type(header).__name__}")
        if not 1 <= frames_per_chunk <= MAX_FRAMES_PER_CHUNK:
            raise ValueError(
                f"frames_per_chunk must be 1 to {MAX_FRAMES_PER_CHUNK}, got {frames_per_chunk}"
            )
        worst_case_bytes = frames_per_chunk * header.camera.width * header.camera.height * 5
        if worst_case_bytes > MAX_CHUNK_BODY_BYTES:
            raise ValueError(
                f"frames_per_chunk={frames_per_chunk} of {header.camera.width}x"
                f"{header.camera.height} frames may exceed the chunk limit of "
                f"{MAX_CHUNK_BODY_BYTES} bytes: use fewer frames per chunk"
            )
        if recording_id is None:
            recording_id = uuid.uuid4().bytes
        if len(recording_id) != 16:
            raise ValueError(f"recording_id must be 16 bytes, got {len(recording_id)}")
        self.header = header
        self.shape = (header.camera.height, header.camera.width)
        self._codec = Codec(codec)
        self._frames_per_chunk = frames_per_chunk
        self._recording_id = recording_id
        self._on_part = on_part
        self._fsync = fsync
        self._phases: list[Phase] = list(header.phases)
        self._open_phase: tuple[PhaseName, int] | None = None
        self._pending: list[tuple[int, np.ndarray, np.ndarray]] = []
        self._chunks: list[ChunkEntry] = []
        self._timestamps_us: list[int] = []
        self._file = open(path, "xb")
        self._offset = 0
        self._closed = False
        self._write_part("header", 0, encode_header_body(header, frames_per_chunk))

    @property
    def n_frames(self) -> int:
        """Frames written so far."""
        return len(self._timestamps_us)

    def write_frame(self, timestamp_us: int, ir: ArrayLike, depth_mm: ArrayLike) -> None:
        """Append one frame.

        Parameters
        ----------
        timestamp_us : int
            Capture time in microseconds, >= 0 and above the previous frame's.
        ir, depth_mm : ndarray of shape (H, W), uint16
            With (H, W) the header's image size.
        """
        self._check_open()
        if isinstance(timestamp_us, bool) or not isinstance(timestamp_us, int | np.integer):
            raise TypeError(f"timestamp_us must be an int, got {type(timestamp_us).__name__}")
        previous = self._timestamps_us[-1] if self._timestamps_us else -1
        if timestamp_us <= previous:
            raise TimestampOrderError(
                f"timestamp_us {timestamp_us} of frame {self.n_frames} does not follow "
                f"{previous}: timestamps must be strictly increasing from 0"
            )
        planes = [self._check_plane(name, a) for name, a in (("ir", ir), ("depth_mm", depth_mm))]
        self._pending.append((int(timestamp_us), planes[0], planes[1]))
        self._timestamps_us.append(int(timestamp_us))
        if len(self._pending) == self._frames_per_chunk:
            self._flush_chunk()

    def _check_plane(self, name: str, image: ArrayLike) -> np.ndarray:
        if not isinstance(image, np.ndarray) or image.dtype != np.uint16:
            dtype = getattr(image, "dtype", type(image).__name__)
            raise FrameShapeError(f"{name} must be a uint16 ndarray, got {dtype}")
        if image.shape != self.shape:
            raise FrameShapeError(f"{name} has shape {image.shape}, the header says {self.shape}")
        return image.copy()

    def mark_phase(self, name: PhaseName, start_frame: int, end_frame: int) -> None:
        """Record that frames ``start_frame`` to ``end_frame`` (inclusive) form a phase."""
        self._check_open()
        try:
            phase = Phase(name=name, start_frame=start_frame, end_frame=end_frame)
            RecordingHeader.model_validate(
                {**self.header.model_dump(), "phases": [*self._phases, phase]}
            )
        except pydantic.ValidationError as exc:
            raise InvalidHeaderError(f"cannot mark phase {name!r}: {exc}") from None
        self._phases.append(phase)

    def start_phase(self, name: PhaseName) -> None:
        """Open a phase starting at the next frame written; :meth:`end_phase` closes it."""
        self._check_open()
        if self._open_phase is not None:
            raise InvalidHeaderError(
                f"phase {self._open_phase[0]!r} is still open: call end_phase() first"
            )
        self._open_phase = (name, self.n_frames)

    def end_phase(self) -> None:
        """Close the open phase at the last frame written."""
        self._check_open()
        if self._open_phase is None:
            raise InvalidHeaderError("end_phase() without start_phase()")
        name, start = self._open_phase
        self._open_phase = None
        if self.n_frames > start:
            self.mark_phase(name, start, self.n_frames - 1)

    def close(self) -> None:
        """Write the last chunk and the trailer; the recording is then complete."""
        if self._closed:
            return
        if self._open_phase is not None:
            self.end_phase()
        late = [p for p in self._phases if p.end_frame >= self.n_frames]
        if late:
            self._abort()
            raise InvalidHeaderError(
                f"phases {[p.name for p in late]} end after the last frame "
                f"({self.n_frames - 1}); the recording was left incomplete"
            )
        self._flush_chunk()
        trailer = Trailer(
            tuple(sorted(self._phases, key=lambda p: p.start_frame)),
            tuple(self._chunks),
            np.asarray(self._timestamps_us, dtype=np.int64),
        )
        self._write_part("trailer", 0, encode_trailer_body(trailer))
        self._file.close()
        self._closed = True

    def _abort(self) -> None:
        """Keep what is complete on disk but write no trailer (as a crash would)."""
        self._flush_chunk()
        self._file.close()
        self._closed = True

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        elif not self._closed:
            self._abort()

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError("the recording writer is closed")

    def _flush_chunk(self) -> None:
        if not self._pending:
            return
        first = self.n_frames - len(self._pending)
        stamps, irs, depths = zip(*self._pending, strict=True)
        body = encode_chunk_body(first, stamps, irs, depths, self._codec)
        offset = self._offset
        part = self._write_part("chunk", len(self._chunks), body)
        self._chunks.append(ChunkEntry(offset, len(part.data), first, len(stamps), part.sha256))
        self._pending.clear()

    def _write_part(self, kind: PartKind, index: int, body: bytes) -> Part:
        part = build_part(kind, index, self._recording_id, body)
        self._file.write(part.data)
        self._file.flush()
        if self._fsync:
            os.fsync(self._file.fileno())
        self._offset += len(part.data)
        if self._on_part is not None:
            self._on_part(part)
        return part
