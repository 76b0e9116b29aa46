"""The calls into the core's analysis, resolved from ``TELEGAIT_SERVER__PIPELINE``.

Contract (docs/service.md): the module named by ``module:function`` has

- ``function(recording_path, scene, model)`` -> ``(report, model, trajectories)`` or
  ``(report, model, trajectories, detections)``: a :class:`telegait.gait.report.GaitReport`,
  the updated subject model as a JSON-able dict (or None), the labelled
  :class:`telegait.gait.trajectories.MarkerTrajectories` (or None) and, optionally, the
  :class:`FrameDetections` of every recording frame (or None; a 3-tuple means None, so a
  pipeline written before detections were stored keeps working); ``scene`` is the stored
  result of ``calibrate_recording`` (or None: no calibration yet);
- ``calibrate_recording(calibration_path)`` -> the scene as a JSON-able dict, raising
  ``ValueError`` with a readable reason when the recording gives no calibration;
- optionally ``PIPELINE_VERSION`` (else ``telegait.gait.report.PIPELINE_VERSION``).
"""

from __future__ import annotations

import importlib
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from telegait.gait.report import GaitReport
from telegait.gait.trajectories import MarkerTrajectories
from telegait.mocap.pipeline import FrameMarkers


class PipelineUnavailable(RuntimeError):
    """The configured analysis function cannot be imported."""


@dataclass(frozen=True)
class Pipeline:
    analyse: Callable[..., Any]
    calibrate: Callable[..., Any]
    version: str


@dataclass(frozen=True)
class FrameDetections:
    """Every blob the motion capture found in each recording frame, labelled or not.

    A ragged array: frame ``f``'s K_f detections are ``uv_px[offsets[f]:offsets[f + 1]]``.

    Attributes
    ----------
    offsets : ndarray of shape (F + 1,), int64
        Non-decreasing, from 0 to N; F is the recording's frame count.
    uv_px : ndarray of shape (N, 2), float32
        Centroids ``(u, v)`` in the distorted image, px (``telegait.mocap.camera`` convention).

    Examples
    --------
    >>> d = FrameDetections(np.array([0, 2, 2]), np.array([[1, 2], [3, 4]], np.float32))
    >>> d.n_frames, d.frame(0).tolist(), d.frame(1).shape
    (2, [[1.0, 2.0], [3.0, 4.0]], (0, 2))
    """

    offsets: NDArray[np.int64]
    uv_px: NDArray[np.float32]

    def __post_init__(self) -> None:
        offsets, uv = np.asarray(self.offsets), np.asarray(self.uv_px)
        if offsets.ndim != 1 or not len(offsets) or offsets[0] != 0 or np.any(np.diff(offsets) < 0):
            raise ValueError("offsets must be of shape (F + 1,), non-decreasing from 0")
        if uv.ndim != 2 or uv.shape[1] != 2 or len(uv) != offsets[-1]:
            raise ValueError(f"uv_px must be of shape ({offsets[-1]}, 2), got {uv.shape}")
        object.__setattr__(self, "offsets", offsets.astype(np.int64))
        object.__setattr__(self, "uv_px", uv.astype(np.float32))

    @property
    def n_frames(self) -> int:
        return len(self.offsets) - 1

    def frame(self, index: int) -> NDArray[np.float32]:
        """Frame ``index``'s detections, shape (K, 2), px."""
        return self.uv_px[self.offsets[index] : self.offsets[index + 1]]

    @classmethod
    def from_markers(cls, markers: Sequence[FrameMarkers], n_frames: int) -> FrameDetections:
        """The detections of motion-captured frames (``FrameMarkers.index`` in 0..n_frames-1,
        each at most once); a frame without FrameMarkers has none."""
        index = np.array([m.index for m in markers], np.int64)
        if len(index) and (index.min() < 0 or index.max() >= n_frames
                           or len(np.unique(index)) != len(index)):  # fmt: skip
            raise ValueError(f"markers' frame indices must be distinct, in 0..{n_frames - 1}")
        counts = np.zeros(n_frames, np.int64)
        counts[index] = [len(m.uv_px) for m in markers]
        order = np.argsort(index)
        uv = [np.asarray(markers[i].uv_px).reshape(-1, 2) for i in order]
        return cls(np.concatenate([[0], np.cumsum(counts)]),
                   np.concatenate([*uv, np.zeros((0, 2))]))  # fmt: skip


@dataclass(frozen=True)
class AnalysisResult:
    """A pipeline call's answer, the optional detections filled in (None)."""

    report: GaitReport
    model: dict[str, Any] | None
    trajectories: MarkerTrajectories | None
    detections: FrameDetections | None = None

    @classmethod
    def of(cls, answer: Sequence[Any]) -> AnalysisResult:
        """The pipeline function's 3- or 4-tuple (module docstring)."""
        if len(answer) not in (3, 4):
            raise TypeError(f"the pipeline returned {len(answer)} values, expected 3 or 4")
        return cls(*answer)


def load_pipeline(spec: str) -> Pipeline:
    """The functions of the pipeline named ``module:function`` and the version it reports."""
    module_name, _, func_name = spec.partition(":")
    try:
        module = importlib.import_module(module_name)
        func = getattr(module, func_name)
        calibrate = module.calibrate_recording
    except (ImportError, AttributeError) as exc:
        raise PipelineUnavailable(
            f"the analysis pipeline {spec!r} is not available in this installation ({exc})"
        ) from None
    version = getattr(module, "PIPELINE_VERSION", None)
    if version is None:
        from telegait.gait.report import PIPELINE_VERSION as version
    return Pipeline(func, calibrate, str(version))


def trajectories_to_npz(tr: MarkerTrajectories) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(
        buf, t_s=tr.t_s, marker_names=np.array(tr.marker_names), xyz_mm=tr.xyz_mm,
        floor_normal=tr.floor_normal, floor_offset_mm=np.array(tr.floor_offset_mm),
        filled=tr.filled, lateral_from_planes=np.array(tr.lateral_from_planes),
        circumducting_sides=np.array(tr.circumducting_sides, dtype="<U1"),
    )  # fmt: skip
    return buf.getvalue()


def trajectories_from_npz(data: bytes) -> MarkerTrajectories:
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        # stored before the flag: the pipeline's own output, whose markers are on their planes
        on_planes = bool(z["lateral_from_planes"]) if "lateral_from_planes" in z else True
        # stored before the sides were: none taken as circumducting (every foot gives the offset)
        sides = (
            tuple(str(s) for s in z["circumducting_sides"]) if "circumducting_sides" in z else ()
        )
        return MarkerTrajectories(
            z["t_s"], tuple(str(n) for n in z["marker_names"]), z["xyz_mm"], z["floor_normal"],
            float(z["floor_offset_mm"]), z["filled"], on_planes, sides,
        )  # fmt: skip


def detections_to_npz(d: FrameDetections) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(buf, offsets=d.offsets, uv_px=d.uv_px)
    return buf.getvalue()


def detections_from_npz(data: bytes) -> FrameDetections:
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        return FrameDetections(z["offsets"], z["uv_px"])
