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

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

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
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """IR amplitude (float, not yet clipped) and the saturation mask.

    Markers return ``MARKER_GAIN`` x full scale where they cover a pixel fully, blended
    with the surface behind by coverage (soft edges); bloom spreads a fraction of the
    marker light over the neighbours (optics); with ``dark_core`` fully covered pixels
    collapse toward 0 (both taps over-saturated, iai_kinect2#398).
    """
    marker = MARKER_GAIN * IR_SATURATED * coverage
    if realism.dark_core > 0:
        core = np.clip((coverage - 0.85) / 0.15, 0.0, 1.0) * min(realism.dark_core, 1.0)
        marker = marker * (1 - core)
    ir = surface * (1 - np.clip(coverage, 0.0, 1.0)) + marker
    if realism.marker_bloom > 0 and coverage.any():
        glow = ndimage.gaussian_filter(MARKER_GAIN * IR_SATURATED * coverage, sigma=1.2)
        ir = ir + 0.08 * realism.marker_bloom * glow
    saturated = ir >= IR_SATURATED
    if realism.ir_noise > 0:
        sigma = realism.ir_noise * (np.sqrt(np.maximum(ir, 0.0)) + 3.0)
        ir = ir + sigma * rng.standard_normal(ir.shape)
    return np.maximum(ir, 0.0), saturated


def form_depth(
    z_mm: NDArray[np.float64],
    motion_alt_z_mm: NDArray[np.float64] | None,
    ir_surface: NDArray[np.float64],
    saturated: NDArray[np.bool_],
    radial: NDArray[np.float64],
    cos_incidence: NDArray[np.float64],
    realism: RealismConfig,
    bias_mm: float,
    scale: float,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """Depth in mm (float, 0 = no reading) from the geometric z-buffer.

    ``motion_alt_z_mm``: the z-buffer at the exposure's start and end stacked (2, H, W),
    or None without motion blur; pixels whose surface changes within the exposure get
    inconsistent phases and read 0 or a mixed depth.
    """
    z = z_mm.copy()
    invalid = ~np.isfinite(z)
    z[invalid] = 0.0
    if realism.edge_artifacts > 0:
        z = _edge_artifacts(z, invalid, realism.edge_artifacts, rng)
    if motion_alt_z_mm is not None and realism.motion_blur > 0:
        alt = np.where(np.isfinite(motion_alt_z_mm), motion_alt_z_mm, 0.0)
        moving = np.any(np.abs(alt - z_mm[None]) > EDGE_JUMP_MM, axis=0) & ~invalid
        u = rng.random(z.shape)
        drop = moving & (u < min(0.5 * realism.motion_blur, 1.0))
        mix = moving & ~drop
        frac = rng.random(z.shape)
        z = np.where(mix, frac * alt[0] + (1 - frac) * alt[1], z)
        z[drop] = 0.0
    valid = z > 0
    z = np.where(valid, scale * z + bias_mm, 0.0)
    if realism.depth_noise > 0:
        sigma = realism.depth_noise * depth_sigma_mm(z, radial, cos_incidence, ir_surface)
        z = np.where(valid, z + sigma * rng.standard_normal(z.shape), 0.0)
    if realism.low_amplitude_invalid > 0:
        z[ir_surface < LOW_AMPLITUDE * realism.low_amplitude_invalid] = 0.0
    holes = saturated
    grow = round(realism.hole_growth)
    if grow > 0 and holes.any():
        holes = ndimage.binary_dilation(holes, iterations=grow)
    z[holes] = 0.0
    z[(z < MIN_DEPTH_MM) | (z > MAX_DEPTH_MM)] = 0.0
    return z


def _edge_artifacts(
    z: NDArray[np.float64], invalid: NDArray[np.bool_], strength: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """Zero ring (edge-aware filter) and flying pixels at depth jumps > 50 mm."""
    pad = np.pad(z, 1, mode="edge")
    neighbours = np.stack(
        [pad[:-2, 1:-1], pad[2:, 1:-1], pad[1:-1, :-2], pad[1:-1, 2:]]
    )  # up, down, left, right
    jump = np.abs(neighbours - z[None])
    far = np.max(np.where(jump > EDGE_JUMP_MM, neighbours, 0.0), axis=0)
    edge = (far > 0) & ~invalid
    # The far side of a jump: the pixel behind a nearer neighbour.
    near = np.min(np.where(jump > EDGE_JUMP_MM, neighbours, np.inf), axis=0)
    behind = edge & (near < z)
    u = rng.random(z.shape)
    out = z.copy()
    zero = behind & (u < min(0.85 * strength, 1.0))
    flying = edge & ~zero & (u > 1 - min(0.15 * strength, 1.0))
    frac = rng.random(z.shape)
    other = np.where(near < z, near, far)
    out = np.where(flying, frac * z + (1 - frac) * other, out)
    out[zero] = 0.0
    return out
