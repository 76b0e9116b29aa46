"""What a recording says about itself: camera, timing, phases, subject.

The same metadata travels in the native format's header and in the
``kinect-v2-frames/1`` folder's ``session.json``; see ``docs/recording-format.md``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from telegait.mocap.camera import CameraModel, CameraParameterError

RecordingKind = Literal["session", "calibration"]
PhaseName = Literal["calibration", "static", "walk"]
# "bridge": un-mirrored, as kinect2_bridge publishes (the convention of telegait.mocap.camera).
# "mirrored": as libfreenect2 delivers; importers flip such frames to "bridge".
Orientation = Literal["bridge", "mirrored"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Device(_Strict):
    model: str = "Kinect v2"
    serial: str = Field("unknown", max_length=64)


class CameraParams(_Strict):
    """The nine intrinsics of :class:`telegait.mocap.camera.CameraModel` and the image size."""

    width: int = 512
    height: int = 424
    fx: float
    fy: float
    cx: float
    cy: float
    k1: float = 0.0
    k2: float = 0.0
    k3: float = 0.0
    p1: float = 0.0
    p2: float = 0.0

    @model_validator(mode="after")
    def _physically_possible(self) -> CameraParams:
        try:
            self.to_model()
        except CameraParameterError as exc:
            raise ValueError(str(exc)) from None
        return self

    def to_model(self) -> CameraModel:
        return CameraModel.from_dict(self.model_dump())

    @classmethod
    def from_model(cls, camera: CameraModel) -> CameraParams:
        return cls(**camera.to_dict())


class Phase(_Strict):
    """A named run of frames; ``end_frame`` is inclusive."""

    name: PhaseName
    start_frame: int = Field(ge=0)
    end_frame: int = Field(ge=0)

    @model_validator(mode="after")
    def _ordered(self) -> Phase:
        if self.end_frame < self.start_frame:
            raise ValueError(
                f"phase {self.name!r} ends (frame {self.end_frame}) before it starts "
                f"(frame {self.start_frame})"
            )
        return self


class Subject(_Strict):
    """Measurements a clinician may enter; both optional."""

    height_mm: float | None = Field(None, gt=500, lt=2600)
    leg_length_mm: float | None = Field(None, gt=200, lt=1500)


class RecordingHeader(_Strict):
    """Everything a reader needs to interpret the frames.

    ``patient`` holds patient-side metadata from the agent (e.g. a pseudonymous
    reference, the prescription it followed); it is opaque to the pipeline.
    """

    kind: RecordingKind = "session"
    device: Device = Device()
    camera: CameraParams
    fps: float = Field(30.0, gt=0, le=120)
    orientation: Literal["bridge"] = "bridge"
    phases: tuple[Phase, ...] = ()
    subject: Subject | None = None
    patient: dict[str, Any] = Field(default_factory=dict)

    @field_validator("phases")
    @classmethod
    def _phases_do_not_overlap(cls, phases: tuple[Phase, ...]) -> tuple[Phase, ...]:
        ordered = sorted(phases, key=lambda p: p.start_frame)
        for before, after in itertools.pairwise(ordered):
            if after.start_frame <= before.end_frame:
                raise ValueError(
                    f"phases {before.name!r} and {after.name!r} overlap "
                    f"(frames {after.start_frame}-{before.end_frame})"
                )
        return tuple(ordered)

    def camera_model(self) -> CameraModel:
        return self.camera.to_model()


@dataclass(frozen=True)
class Frame:
    """One IR + depth frame pair as the sensor delivers it.

    Attributes
    ----------
    index : int
        Frame number from 0.
    timestamp_us : int
        Capture time in microseconds from the recording's start.
    ir : ndarray of shape (H, W), uint16
        Active-brightness image; 65535 = saturated.
    depth_mm : ndarray of shape (H, W), uint16
        Depth z in millimetres; 0 = no reading.
    """

    index: int
    timestamp_us: int
    ir: NDArray[np.uint16]
    depth_mm: NDArray[np.uint16]
