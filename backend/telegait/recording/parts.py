"""The parts of a native ``.tgr`` recording: envelope, header, chunk and trailer bodies.

A recording is exactly the concatenation of its parts (``docs/recording-format.md``).
Every part is ``prefix (40 bytes) + body + SHA-256 of prefix and body (32 bytes)``, with
the prefix ``tag (8 bytes), format version (uint16), flags (uint16), index (uint32),
body length (uint64), recording id (16 bytes)``, all little-endian. Limits are checked
from the prefix before a body is read, so no input makes the reader allocate more than
:data:`MAX_CHUNK_BODY_BYTES` at a time.
"""

from __future__ import annotations

import hashlib
import json
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, BinaryIO, Literal

import numpy as np
import pydantic
from numpy.typing import NDArray

from telegait.recording.codec import Codec, decode_plane, encode_plane
from telegait.recording.errors import (
    ChecksumMismatchError,
    CorruptPartError,
    FrameShapeError,
    InvalidHeaderError,
    MissingIntrinsicsError,
    SizeLimitError,
    TimestampOrderError,
    TruncatedRecordingError,
    UnsupportedVersionError,
)
from telegait.recording.header import Phase, RecordingHeader

FORMAT_VERSION = 1
PartKind = Literal["header", "chunk", "trailer"]
TAGS: dict[PartKind, bytes] = {
    "header": b"\x89TGRHDR\n",
    "chunk": b"\x89TGRCHK\n",
    "trailer": b"\x89TGRTRL\n",
}
_KINDS = {tag: kind for kind, tag in TAGS.items()}
_PREFIX = struct.Struct("<8sHHIQ16s")
PREFIX_BYTES = _PREFIX.size
DIGEST_BYTES = 32
RECORDING_ID_BYTES = 16

MAX_FRAMES_PER_CHUNK = 120
MAX_IMAGE_PIXELS = 1024 * 1024
MAX_HEADER_BODY_BYTES = 1 << 20
MAX_CHUNK_BODY_BYTES = 128 << 20
MAX_TRAILER_BODY_BYTES = 64 << 20
_MAX_BODY_BYTES: dict[PartKind, int] = {
    "header": MAX_HEADER_BODY_BYTES,
    "chunk": MAX_CHUNK_BODY_BYTES,
    "trailer": MAX_TRAILER_BODY_BYTES,
}

_CHUNK_HEAD = struct.Struct("<QIHHB3x")
_TRAILER_JSON_LEN = struct.Struct("<I")
_TRAILER_TAIL = struct.Struct("<Q8s")
TRAILER_END_MAGIC = b"TGR-END\n"
TRAILER_TAIL_BYTES = _TRAILER_TAIL.size


@dataclass(frozen=True)
class Part:
    """One self-contained, checksummed piece of a recording.

    Attributes
    ----------
    kind : {"header", "chunk", "trailer"}
    index : int
        The chunk number from 0; 0 for the header and the trailer.
    data : bytes
        The whole part as it lies in the file (what is uploaded).
    sha256 : str
        Hex SHA-256 that the part carries in its last 32 bytes (of all bytes before them).
    recording_id : str
        Hex id shared by all parts of one recording.
    """

    kind: PartKind
    index: int
    data: bytes
    sha256: str
    recording_id: str

    @property
    def body(self) -> memoryview:
        return memoryview(self.data)[PREFIX_BYTES:-DIGEST_BYTES]


def build_part(kind: PartKind, index: int, recording_id: bytes, body: bytes) -> Part:
    """Wrap ``body`` in the part envelope and sign it."""
    prefix = _PREFIX.pack(TAGS[kind], FORMAT_VERSION, 0, index, len(body), recording_id)
    digest = hashlib.sha256(prefix)
    digest.update(body)
    data = b"".join((prefix, body, digest.digest()))
    return Part(kind, index, data, digest.hexdigest(), recording_id.hex())


def _parse_prefix(prefix: bytes, where: str) -> tuple[PartKind, int, int, bytes]:
    tag, version, flags, index, body_len, recording_id = _PREFIX.unpack(prefix)
    kind = _KINDS.get(tag)
    if kind is None:
        raise CorruptPartError(
            f"{where}: no part starts here (tag {tag!r}); the data is not a TeleGait "
            "recording part or is corrupt"
        )
    if version != FORMAT_VERSION:
        raise UnsupportedVersionError(
            f"{where}: format version {version}; this TeleGait reads version "
            f"{FORMAT_VERSION}: upgrade TeleGait to read it"
        )
    if flags != 0:
        raise CorruptPartError(f"{where}: unknown flags {flags:#06x} in a version-1 part")
    if body_len > _MAX_BODY_BYTES[kind]:
        raise SizeLimitError(
            f"{where}: {kind} part declares {body_len} bytes, over the limit of "
            f"{_MAX_BODY_BYTES[kind]}; the file is corrupt or was not written by TeleGait"
        )
    return kind, index, body_len, recording_id


def _check_digest(data: bytes, where: str) -> str:
    digest = hashlib.sha256(memoryview(data)[:-DIGEST_BYTES]).digest()
    if digest != data[-DIGEST_BYTES:]:
        raise ChecksumMismatchError(
            f"{where}: checksum mismatch, the part's bytes were altered; re-copy or re-upload it"
        )
    return digest.hex()


def parse_part(data: bytes, where: str = "part") -> Part:
    """Check that ``data`` is exactly one intact part and return it.

    Raises
    ------
    TruncatedRecordingError, CorruptPartError, ChecksumMismatchError,
    UnsupportedVersionError, SizeLimitError
    """
    data = bytes(data)
    if len(data) < PREFIX_BYTES + DIGEST_BYTES:
        raise TruncatedRecordingError(f"{where}: {len(data)} bytes is shorter than any part")
    kind, index, body_len, recording_id = _parse_prefix(data[:PREFIX_BYTES], where)
    expected = PREFIX_BYTES + body_len + DIGEST_BYTES
    if len(data) < expected:
        raise TruncatedRecordingError(
            f"{where}: {kind} part is {len(data)} bytes, its prefix declares {expected}"
        )
    if len(data) > expected:
        raise CorruptPartError(
            f"{where}: {len(data) - expected} bytes after the end of the {kind} part"
        )
    sha = _check_digest(data, where)
    return Part(kind, index, data, sha, recording_id.hex())


def read_part(stream: BinaryIO, where: str) -> Part | None:
    """Read the part starting at the stream's position; ``None`` at a clean end of file."""
    prefix = stream.read(PREFIX_BYTES)
    if not prefix:
        return None
    if len(prefix) < PREFIX_BYTES:
        raise TruncatedRecordingError(f"{where}: the file ends inside a part's prefix")
    kind, index, body_len, recording_id = _parse_prefix(prefix, where)
    rest = stream.read(body_len + DIGEST_BYTES)
    if len(rest) < body_len + DIGEST_BYTES:
        raise TruncatedRecordingError(
            f"{where}: the file ends inside {kind} part {index} "
            f"({len(rest)} of {body_len + DIGEST_BYTES} bytes)"
        )
    data = prefix + rest
    sha = _check_digest(data, where)
    return Part(kind, index, data, sha, recording_id.hex())


def _load_json(body: memoryview | bytes, what: str) -> Any:
    try:
        return json.loads(bytes(body).decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InvalidHeaderError(f"{what} is not valid UTF-8 JSON ({exc})") from None


def validate_header(values: Any, what: str) -> RecordingHeader:
    """Build a :class:`RecordingHeader`, turning validation errors into recording errors."""
    try:
        return RecordingHeader.model_validate(values)
    except pydantic.ValidationError as exc:
        missing = [
            ".".join(str(p) for p in err["loc"])
            for err in exc.errors()
            if err["type"] == "missing" and err["loc"][:1] == ("camera",)
        ]
        if missing or not (isinstance(values, dict) and "camera" in values):
            raise MissingIntrinsicsError(
                f"{what} lacks camera intrinsics {missing or ['camera']}: add them "
                "(fx, fy, cx, cy, k1, k2, k3, p1, p2 from the device or a calibration)"
            ) from None
        raise InvalidHeaderError(f"{what} is invalid: {exc}") from None


def encode_header_body(header: RecordingHeader, frames_per_chunk: int) -> bytes:
    doc = {"header": header.model_dump(mode="json"), "frames_per_chunk": frames_per_chunk}
    return json.dumps(doc, sort_keys=True).encode("utf-8")


def decode_header_body(body: memoryview | bytes) -> tuple[RecordingHeader, int]:
    doc = _load_json(body, "recording header")
    if not isinstance(doc, dict) or set(doc) != {"header", "frames_per_chunk"}:
        raise InvalidHeaderError("recording header must hold 'header' and 'frames_per_chunk'")
    frames_per_chunk = doc["frames_per_chunk"]
    if not isinstance(frames_per_chunk, int) or not 1 <= frames_per_chunk <= MAX_FRAMES_PER_CHUNK:
        raise InvalidHeaderError(f"recording header: bad frames_per_chunk {frames_per_chunk!r}")
    header = validate_header(doc["header"], "recording header")
    if header.camera.width * header.camera.height > MAX_IMAGE_PIXELS:
        raise SizeLimitError(
            f"recording header: {header.camera.width}x{header.camera.height} images exceed "
            f"the limit of {MAX_IMAGE_PIXELS} pixels"
        )
    return header, frames_per_chunk


def check_timestamps(timestamps_us: NDArray[np.int64], after_us: int, where: str) -> None:
    """Raise unless the timestamps are >= 0, strictly increasing and above ``after_us``."""
    previous = np.concatenate(([after_us], timestamps_us[:-1]))
    bad = np.flatnonzero(timestamps_us <= previous)
    if bad.size:
        i = int(bad[0])
        raise TimestampOrderError(
            f"{where}: timestamp {int(timestamps_us[i])} us at position {i} does not follow "
            f"{int(previous[i])} us; timestamps must be strictly increasing from 0"
        )


def encode_chunk_body(
    first_frame: int,
    timestamps_us: Sequence[int],
    irs: Sequence[NDArray[np.uint16]],
    depths_mm: Sequence[NDArray[np.uint16]],
    codec: Codec,
) -> bytes:
    """Encode frames ``first_frame ...`` as a chunk body (frames already validated)."""
    height, width = irs[0].shape
    blobs = [
        encode_plane(plane, codec) for pair in zip(irs, depths_mm, strict=True) for plane in pair
    ]
    sizes = np.array([len(b) for b in blobs], dtype="<u4")
    head = _CHUNK_HEAD.pack(first_frame, len(irs), height, width, codec)
    stamps = np.asarray(timestamps_us, dtype="<i8")
    return b"".join([head, stamps.tobytes(), sizes.tobytes(), *blobs])


@dataclass(frozen=True)
class ChunkBody:
    """A parsed chunk body; planes are decoded one frame at a time by :meth:`planes`."""

    first_frame: int
    codec: Codec
    height: int
    width: int
    timestamps_us: NDArray[np.int64]
    _blobs: tuple[memoryview, ...]

    @property
    def n_frames(self) -> int:
        return len(self.timestamps_us)

    def planes(self, j: int) -> tuple[NDArray[np.uint16], NDArray[np.uint16]]:
        """Decode frame ``j`` of the chunk as ``(ir, depth_mm)``."""
        ir_blob, depth_blob = self._blobs[2 * j], self._blobs[2 * j + 1]
        return (
            decode_plane(ir_blob, self.codec, self.height, self.width),
            decode_plane(depth_blob, self.codec, self.height, self.width),
        )


def decode_chunk_body(
    body: memoryview, *, height: int, width: int, after_us: int, where: str
) -> ChunkBody:
    """Parse a chunk body and check it against the image size of its header.

    ``after_us`` is the timestamp of the frame before the chunk (-1 for the first).
    """
    if len(body) < _CHUNK_HEAD.size:
        raise CorruptPartError(f"{where}: chunk body of {len(body)} bytes has no frame table")
    first_frame, n_frames, chunk_h, chunk_w, codec_id = _CHUNK_HEAD.unpack(body[: _CHUNK_HEAD.size])
    if not 1 <= n_frames <= MAX_FRAMES_PER_CHUNK:
        raise SizeLimitError(
            f"{where}: chunk declares {n_frames} frames, allowed 1 to {MAX_FRAMES_PER_CHUNK}"
        )
    if (chunk_h, chunk_w) != (height, width):
        raise FrameShapeError(
            f"{where}: chunk holds {chunk_h}x{chunk_w} frames, the header says {height}x{width}"
        )
    try:
        codec = Codec(codec_id)
    except ValueError:
        raise CorruptPartError(
            f"{where}: unknown codec id {codec_id}; known: {[int(c) for c in Codec]}"
        ) from None
    table_end = _CHUNK_HEAD.size + 8 * n_frames + 8 * n_frames
    if len(body) < table_end:
        raise CorruptPartError(f"{where}: chunk body ends inside its frame table")
    stamps_end = _CHUNK_HEAD.size + 8 * n_frames
    timestamps_us = np.frombuffer(body[_CHUNK_HEAD.size : stamps_end], "<i8").astype(np.int64)
    check_timestamps(timestamps_us, after_us, where)
    sizes = np.frombuffer(body[stamps_end:table_end], "<u4").astype(np.int64)
    if table_end + int(sizes.sum()) != len(body):
        raise CorruptPartError(
            f"{where}: frame table accounts for {table_end + int(sizes.sum())} bytes, "
            f"the chunk body has {len(body)}"
        )
    ends = table_end + np.cumsum(sizes)
    starts = ends - sizes
    blobs = tuple(body[s:e] for s, e in zip(starts.tolist(), ends.tolist(), strict=True))
    return ChunkBody(first_frame, codec, height, width, timestamps_us, blobs)


@dataclass(frozen=True)
class ChunkEntry:
    """The trailer's index entry of one chunk: where it lies and what it must hash to."""

    offset: int
    length: int
    first_frame: int
    n_frames: int
    sha256: str


@dataclass(frozen=True)
class Trailer:
    phases: tuple[Phase, ...]
    chunks: tuple[ChunkEntry, ...]
    timestamps_us: NDArray[np.int64]

    @property
    def n_frames(self) -> int:
        return len(self.timestamps_us)


def encode_trailer_body(trailer: Trailer) -> bytes:
    doc = {
        "n_frames": trailer.n_frames,
        "phases": [p.model_dump(mode="json") for p in trailer.phases],
        "chunks": [
            [c.offset, c.length, c.first_frame, c.n_frames, c.sha256] for c in trailer.chunks
        ],
    }
    text = json.dumps(doc, sort_keys=True).encode("utf-8")
    stamps = np.asarray(trailer.timestamps_us, dtype="<i8").tobytes()
    body_len = _TRAILER_JSON_LEN.size + len(text) + len(stamps) + TRAILER_TAIL_BYTES
    part_len = PREFIX_BYTES + body_len + DIGEST_BYTES
    tail = _TRAILER_TAIL.pack(part_len, TRAILER_END_MAGIC)
    return b"".join((_TRAILER_JSON_LEN.pack(len(text)), text, stamps, tail))


def _chunk_entry(values: Any, where: str) -> ChunkEntry:
    ok = (
        isinstance(values, list)
        and len(values) == 5
        and all(isinstance(v, int) and v >= 0 for v in values[:4])
        and isinstance(values[4], str)
        and len(values[4]) == 64
    )
    if not ok:
        raise CorruptPartError(f"{where}: malformed chunk index entry {values!r}")
    return ChunkEntry(*values)


def decode_trailer_body(body: memoryview, where: str) -> Trailer:
    n_json = _TRAILER_JSON_LEN.size
    if len(body) < n_json + TRAILER_TAIL_BYTES:
        raise CorruptPartError(f"{where}: trailer body is too short")
    (text_len,) = _TRAILER_JSON_LEN.unpack(body[:n_json])
    stamps_bytes = len(body) - n_json - text_len - TRAILER_TAIL_BYTES
    if stamps_bytes < 0 or stamps_bytes % 8:
        raise CorruptPartError(f"{where}: trailer layout is inconsistent")
    doc = _load_json(body[n_json : n_json + text_len], f"{where}: trailer")
    if not isinstance(doc, dict) or set(doc) != {"n_frames", "phases", "chunks"}:
        raise CorruptPartError(f"{where}: trailer must hold n_frames, phases and chunks")
    timestamps_us = np.frombuffer(
        body[n_json + text_len : n_json + text_len + stamps_bytes], "<i8"
    ).astype(np.int64)
    if doc["n_frames"] != len(timestamps_us):
        raise CorruptPartError(
            f"{where}: trailer says {doc['n_frames']!r} frames but holds "
            f"{len(timestamps_us)} timestamps"
        )
    check_timestamps(timestamps_us, -1, f"{where}: trailer")
    if not isinstance(doc["chunks"], list) or not isinstance(doc["phases"], list):
        raise CorruptPartError(f"{where}: trailer chunks and phases must be lists")
    chunks = tuple(_chunk_entry(c, where) for c in doc["chunks"])
    try:
        phases = tuple(Phase.model_validate(p) for p in doc["phases"])
    except pydantic.ValidationError as exc:
        raise InvalidHeaderError(f"{where}: trailer phases are invalid: {exc}") from None
    return Trailer(phases, chunks, timestamps_us)


def trailer_part_length(tail: bytes) -> int | None:
    """The trailer part's length from the file's last bytes, or ``None`` if no trailer ends it.

    ``tail`` is the last ``TRAILER_TAIL_BYTES + DIGEST_BYTES`` bytes of the file.
    """
    if len(tail) < TRAILER_TAIL_BYTES + DIGEST_BYTES:
        return None
    part_len, magic = _TRAILER_TAIL.unpack(tail[:TRAILER_TAIL_BYTES])
    return part_len if magic == TRAILER_END_MAGIC else None
