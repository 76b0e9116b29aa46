"""Small recordings for the recording tests (tiny images keep the suite fast)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from telegait.recording import RecordingHeader, RecordingWriter
from telegait.recording.header import CameraParams, Device, Phase, Subject

HEIGHT, WIDTH = 24, 32


def small_header(**changes) -> RecordingHeader:
    camera = CameraParams(width=WIDTH, height=HEIGHT, fx=30.0, fy=30.5, cx=15.2, cy=11.7,
                          k1=0.09, k2=-0.27, k3=0.09, p1=0.001, p2=-0.002)  # fmt: skip
    values = dict(
        device=Device(serial="012345678912"),
        camera=camera,
        subject=Subject(height_mm=1700.0),
        patient={"ref": "p-17"},
    )
    return RecordingHeader(**{**values, **changes})


def make_frames(n: int, seed: int = 0, height: int = HEIGHT, width: int = WIDTH):
    """``n`` (timestamp_us, ir, depth_mm) triples with sensor-like values and jittered times."""
    rng = np.random.default_rng(seed)
    steps_us = 33333 + rng.integers(-5, 6, n)
    timestamps_us = np.cumsum(steps_us) - steps_us[0]
    frames = []
    for t in timestamps_us:
        ir = rng.poisson(800, (height, width)).astype(np.uint16)
        ir[0, :3] = 65535
        depth_mm = (2500 + rng.normal(0, 3, (height, width))).astype(np.uint16)
        depth_mm[:, 0] = 0
        frames.append((int(t), ir, depth_mm))
    return frames


def write_recording(path: Path, frames, header=None, **kwargs) -> Path:
    header = small_header() if header is None else header
    with RecordingWriter(path, header, fsync=False, **kwargs) as writer:
        for frame in frames:
            writer.write_frame(*frame)
    return path


@pytest.fixture
def frames():
    return make_frames(25)


@pytest.fixture
def recording(tmp_path, frames) -> Path:
    """25 frames in chunks of 10 (three chunks, the last partial) with two phases."""
    header = small_header(phases=(Phase(name="static", start_frame=0, end_frame=4),))
    path = tmp_path / "rec.tgr"
    with RecordingWriter(path, header, frames_per_chunk=10, fsync=False) as writer:
        for frame in frames:
            writer.write_frame(*frame)
        writer.mark_phase("walk", 5, 24)
    return path
