"""Vectorised ray intersections with the scene's solids (capsules, spheres, planes).

Rays start at the camera centre (the origin of camera space) with unit directions
``dirs`` of shape (N, 3); every function returns the ray length ``t`` in mm to the first
hit in front of the camera (``inf`` for a miss), so the hit point is ``t * dirs``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def ray_capsules(
    dirs: NDArray[np.float64],
    a_mm: NDArray[np.float64],
    b_mm: NDArray[np.float64],
    radius_mm: float,
) -> NDArray[np.float64]:
    """First intersection of rays from the origin with one capsule.

    Parameters
    ----------
    dirs : ndarray of shape (N, 3)
        Unit ray directions.
    a_mm, b_mm : ndarray of shape (3,)
        End points of the capsule's axis (equal points give a sphere).
    radius_mm : float

    Returns
    -------
    t_mm : ndarray of shape (N,)
        Ray length to the surface, ``inf`` where the ray misses.
    """
    ba = b_mm - a_mm
    oa = -a_mm
    baba = float(ba @ ba)
    if baba < 1e-9:
        return ray_spheres(dirs, a_mm[None, :], radius_mm)[:, 0]
    bard = dirs @ ba
    baoa = float(ba @ oa)
    rdoa = dirs @ oa
    oaoa = float(oa @ oa)
    r2 = radius_mm * radius_mm
    qa = baba - bard * bard
    qb = baba * rdoa - baoa * bard
    qc = baba * oaoa - baoa * baoa - r2 * baba
    h = qb * qb - qa * qc
    t = np.full(dirs.shape[0], np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        t_side = (-qb - np.sqrt(h)) / qa
    y = baoa + t_side * bard
    side = (h >= 0) & (qa > 1e-12) & (y > 0) & (y < baba) & (t_side > 0)
    t[side] = t_side[side]
    # End caps: the sphere at the end the cylinder hit lies beyond.
    rest = ~side & (h >= 0)
    for centre in (a_mm, b_mm):
        tc = ray_spheres(dirs[rest], centre[None, :], radius_mm)[:, 0]
        idx = np.flatnonzero(rest)
        t[idx] = np.minimum(t[idx], tc)
    return t


def ray_spheres(
    dirs: NDArray[np.float64], centres_mm: NDArray[np.float64], radius_mm: float
) -> NDArray[np.float64]:
    """First intersection of rays with each of several spheres.

    Parameters
    ----------
    dirs : ndarray of shape (N, 3)
        Unit ray directions.
    centres_mm : ndarray of shape (S, 3)
    radius_mm : float

    Returns
    -------
    t_mm : ndarray of shape (N, S)
        ``inf`` where a ray misses a sphere.
    """
    b = dirs @ centres_mm.T
    c = np.einsum("sk,sk->s", centres_mm, centres_mm) - radius_mm * radius_mm
    h = b * b - c[None, :]
    with np.errstate(invalid="ignore"):
        t = b - np.sqrt(h)
    return np.where((h >= 0) & (t > 0), t, np.inf)


def ray_spheres_paired(
    dirs: NDArray[np.float64], centres_mm: NDArray[np.float64], radius_mm: float | NDArray
) -> NDArray[np.float64]:
    """Intersection of ray ``i`` with sphere ``i``: dirs (N, 3), centres (N, 3), radius
    scalar or (N,) -> t (N,)."""
    b = np.einsum("nk,nk->n", dirs, centres_mm)
    c = np.einsum("nk,nk->n", centres_mm, centres_mm) - np.asarray(radius_mm) ** 2
    h = b * b - c
    with np.errstate(invalid="ignore"):
        t = b - np.sqrt(h)
    return np.where((h >= 0) & (t > 0), t, np.inf)


def ray_capsules_paired(
    dirs: NDArray[np.float64],
    a_mm: NDArray[np.float64],
    b_mm: NDArray[np.float64],
    radius_mm: float | NDArray[np.float64],
) -> NDArray[np.float64]:
    """Intersection of ray ``i`` with capsule ``(a_mm[i], b_mm[i])``: all (N, 3), radius
    scalar or (N,) -> t (N,)."""
    ba = b_mm - a_mm
    oa = -a_mm
    baba = np.einsum("nk,nk->n", ba, ba)
    bard = np.einsum("nk,nk->n", dirs, ba)
    baoa = np.einsum("nk,nk->n", ba, oa)
    rdoa = np.einsum("nk,nk->n", dirs, oa)
    oaoa = np.einsum("nk,nk->n", oa, oa)
    r2 = radius_mm * radius_mm
    qa = baba - bard * bard
    qb = baba * rdoa - baoa * bard
    qc = baba * oaoa - baoa * baoa - r2 * baba
    h = qb * qb - qa * qc
    with np.errstate(invalid="ignore", divide="ignore"):
        t_side = (-qb - np.sqrt(h)) / qa
    y = baoa + t_side * bard
    side = (h >= 0) & (qa > 1e-12) & (y > 0) & (y < baba) & (t_side > 0)
    t = np.where(side, t_side, np.inf)
    t = np.minimum(t, ray_spheres_paired(dirs, a_mm, radius_mm))
    t = np.minimum(t, ray_spheres_paired(dirs, b_mm, radius_mm))
    return np.where(side, t_side, t)


def capsule_normals_paired(
    points_mm: NDArray[np.float64], a_mm: NDArray[np.float64], b_mm: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Outward unit normals at points on capsules: point ``i`` on capsule ``(a_mm[i],
    b_mm[i])``, all (N, 3) -> (N, 3)."""
    ba = b_mm - a_mm
    baba = np.einsum("nk,nk->n", ba, ba)
    proj = np.einsum("nk,nk->n", points_mm - a_mm, ba)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(baba > 1e-9, np.clip(proj / baba, 0.0, 1.0), 0.0)
    n = points_mm - (a_mm + s[:, None] * ba)
    return n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
