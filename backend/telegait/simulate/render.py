"""One frame from the solids at a few instants inside its exposure."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from telegait.simulate.config import RealismConfig
from telegait.simulate.raster import Instant, body_zbuffer, sphere_coverage, sphere_zbuffer
from telegait.simulate.scene import Scene
from telegait.simulate.sensor import (
    IR_SATURATED,
    SensorDefects,
    form_depth,
    form_ir,
    surface_ir,
)

N_SUBFRAMES = 5  # instants per exposure with motion blur; the body uses 1st, mid, last


def exposure_offsets_s(exposure_s: float, realism: RealismConfig) -> NDArray[np.float64]:
    """Sample times within an exposure relative to its middle, (J,)."""
    width = exposure_s * realism.motion_blur
    if width <= 0:
        return np.zeros(1)
    return (np.arange(N_SUBFRAMES) / (N_SUBFRAMES - 1) - 0.5) * width


class FrameRenderer:
    """Renders IR and depth of a scene with the sensor effects of a RealismConfig."""

    def __init__(self, scene: Scene, realism: RealismConfig, supersampling: int, seed: int) -> None:
        self.scene = scene
        self.camera = scene.camera
        self.realism = realism
        self.supersampling = supersampling
        self.seed = seed
        rays = scene.unit_rays
        self.ray_z = rays[..., 2]
        bg = scene.background
        self.bg_t = bg.t_mm
        self.bg_cos = bg.cos_incidence
        self.bg_albedo = bg.albedo
        cam = self.camera
        v, u = np.mgrid[0 : cam.height, 0 : cam.width]
        r = np.hypot(u - cam.cx, v - cam.cy)
        self.radial = r / r.max()
        self.defects = SensorDefects((cam.height, cam.width), realism, seed)
        self.bg_ir = surface_ir(
            self.bg_t, self.bg_cos, self.bg_albedo, self.ray_z, realism.illumination_falloff
        )
        self.bias_mm = scene.config.depth_bias_mm * realism.systematic_depth
        self.scale = 1.0 + (scene.config.depth_scale - 1.0) * realism.systematic_depth

    def geometry(self, inst: Instant) -> tuple[NDArray[np.float64], ...]:
        """Ray length, incidence cosine and albedo of the nearest non-marker surface."""
        t_body, cos_body = body_zbuffer(self.camera, self.scene.unit_rays, inst)
        on_body = t_body < self.bg_t
        t = np.where(on_body, t_body, self.bg_t)
        cos = np.where(on_body, cos_body, self.bg_cos)
        albedo = np.where(on_body, self.scene.config.body_albedo, self.bg_albedo)
        return t, cos, albedo

    def zbuffer_mm(self, inst: Instant) -> NDArray[np.float64]:
        """Geometric depth z (mm) at every pixel centre, markers included, (H, W)."""
        t, _, _ = self.geometry(inst)
        t = np.minimum(t, sphere_zbuffer(self.camera, self.scene.unit_rays, inst))
        return t * self.ray_z

    def render(
        self, instants: list[Instant], frame_index: int
    ) -> tuple[NDArray[np.uint16], NDArray[np.uint16]]:
        """IR and depth (uint16, (H, W)) of one frame.

        ``instants`` are the solids at the exposure's sample times (odd count, middle =
        mid-exposure). The noise generator is seeded from (seed, frame_index), so any
        frame renders identically in any order.
        """
        rng = np.random.default_rng([self.seed, frame_index])
        re = self.realism
        mid = len(instants) // 2
        body_idx = sorted({0, mid, len(instants) - 1})
        ir_sum = np.zeros_like(self.bg_t)
        geo: dict[int, tuple[NDArray[np.float64], ...]] = {}
        body_albedo = self.scene.config.body_albedo
        for j in body_idx:
            geo[j] = self.geometry(instants[j])
            t, cos, _ = geo[j]
            on_body = t < self.bg_t
            ir_j = self.bg_ir.copy()
            ir_j[on_body] = surface_ir(
                t[on_body], cos[on_body], body_albedo, self.ray_z[on_body], re.illumination_falloff
            )
            ir_sum += ir_j
        ir_surface = ir_sum / len(body_idx)
        t_mid, cos_mid, _ = geo[mid]
        if instants[mid].sphere_r.shape[0] > 0:
            coverage = sphere_coverage(self.camera, instants, self.supersampling).accumulate(
                self.camera
            )
        else:
            coverage = np.zeros_like(self.bg_t)
        t_depth = np.minimum(
            t_mid, sphere_zbuffer(self.camera, self.scene.unit_rays, instants[mid])
        )
        ir, saturated = form_ir(ir_surface, coverage, re, rng)
        alt = None
        if len(body_idx) > 1:
            alt = np.stack([geo[body_idx[0]][0], geo[body_idx[-1]][0]]) * self.ray_z
        depth = form_depth(
            t_depth * self.ray_z,
            alt,
            ir_surface,
            saturated,
            self.radial,
            cos_mid,
            re,
            self.bias_mm,
            self.scale,
            rng,
        )
        d = self.defects
        ir[d.dead] = 0.0
        ir[d.hot] = IR_SATURATED
        depth[d.dead | d.hot] = 0.0
        ir_u16 = np.clip(np.rint(ir), 0, IR_SATURATED).astype(np.uint16)
        depth_u16 = np.clip(np.rint(depth), 0, 65535).astype(np.uint16)
        return ir_u16, depth_u16
