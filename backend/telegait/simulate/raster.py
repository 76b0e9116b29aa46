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
    capsule_normals_paired,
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


Box = tuple[int, int, int, int]  # pixel rows r0:r1, columns c0:c1 (end exclusive)


def capsule_boxes(
    camera: CameraModel,
    a_mm: NDArray[np.float64],
    b_mm: NDArray[np.float64],
    radius_mm: NDArray[np.float64],
) -> NDArray[np.int64]:
    """Conservative pixel boxes of capsules, (K, 4) as (r0, r1, c0, c1), end exclusive.

    Off-image capsules get an empty box (r0 == r1); a capsule reaching close to the
    camera plane gets the whole image.
    """
    k = radius_mm.shape[0]
    out = np.zeros((k, 4), dtype=np.int64)
    if k == 0:
        return out
    s = np.linspace(0.0, 1.0, 5)[None, :, None]
    pts = a_mm[:, None, :] + s * (b_mm - a_mm)[:, None, :]  # (K, 5, 3)
    near = np.any(pts[..., 2] <= radius_mm[:, None] + 1.0, axis=1)
    pts = np.where(near[:, None, None], np.array([0.0, 0.0, 1000.0]), pts)
    uv = project_points(camera, pts)
    r_px = 1.25 * camera.fx * radius_mm[:, None] / pts[..., 2] + 2.0
    c0 = np.floor(np.min(uv[..., 0] - r_px, axis=1))
    c1 = np.ceil(np.max(uv[..., 0] + r_px, axis=1)) + 1
    r0 = np.floor(np.min(uv[..., 1] - r_px, axis=1))
    r1 = np.ceil(np.max(uv[..., 1] + r_px, axis=1)) + 1
    box = np.stack([r0, r1, c0, c1], axis=1).astype(np.int64)
    box[:, :2] = np.clip(box[:, :2], 0, camera.height)
    box[:, 2:] = np.clip(box[:, 2:], 0, camera.width)
    box[near] = (0, camera.height, 0, camera.width)
    empty = (box[:, 0] >= box[:, 1]) | (box[:, 2] >= box[:, 3])
    box[empty] = 0
    return box


def body_zbuffer(
    camera: CameraModel,
    unit_rays: NDArray[np.float64],
    inst: Instant,
    box: Box | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Ray length to the nearest capsule and the cosine of incidence there.

    ``box`` restricts the work to a pixel window (r0, r1, c0, c1) of the image; the
    returned arrays then have the window's shape.

    Returns
    -------
    t_mm : ndarray of shape (H, W) or the box's shape
        ``inf`` where no capsule is hit.
    cos_incidence : ndarray of the same shape
        0 where no capsule is hit.
    """
    R0, R1, C0, C1 = (0, camera.height, 0, camera.width) if box is None else box
    t_best = np.full((R1 - R0, C1 - C0), np.inf)
    who = np.full(t_best.shape, -1, dtype=np.int32)
    boxes = capsule_boxes(camera, inst.capsule_a, inst.capsule_b, inst.capsule_r)
    boxes[:, :2] = np.clip(boxes[:, :2], R0, R1) - R0
    boxes[:, 2:] = np.clip(boxes[:, 2:], C0, C1) - C0
    live = np.flatnonzero((boxes[:, 0] < boxes[:, 1]) & (boxes[:, 2] < boxes[:, 3]))
    rays = unit_rays[R0:R1, C0:C1]
    for k in live:
        r0, r1, c0, c1 = boxes[k]
        dirs = rays[r0:r1, c0:c1].reshape(-1, 3)
        t = ray_capsules(dirs, inst.capsule_a[k], inst.capsule_b[k], inst.capsule_r[k])
        t = t.reshape(r1 - r0, c1 - c0)
        sub_t = t_best[r0:r1, c0:c1]
        better = t < sub_t
        sub_t[better] = t[better]
        who[r0:r1, c0:c1][better] = k
    cos_inc = np.zeros(t_best.shape)
    hit = np.flatnonzero(who.ravel() >= 0)
    if hit.shape[0]:
        k = who.ravel()[hit]
        dirs = rays.reshape(-1, 3)[hit]
        pts = dirs * t_best.ravel()[hit][:, None]
        n = capsule_normals_paired(pts, inst.capsule_a[k], inst.capsule_b[k])
        cos_inc.ravel()[hit] = np.abs(np.einsum("nk,nk->n", n, dirs))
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
    """Supersampled coverage of every sphere at every instant, occluded by the capsules and
    the other spheres.

    Each sphere gets a square pixel window around its projected centre; each pixel is
    split into ``supersampling``^2 sub-pixels whose rays are tested against the sphere,
    against every capsule that can cover part of the sphere and against every other sphere
    (a sub-sample counts when the sphere is the nearest). Sub-samples well outside the
    projected disc are skipped.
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
    occluded = _occluded(instants, dirs, t_sph, hit, js) | _behind_spheres(
        centres, radii, dirs, t_sph, hit, js
    )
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


def _occluded(
    instants: list[Instant],
    dirs: NDArray[np.float64],
    t_sph: NDArray[np.float64],
    hit: NDArray[np.bool_],
    js: NDArray[np.int64],
) -> NDArray[np.bool_]:
    """Which sub-sample rays (N,) meet a capsule before their sphere.

    Each sphere is tested only against the capsules that can cover part of it
    (:func:`_may_occlude`), all (sample, capsule) pairs in one call. ``js`` (N,) is the
    flat (instant, sphere) index of every sample, sorted.
    """
    n_s = instants[0].sphere_r.shape[0]
    occluded = np.zeros(hit.shape[0], dtype=bool)
    hit_idx = np.flatnonzero(hit)
    if hit_idx.shape[0] == 0:
        return occluded
    starts = np.searchsorted(js[hit_idx], np.arange(len(instants) * n_s + 1))
    pair_js: list[NDArray[np.int64]] = []
    pair_a, pair_b, pair_r = [], [], []
    for j, inst in enumerate(instants):
        if inst.capsule_r.shape[0] == 0:
            continue
        s_idx, k_idx = np.nonzero(
            _may_occlude(
                inst.sphere_c, inst.sphere_r, inst.capsule_a, inst.capsule_b, inst.capsule_r
            )
        )
        pair_js.append(j * n_s + s_idx)
        pair_a.append(inst.capsule_a[k_idx])
        pair_b.append(inst.capsule_b[k_idx])
        pair_r.append(inst.capsule_r[k_idx])
    if not pair_js:
        return occluded
    p_js = np.concatenate(pair_js)
    counts = starts[p_js + 1] - starts[p_js]
    total = int(counts.sum())
    if total == 0:
        return occluded
    pair_of = np.repeat(np.arange(p_js.shape[0]), counts)
    first = np.cumsum(counts) - counts
    sample = hit_idx[starts[p_js][pair_of] + np.arange(total) - first[pair_of]]
    t_cap = ray_capsules_paired(
        dirs[sample],
        np.concatenate(pair_a)[pair_of],
        np.concatenate(pair_b)[pair_of],
        np.concatenate(pair_r)[pair_of],
    )
    occluded[sample[t_cap < t_sph[sample]]] = True
    return occluded


def _behind_spheres(
    centres_mm: NDArray[np.float64],
    radii_mm: NDArray[np.float64],
    dirs: NDArray[np.float64],
    t_sph: NDArray[np.float64],
    hit: NDArray[np.bool_],
    js: NDArray[np.int64],
) -> NDArray[np.bool_]:
    """Which sub-sample rays (N,) meet another sphere of their instant before their own.

    A marker behind another one (the far hip straight behind the near hip marker) is hidden
    by it as by the body: one blob in the image, the nearer marker's.

    Parameters
    ----------
    centres_mm : ndarray of shape (J, S, 3)
    radii_mm : ndarray of shape (S,)
    dirs : ndarray of shape (N, 3)
        Unit sample rays.
    t_sph : ndarray of shape (N,)
        Distance along each ray to its own sphere (inf = missed).
    hit : ndarray of shape (N,), bool
    js : ndarray of shape (N,), int
        Flat (instant, sphere) index of every sample.
    """
    n_s = centres_mm.shape[1]
    out = np.zeros(hit.shape[0], dtype=bool)
    idx = np.flatnonzero(hit)
    j, s = np.divmod(js[idx], n_s)
    for other in range(n_s):
        t = ray_spheres_paired(dirs[idx], centres_mm[j, other], radii_mm[other])
        out[idx[(s != other) & (t < t_sph[idx])]] = True
    return out


def _may_occlude(
    centres_mm: NDArray[np.float64],
    radii_mm: NDArray[np.float64],
    a_mm: NDArray[np.float64],
    b_mm: NDArray[np.float64],
    r_mm: NDArray[np.float64],
) -> NDArray[np.bool_]:
    """Conservative test whether capsule k can hide part of sphere s, (S, K) bool.

    A ray from the camera that hits sphere s lies within the angle asin(r_s / |c_s|) of
    the sphere's centre ray; it can meet capsule k only if the capsule's axis comes
    within ``r_k + |q| sin(angle)`` of that centre ray, and the capsule hides the
    sphere only if its nearest point is closer to the camera than the sphere's centre.
    """
    dist_c = np.linalg.norm(centres_mm, axis=1)  # (S,)
    d = centres_mm / dist_c[:, None]
    sin_cone = np.minimum(radii_mm / dist_c, 1.0) * 1.01 + 1e-6
    e = b_mm - a_mm  # (K, 3)
    a_dot = d @ a_mm.T  # (S, K)
    e_dot = d @ e.T
    a_perp = a_mm[None] - a_dot[..., None] * d[:, None]  # (S, K, 3)
    e_perp = e[None] - e_dot[..., None] * d[:, None]
    ee = np.einsum("skx,skx->sk", e_perp, e_perp)
    with np.errstate(invalid="ignore", divide="ignore"):
        s_star = np.where(ee > 1e-12, -np.einsum("skx,skx->sk", a_perp, e_perp) / ee, 0.0)
    s_star = np.clip(s_star, 0.0, 1.0)
    off_axis = np.linalg.norm(a_perp + s_star[..., None] * e_perp, axis=-1)
    reach = np.maximum(np.linalg.norm(a_mm, axis=1), np.linalg.norm(b_mm, axis=1))  # (K,)
    near_ray = off_axis <= r_mm[None] + reach[None] * sin_cone[:, None] + 1.0
    ee3 = np.einsum("kx,kx->k", e, e)
    with np.errstate(invalid="ignore", divide="ignore"):
        s0 = np.where(ee3 > 1e-12, -np.einsum("kx,kx->k", a_mm, e) / ee3, 0.0)
    closest = np.linalg.norm(a_mm + np.clip(s0, 0.0, 1.0)[:, None] * e, axis=1)  # (K,)
    in_front = closest[None] - r_mm[None] < dist_c[:, None]
    return near_ray & in_front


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
