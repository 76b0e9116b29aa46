"""Replay a recording (native ``.tgr`` or ``kinect-v2-frames/1`` folder) as if live."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from telegait.recording import Frame, Phase, open_recording
from telegait.recording.header import CameraParams, Device
from telegait_agent.sources.base import FrameSource


class ReplaySource(FrameSource):
    label = "recording replay"

    def __init__(self, path: str | Path) -> None:
        self._rec = open_recording(path)

    @property
    def camera(self) -> CameraParams:
        return self._rec.header.camera

    @property
    def device(self) -> Device:
        return self._rec.header.device

    @property
    def fps(self) -> float:
        return self._rec.header.fps

    @property
    def scripted_phases(self) -> tuple[Phase, ...]:
        return self._rec.header.phases

    @property
    def n_frames(self) -> int:
        return self._rec.n_frames

    def frames(self) -> Iterator[Frame]:
        return self._rec.iter_frames()

    def close(self) -> None:
        self._rec.close()
