"""Alg. 4 step 12: the live status of the calibration-marker plane relative to the camera.

While the patient places the four floor markers, the capture agent calls
:func:`plane_status` on every frame's markers and shows the guidance (Ye et al. 2016,
Sec. IV-A): Uninitialised, Move Left/Right, Tilt Up/Down, Pan Left/Right, Replace Markers,
Done. The function is pure: the state it returns goes in with the next frame.

Directions are the camera operator's: ``MOVE_RIGHT`` = move the camera to its right,
``TILT_UP`` = raise its optical axis, ``PAN_LEFT`` = turn it to its left (about the
vertical). Camera space is that of :mod:`telegait.mocap.camera`. Tolerances are
``CalibrationParams`` fields (docs/calibration.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from telegait.mocap.camera import CameraModel
from telegait.params import CalibrationParams


class PlaneStatus(StrEnum):
    """The paper's six plane statuses (Alg. 4 step 12), split by direction."""

    UNINITIALISED = "uninitialised"
    MOVE_LEFT = "move_left"
    MOVE_RIGHT = "move_right"
    TILT_UP = "tilt_up"
    TILT_DOWN = "tilt_down"
    PAN_LEFT = "pan_left"
    PAN_RIGHT = "pan_right"
    REPLACE_MARKERS = "replace_markers"
    DONE = "done"


@dataclass(frozen=True)
class MarkersInView:
    """The calibration markers detected in one frame.

    Attributes
    ----------
    uv_px : ndarray of shape (K, 2)
        Centroids ``(p, q)`` in the distorted image, px.
    xyz_mm : ndarray of shape (K, 3)
        Marker centres in camera space, mm (NaN rows where the depth is unknown), e.g.
        ``FrameMarkers.centre_xyz_mm`` of :func:`telegait.mocap.pipeline.process_frame`.
    """

    uv_px: NDArray[np.float64]
    xyz_mm: NDArray[np.float64]

    def __post_init__(self) -> None:
        uv = np.asarray(self.uv_px, dtype=np.float64)
        xyz = np.asarray(self.xyz_mm, dtype=np.float64)
        if uv.ndim != 2 or uv.shape[1] != 2:
            raise ValueError(f"uv_px must have shape (K, 2), got {uv.shape}")
        if xyz.shape != (uv.shape[0], 3):
            raise ValueError(f"xyz_mm must have shape ({uv.shape[0]}, 3), got {xyz.shape}")
        object.__setattr__(self, "uv_px", uv)
        object.__setattr__(self, "xyz_mm", xyz)


@dataclass(frozen=True)
class PlaneMeasures:
    """What the status was decided on (for display), one frame.

    Attributes
    ----------
    pitch_down_deg : float
        Angle of the optical axis below the marker plane (positive = looking down).
    pan_deg : float
        Angle in the floor plane from the camera's x axis to the rectangle's long side,
        positive counter-clockwise seen from above.
    offset_x_mm : float
        Sideways offset of the rectangle's centre from the optical axis (camera x).
    spacing_error_mm : float
        Largest |measured - known| over the four sides and two diagonals.
    diagonal_gap_mm : float
        3D distance between the two diagonals.
    """

    pitch_down_deg: float
    pan_deg: float
    offset_x_mm: float
    spacing_error_mm: float
    diagonal_gap_mm: float


@dataclass(frozen=True)
class PlaneStatusState:
    """Carried from frame to frame: the reported status and the one waiting to be held."""

    status: PlaneStatus = PlaneStatus.UNINITIALISED
    candidate: PlaneStatus = PlaneStatus.UNINITIALISED
    candidate_frames: int = 0
    measures: PlaneMeasures | None = None


def order_rectangle(uv_px: ArrayLike) -> NDArray[np.intp]:
    """Order four image points around their centre, starting with a long side.

    Parameters
    ----------
    uv_px : array_like of shape (4, 2)

    Returns
    -------
    order : ndarray of shape (4,), intp
        ``uv_px[order]`` runs around the quadrilateral (clockwise on screen); side 0-1 is
        one of the two longer opposite sides in the image, with point 0 left of point 1.

    Examples
    --------
    >>> order_rectangle([[400, 300], [100, 300], [110, 280], [390, 280]]).tolist()
    [2, 3, 0, 1]
    """
    uv = np.asarray(uv_px, dtype=np.float64)
    if uv.shape != (4, 2):
        raise ValueError(f"uv_px must have shape (4, 2), got {uv.shape}")
    d = uv - uv.mean(axis=0)
    order = np.argsort(np.arctan2(d[:, 1], d[:, 0]), kind="stable")
    p = uv[order]
    side = np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1)
    if side[0] + side[2] < side[1] + side[3]:
        order = np.roll(order, -1)
    if uv[order[0], 0] > uv[order[1], 0]:
        order = np.roll(order, -2)
    return order


def diagonals_cross(points: ArrayLike) -> bool:
    """The diagonal-connection check (Alg. 4 step 10) in the image.

    Parameters
    ----------
    points : array_like of shape (4, 2)
        Quadrilateral corners in order (see :func:`order_rectangle`).

    Returns
    -------
    bool
        True if segments 0-2 and 1-3 intersect strictly inside both.
    """
    p = np.asarray(points, dtype=np.float64)
    a, b = p[2] - p[0], p[3] - p[1]
    m = np.array([[a[0], -b[0]], [a[1], -b[1]]])
    if abs(np.linalg.det(m)) < 1e-9 * max(float(np.dot(a, a) * np.dot(b, b)), 1e-300):
        return False
    t, s = np.linalg.solve(m, p[1] - p[0])
    return bool(0 < t < 1 and 0 < s < 1)


def diagonal_gap_mm(xyz_mm: ArrayLike) -> tuple[float, float, float]:
    """Closest approach of the 3D diagonals 0-2 and 1-3 of an ordered quadrilateral.

    Returns
    -------
    gap_mm : float
        Distance between the two diagonal lines (0 for a planar quadrilateral).
    t, s : float
        Positions of the closest points along 0->2 and 1->3 (both in (0, 1) when the
        diagonals cross inside; 0.5 for a rectangle).
    """
    p = np.asarray(xyz_mm, dtype=np.float64)
    a, b, w = p[2] - p[0], p[3] - p[1], p[0] - p[1]
    aa, bb, ab = a @ a, b @ b, a @ b
    den = aa * bb - ab * ab
    if den <= 1e-12 * aa * bb:
        return math.inf, math.nan, math.nan
    t = (ab * (b @ w) - bb * (a @ w)) / den
    s = (aa * (b @ w) - ab * (a @ w)) / den
    gap = float(np.linalg.norm(w + t * a - s * b))
    return gap, float(t), float(s)


def rectangle_distances_mm(xyz_mm: ArrayLike) -> NDArray[np.float64]:
    """Sides 0-1, 1-2, 2-3, 3-0 and diagonals 0-2, 1-3 of an ordered quadrilateral, (6,)."""
    p = np.asarray(xyz_mm, dtype=np.float64)
    i, j = RECTANGLE_PAIRS.T
    return np.linalg.norm(p[..., i, :] - p[..., j, :], axis=-1)


def known_distances_mm(along_mm: float, across_mm: float) -> NDArray[np.float64]:
    """The six distances of :func:`rectangle_distances_mm` for the known rectangle."""
    diag = math.hypot(along_mm, across_mm)
    return np.array([along_mm, across_mm, along_mm, across_mm, diag, diag])


RECTANGLE_PAIRS = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3]])


def measure_plane(xyz_mm: ArrayLike, along_mm: float, across_mm: float) -> PlaneMeasures:
    """Pose of an ordered marker rectangle relative to the camera.

    Parameters
    ----------
    xyz_mm : array_like of shape (4, 3)
        Marker centres in the order of :func:`order_rectangle`, camera space, mm.
    along_mm, across_mm : float
        Known long and short side.

    Returns
    -------
    PlaneMeasures
    """
    p = np.asarray(xyz_mm, dtype=np.float64)
    centre = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - centre)
    normal = vt[2] if vt[2] @ -centre > 0 else -vt[2]  # up: toward the camera
    long_axis = (p[1] - p[0]) + (p[2] - p[3])
    long_axis -= (long_axis @ normal) * normal
    x_axis = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
    pan = math.atan2(float(normal @ np.cross(x_axis, long_axis)), float(x_axis @ long_axis))
    error = rectangle_distances_mm(p) - known_distances_mm(along_mm, across_mm)
    return PlaneMeasures(
        pitch_down_deg=math.degrees(math.asin(float(np.clip(-normal[2], -1, 1)))),
        pan_deg=math.degrees(pan),
        offset_x_mm=float(centre[0]),
        spacing_error_mm=float(np.max(np.abs(error))),
        diagonal_gap_mm=diagonal_gap_mm(p)[0],
    )


def plane_status(
    markers: MarkersInView,
    camera: CameraModel,
    state: PlaneStatusState | None,
    params: CalibrationParams,
) -> tuple[PlaneStatus, PlaneStatusState]:
    """The plane status of one frame (Alg. 4 steps 10-12), held over frames.

    The frame's status is, in this order of precedence: ``UNINITIALISED`` with fewer than
    ``C`` markers; ``REPLACE_MARKERS`` with more than ``C``, a marker without depth or
    outside the image, diagonals that do not cross (in the image, or more than
    ``max_diagonal_gap_mm`` apart in 3D), or a side or diagonal more than
    ``spacing_tolerance_mm`` from the known rectangle; ``TILT_UP/DOWN`` if the optical axis
    is more than ``tilt_tolerance_deg`` below/above the marker plane; ``PAN_LEFT/RIGHT`` if
    the long side is more than ``pan_tolerance_deg`` from the camera's x axis; ``MOVE_LEFT/
    RIGHT`` if the centre is more than ``centre_tolerance_mm`` beside the optical axis;
    otherwise ``DONE``. A new status is reported once it held ``status_hold_frames``
    frames.

    Parameters
    ----------
    markers : MarkersInView
        The frame's markers (K of them).
    camera : CameraModel
    state : PlaneStatusState or None
        From the previous frame; None on the first.
    params : CalibrationParams

    Returns
    -------
    status : PlaneStatus
        The reported status.
    state : PlaneStatusState
        For the next frame; ``state.measures`` holds this frame's pose (None if it had
        fewer or more than ``C`` markers).

    Examples
    --------
    >>> cam = CameraModel.kinect_v2_default()
    >>> none = MarkersInView(np.zeros((0, 2)), np.zeros((0, 3)))
    >>> plane_status(none, cam, None, CalibrationParams())[0].value
    'uninitialised'
    """
    if not isinstance(markers, MarkersInView):
        raise TypeError(f"markers must be MarkersInView, got {type(markers).__name__}")
    if not isinstance(camera, CameraModel):
        raise TypeError(f"camera must be a CameraModel, got {type(camera).__name__}")
    state = state or PlaneStatusState()
    frame_status, measures = _frame_status(markers, camera, params)
    if frame_status == state.candidate:
        held = state.candidate_frames + 1
    else:
        held = 1
    reported = frame_status if held >= params.status_hold_frames else state.status
    return reported, PlaneStatusState(reported, frame_status, held, measures)


def _frame_status(
    markers: MarkersInView, camera: CameraModel, params: CalibrationParams
) -> tuple[PlaneStatus, PlaneMeasures | None]:
    k, c = len(markers.uv_px), params.n_calibration_markers
    if k < c:
        return PlaneStatus.UNINITIALISED, None
    if k > c or c != 4:
        return PlaneStatus.REPLACE_MARKERS, None
    uv, xyz = markers.uv_px, markers.xyz_mm
    inside = (uv[:, 0] >= 0) & (uv[:, 0] <= camera.width - 1)
    inside &= (uv[:, 1] >= 0) & (uv[:, 1] <= camera.height - 1)
    if not (np.all(np.isfinite(xyz)) and np.all(inside)):
        return PlaneStatus.REPLACE_MARKERS, None
    order = order_rectangle(uv)
    if not diagonals_cross(uv[order]):
        return PlaneStatus.REPLACE_MARKERS, None
    m = measure_plane(xyz[order], params.rectangle_along_mm, params.rectangle_across_mm)
    if m.diagonal_gap_mm > params.max_diagonal_gap_mm or (
        m.spacing_error_mm > params.spacing_tolerance_mm
    ):
        return PlaneStatus.REPLACE_MARKERS, m
    if abs(m.pitch_down_deg) > params.tilt_tolerance_deg:
        return (PlaneStatus.TILT_UP if m.pitch_down_deg > 0 else PlaneStatus.TILT_DOWN), m
    if abs(m.pan_deg) > params.pan_tolerance_deg:
        return (PlaneStatus.PAN_LEFT if m.pan_deg > 0 else PlaneStatus.PAN_RIGHT), m
    if abs(m.offset_x_mm) > params.centre_tolerance_mm:
        return (PlaneStatus.MOVE_RIGHT if m.offset_x_mm > 0 else PlaneStatus.MOVE_LEFT), m
    return PlaneStatus.DONE, m
