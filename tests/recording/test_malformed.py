"""The reader's answer to malformed input: a specific RecordingError, or the exact frames."""

import struct
import tempfile
from pathlib import Path

import blosc2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from telegait.recording import (
    Codec,
    DecompressionBombError,
    RecordingError,
    SizeLimitError,
    assemble_parts,
    iter_parts,
    open_recording,
    parse_part,
)
from telegait.recording.parts import (
    PREFIX_BYTES,
    ChunkEntry,
    Trailer,
    build_part,
    encode_header_body,
)

from .conftest import HEIGHT, WIDTH, make_frames, small_header, write_recording

FRAMES = make_frames(7, seed=3)
_DIR = Path(tempfile.mkdtemp(prefix="tgr-fuzz-"))
VALID = write_recording(_DIR / "valid.tgr", FRAMES, frames_per_chunk=3).read_bytes()


def read_all(data: bytes):
    path = _DIR / "input.tgr"
    path.write_bytes(data)
    with open_recording(path) as rec:
        return rec.timestamps_us, [(f.ir, f.depth_mm) for f in rec.iter_frames()]


def assert_rejected_or_exact(data: bytes) -> None:
    try:
        timestamps_us, planes = read_all(data)
    except RecordingError:
        return
    np.testing.assert_array_equal(timestamps_us, [f[0] for f in FRAMES])
    for (ir, depth_mm), (_, ir0, depth0) in zip(planes, FRAMES, strict=True):
        np.testing.assert_array_equal(ir, ir0)
        np.testing.assert_array_equal(depth_mm, depth0)


FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(st.data())
def test_flipped_bytes_are_rejected_or_harmless(data):
    mutated = bytearray(VALID)
    for _ in range(data.draw(st.integers(1, 4))):
        pos = data.draw(st.integers(0, len(mutated) - 1))
        mutated[pos] = data.draw(st.integers(0, 255))
    assert_rejected_or_exact(bytes(mutated))


@FUZZ
@given(st.integers(0, len(VALID) - 1), st.binary(max_size=64))
def test_truncated_or_spliced_files_are_rejected(cut, junk):
    assert_rejected_or_exact(VALID[:cut] + junk)


@FUZZ
@given(st.binary(max_size=300))
def test_random_bytes_after_the_magic_are_rejected(junk):
    assert_rejected_or_exact(VALID[:8] + junk)
    assert_rejected_or_exact(junk)


@FUZZ
@given(st.binary(max_size=200), st.integers(0, 4))
def test_parse_part_rejects_random_and_mutated_parts(junk, which):
    part = list(iter_parts(_DIR / "valid.tgr"))[which]
    for candidate in (junk, part.data[: len(junk)], part.data[:PREFIX_BYTES] + junk):
        if candidate == part.data:
            continue
        with pytest.raises(RecordingError):
            parse_part(candidate)


def _file_with_chunk_body(tmp_path: Path, body: bytes, n_frames: int) -> Path:
    """A well-formed, correctly checksummed file whose one chunk carries ``body``."""
    rid = bytes(16)
    header = build_part("header", 0, rid, encode_header_body(small_header(), 30))
    chunk = build_part("chunk", 0, rid, body)
    from telegait.recording.parts import encode_trailer_body

    trailer = Trailer(
        (),
        (ChunkEntry(len(header.data), len(chunk.data), 0, n_frames, chunk.sha256),),
        np.arange(n_frames, dtype=np.int64) * 33333,
    )
    path = tmp_path / "crafted.tgr"
    path.write_bytes(
        header.data + chunk.data + build_part("trailer", 0, rid, encode_trailer_body(trailer)).data
    )
    return path


def _chunk_body(blobs, n_frames=1, codec=Codec.BLOSC2_BITSHUFFLE_LZ4):
    head = struct.pack("<QIHHB3x", 0, n_frames, HEIGHT, WIDTH, codec)
    stamps = (np.arange(n_frames, dtype="<i8") * 33333).tobytes()
    sizes = np.array([len(b) for b in blobs], "<u4").tobytes()
    return b"".join([head, stamps, sizes, *blobs])


def test_decompression_bomb_is_refused_before_decompressing(tmp_path):
    bomb = blosc2.compress2(
        np.zeros(HEIGHT * WIDTH * 1000, np.uint16), codec=blosc2.Codec.LZ4, typesize=2
    )
    assert len(bomb) < 50_000
    path = _file_with_chunk_body(tmp_path, _chunk_body([bomb, bomb]), 1)
    with open_recording(path) as rec:
        with pytest.raises(DecompressionBombError, match="refusing"):
            rec.read_frame(0)


def test_chunk_declaring_too_many_frames_or_bytes_is_a_size_error(tmp_path):
    path = _file_with_chunk_body(
        tmp_path,
        _chunk_body([b"", b""], n_frames=1)[:0]
        + struct.pack("<QIHHB3x", 0, 10_000, HEIGHT, WIDTH, 1),
        1,
    )
    with open_recording(path) as rec:
        with pytest.raises(SizeLimitError, match="10000 frames"):
            rec.read_frame(0)
    data = bytearray(VALID)
    header_len = len(next(iter_parts(_DIR / "valid.tgr")).data)
    struct.pack_into("<Q", data, header_len + 16, 1 << 40)  # chunk 0's body length
    with pytest.raises(SizeLimitError):
        read_all(bytes(data))
    with pytest.raises(SizeLimitError):
        assemble_parts([bytes(data)[header_len:]], tmp_path / "x.tgr")
