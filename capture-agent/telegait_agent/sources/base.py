"""The interface every frame source implements.

A source yields :class:`telegait.recording.Frame` objects (IR and depth only: no source
ever asks a device for colour, so no colour image can be recorded) with timestamps in µs
from its first frame, in the un-mirrored ("bridge") orientation of the native format.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator

from telegait.recording import Frame, Phase
from telegait.recording.header import CameraParams, Device


class FrameSource(ABC):
    """A stream of IR + depth frames; use as a context manager."""

    #: Shown to the patient, e.g. "Kinect v2".
    label: str = "source"

    @property
    @abstractmethod
    def camera(self) -> CameraParams: ...

    @property
    def device(self) -> Device:
        return Device()

    @property
    def fps(self) -> float:
        return 30.0

    @property
    def scripted_phases(self) -> tuple[Phase, ...] | None:
        """Phases the source already knows (a replay, the simulator); None for a live camera,
        whose phases the recorder marks from the patient's guidance."""
        return None

    @property
    def n_frames(self) -> int | None:
        """Frame count if known in advance (for progress bars)."""
        return None

    @abstractmethod
    def frames(self) -> Iterator[Frame]: ...

    def close(self) -> None:
        return None

    def __enter__(self) -> FrameSource:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_source(spec: str, *, kind: str = "session", seed: int = 0, n_passes: int = 3,
                static_s: float = 3.0) -> FrameSource:  # fmt: skip
    """``kinect``, ``simulator`` or ``replay:PATH`` (a ``.tgr`` file or frame folder)."""
    if spec == "kinect":
        from telegait_agent.sources.kinect import KinectSource

        return KinectSource()
    if spec == "simulator":
        from telegait_agent.sources.simulator import SimulatorSource

        return SimulatorSource(kind=kind, seed=seed, n_passes=n_passes, static_s=static_s)
    if spec.startswith("replay:"):
        from telegait_agent.sources.replay import ReplaySource

        return ReplaySource(spec.removeprefix("replay:"))
    raise ValueError(f"unknown source {spec!r}: use kinect, simulator or replay:PATH")
