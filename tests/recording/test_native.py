import numpy as np
import pytest

from telegait.recording import (
    ChecksumMismatchError,
    Codec,
    CorruptPartError,
    FrameShapeError,
    IncompleteRecordingError,
    InvalidHeaderError,
    NotARecordingError,
    RecordingWriter,
    TimestampOrderError,
    TruncatedRecordingError,
    UnsupportedVersionError,
    assemble_parts,
    iter_parts,
    open_recording,
    parse_part,
    recover_recording,
)
from telegait.recording.header import Phase
from telegait.recording.parts import PREFIX_BYTES

from .conftest import HEIGHT, WIDTH, make_frames, small_header, write_recording


def assert_same_frames(recording, frames):
    assert recording.n_frames == len(frames)
    np.testing.assert_array_equal(recording.timestamps_us, [f[0] for f in frames])
    for frame, (t, ir, depth_mm) in zip(recording.iter_frames(), frames, strict=True):
        assert frame.timestamp_us == t
        np.testing.assert_array_equal(frame.ir, ir)
        np.testing.assert_array_equal(frame.depth_mm, depth_mm)
        assert frame.ir.dtype == np.uint16 and frame.depth_mm.dtype == np.uint16


@pytest.mark.parametrize("codec", list(Codec))
def test_every_codec_round_trips_frames_exactly(tmp_path, frames, codec):
    path = write_recording(tmp_path / "r.tgr", frames, frames_per_chunk=7, codec=codec)
    with open_recording(path) as rec:
        assert_same_frames(rec, frames)


def test_header_and_final_phases_are_read_back(recording):
    with open_recording(recording) as rec:
        assert rec.n_chunks == 3
        assert rec.header.device.serial == "012345678912"
        assert rec.header.patient == {"ref": "p-17"}
        assert rec.header.camera == small_header().camera
        assert [(p.name, p.start_frame, p.end_frame) for p in rec.header.phases] == [
            ("static", 0, 4),
            ("walk", 5, 24),
        ]


def test_read_frame_and_ranges_match_iteration(recording, frames):
    with open_recording(recording) as rec:
        for i in (24, 0, 13, 10, 9):
            np.testing.assert_array_equal(rec.read_frame(i).depth_mm, frames[i][2])
        assert [f.index for f in rec.iter_frames(8, 12)] == [8, 9, 10, 11]
        with pytest.raises(IndexError):
            rec.read_frame(25)


def test_start_and_end_phase_mark_frames_as_they_arrive(tmp_path, frames):
    with RecordingWriter(tmp_path / "r.tgr", small_header(), fsync=False) as writer:
        writer.start_phase("static")
        for frame in frames[:3]:
            writer.write_frame(*frame)
        writer.end_phase()
        writer.start_phase("walk")
        for frame in frames[3:]:
            writer.write_frame(*frame)
    with open_recording(tmp_path / "r.tgr") as rec:
        assert [(p.start_frame, p.end_frame) for p in rec.header.phases] == [(0, 2), (3, 24)]


def test_writer_rejects_bad_frames_naming_the_argument(tmp_path):
    (_, ir, depth_mm), _ = make_frames(2)
    with RecordingWriter(tmp_path / "r.tgr", small_header(), fsync=False) as writer:
        with pytest.raises(FrameShapeError, match="ir must be a uint16"):
            writer.write_frame(0, ir.astype(np.int32), depth_mm)
        with pytest.raises(FrameShapeError, match="depth_mm has shape"):
            writer.write_frame(0, ir, depth_mm[:, :-1])
        writer.write_frame(100, ir, depth_mm)
        with pytest.raises(TimestampOrderError):
            writer.write_frame(100, ir, depth_mm)
        with pytest.raises(InvalidHeaderError, match="overlap"):
            writer.mark_phase("walk", 0, 0)
            writer.mark_phase("static", 0, 0)


def test_phase_beyond_last_frame_leaves_recording_incomplete(tmp_path, frames):
    writer = RecordingWriter(tmp_path / "r.tgr", small_header(), fsync=False)
    writer.write_frame(*frames[0])
    writer.mark_phase("walk", 0, 5)
    with pytest.raises(InvalidHeaderError, match="end after the last frame"):
        writer.close()
    with pytest.raises(IncompleteRecordingError):
        open_recording(tmp_path / "r.tgr")


def test_unclosed_writer_is_incomplete_and_recover_keeps_complete_chunks(tmp_path, frames):
    path = tmp_path / "crash.tgr"
    writer = RecordingWriter(path, small_header(), frames_per_chunk=10, fsync=False)
    for frame in frames:
        writer.write_frame(*frame)
    writer._file.close()  # the process dies: 20 frames in two chunks, 5 still buffered
    with pytest.raises(IncompleteRecordingError, match="recover_recording"):
        open_recording(path)
    with pytest.raises(IncompleteRecordingError):
        list(iter_parts(path))
    phases = [Phase(name="walk", start_frame=2, end_frame=19)]
    assert recover_recording(path, tmp_path / "fixed.tgr", phases=phases) == 20
    with open_recording(tmp_path / "fixed.tgr") as rec:
        assert_same_frames(rec, frames[:20])
        assert rec.header.phases == tuple(phases)


def test_exception_inside_writer_block_leaves_an_incomplete_recording(tmp_path, frames):
    path = tmp_path / "r.tgr"
    with pytest.raises(RuntimeError):
        with RecordingWriter(path, small_header(), frames_per_chunk=10, fsync=False) as writer:
            for frame in frames[:12]:
                writer.write_frame(*frame)
            raise RuntimeError("camera unplugged")
    with pytest.raises(IncompleteRecordingError):
        open_recording(path)
    assert recover_recording(path, tmp_path / "fixed.tgr") == 12


def test_recover_of_file_truncated_inside_a_chunk(recording, tmp_path, frames):
    data = recording.read_bytes()
    cut = tmp_path / "cut.tgr"
    cut.write_bytes(data[: len(data) // 2])
    n = recover_recording(cut, tmp_path / "fixed.tgr")
    assert n in (10, 20)
    with open_recording(tmp_path / "fixed.tgr") as rec:
        assert_same_frames(rec, frames[:n])


def test_parts_reassemble_to_the_identical_file(recording, tmp_path):
    parts = list(iter_parts(recording))
    assert [(p.kind, p.index) for p in parts] == [
        ("header", 0), ("chunk", 0), ("chunk", 1), ("chunk", 2), ("trailer", 0),
    ]  # fmt: skip
    assert b"".join(p.data for p in parts) == recording.read_bytes()
    received = [parse_part(p.data) for p in parts]
    assert [p.sha256 for p in received] == [p.sha256 for p in parts]
    out = assemble_parts([p.data for p in parts], tmp_path / "server.tgr")
    assert out.read_bytes() == recording.read_bytes()


def test_assemble_refuses_missing_reordered_or_foreign_parts(recording, tmp_path, frames):
    parts = [p.data for p in iter_parts(recording)]
    other = [p.data for p in iter_parts(write_recording(tmp_path / "o.tgr", frames))]
    cases = {
        "missing": parts[:2] + parts[3:],
        "reordered": [parts[0], parts[2], parts[1], *parts[3:]],
        "foreign": [parts[0], other[1], *parts[2:]],
        "no trailer": parts[:-1],
    }
    for name, bad in cases.items():
        dest = tmp_path / f"{name}.tgr"
        with pytest.raises((CorruptPartError, IncompleteRecordingError)):
            assemble_parts(bad, dest)
        assert not dest.exists()
        assert not (tmp_path / f"{name}.tgr.partial").exists()


def test_a_flipped_byte_in_a_chunk_is_a_checksum_error(recording):
    data = bytearray(recording.read_bytes())
    first_chunk_body = len(next(iter_parts(recording)).data) + PREFIX_BYTES + 100
    data[first_chunk_body] ^= 0x10
    recording.write_bytes(bytes(data))
    with open_recording(recording) as rec:
        with pytest.raises(ChecksumMismatchError):
            rec.read_frame(0)
        rec.read_frame(24)  # other chunks stay readable


def test_unknown_version_is_reported_as_such(recording):
    data = bytearray(recording.read_bytes())
    data[8] = 2
    recording.write_bytes(bytes(data))
    with pytest.raises(UnsupportedVersionError, match="version 2"):
        open_recording(recording)


def test_truncation_at_every_part_boundary_and_inside_is_detected(recording):
    data = recording.read_bytes()
    boundaries = np.cumsum([len(p.data) for p in iter_parts(recording)])
    offsets = sorted(
        {*boundaries[:-1].tolist(), *(boundaries[:-1] + 7).tolist(), 3, 60, len(data) - 1}
    )
    for cut in offsets:
        recording.write_bytes(data[:cut])
        with pytest.raises((TruncatedRecordingError, NotARecordingError)):
            open_recording(recording)


def test_not_a_recording(tmp_path):
    (tmp_path / "x.bin").write_bytes(b"hello")
    with pytest.raises(NotARecordingError):
        open_recording(tmp_path / "x.bin")
    with pytest.raises(NotARecordingError):
        open_recording(tmp_path)


def test_chunk_with_wrong_image_size_is_a_shape_error(tmp_path, frames):
    big = make_frames(3, height=HEIGHT + 1, width=WIDTH)
    header = small_header()
    bad_header = header.model_copy(
        update={"camera": header.camera.model_copy(update={"height": HEIGHT + 1})}
    )
    same_id = bytes(16)
    good = list(
        iter_parts(write_recording(tmp_path / "a.tgr", frames[:3], header, recording_id=same_id))
    )
    bad = list(
        iter_parts(write_recording(tmp_path / "b.tgr", big, bad_header, recording_id=same_id))
    )
    with pytest.raises(FrameShapeError):
        assemble_parts([good[0].data, *(p.data for p in bad[1:])], tmp_path / "c.tgr")
