"""Live plane status (Alg. 4 step 12) on constructed camera poses: no rendering."""

import numpy as np
import pytest

from telegait.gait.plane_status import (
    MarkersInView,
    PlaneStatus,
    diagonals_cross,
    order_rectangle,
    plane_status,
)
from telegait.mocap.camera import CameraModel, project_points
from telegait.params import CalibrationParams
from telegait.simulate import CalibrationConfig, SceneConfig, simulate_calibration

CAMERA = CameraModel.kinect_v2_default()
PARAMS = CalibrationParams()


def scene_markers(**pose: float) -> np.ndarray:
    """Marker centres (4, 3) of the simulator's calibration rectangle for a camera pose."""
    truth = simulate_calibration(CalibrationConfig(scene=SceneConfig(**pose))).truth
    return truth.floor_marker_xyz_mm


def view(xyz_mm: np.ndarray) -> MarkersInView:
    return MarkersInView(project_points(CAMERA, xyz_mm), xyz_mm)


def held_status(markers: MarkersInView, state=None) -> PlaneStatus:
    status = None
    for _ in range(PARAMS.status_hold_frames):
        status, state = plane_status(markers, CAMERA, state, PARAMS)
    return status


def test_default_scene_is_done():
    assert held_status(view(scene_markers())) is PlaneStatus.DONE


@pytest.mark.parametrize(
    ("pose", "expected"),
    [
        ({"camera_tilt_deg": 12.0}, PlaneStatus.TILT_UP),
        ({"camera_tilt_deg": -8.0}, PlaneStatus.TILT_DOWN),
        ({"camera_pan_deg": 5.0}, PlaneStatus.PAN_RIGHT),
        ({"camera_pan_deg": -5.0}, PlaneStatus.PAN_LEFT),
    ],
)
def test_camera_pose_gives_the_correcting_status(pose, expected):
    assert held_status(view(scene_markers(**pose))) is expected


def test_pose_inside_the_tolerances_is_done():
    xyz = scene_markers(camera_tilt_deg=-1.0, camera_pan_deg=2.0)
    assert held_status(view(xyz)) is PlaneStatus.DONE


@pytest.mark.parametrize(
    ("shift_x_mm", "expected"), [(300.0, PlaneStatus.MOVE_RIGHT), (-300.0, PlaneStatus.MOVE_LEFT)]
)
def test_rectangle_beside_the_optical_axis_gives_move(shift_x_mm, expected):
    # The rectangle 300 mm to the camera's right is the camera 300 mm too far left.
    xyz = scene_markers(line_distance_mm=3300.0) + np.array([shift_x_mm, 0.0, 0.0])
    uv = project_points(CAMERA, xyz)
    assert np.all((uv[:, 0] > 0) & (uv[:, 0] < CAMERA.width - 1))
    assert held_status(view(xyz)) is expected


def test_fewer_markers_is_uninitialised():
    xyz = scene_markers()
    assert held_status(view(xyz[:3])) is PlaneStatus.UNINITIALISED
    assert held_status(view(xyz[:0])) is PlaneStatus.UNINITIALISED


@pytest.mark.parametrize("fault", ["fifth", "inside", "spacing", "no_depth", "off_plane"])
def test_bad_placement_gives_replace_markers(fault):
    xyz = scene_markers()
    if fault == "fifth":
        xyz = np.vstack([xyz, xyz.mean(axis=0)])
    elif fault == "inside":  # one marker inside the triangle of the others
        xyz[0] = xyz.mean(axis=0) + 0.3 * (xyz[2] - xyz.mean(axis=0))
    elif fault == "spacing":  # a 3.4 m long side instead of 3 m
        xyz[[0, 3], 0] -= 400.0
    elif fault == "off_plane":  # a marker lifted 0.2 m (on a box)
        xyz[1, 1] -= 200.0
    markers = view(xyz)
    if fault == "no_depth":
        markers = MarkersInView(markers.uv_px, np.where(np.arange(4)[:, None] == 2, np.nan, xyz))
    assert held_status(markers) is PlaneStatus.REPLACE_MARKERS


def test_status_changes_only_after_it_held():
    good, tilted = view(scene_markers()), view(scene_markers(camera_tilt_deg=12.0))
    status, state = plane_status(good, CAMERA, None, PARAMS)
    assert status is PlaneStatus.UNINITIALISED  # nothing held yet
    for _ in range(PARAMS.status_hold_frames):
        status, state = plane_status(good, CAMERA, state, PARAMS)
    assert status is PlaneStatus.DONE
    statuses = []
    for _ in range(PARAMS.status_hold_frames):
        status, state = plane_status(tilted, CAMERA, state, PARAMS)
        statuses.append(status)
    assert statuses[:-1] == [PlaneStatus.DONE] * (PARAMS.status_hold_frames - 1)
    assert statuses[-1] is PlaneStatus.TILT_UP
    assert state.measures.pitch_down_deg == pytest.approx(12.0, abs=0.01)


def test_measures_report_the_pose():
    _, state = plane_status(view(scene_markers(camera_pan_deg=5.0)), CAMERA, None, PARAMS)
    m = state.measures
    assert m.pan_deg == pytest.approx(-5.0, abs=0.01)
    assert m.pitch_down_deg == pytest.approx(3.0, abs=0.1)
    assert m.spacing_error_mm == pytest.approx(0.0, abs=1e-6)
    assert m.diagonal_gap_mm == pytest.approx(0.0, abs=1e-6)


def test_order_rectangle_starts_on_the_long_side_left_to_right():
    uv = project_points(CAMERA, scene_markers())
    for perm in ([0, 1, 2, 3], [2, 0, 3, 1], [3, 2, 1, 0]):
        ordered = uv[perm][order_rectangle(uv[perm])]
        assert ordered[0, 0] < ordered[1, 0]
        assert np.linalg.norm(ordered[1] - ordered[0]) > 4 * np.linalg.norm(ordered[2] - ordered[1])
        assert diagonals_cross(ordered)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="xyz_mm must have shape"):
        MarkersInView(np.zeros((4, 2)), np.zeros((3, 3)))
    with pytest.raises(TypeError, match="markers must be MarkersInView"):
        plane_status(np.zeros((4, 2)), CAMERA, None, PARAMS)
