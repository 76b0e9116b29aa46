"""The simulator as a source: a rendered session or calibration with exact ground truth."""

from __future__ import annotations

from collections.abc import Iterator

from telegait.recording import Frame, Phase
from telegait.recording.header import CameraParams
from telegait.simulate import (
    CalibrationConfig,
    SessionConfig,
    simulate_calibration,
    simulate_session,
)
from telegait_agent.sources.base import FrameSource


class SimulatorSource(FrameSource):
    label = "simulator"

    def __init__(self, *, kind: str = "session", seed: int = 0, n_passes: int = 3,
                 static_s: float = 3.0, end_stand_s: float = 0.5) -> None:  # fmt: skip
        if kind == "calibration":
            self._sim = simulate_calibration(CalibrationConfig(seed=seed))
        else:
            self._sim = simulate_session(SessionConfig(seed=seed, n_passes=n_passes,
                                                       static_s=static_s,
                                                       end_stand_s=end_stand_s))  # fmt: skip

    @property
    def camera(self) -> CameraParams:
        return self._sim.header.camera

    @property
    def fps(self) -> float:
        return self._sim.header.fps

    @property
    def scripted_phases(self) -> tuple[Phase, ...]:
        return self._sim.header.phases

    @property
    def n_frames(self) -> int:
        return self._sim.n_frames

    def frames(self) -> Iterator[Frame]:
        return self._sim.frames()
