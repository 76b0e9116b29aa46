"""One frame from the solids at a few instants inside its exposure."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from telegait.simulate.config import RealismConfig
from telegait.simulate.raster import (
    Box,
    Instant,
    body_zbuffer,
    capsule_boxes,
    sphere_coverage,
    sphere_zbuffer,
)
from telegait.simulate.scene import Scene
from telegait.simulate.sensor import (
    IR_SATURATED,
    DepthSensor,
    SensorDefects,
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


BOX_MARGIN_PX = 2  # empty-room pixels around the moving solids' box (edge tests need 1)


class FrameRenderer:
    """Renders IR and depth of a scene with the sensor effects of a RealismConfig.

    The empty room's images are computed once; per frame, ray casting and the
    geometry-dependent sensor stages run only inside the pixel box of the moving solids.
    """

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
        # The sensor's defects belong to the camera, not to one recording.
        self.defects = SensorDefects((cam.height, cam.width), realism, scene.config.sensor_seed)
        self.bg_ir = surface_ir(
            self.bg_t, self.bg_cos, self.bg_albedo, self.ray_z, realism.illumination_falloff
        )
        self.bg_z = self.bg_t * self.ray_z
        self.bias_mm = scene.config.depth_bias_mm * realism.systematic_depth
        self.scale = 1.0 + (scene.config.depth_scale - 1.0) * realism.systematic_depth
        self.depth_sensor = DepthSensor(
            self.bg_z, self.bg_cos, self.bg_ir, self.radial, realism, self.bias_mm, self.scale
        )

    def geometry(self, inst: Instant, box: Box | None = None) -> tuple[NDArray[np.float64], ...]:
        """Ray length, incidence cosine and albedo of the nearest non-marker surface, in
        the whole image or in a pixel box (r0, r1, c0, c1)."""
        win = _window(box)
        t_body, cos_body = body_zbuffer(self.camera, self.scene.unit_rays, inst, box)
        on_body = t_body < self.bg_t[win]
        t = np.where(on_body, t_body, self.bg_t[win])
        cos = np.where(on_body, cos_body, self.bg_cos[win])
        albedo = np.where(on_body, self.scene.config.body_albedo, self.bg_albedo[win])
        return t, cos, albedo

    def zbuffer_mm(self, inst: Instant) -> NDArray[np.float64]:
        """Geometric depth z (mm) at every pixel centre, markers included, (H, W)."""
        t, _, _ = self.geometry(inst)
        t = np.minimum(t, sphere_zbuffer(self.camera, self.scene.unit_rays, inst))
        return t * self.ray_z

    def solids_box(self, instants: list[Instant]) -> Box | None:
        """Pixel box holding every capsule and sphere of the instants plus a margin of
        ``BOX_MARGIN_PX``, or None when there are none."""
        cam = self.camera
        parts = [
            capsule_boxes(cam, i.capsule_a, i.capsule_b, i.capsule_r)
            for i in instants
            if i.capsule_r.shape[0]
        ]
        if instants[0].sphere_r.shape[0]:
            c = np.concatenate([i.sphere_c for i in instants])
            r = np.concatenate([i.sphere_r for i in instants])
            parts.append(capsule_boxes(cam, c, c, r))
        if not parts:
            return None
        boxes = np.concatenate(parts)
        boxes = boxes[(boxes[:, 0] < boxes[:, 1]) & (boxes[:, 2] < boxes[:, 3])]
        if boxes.shape[0] == 0:
            return None
        m = BOX_MARGIN_PX
        return (
            max(int(boxes[:, 0].min()) - m, 0),
            min(int(boxes[:, 1].max()) + m, cam.height),
            max(int(boxes[:, 2].min()) - m, 0),
            min(int(boxes[:, 3].max()) + m, cam.width),
        )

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
        box = self.solids_box(instants)
        ir_surface = self.bg_ir.copy()
        z_mm = self.bg_z.copy()
        cos_mid = self.bg_cos
        alt = None
        if box is not None:
            win = _window(box)
            ray_z = self.ray_z[win]
            ir_sum = np.zeros_like(ray_z)
            t_body: dict[int, NDArray[np.float64]] = {}
            for j in body_idx:
                t, cos, albedo = self.geometry(instants[j], box)
                t_body[j] = t
                ir_sum += surface_ir(t, cos, albedo, ray_z, re.illumination_falloff)
                if j == mid:
                    cos_mid = self.bg_cos.copy()
                    cos_mid[win] = cos
            ir_surface[win] = ir_sum / len(body_idx)
            t_depth = np.minimum(
                t_body[mid], sphere_zbuffer(self.camera, self.scene.unit_rays, instants[mid])[win]
            )
            z_mm[win] = t_depth * ray_z
            if len(body_idx) > 1:
                alt = np.stack([t_body[body_idx[0]], t_body[body_idx[-1]]]) * ray_z
        if instants[mid].sphere_r.shape[0] > 0:
            coverage = sphere_coverage(self.camera, instants, self.supersampling).accumulate(
                self.camera
            )
        else:
            coverage = np.zeros_like(self.bg_t)
        ir, saturated = form_ir(ir_surface, coverage, re, rng)
        depth = self.depth_sensor.form(z_mm, box, alt, ir_surface, cos_mid, saturated, rng)
        d = self.defects
        ir[d.dead] = 0.0
        ir[d.hot] = IR_SATURATED
        depth[d.dead | d.hot] = 0.0
        ir_u16 = np.clip(np.rint(ir), 0, IR_SATURATED).astype(np.uint16)
        depth_u16 = np.clip(np.rint(depth), 0, 65535).astype(np.uint16)
        return ir_u16, depth_u16


def _window(box: Box | None) -> tuple[slice, slice]:
    if box is None:
        return slice(None), slice(None)
    r0, r1, c0, c1 = box
    return slice(r0, r1), slice(c0, c1)
