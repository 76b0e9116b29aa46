"""The camera model against OpenCV's implementation of the same Brown-Conrady lens."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from telegait.mocap.camera import (
    CameraModel,
    CameraParameterError,
    back_project,
    mirrored,
    pixel_rays,
    project_points,
    undistort_pixels,
)

CAM = CameraModel.kinect_v2_default()
# A checkerboard calibration with tangential terms (iai_kinect2 device 196605135147).
CAM_TANGENTIAL = CameraModel(
    fx=366.948, fy=364.791, cx=242.986, cy=207.699,
    k1=0.096558, k2=-0.282982, k3=0.105239, p1=1.59e-4, p2=-5.08e-4,
)  # fmt: skip


def points_in_view(rng: np.random.Generator, camera: CameraModel, n: int) -> np.ndarray:
    uv = np.c_[rng.uniform(0, camera.width - 1, n), rng.uniform(0, camera.height - 1, n)]
    z = rng.uniform(500, 4500, n)
    return back_project(camera, uv, z)


@pytest.mark.parametrize("camera", [CAM, CAM_TANGENTIAL])
def test_projection_equals_opencv(camera: CameraModel) -> None:
    points = points_in_view(np.random.default_rng(0), camera, 500)
    ours = project_points(camera, points)
    theirs, _ = cv2.projectPoints(
        points.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), camera.matrix, camera.distortion
    )
    np.testing.assert_allclose(ours, theirs.reshape(-1, 2), atol=1e-9)


@pytest.mark.parametrize("camera", [CAM, CAM_TANGENTIAL])
def test_undistortion_inverts_opencv_distortion_everywhere_in_the_image(
    camera: CameraModel,
) -> None:
    v, u = np.mgrid[0 : camera.height : 7, 0 : camera.width : 7].astype(float)
    uv = np.stack([u.ravel(), v.ravel()], axis=-1)
    xy = undistort_pixels(camera, uv)
    redistorted, _ = cv2.projectPoints(
        np.c_[xy, np.ones(len(xy))].reshape(-1, 1, 3),
        np.zeros(3), np.zeros(3), camera.matrix, camera.distortion,
    )  # fmt: skip
    np.testing.assert_allclose(redistorted.reshape(-1, 2), uv, atol=1e-8)


@settings(max_examples=200, deadline=None)
@given(
    u=st.floats(0, 511),
    v=st.floats(0, 423),
    z_mm=st.floats(500, 8000),
)
def test_back_projection_then_projection_returns_the_pixel(u: float, v: float, z_mm: float) -> None:
    point = back_project(CAM_TANGENTIAL, [u, v], z_mm)
    assert point[2] == pytest.approx(z_mm)
    np.testing.assert_allclose(project_points(CAM_TANGENTIAL, point), [u, v], atol=1e-7)


def test_zero_depth_is_no_reading() -> None:
    points = back_project(CAM, [[10.0, 20.0], [100.0, 200.0]], [0.0, 1500.0])
    assert np.isnan(points[0]).all()
    assert np.isfinite(points[1]).all()


def test_pixel_rays_are_the_undistorted_pixel_centres() -> None:
    rays = pixel_rays(CAM)
    assert rays.shape == (CAM.height, CAM.width, 2)
    assert not rays.flags.writeable
    np.testing.assert_allclose(rays[37, 401], undistort_pixels(CAM, [401.0, 37.0]))


def test_mirroring_maps_a_point_to_the_flipped_column() -> None:
    points = points_in_view(np.random.default_rng(1), CAM_TANGENTIAL, 50)
    uv = project_points(CAM_TANGENTIAL, points)
    flipped_points = points * np.array([-1.0, 1.0, 1.0])
    uv_mirror = project_points(mirrored(CAM_TANGENTIAL), flipped_points)
    np.testing.assert_allclose(uv_mirror[:, 0], CAM.width - 1 - uv[:, 0], atol=1e-9)
    np.testing.assert_allclose(uv_mirror[:, 1], uv[:, 1], atol=1e-9)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"fx": 0.0}, "focal lengths must be positive"),
        ({"fy": -365.0}, "focal lengths must be positive"),
        ({"cx": 512.0}, "outside"),
        ({"cy": -1.0}, "outside"),
        ({"fx": float("nan")}, "finite"),
        ({"k1": -3.0}, "fold"),
        ({"width": 0}, "positive integer"),
    ],
)
def test_impossible_intrinsics_are_refused(changes: dict, message: str) -> None:
    values = CAM.to_dict() | changes
    with pytest.raises(CameraParameterError, match=message):
        CameraModel(**values)


def test_from_dict_names_unknown_and_missing_keys() -> None:
    with pytest.raises(CameraParameterError, match="unknown camera parameters: \\['focal'\\]"):
        CameraModel.from_dict(CAM.to_dict() | {"focal": 1.0})
    with pytest.raises(CameraParameterError, match="missing camera intrinsics: \\['cy'\\]"):
        CameraModel.from_dict({"fx": 1.0, "fy": 1.0, "cx": 1.0})


def test_points_behind_the_camera_are_refused() -> None:
    with pytest.raises(ValueError, match="z > 0"):
        project_points(CAM, [0.0, 0.0, -10.0])
