"""Ray-cast geometry of one instant: body z-buffer and supersampled sphere coverage.

Rays go through the *distorted* pixel positions (undistorted with the camera model), so
the rendered image carries the lens distortion exactly as the sensor's does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from telegait.mocap.camera import CameraModel, pixel_rays, project_points
from telegait.simulate.raycast import (
    capsule_normals,
    ray_capsules,
    ray_capsules_paired,
    ray_spheres_paired,
)


@dataclass(frozen=True)
class Instant:
    """Solids at one instant, camera space, mm.

    capsule_a, capsule_b : (K, 3); capsule_r : (K,); sphere_c : (S, 3); sphere_r : (S,)
    """

    capsule_a: NDArray[np.float64]
    capsule_b: NDArray[np.float64]
    capsule_r: NDArray[np.float64]
    sphere_c: NDArray[np.float64]
    sphere_r: NDArray[np.float64]


def _capsule_bbox(
    camera: CameraModel, a: NDArray[np.float64], b: NDArray[np.float64], r: float
) -> tuple[int, int, int, int] | None:
    """Conservative pixel box (r0, r1, c0, c1), end exclusive, or None if off-image."""
    pts = a[None, :] + np.linspace(0.0, 1.0, 5)[:, None] * (b - a)[None, :]
    if np.any(pts[:, 2] <= r + 1.0):
        return 0, camera.height, 0, camera.width
    uv = project_points(camera, pts)
    r_px = 1.25 * camera.fx * r / pts[:, 2] + 2.0
    c0 = int(np.floor(np.min(uv[:, 0] - r_px)))
    c1 = int(np.ceil(np.max(uv[:, 0] + r_px))) + 1
    r0 = int(np.floor(np.min(uv[:, 1] - r_px)))
    r1 = int(np.ceil(np.max(uv[:, 1] + r_px))) + 1
    c0, c1 = max(c0, 0), min(c1, camera.width)
    r0, r1 = max(r0, 0), min(r1, camera.height)
    if c0 >= c1 or r0 >= r1:
        return None
    return r0, r1, c0, c1


def body_zbuffer(
    camera: CameraModel, unit_rays: NDArray[np.float64], inst: Instant
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Ray length to the nearest capsule and the cosine of incidence there.

    Returns
    -------
    t_mm : ndarray of shape (H, W)
        ``inf`` where no capsule is hit.
    cos_incidence : ndarray of shape (H, W)
        0 where no capsule is hit.
    """
    h, w = camera.height, camera.width
    t_best = np.full((h, w), np.inf)
    who = np.full((h, w), -1, dtype=np.int32)
    boxes = []
    for k in range(inst.capsule_r.shape[0]):
        box = _capsule_bbox(camera, inst.capsule_a[k], inst.capsule_b[k], inst.capsule_r[k])
        boxes.append(box)
        if box is None:
            continue
        r0, r1, c0, c1 = box
        dirs = unit_rays[r0:r1, c0:c1].reshape(-1, 3)
        t = ray_capsules(dirs, inst.capsule_a[k], inst.capsule_b[k], inst.capsule_r[k])
        t = t.reshape(r1 - r0, c1 - c0)
        sub_t = t_best[r0:r1, c0:c1]
        better = t < sub_t
        sub_t[better] = t[better]
        who[r0:r1, c0:c1][better] = k
    cos_inc = np.zeros((h, w))
    for k, box in enumerate(boxes):
        if box is None:
            continue
        r0, r1, c0, c1 = box
        mine = who[r0:r1, c0:c1] == k
        if not mine.any():
            continue
        dirs = unit_rays[r0:r1, c0:c1][mine]
        pts = dirs * t_best[r0:r1, c0:c1][mine][:, None]
        n = capsule_normals(pts, inst.capsule_a[k], inst.capsule_b[k])
        cos_inc[r0:r1, c0:c1][mine] = np.abs(np.einsum("nk,nk->n", n, dirs))
    return t_best, cos_inc


@dataclass(frozen=True)
class SphereCoverage:
    """Supersampled image coverage of spheres over one or more instants.

    Attributes
    ----------
    rows, cols : ndarray of shape (J, S, B, B)
        Pixel of each window cell (may lie outside the image).
    visible : ndarray of shape (J, S, B, B)
        Fraction of the cell's sub-samples where the sphere is the nearest surface.
    hit : ndarray of shape (J, S, B, B)
        Fraction where the ray meets the sphere at all (occlusion ignored).
    """

    rows: NDArray[np.int64]
    cols: NDArray[np.int64]
    visible: NDArray[np.float64]
    hit: NDArray[np.float64]

    def inside(self, camera: CameraModel) -> NDArray[np.bool_]:
        return (
            (self.rows >= 0)
            & (self.rows < camera.height)
            & (self.cols >= 0)
            & (self.cols < camera.width)
        )

    def visible_fraction(self, camera: CameraModel) -> NDArray[np.float64]:
        """Per instant and sphere: visible in-image area over the whole projected area."""
        vis = np.where(self.inside(camera), self.visible, 0.0).sum(axis=(2, 3))
        total = self.hit.sum(axis=(2, 3))
        return np.where(total > 0, vis / np.maximum(total, 1e-12), 0.0)

    def accumulate(self, camera: CameraModel) -> NDArray[np.float64]:
        """Coverage map (H, W): visible fraction averaged over the instants."""
        out = np.zeros((camera.height, camera.width))
        m = self.inside(camera) & (self.visible > 0)
        j = self.visible.shape[0]
        np.add.at(out, (self.rows[m], self.cols[m]), self.visible[m] / j)
        return out


def sphere_coverage(
    camera: CameraModel, instants: list[Instant], supersampling: int
) -> SphereCoverage:
    """Supersampled coverage of every sphere at every instant, occluded by the capsules.

    Each sphere gets a square pixel window around its projected centre; each pixel is
    split into ``supersampling``^2 sub-pixels whose rays are tested against the sphere
    and against every capsule whose image box contains them (a sub-sample counts when
    the sphere is nearer). Sub-samples well outside the projected disc are skipped.
    """
    n_j = len(instants)
    centres = np.stack([i.sphere_c for i in instants])  # (J, S, 3)
    radii = instants[0].sphere_r
    n_s = centres.shape[1]
    uv = project_points(camera, centres)
    r_px = 1.2 * camera.fx * radii[None, :] / centres[..., 2]  # (J, S)
    half = int(np.ceil(np.max(r_px) + 1.0))
    size = 2 * half + 1
    ss = supersampling
    base = np.round(uv).astype(np.int64)  # (J, S, 2)
    off = np.arange(-half, half + 1)
    cols = np.broadcast_to(
        base[..., 0][:, :, None, None] + off[None, None, None, :], (n_j, n_s, size, size)
    )
    rows = np.broadcast_to(
        base[..., 1][:, :, None, None] + off[None, None, :, None], (n_j, n_s, size, size)
    )
    sub = (np.arange(ss) + 0.5) / ss - 0.5
    full = (n_j, n_s, size, size, ss, ss)
    su = np.broadcast_to(cols[..., None, None] + sub[None, :], full).reshape(n_j, n_s, -1)
    sv = np.broadcast_to(rows[..., None, None] + sub[:, None], full).reshape(n_j, n_s, -1)
    near_disc = (su - uv[..., 0:1]) ** 2 + (sv - uv[..., 1:2]) ** 2 <= (r_px[..., None] + 0.5) ** 2
    keep = np.flatnonzero(near_disc.ravel())
    per_sphere = su.shape[-1]
    js = keep // per_sphere  # flat (j, s) index
    cell = keep // (ss * ss)
    u_k, v_k = su.ravel()[keep], sv.ravel()[keep]
    xy = interpolate_rays(camera, u_k, v_k)
    dirs = np.concatenate([xy, np.ones((xy.shape[0], 1))], axis=1)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    t_sph = ray_spheres_paired(dirs, centres.reshape(-1, 3)[js], np.tile(radii, n_j)[js])
    hit = np.isfinite(t_sph)
    occluded = np.zeros(hit.shape[0], dtype=bool)
    j_of = js // n_s
    for j, inst in enumerate(instants):
        sel = np.flatnonzero(hit & (j_of == j))
        if sel.shape[0] == 0:
            continue
        u_sel, v_sel = u_k[sel], v_k[sel]
        for k in range(inst.capsule_r.shape[0]):
            box = _capsule_bbox(camera, inst.capsule_a[k], inst.capsule_b[k], inst.capsule_r[k])
            if box is None:
                continue
            r0, r1, c0, c1 = box
            near = sel[(u_sel >= c0 - 1) & (u_sel <= c1) & (v_sel >= r0 - 1) & (v_sel <= r1)]
            if near.shape[0] == 0:
                continue
            a = np.broadcast_to(inst.capsule_a[k], (near.shape[0], 3))
            b = np.broadcast_to(inst.capsule_b[k], (near.shape[0], 3))
            t_cap = ray_capsules_paired(dirs[near], a, b, float(inst.capsule_r[k]))
            occluded[near] |= t_cap < t_sph[near]
    n_cells = n_j * n_s * size * size
    norm = 1.0 / (ss * ss)
    hit_frac = np.bincount(cell, weights=hit * norm, minlength=n_cells)
    vis_frac = np.bincount(cell, weights=(hit & ~occluded) * norm, minlength=n_cells)
    shape = (n_j, n_s, size, size)
    return SphereCoverage(
        rows=np.ascontiguousarray(rows),
        cols=np.ascontiguousarray(cols),
        visible=vis_frac.reshape(shape),
        hit=hit_frac.reshape(shape),
    )


def interpolate_rays(
    camera: CameraModel, u_px: NDArray[np.float64], v_px: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Undistorted normalised coordinates of arbitrary distorted positions, (N, 2).

    Bilinear interpolation (linear extrapolation beyond the border) of
    :func:`pixel_rays`, refined by one Newton step of the distortion equations
    (residual below 1e-5 px); much faster than Newton iteration from scratch.
    """
    rays = pixel_rays(camera)
    c0 = np.clip(np.floor(u_px).astype(np.int64), 0, camera.width - 2)
    r0 = np.clip(np.floor(v_px).astype(np.int64), 0, camera.height - 2)
    fu = (u_px - c0)[:, None]
    fv = (v_px - r0)[:, None]
    top = rays[r0, c0] * (1 - fu) + rays[r0, c0 + 1] * fu
    bottom = rays[r0 + 1, c0] * (1 - fu) + rays[r0 + 1, c0 + 1] * fu
    xy = top * (1 - fv) + bottom * fv
    return _newton_step(camera, xy, u_px, v_px)


def _newton_step(
    camera: CameraModel,
    xy: NDArray[np.float64],
    u_px: NDArray[np.float64],
    v_px: NDArray[np.float64],
) -> NDArray[np.float64]:
    x, y = xy[:, 0], xy[:, 1]
    k1, k2, k3, p1, p2 = camera.k1, camera.k2, camera.k3, camera.p1, camera.p2
    r2 = x * x + y * y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    d_radial = k1 + r2 * (2 * k2 + 3 * k3 * r2)
    res_x = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) - (u_px - camera.cx) / camera.fx
    res_y = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y - (v_px - camera.cy) / camera.fy
    j11 = radial + 2 * x * x * d_radial + 2 * p1 * y + 6 * p2 * x
    j12 = 2 * x * y * d_radial + 2 * p1 * x + 2 * p2 * y
    j22 = radial + 2 * y * y * d_radial + 6 * p1 * y + 2 * p2 * x
    det = j11 * j22 - j12 * j12
    return np.stack(
        [x - (res_x * j22 - res_y * j12) / det, y - (res_y * j11 - res_x * j12) / det], axis=-1
    )


def sphere_zbuffer(
    camera: CameraModel, unit_rays: NDArray[np.float64], inst: Instant
) -> NDArray[np.float64]:
    """Ray length to the nearest sphere through each pixel centre, (H, W), ``inf`` = miss."""
    out = np.full((camera.height, camera.width), np.inf)
    if inst.sphere_r.shape[0] == 0:
        return out
    uv = project_points(camera, inst.sphere_c)
    r_px = 1.3 * camera.fx * inst.sphere_r / inst.sphere_c[:, 2] + 1.5
    for s in range(inst.sphere_r.shape[0]):
        c0 = max(int(np.floor(uv[s, 0] - r_px[s])), 0)
        c1 = min(int(np.ceil(uv[s, 0] + r_px[s])) + 1, camera.width)
        r0 = max(int(np.floor(uv[s, 1] - r_px[s])), 0)
        r1 = min(int(np.ceil(uv[s, 1] + r_px[s])) + 1, camera.height)
        if c0 >= c1 or r0 >= r1:
            continue
        dirs = unit_rays[r0:r1, c0:c1].reshape(-1, 3)
        centre = np.broadcast_to(inst.sphere_c[s], dirs.shape)
        t = ray_spheres_paired(dirs, centre, float(inst.sphere_r[s])).reshape(r1 - r0, c1 - c0)
        np.minimum(out[r0:r1, c0:c1], t, out=out[r0:r1, c0:c1])
    return out
