"""``telegait import / export / info`` run in-process on small recordings."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from telegait.cli import main
from telegait.cli.common import ExitStatus
from telegait.recording import open_recording
from tests.recording.conftest import make_frames, small_header, write_recording


@pytest.fixture
def recording(tmp_path: Path) -> Path:
    return write_recording(tmp_path / "rec.tgr", make_frames(12), header=small_header())


def test_export_import_and_info_round_trip(tmp_path: Path, recording: Path, capsys) -> None:
    folder = tmp_path / "frames"
    assert main(["export", str(recording), str(folder)]) == ExitStatus.OK
    assert (folder / "session.json").is_file()
    again = tmp_path / "again.tgr"
    assert main(["import", str(folder), str(again)]) == ExitStatus.OK
    with open_recording(recording) as a, open_recording(again) as b:
        assert b.header == a.header
        np.testing.assert_array_equal(b.timestamps_us, a.timestamps_us)
        for fa, fb in zip(a.iter_frames(), b.iter_frames(), strict=True):
            np.testing.assert_array_equal(fb.ir, fa.ir)
            np.testing.assert_array_equal(fb.depth_mm, fa.depth_mm)

    capsys.readouterr()
    assert main(["info", str(again), "--json", "--verify"]) == ExitStatus.OK
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_frames"] == 12
    assert summary["verified"] is True
    assert summary["camera"]["fx"] == pytest.approx(30.0)
    assert summary["device"]["serial"] == "012345678912"


def test_info_reads_a_frame_folder_too(tmp_path: Path, recording: Path, capsys) -> None:
    folder = tmp_path / "frames"
    main(["export", str(recording), str(folder)])
    capsys.readouterr()
    assert main(["info", str(folder)]) == ExitStatus.OK
    out = capsys.readouterr().out
    assert "kinect-v2-frames/1" in out
    assert "12 at 30 fps" in out


def test_a_missing_recording_is_a_one_line_failure(tmp_path: Path, capsys) -> None:
    assert main(["info", str(tmp_path / "nope.tgr")]) == ExitStatus.FAILURE
    err = capsys.readouterr().err
    assert "nope.tgr does not exist" in err
    assert "Traceback" not in err


def test_importing_something_that_is_no_recording_names_the_problem(tmp_path: Path, capsys) -> None:
    (tmp_path / "empty").mkdir()
    assert main(["import", str(tmp_path / "empty"), str(tmp_path / "x.tgr")]) == 1
    assert "neither a kinect-v2-frames/1 folder" in capsys.readouterr().err
    assert not (tmp_path / "x.tgr").exists()


def test_a_truncated_recording_is_refused_with_its_reason(
    tmp_path: Path, recording: Path, capsys
) -> None:
    data = recording.read_bytes()
    cut = tmp_path / "cut.tgr"
    cut.write_bytes(data[: len(data) // 2])
    assert main(["info", str(cut)]) == ExitStatus.FAILURE
    assert "error:" in capsys.readouterr().err


def test_usage_errors_exit_2(capsys) -> None:
    assert main(["info"]) == ExitStatus.USAGE
    assert main(["no-such-command"]) == ExitStatus.USAGE
