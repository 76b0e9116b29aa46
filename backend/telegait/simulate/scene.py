"""The room: camera pose, floor, back wall and their static images.

World frame: origin on the floor at the walking line's centre, X along the line toward
the image's right, Y up, Z toward the camera (right-handed). Camera space is that of
``telegait.mocap.camera`` (x right, y down, z forward, mm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from telegait.mocap.camera import CameraModel, pixel_rays
from telegait.simulate.config import SceneConfig

UP = np.array([0.0, 1.0, 0.0])


def _rotation(axis: NDArray[np.float64], angle_rad: float) -> NDArray[np.float64]:
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle_rad) * k + (1 - math.cos(angle_rad)) * (k @ k)


@dataclass(frozen=True)
class Scene:
    """Camera pose and planes of one room, built from a :class:`SceneConfig`."""

    config: SceneConfig

    @cached_property
    def camera(self) -> CameraModel:
        return self.config.camera.to_model()

    @cached_property
    def camera_centre_w(self) -> NDArray[np.float64]:
        """Camera centre in world coordinates, mm, shape (3,)."""
        return np.array([0.0, self.config.camera_height_mm, self.config.line_distance_mm])

    @cached_property
    def rotation_wc(self) -> NDArray[np.float64]:
        """Columns are the camera's x, y, z axes in world coordinates, shape (3, 3)."""
        c = self.config
        axes = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]).T
        tilt = _rotation(np.array([1.0, 0.0, 0.0]), -math.radians(c.camera_tilt_deg))
        pan = _rotation(UP, math.radians(c.camera_pan_deg))
        r = pan @ tilt @ axes
        roll = _rotation(r[:, 2], math.radians(c.camera_roll_deg))
        return roll @ r

    def to_camera(self, points_w: NDArray[np.float64]) -> NDArray[np.float64]:
        """World points (..., 3) to camera space (..., 3), mm."""
        return (np.asarray(points_w) - self.camera_centre_w) @ self.rotation_wc

    def to_world(self, points_c: NDArray[np.float64]) -> NDArray[np.float64]:
        """Camera-space points (..., 3) to world coordinates (..., 3), mm."""
        return np.asarray(points_c) @ self.rotation_wc.T + self.camera_centre_w

    def vector_to_camera(self, vectors_w: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(vectors_w) @ self.rotation_wc

    @cached_property
    def floor_normal(self) -> NDArray[np.float64]:
        """Unit floor normal (up) in camera space, shape (3,)."""
        return self.vector_to_camera(UP)

    @cached_property
    def floor_offset_mm(self) -> float:
        """Floor points p (camera space) satisfy ``floor_normal @ p + floor_offset_mm == 0``."""
        return float(self.config.camera_height_mm)

    @cached_property
    def unit_rays(self) -> NDArray[np.float64]:
        """Unit direction of every pixel's ray in camera space, shape (H, W, 3)."""
        return unit_rays_of(self.camera)

    @cached_property
    def background(self) -> Background:
        return _render_background(self)


def unit_rays_of(camera: CameraModel) -> NDArray[np.float64]:
    """Unit camera-space directions through every distorted pixel centre, (H, W, 3)."""
    xy = pixel_rays(camera)
    d = np.concatenate([xy, np.ones((*xy.shape[:2], 1))], axis=-1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@dataclass(frozen=True)
class Background:
    """The empty room as the camera sees it.

    Attributes
    ----------
    t_mm : ndarray of shape (H, W)
        Ray length to the floor or the wall.
    cos_incidence : ndarray of shape (H, W)
        |cos| of the angle between the ray and the surface normal.
    albedo : ndarray of shape (H, W)
    """

    t_mm: NDArray[np.float64]
    cos_incidence: NDArray[np.float64]
    albedo: NDArray[np.float64]


def _plane_hits(
    rays: NDArray[np.float64], normal_c: NDArray[np.float64], offset_mm: float
) -> NDArray[np.float64]:
    denom = rays @ normal_c
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -offset_mm / denom
    return np.where(t > 0, t, np.inf)


def _render_background(scene: Scene) -> Background:
    rays = scene.unit_rays
    n_floor = scene.floor_normal
    t_floor = _plane_hits(rays, n_floor, scene.floor_offset_mm)
    wall_w = np.array([0.0, 0.0, 1.0])
    n_wall = scene.vector_to_camera(wall_w)
    wall_offset = float(wall_w @ scene.camera_centre_w + scene.config.wall_behind_line_mm)
    t_wall = _plane_hits(rays, n_wall, wall_offset)
    on_floor = t_floor < t_wall
    t = np.where(on_floor, t_floor, t_wall)
    cos_inc = np.abs(np.where(on_floor, rays @ n_floor, rays @ n_wall))
    albedo = np.where(on_floor, scene.config.floor_albedo, scene.config.wall_albedo)
    return Background(t_mm=t, cos_incidence=cos_inc, albedo=albedo)
