import json

import cv2
import numpy as np
import pytest

from telegait.mocap.camera import mirrored
from telegait.recording import (
    FrameCountMismatchError,
    FrameShapeError,
    MissingFileError,
    MissingIntrinsicsError,
    NotARecordingError,
    TimestampOrderError,
    export_frames_folder,
    import_frames_folder,
    open_recording,
)
from telegait.recording.header import CameraParams

from .test_native import assert_same_frames


def folder_contents(folder):
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def test_native_to_folder_to_native_is_exact(recording, frames, tmp_path):
    folder = export_frames_folder(recording, tmp_path / "folder")
    session = json.loads((folder / "session.json").read_text())
    assert session["format"] == "kinect-v2-frames/1"
    assert session["phases"] == [
        {"name": "static", "start_frame": 0, "end_frame": 4},
        {"name": "walk", "start_frame": 5, "end_frame": 24},
    ]
    assert (folder / "frames.csv").read_text().splitlines()[:2] == ["frame,timestamp_us", "0,0"]
    png = cv2.imread(str(folder / "depth" / "000003.png"), cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(png, frames[3][2])
    with open_recording(folder) as rec:
        assert_same_frames(rec, frames)
    native = import_frames_folder(folder, tmp_path / "back.tgr")
    with open_recording(native) as back, open_recording(recording) as original:
        assert back.header == original.header
        assert_same_frames(back, frames)
    again = export_frames_folder(native, tmp_path / "again")
    assert folder_contents(again) == folder_contents(folder)


def test_progress_is_reported_per_frame(recording, tmp_path):
    calls = []
    export_frames_folder(recording, tmp_path / "f", on_progress=lambda d, t: calls.append((d, t)))
    assert calls == [(i, 25) for i in range(1, 26)]


def test_mirrored_folder_is_flipped_with_its_camera(recording, frames, tmp_path):
    folder = export_frames_folder(recording, tmp_path / "f")
    session = json.loads((folder / "session.json").read_text())
    session["orientation"] = "mirrored"
    (folder / "session.json").write_text(json.dumps(session))
    native = import_frames_folder(folder, tmp_path / "m.tgr")
    with open_recording(native) as rec:
        expected = CameraParams.from_model(mirrored(CameraParams(**session["camera"]).to_model()))
        assert rec.header.camera == expected
        frame = rec.read_frame(2)
        np.testing.assert_array_equal(frame.ir, frames[2][1][:, ::-1])
        np.testing.assert_array_equal(frame.depth_mm, frames[2][2][:, ::-1])


@pytest.fixture
def folder(recording, tmp_path):
    return export_frames_folder(recording, tmp_path / "folder")


def edit_session(folder, edit):
    session = json.loads((folder / "session.json").read_text())
    edit(session)
    (folder / "session.json").write_text(json.dumps(session))


def test_missing_files_are_named(folder):
    (folder / "depth" / "000007.png").unlink()
    with pytest.raises(MissingFileError, match=r"000007\.png"):
        open_recording(folder)
    (folder / "frames.csv").unlink()
    with pytest.raises(MissingFileError, match=r"frames\.csv"):
        open_recording(folder)
    (folder / "session.json").unlink()
    with pytest.raises(NotARecordingError, match=r"session\.json"):
        open_recording(folder)


def test_extra_png_is_a_frame_count_mismatch(folder):
    (folder / "ir" / "000025.png").write_bytes((folder / "ir" / "000000.png").read_bytes())
    with pytest.raises(FrameCountMismatchError, match="holds 26 PNGs"):
        open_recording(folder)


def test_csv_row_count_and_order_are_checked(folder):
    lines = (folder / "frames.csv").read_text().splitlines()
    (folder / "frames.csv").write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(FrameCountMismatchError):
        open_recording(folder)
    lines[3] = "2,1"
    (folder / "frames.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(TimestampOrderError):
        open_recording(folder)


def test_missing_intrinsics_are_named(folder):
    edit_session(folder, lambda s: s["camera"].pop("k3"))
    with pytest.raises(MissingIntrinsicsError, match="k3"):
        open_recording(folder)
    edit_session(folder, lambda s: s.pop("camera"))
    with pytest.raises(MissingIntrinsicsError):
        open_recording(folder)


def test_8_bit_and_wrong_size_pngs_are_rejected(folder):
    eight_bit = folder / "ir" / "000001.png"
    cv2.imwrite(str(eight_bit), np.zeros((24, 32), np.uint8))
    with open_recording(folder) as rec:
        with pytest.raises(FrameShapeError, match="16-bit"):
            rec.read_frame(1)
    cv2.imwrite(str(eight_bit), np.zeros((24, 31), np.uint16))
    with open_recording(folder) as rec:
        with pytest.raises(FrameShapeError, match="shape"):
            list(rec.iter_frames())
    cv2.imwrite(str(eight_bit), np.zeros((24, 32, 3), np.uint16))
    with open_recording(folder) as rec:
        with pytest.raises(FrameShapeError):
            rec.read_frame(1)


def test_phase_past_the_last_frame_is_rejected(folder):
    edit_session(folder, lambda s: s["phases"][1].update(end_frame=25))
    with pytest.raises(FrameCountMismatchError, match="walk"):
        open_recording(folder)


def test_export_refuses_a_non_empty_destination(recording, folder):
    with pytest.raises(FileExistsError):
        export_frames_folder(recording, folder)
