"""Frames of an analysed recording for the viewer: the IR image as an 8-bit PNG and the
labelled markers of that frame in image coordinates.

The trajectories are camera-space millimetres (``telegait.mocap.camera`` convention) after the
scene's depth correction, sampled at the walking frames' timestamps; a frame's markers are the
trajectory sample at its timestamp, projected with the recording header's camera. Frames of
the static trial (before the walk) have no labelled markers.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from telegait.gait.trajectories import MarkerTrajectories
from telegait.mocap.camera import project_points
from telegait.recording import open_recording
from telegait.recording.header import Frame, RecordingHeader
from telegait.server.core.context import ServerContext
from telegait.server.core.errors import NotFound
from telegait.server.recordings.models import Recording
from telegait.simulate.preview import ir_display

MATCH_TOLERANCE_S = 1e-3  # a trajectory sample belongs to a frame when their times agree


@dataclass(frozen=True)
class FrameMarkers:
    index: int
    timestamp_us: int
    width: int
    height: int
    names: tuple[str, ...]
    uv_px: list[list[float] | None]  # one per name; None where the marker is missing
    first_frame: int | None  # the recording frame of the first trajectory sample


def first_trajectory_frame(
    timestamps_us: NDArray[np.int64], tr: MarkerTrajectories | None
) -> int | None:
    """The recording frame of the trajectories' first sample (the walk's first frame)."""
    if tr is None or not len(tr.t_s) or not len(timestamps_us):
        return None
    k = int(np.argmin(np.abs(timestamps_us * 1e-6 - tr.t_s[0])))
    return k if abs(timestamps_us[k] * 1e-6 - tr.t_s[0]) <= MATCH_TOLERANCE_S else None


def read_frame(
    ctx: ServerContext, recording: Recording, index: int
) -> tuple[RecordingHeader, Frame, NDArray[np.int64]]:
    """Frame ``index`` of the recording and every frame's timestamp (NotFound when the
    recording or the frame is absent)."""
    if recording.blob_key is None:
        raise NotFound("the recording has no stored file")
    with open_recording(ctx.local_copies.path(recording.blob_key)) as rec:
        if not 0 <= index < rec.n_frames:
            raise NotFound(f"no frame {index}: the recording has 0..{rec.n_frames - 1}")
        return rec.header, rec.read_frame(index), rec.timestamps_us


def ir_png(frame: Frame) -> bytes:
    """The frame's IR as an 8-bit PNG, log-scaled like the simulator's previews."""
    ok, buf = cv2.imencode(".png", ir_display(frame.ir, "log"))
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return buf.tobytes()


def markers_of_frame(
    header: RecordingHeader,
    frame: Frame,
    tr: MarkerTrajectories | None,
    timestamps_us: NDArray[np.int64] | None = None,
) -> FrameMarkers:
    """The labelled markers of ``frame`` projected to pixels (all None when not labelled)."""
    names = tuple(tr.marker_names) if tr is not None else ()
    uv: list[list[float] | None] = [None] * len(names)
    if tr is not None and len(tr.t_s):
        t_s = frame.timestamp_us * 1e-6
        k = int(np.argmin(np.abs(tr.t_s - t_s)))
        if abs(tr.t_s[k] - t_s) <= MATCH_TOLERANCE_S:
            uv = _project(header, tr.xyz_mm[k])
    first = None if timestamps_us is None else first_trajectory_frame(timestamps_us, tr)
    return FrameMarkers(frame.index, frame.timestamp_us, header.camera.width,
                        header.camera.height, names, uv, first)  # fmt: skip


def _project(header: RecordingHeader, xyz_mm: NDArray[np.float64]) -> list[list[float] | None]:
    ok = np.isfinite(xyz_mm).all(axis=1) & (np.nan_to_num(xyz_mm[:, 2]) > 0)
    out: list[list[float] | None] = [None] * len(xyz_mm)
    if ok.any():
        uv = project_points(header.camera_model(), xyz_mm[ok])
        for i, p in zip(np.flatnonzero(ok), uv, strict=True):
            out[i] = [round(float(p[0]), 2), round(float(p[1]), 2)]
    return out
