"""Alg. 4: straight-line walking scene calibration (Ye et al. 2016, Sec. IV-A).

From a calibration recording (the empty room, then ``C = 4`` floor markers placed one at a
time at the corners of a rectangle of known size around the walking line):

1. frame subtraction finds the frames without significant motion (steps 3-5);
2. each time the scene becomes still again, the still frame minus the last still frame
   before the motion shows the new marker (step 6); its blob gives ``e_d`` (the minimum IR
   in the blob) for Alg. 2 (step 8) and the edge-pixel histogram whose most populated bin
   gives ``w`` (step 9, minimum over markers);
3. with all markers down, the diagonal-connection check (step 10), the marker centres
   from the floor depth around each marker (our addition, below), the depth correction
   from the known rectangle, the floor plane, ``r_b`` (step 16), the walking line and its
   length ``L`` (steps 17-18);
4. the empty room's first frames (before anyone moves) give the interferers and hot pixels
   that every session of the scene leaves out from its first frame (Sec. III-A, at ``w``):
   :meth:`SceneCalibration.mocap_state`.

Floor markers are located by fitting a plane to the floor's depth pixels around the
marker's depth hole and intersecting the centroid's viewing ray with that plane lifted by
the marker radius: Alg. 3 would take the floor *behind* the marker for a skin under it.
The systematic depth error is modelled as ``z_measured = depth_scale * z + depth_bias_mm``
and fitted so that the six distances of the corrected rectangle match the known ones.
See docs/calibration.md. Camera space: :mod:`telegait.mocap.camera`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from telegait.gait.plane_status import (
    diagonal_gap_mm,
    diagonals_cross,
    known_distances_mm,
    order_rectangle,
    rectangle_distances_mm,
)
from telegait.mocap import cleaning
from telegait.mocap.camera import CameraModel, pixel_rays, project_points, undistort_pixels
from telegait.mocap.detect import check_frame, detect_blobs, find_candidates
from telegait.mocap.pipeline import MocapState, empty_scene_state
from telegait.params import CalibrationParams, PipelineParams
from telegait.recording.header import Frame

SCENE_FORMAT = "telegait-scene/1"
_EMPTY_ROOM_KEYS = ("interferer_uv_px", "interferer_radius_px", "interferer_area_px",
                    "hot_pixel_index")  # fmt: skip
_MIN_FLOOR_PIXELS = 12
_SATURATED_IR = 65535
_LINE_SEARCH_MM = 8000.0
_LINE_STEP_MM = 5.0


class CalibrationError(ValueError):
    """The recording cannot give a calibration; ``reason`` is a stable code.

    Reasons: ``no_still_scene`` (too much motion: never ``stillness_frames`` still frames
    in a row), ``no_markers``, ``too_few_markers``, ``too_many_markers``,
    ``not_rectangle`` (diagonals do not cross), ``no_floor_depth``, ``spacing`` (a side or
    diagonal far from the known one), ``bad_argument``.
    """

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


@dataclass(frozen=True)
class CalibrationProgress:
    """Passed to ``on_progress`` after every frame."""

    frame_index: int
    moving: bool
    n_markers: int


@dataclass(frozen=True)
class SceneCalibration:
    """Result of Alg. 4, in camera space (mm) with the depth correction applied.

    Attributes
    ----------
    marker_uv_px : ndarray of shape (C, 2)
        Centroids ``(p, q)`` of the floor markers, ordered round the rectangle (0-1 a long
        side, 0 left of 1), px.
    marker_radius_px : ndarray of shape (C,)
        Alg. 2's ``r_m`` of each marker.
    marker_xyz_mm : ndarray of shape (C, 3)
        Marker **centres**, depth-corrected.
    raw_marker_xyz_mm : ndarray of shape (C, 3)
        The same before the depth correction.
    initial_threshold_ir : float
        ``w`` (step 9).
    base_radius_px : float
        ``r_b`` (step 16).
    depth_scale, depth_bias_mm : float
        Fitted sensor error ``z_measured = depth_scale * z + depth_bias_mm``.
    depth_residual_mm, raw_depth_residual_mm : float
        RMS of the rectangle's six distances minus the known ones, after and before the
        correction.
    rectangle_mm : (float, float)
        The known long and short sides used.
    floor_normal : ndarray of shape (3,)
        Unit normal of the floor, pointing up (to the camera's side).
    floor_offset_mm : float
        Floor points ``p`` satisfy ``floor_normal @ p + floor_offset_mm == 0``; this is
        the camera's height above the floor.
    walking_line_start_xyz_mm, walking_line_end_xyz_mm : ndarray of shape (3,)
        Ends of the walking line on the floor, start on the image's left.
    walking_line_start_uv_px, walking_line_end_uv_px : ndarray of shape (2,)
        Their pixels, ``(r, s)_0`` and ``(r, s)_1`` of the paper.
    walking_line_length_mm : float
        ``L``.
    visible_line_length_mm : float
        Longest walking line centred on the markers that stays inside the image.
    walking_direction : ndarray of shape (3,)
        Unit vector from start to end.
    interferer_uv_px : ndarray of shape (K, 2)
        The empty room's interferers (Sec. III-A): image position, px.
    interferer_radius_px, interferer_area_px : ndarray of shape (K,)
        Their region radius (px) and bright pixel count.
    hot_pixel_index : ndarray of shape (D,), int
        The empty room's hot pixels, flat indices ``v * width + u``.

    The last four are empty for a scene saved before they were kept (nothing known of its
    empty room).
    """

    marker_uv_px: NDArray[np.float64]
    marker_radius_px: NDArray[np.float64]
    marker_xyz_mm: NDArray[np.float64]
    raw_marker_xyz_mm: NDArray[np.float64]
    initial_threshold_ir: float
    base_radius_px: float
    depth_scale: float
    depth_bias_mm: float
    depth_residual_mm: float
    raw_depth_residual_mm: float
    rectangle_mm: tuple[float, float]
    floor_normal: NDArray[np.float64]
    floor_offset_mm: float
    walking_line_start_xyz_mm: NDArray[np.float64]
    walking_line_end_xyz_mm: NDArray[np.float64]
    walking_line_start_uv_px: NDArray[np.float64]
    walking_line_end_uv_px: NDArray[np.float64]
    walking_line_length_mm: float
    visible_line_length_mm: float
    walking_direction: NDArray[np.float64] = field(repr=False)
    interferer_uv_px: NDArray[np.float64] = field(
        default_factory=lambda: np.zeros((0, 2)), repr=False
    )
    interferer_radius_px: NDArray[np.float64] = field(
        default_factory=lambda: np.zeros(0), repr=False
    )
    interferer_area_px: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0), repr=False)
    hot_pixel_index: NDArray[np.int64] = field(
        default_factory=lambda: np.zeros(0, np.int64), repr=False
    )

    def correct_depth(self, depth_mm: ArrayLike) -> NDArray[np.float64]:
        """Corrected depth ``(z - bias) / scale`` (same shape; 0 = no reading stays 0)."""
        z = np.asarray(depth_mm, dtype=np.float64)
        return np.where(z > 0, (z - self.depth_bias_mm) / self.depth_scale, 0.0)

    def correct_points(self, xyz_mm: ArrayLike) -> NDArray[np.float64]:
        """Camera-space points (..., 3) moved along their rays to the corrected depth.

        NaN rows stay NaN.
        """
        p = np.asarray(xyz_mm, dtype=np.float64)
        if p.shape[-1:] != (3,):
            raise ValueError(f"xyz_mm must have shape (..., 3), got {p.shape}")
        z = p[..., 2]
        with np.errstate(invalid="ignore", divide="ignore"):
            factor = (z - self.depth_bias_mm) / self.depth_scale / z
        return p * factor[..., None]

    def pipeline_params(self, params: PipelineParams) -> PipelineParams:
        """``params`` with Alg. 1's ``w`` and ``r_b`` from this calibration."""
        threshold = params.threshold.model_copy(
            update={
                "initial_threshold_ir": self.initial_threshold_ir,
                "base_radius_px": self.base_radius_px,
            }
        )
        return params.model_copy(update={"threshold": threshold})

    def mocap_state(self, params: PipelineParams) -> MocapState:
        """The motion capture's starting state for a session of this scene (Sec. III-A).

        The empty room's interferers become Kalman tracks at rest where they were (a track
        follows an object that drifted since, within its gate), its hot pixels are left out.
        """
        tracks = tuple(
            cleaning.new_track(uv, radius, params.cleaning, area)
            for uv, radius, area in zip(
                self.interferer_uv_px,
                self.interferer_radius_px,
                self.interferer_area_px,
                strict=True,
            )
        )
        return MocapState(tracks=tracks, defect_index=np.asarray(self.hot_pixel_index, np.int64))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready values, with ``"format": "telegait-scene/1"``."""
        out: dict[str, Any] = {"format": SCENE_FORMAT}
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            out[name] = value.tolist() if isinstance(value, np.ndarray) else value
        out["rectangle_mm"] = list(self.rectangle_mm)
        return out

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> SceneCalibration:
        """Inverse of :meth:`to_dict`; unknown or missing keys are an error, except the empty
        room's (:data:`_EMPTY_ROOM_KEYS`), which scenes saved before them lack."""
        values = dict(values)
        if values.pop("format", None) != SCENE_FORMAT:
            raise ValueError(f"not a {SCENE_FORMAT} scene calibration")
        names = set(cls.__dataclass_fields__)
        missing = names - set(values) - set(_EMPTY_ROOM_KEYS)
        if missing or set(values) - names:
            raise ValueError(
                f"scene calibration keys differ: missing {sorted(missing)}, "
                f"unknown {sorted(set(values) - names)}"
            )
        kwargs: dict[str, Any] = {}
        for name, value in values.items():
            kwargs[name] = np.asarray(value, dtype=np.float64) if isinstance(value, list) else value
        kwargs["rectangle_mm"] = tuple(float(v) for v in values["rectangle_mm"])
        if "interferer_uv_px" in kwargs:
            kwargs["interferer_uv_px"] = kwargs["interferer_uv_px"].reshape(-1, 2)
        if "hot_pixel_index" in kwargs:
            kwargs["hot_pixel_index"] = kwargs["hot_pixel_index"].astype(np.int64)
        return cls(**kwargs)

    def save(self, path: str | Path) -> None:
        """Write as JSON."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> SceneCalibration:
        """Read a file written by :meth:`save`."""
        return cls.from_dict(json.loads(Path(path).read_text()))


@dataclass
class _Marker:
    """A placed marker: its detection threshold, ``w`` candidate and still-frame samples."""

    uv_px: NDArray[np.float64]
    threshold_ir: float
    edge_peak_ir: float
    pixels: tuple[NDArray[np.intp], NDArray[np.intp]]
    uv_samples: list[NDArray[np.float64]] = field(default_factory=list)
    radius_samples: list[float] = field(default_factory=list)
    region_samples: list[float] = field(default_factory=list)


def calibrate_scene(
    frames: Iterable[Frame],
    camera: CameraModel,
    params: PipelineParams,
    *,
    marker_spacing_mm: tuple[float, float] | None = None,
    on_progress: Callable[[CalibrationProgress], None] | None = None,
) -> SceneCalibration:
    """Alg. 4 on a calibration recording.

    Parameters
    ----------
    frames : iterable of Frame
        The recording, in order (consumed once).
    camera : CameraModel
    params : PipelineParams
        Uses ``calibration``.
    marker_spacing_mm : (float, float), optional
        Known long and short side of the marker rectangle; default
        ``(rectangle_along_mm, rectangle_across_mm)`` of ``params.calibration``.
    on_progress : callable, optional
        Called with a :class:`CalibrationProgress` after every frame.

    Returns
    -------
    SceneCalibration

    Raises
    ------
    CalibrationError
        With a ``reason`` (see the class) when the recording cannot give a calibration.
    TypeError
        If ``camera`` is not a CameraModel.
    """
    if not isinstance(camera, CameraModel):
        raise TypeError(f"camera must be a CameraModel, got {type(camera).__name__}")
    cp = params.calibration
    if cp.n_calibration_markers != 4:
        raise CalibrationError(
            "bad_argument", f"Alg. 4 here needs 4 markers, got {cp.n_calibration_markers}"
        )
    along, across = _spacing(marker_spacing_mm, cp)
    markers, depth_mean, empty_irs = _scan(frames, camera, cp, on_progress)
    order = order_rectangle(np.array([m.uv_px for m in markers]))
    markers = [markers[i] for i in order]
    uv = np.array([np.median(m.uv_samples, axis=0) for m in markers])
    if not diagonals_cross(uv):
        raise CalibrationError("not_rectangle", "the markers' diagonals do not cross in the image")
    region = np.array([np.median(m.region_samples) for m in markers])
    raw = np.array(
        [
            _floor_marker_centre(
                depth_mm=depth_mean,
                uv_px=uv[i],
                region_radius_px=region[i],
                camera=camera,
                params=cp,
            )
            for i in range(4)
        ]
    )
    gap, t, s = diagonal_gap_mm(raw)
    if not (gap <= cp.max_diagonal_gap_mm and 0 < t < 1 and 0 < s < 1):
        raise CalibrationError(
            "not_rectangle", f"the markers' 3D diagonals do not cross (gap {gap:.0f} mm)"
        )
    known = known_distances_mm(along, across)
    raw_error = rectangle_distances_mm(raw) - known
    if np.max(np.abs(raw_error)) > cp.spacing_tolerance_mm:
        raise CalibrationError(
            "spacing",
            "the marker rectangle's sides and diagonals differ from the known "
            f"{along:.0f} x {across:.0f} mm by up to {np.max(np.abs(raw_error)):.0f} mm "
            "(replace the markers)",
        )
    scale, bias = fit_depth_correction(raw, known)
    corrected = raw * ((raw[:, 2] - bias) / scale / raw[:, 2])[:, None]
    residual = rectangle_distances_mm(corrected) - known
    normal, offset = _floor_plane(corrected, cp.marker_radius_mm)
    start, end, visible = _walking_line(corrected, normal, offset, camera, cp)
    w = float(min(m.edge_peak_ir for m in markers))
    at_w = params.threshold.model_copy(update={"initial_threshold_ir": w})
    empty = empty_scene_state(empty_irs, camera, params.model_copy(update={"threshold": at_w}))
    return SceneCalibration(
        marker_uv_px=uv,
        marker_radius_px=np.array([np.median(m.radius_samples) for m in markers]),
        marker_xyz_mm=corrected,
        raw_marker_xyz_mm=raw,
        initial_threshold_ir=w,
        base_radius_px=float(np.mean([np.median(m.radius_samples) for m in markers])),
        depth_scale=scale,
        depth_bias_mm=bias,
        depth_residual_mm=float(np.sqrt(np.mean(residual**2))),
        raw_depth_residual_mm=float(np.sqrt(np.mean(raw_error**2))),
        rectangle_mm=(along, across),
        floor_normal=normal,
        floor_offset_mm=offset,
        walking_line_start_xyz_mm=start,
        walking_line_end_xyz_mm=end,
        walking_line_start_uv_px=project_points(camera, start),
        walking_line_end_uv_px=project_points(camera, end),
        walking_line_length_mm=float(np.linalg.norm(end - start)),
        visible_line_length_mm=visible,
        walking_direction=(end - start) / np.linalg.norm(end - start),
        interferer_uv_px=np.array([t.uv_px for t in empty.tracks]).reshape(-1, 2),
        interferer_radius_px=np.array([t.region_radius_px for t in empty.tracks]),
        interferer_area_px=np.array([t.area_px for t in empty.tracks]),
        hot_pixel_index=empty.defect_index,
    )


def _spacing(
    marker_spacing_mm: tuple[float, float] | None, cp: CalibrationParams
) -> tuple[float, float]:
    if marker_spacing_mm is None:
        return cp.rectangle_along_mm, cp.rectangle_across_mm
    try:
        along, across = (float(v) for v in marker_spacing_mm)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(
            "bad_argument",
            f"marker_spacing_mm must be (along, across) in mm, got {marker_spacing_mm!r}",
        ) from exc
    if not (math.isfinite(along) and math.isfinite(across) and along >= across > 0):
        raise CalibrationError(
            "bad_argument",
            f"marker_spacing_mm must be finite with along >= across > 0, got {marker_spacing_mm!r}",
        )
    return along, across


def _scan(
    frames: Iterable[Frame],
    camera: CameraModel,
    cp: CalibrationParams,
    on_progress: Callable[[CalibrationProgress], None] | None,
) -> tuple[list[_Marker], NDArray[np.float64], list[NDArray[np.uint16]]]:
    """Steps 1-9 over the recording: the placed markers, the mean still depth and the
    empty room's first ``cp.empty_scene_frames`` IR frames (before the first motion; none if
    the recording moves within its first ``cp.stillness_frames``)."""
    shape = (camera.height, camera.width)
    markers: list[_Marker] = []
    prev: NDArray[np.int32] | None = None
    background: NDArray[np.int32] | None = None
    still_run = 0
    settled = False
    ever_settled = False
    depth_sum = np.zeros(shape)
    depth_count = np.zeros(shape)
    empty_irs: list[NDArray[np.uint16]] = []
    ever_moved = False
    for frame in frames:
        ir16 = check_frame("frame.ir", frame.ir, shape)
        ir = ir16.astype(np.int32)
        depth = check_frame("frame.depth_mm", frame.depth_mm, shape)
        moving = prev is not None and _moved_pixels(ir, prev, cp.motion_diff_ir) > (
            cp.motion_min_pixels
        )
        prev = ir
        ever_moved |= moving
        if not ever_moved and len(empty_irs) < cp.empty_scene_frames:
            empty_irs.append(ir16)
        still_run = 0 if moving else still_run + 1
        if moving:
            settled = False
        elif not settled and still_run >= cp.stillness_frames:
            settled = ever_settled = True
            if background is not None:
                changed = _update_markers(markers, ir, background, cp)
                if changed:
                    depth_sum[:] = 0
                    depth_count[:] = 0
        if settled:
            background = ir
            if len(markers) == cp.n_calibration_markers:
                _sample_markers(markers, ir)
                valid = depth > 0
                depth_sum += np.where(valid, depth, 0)
                depth_count += valid
        if on_progress is not None:
            on_progress(CalibrationProgress(int(frame.index), bool(moving), len(markers)))
    c = cp.n_calibration_markers
    if not ever_settled:
        raise CalibrationError(
            "no_still_scene",
            f"too much motion: never {cp.stillness_frames} still frames in a row",
        )
    if not markers:
        raise CalibrationError(
            "no_markers", "no marker appeared (the recording must start on the empty scene)"
        )
    if len(markers) < c:
        raise CalibrationError("too_few_markers", f"found {len(markers)} of {c} markers")
    if len(markers) > c:
        raise CalibrationError("too_many_markers", f"found {len(markers)} markers, expected {c}")
    if not markers[0].uv_samples:
        raise CalibrationError(
            "no_still_scene", "the scene was never still with all markers placed"
        )
    with np.errstate(invalid="ignore", divide="ignore"):
        depth_mean = np.where(depth_count > 0, depth_sum / depth_count, 0.0)
    # Fewer still frames than stillness_frames before the first motion: the room was never
    # seen empty and still (someone in view from the start), so nothing is known of it.
    return markers, depth_mean, empty_irs if len(empty_irs) >= cp.stillness_frames else []


def _moved_pixels(ir: NDArray[np.int32], prev: NDArray[np.int32], diff_ir: float) -> int:
    """Frame subtraction: the largest connected region of pixels whose IR changed by more
    than ``diff_ir`` (noise moves isolated pixels, a drifting reflector a small patch)."""
    _, areas = _blobs(np.abs(ir - prev) > diff_ir)
    return int(areas.max(initial=0))


def _update_markers(
    markers: list[_Marker],
    ir: NDArray[np.int32],
    background: NDArray[np.int32],
    cp: CalibrationParams,
) -> bool:
    """Step 6: markers removed (their pixels fell) and new ones (blobs that rose)."""
    fell = (background - ir) > cp.marker_rise_ir
    kept = [m for m in markers if not fell[m.pixels].any()]
    changed = len(kept) != len(markers)
    for m in markers:
        fell[m.pixels] = False
    markers[:] = kept
    fell_uv, fell_area = _blobs(fell)
    rose = ((ir - background) > cp.marker_rise_ir).astype(np.uint8)
    n, labels = cv2.connectedComponents(rose, connectivity=8)
    for k in range(1, n):
        pixels = np.nonzero(labels == k)
        centre = np.array([pixels[1].mean(), pixels[0].mean()])
        # A blob that rose beside one of similar size that fell is an object of the room
        # that moved (e.g. a drifting reflector), not a marker placed on the floor.
        near = np.linalg.norm(fell_uv - centre, axis=1) <= cp.moved_object_gate_px
        if np.any(near & (fell_area >= 0.5 * len(pixels[0]))):
            continue
        marker = _new_marker(ir, pixels, labels == k, cp)
        if marker is not None:
            markers.append(marker)
            changed = True
    return changed


def _blobs(mask: NDArray[np.bool_]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Centres ``(u, v)`` (K, 2) and pixel counts (K,) of the connected blobs of ``mask``."""
    n, _, stats, centroids = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    uv = np.asarray(centroids[1:n], dtype=np.float64).reshape(-1, 2)
    return uv, stats[1:n, cv2.CC_STAT_AREA].astype(np.int64)


def _new_marker(
    ir: NDArray[np.int32],
    pixels: tuple[NDArray[np.intp], NDArray[np.intp]],
    mask: NDArray[np.bool_],
    cp: CalibrationParams,
) -> _Marker | None:
    """Steps 8-9 for one new blob: ``e_d``, Alg. 2's centroid and the edge histogram peak."""
    values = ir[pixels]
    threshold = float(values.min()) - 0.5
    blobs = detect_blobs(find_candidates(ir.astype(np.uint16), threshold), threshold)
    centre = np.array([pixels[1].mean(), pixels[0].mean()])
    if len(blobs) == 0:
        return None
    nearest = int(np.argmin(np.linalg.norm(blobs.uv_px - centre, axis=1)))
    eroded = cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8), borderValue=0)
    edge_values = ir[mask & ~eroded.astype(bool)]
    edge_values = edge_values[edge_values < _SATURATED_IR]
    if edge_values.size:
        octave = np.floor(np.log2(edge_values) / cp.edge_histogram_bin_octaves).astype(np.int64)
        low, counts = np.unique(octave, return_counts=True)
        peak_ir = float(2.0 ** (low[np.argmax(counts)] * cp.edge_histogram_bin_octaves))
    else:
        peak_ir = threshold
    return _Marker(
        uv_px=blobs.uv_px[nearest],
        threshold_ir=threshold,
        edge_peak_ir=peak_ir,
        pixels=pixels,
    )


def _sample_markers(markers: list[_Marker], ir: NDArray[np.int32]) -> None:
    """Alg. 2 with each marker's ``e_d`` in a still frame; the blob nearest the marker."""
    ir16 = ir.astype(np.uint16)
    for m in markers:
        blobs = detect_blobs(find_candidates(ir16, m.threshold_ir), m.threshold_ir)
        if len(blobs) == 0:
            continue
        dist = np.linalg.norm(blobs.uv_px - m.uv_px, axis=1)
        i = int(np.argmin(dist))
        if dist[i] > blobs.region_radius_px[i] + 2:
            continue
        m.uv_samples.append(blobs.uv_px[i])
        m.radius_samples.append(float(blobs.radius_px[i]))
        m.region_samples.append(float(blobs.region_radius_px[i]))


def _floor_marker_centre(
    *,
    depth_mm: NDArray[np.float64],
    uv_px: NDArray[np.float64],
    region_radius_px: float,
    camera: CameraModel,
    params: CalibrationParams,
) -> NDArray[np.float64]:
    """A floor marker's centre: its ray meets the local floor plane lifted by its radius."""
    rays = pixel_rays(camera)
    h, w = depth_mm.shape
    r_out = params.floor_window_px
    r_in = region_radius_px + params.floor_hole_margin_px
    c0, c1 = max(int(uv_px[0] - r_out), 0), min(int(uv_px[0] + r_out) + 2, w)
    r0, r1 = max(int(uv_px[1] - r_out), 0), min(int(uv_px[1] + r_out) + 2, h)
    vv, uu = np.mgrid[r0:r1, c0:c1]
    dist = np.hypot(uu - uv_px[0], vv - uv_px[1])
    z = depth_mm[r0:r1, c0:c1]
    use = (dist <= r_out) & (dist > r_in) & (z > 0)
    if np.count_nonzero(use) < _MIN_FLOOR_PIXELS:
        raise CalibrationError(
            "no_floor_depth", f"too little floor depth around the marker at {uv_px.round(1)} px"
        )
    ray = rays[r0:r1, c0:c1][use]
    points = np.column_stack([ray * z[use][:, None], z[use]])
    normal, offset = _robust_plane(points)
    xy = undistort_pixels(camera, uv_px)
    direction = np.array([xy[0], xy[1], 1.0])
    t = (params.marker_radius_mm - offset) / float(normal @ direction)
    return direction * t


def _robust_plane(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """Least-squares plane ``n @ p + d = 0`` (``d > 0``: camera on the positive side),
    refitted once without points beyond 3 robust sigmas."""
    keep = np.ones(len(points), bool)
    for _ in range(2):
        centre = points[keep].mean(axis=0)
        normal = np.linalg.svd(points[keep] - centre)[2][2]
        dist = (points - centre) @ normal
        mad = np.median(np.abs(dist[keep])) * 1.4826
        keep = np.abs(dist) <= max(3 * mad, 1.0)
    d = -float(normal @ centre)
    return (normal, d) if d > 0 else (-normal, -d)


def fit_depth_correction(xyz_mm: ArrayLike, known_mm: ArrayLike) -> tuple[float, float]:
    """Depth scale and bias that make the rectangle's six distances match the known ones.

    Each point moves along its ray to ``z = (z_measured - bias) / scale``; the two
    numbers minimise the squared differences of the sides and diagonals.

    Parameters
    ----------
    xyz_mm : array_like of shape (4, 3)
        Measured corners in rectangle order, camera space, mm.
    known_mm : array_like of shape (6,)
        From :func:`telegait.gait.plane_status.known_distances_mm`.

    Returns
    -------
    depth_scale, depth_bias_mm : float

    Examples
    --------
    >>> from telegait.gait.plane_status import known_distances_mm
    >>> true = np.array([[-1500, 600, 2800], [1500, 600, 2800], [1500, 600, 3300],
    ...                  [-1500, 600, 3300]], float)
    >>> measured = true * ((1.01 * true[:, 2] + 20) / true[:, 2])[:, None]
    >>> [round(v, 4) for v in fit_depth_correction(measured, known_distances_mm(3000, 500))]
    [1.01, 20.0]
    """
    p = np.asarray(xyz_mm, dtype=np.float64)
    known = np.asarray(known_mm, dtype=np.float64)
    rays = p / p[:, 2:3]
    z = p[:, 2]

    def residual(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return rectangle_distances_mm(rays * ((z - x[1]) / x[0])[:, None]) - known

    fit = least_squares(residual, x0=np.array([1.0, 0.0]), x_scale=np.array([0.01, 10.0]))
    return float(fit.x[0]), float(fit.x[1])


def _floor_plane(
    centres_mm: NDArray[np.float64], marker_radius_mm: float
) -> tuple[NDArray[np.float64], float]:
    """The plane through the marker centres, moved down by the marker radius to the floor."""
    centre = centres_mm.mean(axis=0)
    normal = np.linalg.svd(centres_mm - centre)[2][2]
    d = -float(normal @ centre)
    if d < 0:
        normal, d = -normal, -d
    return normal, d + marker_radius_mm


def _walking_line(
    centres_mm: NDArray[np.float64],
    normal: NDArray[np.float64],
    offset_mm: float,
    camera: CameraModel,
    cp: CalibrationParams,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Steps 17-18: the line on the floor through the rectangle's centre along its long
    side, ``L`` long (shortened to what stays inside the image), start on the left."""
    centre = centres_mm.mean(axis=0)
    centre = centre - (normal @ centre + offset_mm) * normal
    axis = (centres_mm[1] - centres_mm[0]) + (centres_mm[2] - centres_mm[3])
    axis -= (axis @ normal) * normal
    axis /= np.linalg.norm(axis)
    t = np.arange(0.0, _LINE_SEARCH_MM, _LINE_STEP_MM)
    reach = []
    for sign in (1.0, -1.0):
        points = centre + sign * t[:, None] * axis
        ok = points[:, 2] > 0
        uv = np.full((len(t), 2), np.nan)
        uv[ok] = project_points(camera, points[ok])
        inside = ok & (uv[:, 0] >= 0) & (uv[:, 0] <= camera.width - 1)
        inside &= (uv[:, 1] >= 0) & (uv[:, 1] <= camera.height - 1)
        first_out = int(np.argmin(inside)) if not inside.all() else len(t)
        reach.append(float(t[max(first_out - 1, 0)]))
    visible = 2 * min(reach)
    half = min(cp.walking_line_length_mm, visible) / 2
    return centre - half * axis, centre + half * axis, visible
