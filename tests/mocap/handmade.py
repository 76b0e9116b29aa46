"""Small hand-made IR and depth frames whose answers are known exactly."""

from __future__ import annotations

import numpy as np

SHAPE = (424, 512)
SATURATED = 65535


def disc_coverage(u_px: float, v_px: float, radius_px: float, supersample: int = 16) -> np.ndarray:
    """Fraction of each pixel covered by a disc, shape (H, W), float64.

    Pixel ``[r, c]`` is the square of side 1 centred at ``(c, r)``; the fraction is
    sampled on a ``supersample`` x ``supersample`` grid inside it.
    """
    cover = np.zeros(SHAPE)
    c0, c1 = int(np.floor(u_px - radius_px - 1)), int(np.ceil(u_px + radius_px + 1)) + 1
    r0, r1 = int(np.floor(v_px - radius_px - 1)), int(np.ceil(v_px + radius_px + 1)) + 1
    offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
    rows, cols = np.mgrid[r0:r1, c0:c1]
    su = cols[..., None, None] + offsets[None, None, None, :]
    sv = rows[..., None, None] + offsets[None, None, :, None]
    inside = (su - u_px) ** 2 + (sv - v_px) ** 2 <= radius_px**2
    cover[r0:r1, c0:c1] = inside.mean(axis=(2, 3))
    return cover


def ir_frame(
    discs: list[tuple[float, float, float]], peak: float = SATURATED, background: float = 0.0
) -> np.ndarray:
    """IR frame of area-sampled discs ``(u, v, radius)`` of brightness ``peak``, uint16."""
    cover = np.zeros(SHAPE)
    for u, v, r in discs:
        cover = np.maximum(cover, disc_coverage(u, v, r))
    ir = background + cover * (peak - background)
    return np.clip(np.round(ir), 0, SATURATED).astype(np.uint16)


def depth_frame(surface_mm: float, holes: list[tuple[float, float, float]]) -> np.ndarray:
    """Flat depth ``surface_mm`` with zero-depth holes (discs ``(u, v, radius)``), uint16."""
    depth = np.full(SHAPE, surface_mm, np.uint16)
    for u, v, r in holes:
        depth[disc_coverage(u, v, r + 0.5, supersample=4) > 0] = 0
    return depth
