"""Live quality checks, so an unsupervised patient does not send a useless session.

Per frame the motion capture (:func:`telegait.mocap.pipeline.process_frame`) gives the
markers; the monitor keeps a few numbers per frame and, at the end, says in plain words
what to fix:

- markers: in the static trial, at least ``n_markers`` body markers are seen;
- range: the subject (median of the body markers) stays inside the sensor's working
  range (``min_depth_mm`` .. ``max_depth_mm``);
- walking line: with a scene calibration, the subject stays within ``max_line_offset_mm``
  of the calibrated walking line (distance in the floor plane);
- strides: the walk holds the prescribed number of passes, each a straight run of at least
  ``min_pass_mm`` along the walking direction, and at least ``min_strides`` strides in all
  (a pass's length over ``stride_length_mm``).

Floor markers of the scene are not body markers: with a scene they are left out by position.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from telegait.mocap.camera import CameraModel
from telegait.mocap.pipeline import MocapState, process_frame
from telegait.params import PipelineParams


@dataclass(frozen=True)
class QualityParams:
    n_markers: int = 12
    min_depth_mm: float = 500.0  # Kinect v2 depth working range
    max_depth_mm: float = 4500.0
    max_line_offset_mm: float = 500.0
    min_pass_mm: float = 1000.0
    stride_length_mm: float = 1300.0
    min_strides: int = 1
    min_fraction: float = 0.9  # of frames that must satisfy a per-frame check
    floor_marker_px: float = 6.0


@dataclass(frozen=True)
class Problem:
    code: str
    message: str


@dataclass(frozen=True)
class QualityReport:
    problems: tuple[Problem, ...]
    n_passes: int
    strides: float
    static_markers: int

    @property
    def ok(self) -> bool:
        return not self.problems


@dataclass
class QualityMonitor:
    """Feed every frame with its phase; ``report()`` at the end, ``precheck()`` at the start."""

    camera: CameraModel
    n_passes_required: int
    params: QualityParams = QualityParams()
    pipeline: PipelineParams = field(default_factory=PipelineParams)
    floor_uv_px: NDArray[np.float64] | None = None
    line_start_mm: NDArray[np.float64] | None = None
    line_direction: NDArray[np.float64] | None = None
    floor_normal: NDArray[np.float64] | None = None
    _state: MocapState | None = None
    _static_counts: list[int] = field(default_factory=list)
    _walk_pos: list[NDArray[np.float64]] = field(default_factory=list)

    @classmethod
    def for_scene(cls, camera: CameraModel, n_passes: int, scene, **kwargs) -> QualityMonitor:
        """With a :class:`telegait.gait.calibration.SceneCalibration` (or None)."""
        if scene is None:
            return cls(camera, n_passes, **kwargs)
        return cls(camera, n_passes, floor_uv_px=np.asarray(scene.marker_uv_px),
                   line_start_mm=np.asarray(scene.walking_line_start_xyz_mm),
                   line_direction=np.asarray(scene.walking_direction),
                   floor_normal=np.asarray(scene.floor_normal),
                   pipeline=scene.pipeline_params(kwargs.pop("pipeline", PipelineParams())),
                   **kwargs)  # fmt: skip

    def body_markers(self, uv_px: NDArray[np.float64], xyz_mm: NDArray[np.float64]):
        """The markers that are not the scene's floor markers, with a known depth."""
        keep = np.all(np.isfinite(xyz_mm), axis=1)
        if self.floor_uv_px is not None and len(uv_px):
            d = np.linalg.norm(uv_px[:, None, :] - self.floor_uv_px[None, :, :], axis=2)
            keep &= d.min(axis=1) > self.params.floor_marker_px
        return xyz_mm[keep]

    def observe_frame(self, ir, depth_mm, phase: str | None, index: int, timestamp_us: int):
        markers, self._state = process_frame(ir, depth_mm, self.camera, self.pipeline,
                                             self._state, index=index,
                                             timestamp_us=timestamp_us)  # fmt: skip
        self.observe(phase, self.body_markers(markers.uv_px, markers.centre_xyz_mm))

    def observe(self, phase: str | None, body_xyz_mm: NDArray[np.float64]) -> None:
        """One frame's body markers, shape (K, 3), mm, camera space."""
        if phase == "static":
            self._static_counts.append(len(body_xyz_mm))
        elif phase == "walk":
            centre = (np.median(body_xyz_mm, axis=0) if len(body_xyz_mm)
                      else np.full(3, np.nan))  # fmt: skip
            self._walk_pos.append(centre)

    def markers_visible(self) -> bool:
        """The check before the walk starts: enough markers in the static frames so far."""
        if not self._static_counts:
            return False
        return float(np.median(self._static_counts)) >= self.params.n_markers

    def _along(self, pos: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.line_direction is None:
            return pos[:, 0]  # without a scene the walk is across the image (camera x)
        return (pos - self.line_start_mm) @ self.line_direction

    def _line_offset(self, pos: NDArray[np.float64]) -> NDArray[np.float64] | None:
        if self.line_direction is None or self.floor_normal is None:
            return None
        rel = pos - self.line_start_mm
        rel = rel - np.outer(rel @ self.floor_normal, self.floor_normal)  # onto the floor
        return np.linalg.norm(rel - np.outer(rel @ self.line_direction, self.line_direction),
                              axis=1)  # fmt: skip

    def passes(self, along_mm: NDArray[np.float64]) -> list[float]:
        """Lengths of the monotone runs (direction changes with hysteresis ``min_pass_mm/4``)."""
        a = along_mm[np.isfinite(along_mm)]
        if len(a) < 2:
            return []
        runs, lo, hi, start, direction = [], a[0], a[0], a[0], 0
        hysteresis = self.params.min_pass_mm / 4
        for x in a[1:]:
            if direction >= 0 and x < hi - hysteresis:
                if direction > 0:
                    runs.append(hi - start)
                start, lo, direction = hi, x, -1
            elif direction <= 0 and x > lo + hysteresis:
                if direction < 0:
                    runs.append(start - lo)
                start, hi, direction = lo, x, 1
            hi, lo = max(hi, x), min(lo, x)
        runs.append(hi - start if direction > 0 else start - lo)
        return [float(r) for r in runs if r >= self.params.min_pass_mm]

    def report(self) -> QualityReport:
        p = self.params
        problems = []
        static = int(np.median(self._static_counts)) if self._static_counts else 0
        if static < p.n_markers:
            problems.append(Problem("markers", (
                f"Only {static} of the {p.n_markers} stickers on your legs were seen while you "
                "stood still. Check that they are all in place and not covered by clothing, "
                "and that nothing stands between you and the camera.")))  # fmt: skip
        pos = np.array(self._walk_pos).reshape(-1, 3)
        seen = pos[np.all(np.isfinite(pos), axis=1)]
        if len(seen):
            inside = (seen[:, 2] >= p.min_depth_mm) & (seen[:, 2] <= p.max_depth_mm)
            if inside.mean() < p.min_fraction:
                problems.append(Problem("range", (
                    f"You were too close to or too far from the camera (it sees from "
                    f"{p.min_depth_mm / 1000:.1f} m to {p.max_depth_mm / 1000:.1f} m). Walk "
                    "along the line between the floor markers.")))  # fmt: skip
            offset = self._line_offset(seen)
            if offset is not None and (offset <= p.max_line_offset_mm).mean() < p.min_fraction:
                problems.append(Problem("line", (
                    "You walked away from the line between the floor markers. Walk straight "
                    "along it, from one end to the other.")))  # fmt: skip
        runs = self.passes(self._along(seen)) if len(seen) else []
        strides = sum(runs) / p.stride_length_mm
        if len(runs) < self.n_passes_required or strides < p.min_strides:
            problems.append(Problem("strides", (
                f"Not enough walking was captured: {len(runs)} of the "
                f"{self.n_passes_required} walks along the line were complete. Walk the whole "
                "length of the line each time, at your usual pace.")))  # fmt: skip
        return QualityReport(tuple(problems), len(runs), strides, static)
