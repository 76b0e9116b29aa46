"""How the Kinect v2 turns the scene into IR and depth values, with each effect's knob.

Sources (``shared/docs/kinect-v2-facts.md``): saturated pixels read IR 65535 and depth 0
(section 4, libfreenect2 cpu_depth_packet_processor.cpp); depth clipped to [500, 4500] mm
(section 2); the edge-aware filter leaves a ring of about 1 px of zeros at depth jumps
> 50 mm, and some flying (mixed) pixels survive (section 5); the IR image is the active
amplitude, ~ albedo cos(incidence) / r^2 with falloff toward the corners, O(1e3) for a
body at 2-3 m (section 3); depth noise after Fankhauser et al. 2015, larger toward the
corners, at grazing incidence and where the amplitude is low (section 5).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from telegait.simulate.config import RealismConfig

IR_SATURATED = 65535
IR_SCALE = 22500.0  # counts of a frontal albedo-1 surface at 1 m on the optical axis
MARKER_GAIN = 4.0  # retro-reflector return in units of full scale: 1/4 coverage saturates
MIN_DEPTH_MM = 500.0
MAX_DEPTH_MM = 4500.0
EDGE_JUMP_MM = 50.0
LOW_AMPLITUDE = 12.0  # IR counts below which the phase is unreliable (depth 0)
DEAD_FRACTION = 1e-4
HOT_FRACTION = 5e-5
BLOOM_SIGMA_PX = 1.2


def surface_ir(
    t_mm: NDArray[np.float64],
    cos_incidence: NDArray[np.float64],
    albedo: NDArray[np.float64] | float,
    ray_z: NDArray[np.float64],
    falloff: float,
) -> NDArray[np.float64]:
    """Active-brightness amplitude of diffuse surfaces, (H, W) float counts.

    ``ray_z`` is the optical-axis component of each unit ray (the cosine of the angle off
    axis); the emitter's falloff toward the corners is ``ray_z ** (3 * falloff)``.
    """
    r_m = t_mm / 1000.0
    with np.errstate(divide="ignore", invalid="ignore"):
        ir = IR_SCALE * albedo * cos_incidence / (r_m * r_m)
    ir = np.where(np.isfinite(ir), ir, 0.0)
    return ir * ray_z ** (3.0 * falloff)


def depth_sigma_mm(
    z_mm: NDArray[np.float64],
    radial: NDArray[np.float64],
    cos_incidence: NDArray[np.float64],
    ir: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Per-pixel depth noise (1 sigma, mm) before the realism scale.

    Axial model of Fankhauser et al. (2015), 1.5 - 0.5 z + 0.3 z^2 mm (z in m) plus their
    incidence term; x2 from 0.7 to 1.0 of the image's corner radius (Corti et al. 2016:
    uncertainty grows with radial position); x sqrt(200 / IR) where the amplitude is
    below 200 counts.
    """
    z = z_mm / 1000.0
    base = 1.5 - 0.5 * z + 0.3 * z * z
    theta = np.arccos(np.clip(cos_incidence, 0.05, 1.0))
    incid = 0.1 * z**1.5 * theta**2 / (np.pi / 2 - theta) ** 2
    corner = 1.0 + np.clip((radial - 0.7) / 0.3, 0.0, 1.0)
    amp = np.sqrt(np.maximum(1.0, 200.0 / np.maximum(ir, 1.0)))
    return (base + incid) * corner * amp


class SensorDefects:
    """Fixed dead (IR 0, depth 0) and hot (IR 65535, depth 0) pixels of one sensor."""

    def __init__(self, shape: tuple[int, int], realism: RealismConfig, seed: int) -> None:
        rng = np.random.default_rng([seed, 7919])
        n = shape[0] * shape[1]
        n_dead = round(DEAD_FRACTION * n * realism.dead_pixels)
        n_hot = round(HOT_FRACTION * n * realism.hot_pixels)
        picks = rng.choice(n, size=n_dead + n_hot, replace=False)
        self.dead = np.zeros(n, dtype=bool)
        self.hot = np.zeros(n, dtype=bool)
        self.dead[picks[:n_dead]] = True
        self.hot[picks[n_dead:]] = True
        self.dead = self.dead.reshape(shape)
        self.hot = self.hot.reshape(shape)


def form_ir(
    surface: NDArray[np.float64],
    coverage: NDArray[np.float64],
    realism: RealismConfig,
    rng: np.random.Generator,
) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """IR amplitude (float32, not yet clipped) and the saturation mask, both (H, W).

    Markers return ``MARKER_GAIN`` x full scale where they cover a pixel fully, blended
    with the surface behind by coverage (soft edges); bloom spreads a fraction of the
    marker light over the neighbours (optics); with ``dark_core`` fully covered pixels
    collapse toward 0 (both taps over-saturated, iai_kinect2#398).
    """
    ir = surface.astype(np.float32)
    rows, cols = np.nonzero(coverage)
    if rows.shape[0]:
        cov = coverage[rows, cols]
        marker = MARKER_GAIN * IR_SATURATED * cov
        if realism.dark_core > 0:
            core = np.clip((cov - 0.85) / 0.15, 0.0, 1.0) * min(realism.dark_core, 1.0)
            marker = marker * (1 - core)
        ir[rows, cols] = ir[rows, cols] * (1 - np.clip(cov, 0.0, 1.0)) + marker
        if realism.marker_bloom > 0:
            _add_bloom(ir, coverage, rows, cols, 0.08 * realism.marker_bloom)
    saturated = ir >= IR_SATURATED
    if realism.ir_noise > 0:
        sigma = np.float32(realism.ir_noise) * (np.sqrt(np.maximum(ir, 0.0)) + np.float32(3.0))
        ir += sigma * rng.standard_normal(ir.shape, dtype=np.float32)
    return np.maximum(ir, 0.0), saturated


def _add_bloom(
    ir: NDArray[np.float32],
    coverage: NDArray[np.float64],
    rows: NDArray[np.int64],
    cols: NDArray[np.int64],
    gain: float,
) -> None:
    """Add ``gain`` x the Gaussian-spread marker light to ``ir`` in place, computed in the
    window around the covered pixels (identical to filtering the whole image: the
    window has the kernel's radius of zeros inside the image, the mirrored border at it).
    """
    radius = int(4.0 * BLOOM_SIGMA_PX + 0.5)
    h, w = ir.shape
    r0, r1 = max(int(rows.min()) - radius, 0), min(int(rows.max()) + radius + 1, h)
    c0, c1 = max(int(cols.min()) - radius, 0), min(int(cols.max()) + radius + 1, w)
    light = (MARKER_GAIN * IR_SATURATED * coverage[r0:r1, c0:c1]).astype(np.float32)
    ir[r0:r1, c0:c1] += gain * _gaussian_blur(light, BLOOM_SIGMA_PX)


def _gaussian_blur(img: NDArray[np.float32], sigma_px: float) -> NDArray[np.float32]:
    """Gaussian filter truncated at 4 sigma, mirrored border (as scipy.ndimage's)."""
    radius = int(4.0 * sigma_px + 0.5)
    k = 2 * radius + 1
    return cv2.GaussianBlur(img, (k, k), sigma_px, borderType=cv2.BORDER_REFLECT)


@dataclass(frozen=True)
class DepthJumps:
    """Pixels beside a depth jump > ``EDGE_JUMP_MM`` (targets of the edge-aware filter).

    Attributes
    ----------
    edge : ndarray of shape (h, w), bool
        A 4-neighbour differs by more than the jump threshold (and the pixel is valid).
    behind : ndarray of shape (h, w), bool
        Edge pixels on the far side (a nearer neighbour exists).
    other_mm : ndarray of shape (h, w)
        Depth across the jump: the nearest such neighbour if nearer, else the farthest.
    """

    edge: NDArray[np.bool_]
    behind: NDArray[np.bool_]
    other_mm: NDArray[np.float64]


def depth_jumps(z_padded_mm: NDArray[np.float64], invalid: NDArray[np.bool_]) -> DepthJumps:
    """Depth jumps of the inner (h, w) pixels of a 1-px padded z image (h + 2, w + 2),
    invalid pixels = 0."""
    z = z_padded_mm[1:-1, 1:-1]
    far = np.zeros_like(z)
    near = np.full_like(z, np.inf)
    for nb in (
        z_padded_mm[:-2, 1:-1],
        z_padded_mm[2:, 1:-1],
        z_padded_mm[1:-1, :-2],
        z_padded_mm[1:-1, 2:],
    ):
        jump = np.abs(nb - z) > EDGE_JUMP_MM
        np.maximum(far, np.where(jump, nb, 0.0), out=far)
        np.minimum(near, np.where(jump, nb, np.inf), out=near)
    edge = (far > 0) & ~invalid
    closer = near < z
    return DepthJumps(edge=edge, behind=edge & closer, other_mm=np.where(closer, near, far))


class DepthSensor:
    """Turns the geometric z-buffer into Kinect v2 depth (mm, float, 0 = no reading).

    The static room is processed once (its depth jumps and noise sigma); each frame
    recomputes only the pixel box that the moving solids can touch, and draws random
    numbers only for the pixels an effect can change.

    Parameters
    ----------
    bg_z_mm, bg_cos_incidence, bg_ir : ndarray of shape (H, W)
        Geometric depth (``inf`` = nothing), incidence cosine and IR of the empty room.
    radial : ndarray of shape (H, W)
        Distance from the principal point over its maximum (0..1).
    realism : RealismConfig
    bias_mm, scale : float
        Systematic depth error ``scale * z + bias_mm``.
    """

    def __init__(
        self,
        bg_z_mm: NDArray[np.float64],
        bg_cos_incidence: NDArray[np.float64],
        bg_ir: NDArray[np.float64],
        radial: NDArray[np.float64],
        realism: RealismConfig,
        bias_mm: float,
        scale: float,
    ) -> None:
        self.realism = realism
        self.radial = radial
        self.bias_mm = bias_mm
        self.scale = scale
        invalid = ~np.isfinite(bg_z_mm)
        z = np.where(invalid, 0.0, bg_z_mm)
        self.bg_jumps = depth_jumps(np.pad(z, 1, mode="edge"), invalid)
        self._bg_edge_idx = np.flatnonzero(self.bg_jumps.edge)
        self._bg_edge_rc = np.unravel_index(self._bg_edge_idx, z.shape)
        z_sys = np.where(z > 0, scale * z + bias_mm, 0.0)
        self.bg_sigma_mm = (
            realism.depth_noise * depth_sigma_mm(z_sys, radial, bg_cos_incidence, bg_ir)
        ).astype(np.float32)

    def form(
        self,
        z_mm: NDArray[np.float64],
        box: tuple[int, int, int, int] | None,
        motion_alt_z_mm: NDArray[np.float64] | None,
        ir_surface: NDArray[np.float64],
        cos_incidence: NDArray[np.float64],
        saturated: NDArray[np.bool_],
        rng: np.random.Generator,
    ) -> NDArray[np.float64]:
        """Depth (H, W) in mm, float, 0 = no reading.

        Parameters
        ----------
        z_mm, ir_surface, cos_incidence : ndarray of shape (H, W)
            Geometric depth (``inf`` = nothing), surface IR and incidence cosine; equal to
            the empty room's outside ``box``.
        box : (r0, r1, c0, c1) or None
            Pixel window holding everything that moves, with a margin of at least one
            pixel of empty room (None: the room is empty).
        motion_alt_z_mm : ndarray of shape (2, r1 - r0, c1 - c0) or None
            The z-buffer in ``box`` at the exposure's start and end, or None without
            motion blur: pixels whose surface changes within the exposure get inconsistent
            phases and read 0 or a mixed depth.
        saturated : ndarray of shape (H, W), bool
        rng : numpy.random.Generator
        """
        re = self.realism
        invalid = ~np.isfinite(z_mm)
        z = np.where(invalid, 0.0, z_mm)
        changed = np.zeros(0, dtype=np.int64)
        if re.edge_artifacts > 0:
            z, changed = self._edge_artifacts(z, invalid, box, rng)
        if box is not None and motion_alt_z_mm is not None and re.motion_blur > 0:
            r0, r1, c0, c1 = box
            alt = np.where(np.isfinite(motion_alt_z_mm), motion_alt_z_mm, 0.0)
            z_box = z_mm[r0:r1, c0:c1]
            moving = np.any(np.abs(alt - z_box[None]) > EDGE_JUMP_MM, axis=0)
            rows, cols = np.nonzero(moving & ~invalid[r0:r1, c0:c1])
            u = rng.random(rows.shape[0])
            frac = rng.random(rows.shape[0])
            drop = u < min(0.5 * re.motion_blur, 1.0)
            mixed = frac * alt[0, rows, cols] + (1 - frac) * alt[1, rows, cols]
            z[rows + r0, cols + c0] = np.where(drop, 0.0, mixed)
        valid = z > 0
        z = np.where(valid, self.scale * z + self.bias_mm, 0.0)
        if re.depth_noise > 0:
            sigma = self.bg_sigma_mm.copy()
            if box is not None:
                r0, r1, c0, c1 = box
                win = (slice(r0, r1), slice(c0, c1))
                sigma[win] = re.depth_noise * depth_sigma_mm(
                    z[win], self.radial[win], cos_incidence[win], ir_surface[win]
                )
            if changed.shape[0]:
                sigma.ravel()[changed] = re.depth_noise * depth_sigma_mm(
                    z.ravel()[changed],
                    self.radial.ravel()[changed],
                    cos_incidence.ravel()[changed],
                    ir_surface.ravel()[changed],
                )
            noise = rng.standard_normal(z.shape, dtype=np.float32)
            z = np.where(valid, z + sigma * noise, 0.0)
        if re.low_amplitude_invalid > 0:
            z[ir_surface < LOW_AMPLITUDE * re.low_amplitude_invalid] = 0.0
        grow = round(re.hole_growth)
        holes = saturated
        if grow > 0 and saturated.any():
            cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
            holes = cv2.dilate(saturated.astype(np.uint8), cross, iterations=grow) > 0
        z[holes] = 0.0
        z[(z < MIN_DEPTH_MM) | (z > MAX_DEPTH_MM)] = 0.0
        return z

    def _edge_artifacts(
        self,
        z: NDArray[np.float64],
        invalid: NDArray[np.bool_],
        box: tuple[int, int, int, int] | None,
        rng: np.random.Generator,
    ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Zero ring (edge-aware filter) and flying pixels at depth jumps > 50 mm.

        Returns the new z and the flat indices of the flying (mixed) pixels.
        """
        bg = self.bg_jumps
        idx = self._bg_edge_idx
        behind, other = bg.behind.ravel()[idx], bg.other_mm.ravel()[idx]
        if box is not None:
            r0, r1, c0, c1 = box
            h, w = z.shape
            outside = (
                (self._bg_edge_rc[0] < r0)
                | (self._bg_edge_rc[0] >= r1)
                | (self._bg_edge_rc[1] < c0)
                | (self._bg_edge_rc[1] >= c1)
            )
            around = z[max(r0 - 1, 0) : r1 + 1, max(c0 - 1, 0) : c1 + 1]
            pad = ((int(r0 == 0), int(r1 == h)), (int(c0 == 0), int(c1 == w)))
            jumps = depth_jumps(np.pad(around, pad, mode="edge"), invalid[r0:r1, c0:c1])
            rr, cc = np.nonzero(jumps.edge)
            idx = np.concatenate([idx[outside], (rr + r0) * w + cc + c0])
            behind = np.concatenate([behind[outside], jumps.behind[rr, cc]])
            other = np.concatenate([other[outside], jumps.other_mm[rr, cc]])
        strength = self.realism.edge_artifacts
        u = rng.random(idx.shape[0])
        frac = rng.random(idx.shape[0])
        zero = behind & (u < min(0.85 * strength, 1.0))
        flying = ~zero & (u > 1 - min(0.15 * strength, 1.0))
        out = z.copy().ravel()
        fly = idx[flying]
        f = frac[flying]
        out[fly] = f * out[fly] + (1 - f) * other[flying]
        out[idx[zero]] = 0.0
        return out.reshape(z.shape), fly
