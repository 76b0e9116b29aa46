"""record, calibrate, import, the live checks, privacy, a full disk and power-cut recovery."""

from __future__ import annotations

import errno
import json

import numpy as np
import pytest

from telegait.recording import RecordingWriter, export_frames_folder, open_recording
from telegait_agent.config import AgentPaths
from telegait_agent.errors import SourceUnavailableError
from telegait_agent.quality import QualityMonitor, QualityParams
from telegait_agent.sources import open_source
from telegait_agent.spool import Spool
from telegait_agent.ui import ExitStatus
from tests.agent.conftest import write_noise_recording


def spooled(agent) -> list:
    return Spool(AgentPaths(agent.home)).entries()


def test_record_writes_the_phases_passes_the_checks_and_queues_the_session(
    agent, simulated_session
):
    status, out, err = agent.run("record", "--source", f"replay:{simulated_session}",
                                 "--passes", "1")  # fmt: skip
    assert status == ExitStatus.OK, out + err
    assert "Only infrared and depth images are recorded" in out
    assert "Stand still" in out and "walk" in out
    [entry] = spooled(agent)
    with open_recording(entry.recording) as rec, open_recording(simulated_session) as src:
        assert rec.header.kind == "session"
        assert rec.header.phases == src.header.phases
        assert rec.n_frames == src.n_frames
        assert np.array_equal(rec.read_frame(40).ir, src.read_frame(40).ir)


def test_a_session_short_of_the_prescription_is_not_sent_and_repeat_is_offered(
    agent, simulated_session
):
    status, out, err = agent.run("record", "--source", f"replay:{simulated_session}",
                                 "--passes", "2", "--tries", "2", stdin="y\n")  # fmt: skip
    assert status == ExitStatus.QUALITY, out + err
    assert out.count("Would you like to try again now?") == 1
    assert "1 of the 2 walks" in out
    assert spooled(agent) == []
    assert len(list((AgentPaths(agent.home).root / "held").glob("*.tgr"))) == 2


def test_quality_monitor_names_each_problem():
    from telegait.mocap.camera import CameraModel

    cam = CameraModel.kinect_v2_default()
    params = QualityParams(n_markers=3, min_pass_mm=1000)
    good = QualityMonitor(cam, 2, params=params)
    bad = QualityMonitor(cam, 2, params=params, line_start_mm=np.array([-1500.0, 900, 3000]),
                         line_direction=np.array([1.0, 0, 0]),
                         floor_normal=np.array([0.0, -1, 0]))  # fmt: skip
    marker_offsets = np.array([[0, 0, 0], [30, 400, 0], [-30, 600, 0]], float)
    for m in (good, bad):
        for _ in range(10):
            m.observe("static", marker_offsets + np.array([0, 0, 3000]))
    xs = np.concatenate([np.linspace(-1500, 1500, 60), np.linspace(1500, -1500, 60)])
    for x in xs:
        good.observe("walk", marker_offsets + np.array([x, 0, 3000]))
        bad.observe("walk", marker_offsets[:2] + np.array([x, 0, 5200]))  # too far, off the line
    assert good.report().ok and good.report().n_passes == 2
    codes = {p.code for p in bad.report().problems}
    assert codes == {"range", "line"}
    starved = QualityMonitor(cam, 1, params=params)
    starved.observe("static", marker_offsets[:1] + np.array([0, 0, 3000]))
    starved.observe("walk", marker_offsets + np.array([0, 0, 3000]))
    assert {p.code for p in starved.report().problems} == {"markers", "strides"}


def test_calibrate_shows_plane_status_saves_the_scene_and_queues_it(agent, simulated_calibration):
    status, out, err = agent.run("calibrate", "--source", f"replay:{simulated_calibration}")
    assert status == ExitStatus.OK, out + err
    assert "Place the four floor markers" in out
    assert "The camera is set up" in out
    scene = json.loads(AgentPaths(agent.home).scene.read_text())
    assert scene["format"] == "telegait-scene/1"
    assert [e.meta.kind for e in spooled(agent)] == ["calibration"]


def test_the_kinect_missing_gives_a_clear_message(agent):
    with pytest.raises(SourceUnavailableError, match="Kinect support is not installed"):
        open_source("kinect")
    status, _out, err = agent.run("record", "--source", "kinect", "--passes", "1")
    assert status == ExitStatus.FAILURE
    assert "pip install 'telegait-agent[kinect]'" in err


def test_import_of_a_frames_folder_queues_an_identical_recording(agent, tmp_path):
    src = write_noise_recording(tmp_path / "a.tgr", n_frames=6)
    folder = export_frames_folder(src, tmp_path / "frames") or tmp_path / "frames"
    status, data = agent.json("import", str(folder))
    assert status == ExitStatus.OK, data
    [entry] = spooled(agent)
    assert entry.uid == data["uid"]
    with open_recording(entry.recording) as a, open_recording(src) as b:
        assert a.n_frames == b.n_frames
        assert np.array_equal(a.read_frame(5).depth_mm, b.read_frame(5).depth_mm)
    status, _out, err = agent.run("import", str(tmp_path / "nothing-here"))
    assert status == ExitStatus.FAILURE and "does not exist" in err


def test_a_full_disk_while_recording_is_explained_and_nothing_is_queued(
    agent, simulated_session, monkeypatch
):
    real = RecordingWriter._write_part
    calls = []

    def full_after_two(self, *args, **kwargs):
        calls.append(1)
        if len(calls) > 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(self, *args, **kwargs)

    monkeypatch.setattr(RecordingWriter, "_write_part", full_after_two)
    status, _out, err = agent.run("record", "--source", f"replay:{simulated_session}",
                                 "--passes", "1")  # fmt: skip
    assert status == ExitStatus.FAILURE
    assert "The disk is full" in err
    assert spooled(agent) == []


def test_a_full_disk_before_recording_refuses_to_start(agent, simulated_session, monkeypatch):
    import shutil

    usage = shutil.disk_usage(AgentPaths(agent.home).ensure().root)
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage._replace(free=10 << 20))
    status, _out, err = agent.run("record", "--source", f"replay:{simulated_session}")
    assert status == ExitStatus.FAILURE and "The disk is full" in err
    assert list(AgentPaths(agent.home).work.iterdir()) == []


def test_a_full_disk_while_queueing_keeps_the_original(agent, tmp_path, monkeypatch):
    import shutil

    from telegait_agent.errors import DiskFullError

    src = write_noise_recording(tmp_path / "a.tgr")
    before = src.read_bytes()

    def no_space(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(shutil, "copyfile", no_space)
    with pytest.raises(DiskFullError):
        Spool(AgentPaths(agent.home)).add(src, move=False)
    assert src.read_bytes() == before and spooled(agent) == []


def test_a_recording_cut_by_a_power_loss_is_recovered_into_the_spool(agent, tmp_path):
    paths = AgentPaths(agent.home).ensure()
    full = write_noise_recording(tmp_path / "a.tgr", n_frames=20, frames_per_chunk=4)
    data = full.read_bytes()
    with open_recording(full) as rec:
        n_chunks = rec.n_chunks
    cut = paths.work / "session-cut.tgr"
    cut.write_bytes(data[: len(data) - 2000])  # trailer and the end of the last chunk lost
    (paths.work / "session-cut.tgr.phases.json").write_text(
        json.dumps([{"name": "static", "start_frame": 0, "end_frame": 3}]))  # fmt: skip
    _status, data_ = agent.json("status")
    [entry] = spooled(agent)
    assert [w["uid"] for w in data_["waiting"]] == [entry.uid]
    with open_recording(entry.recording) as rec:
        assert rec.n_frames == (n_chunks - 1) * 4
        assert [p.name for p in rec.header.phases] == ["static"]
    assert not cut.exists()
