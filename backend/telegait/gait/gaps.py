"""Occlusion gap filling with cubic Bezier curves (paper Sec. IV-C, ref. [40]).

The paper fills occlusions with "the 2nd or 4th cubic Bezier curve interpolation according to the
occlusion length". Our reading (docs/gait.md): every gap is bridged by one cubic Bezier segment
from the last sample before the gap ``P0`` to the first sample after it ``P3``; the inner control
points are ``P1 = P0 + v0 * dt / 3`` and ``P2 = P3 - v3 * dt / 3`` (the Bezier form of a cubic
Hermite), where the end velocities ``v0, v3`` come from a quadratic fitted to the end sample and
its **2** nearest measured neighbours for short gaps, or its **4** nearest neighbours (least
squares, less sensitive to noise) for long gaps. Gaps longer than ``max_gap_s``, and gaps at the
start or end of a trajectory, are not filled: they are reported and stay NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Gap:
    """One run of missing samples of one marker."""

    marker: str
    start_s: float
    end_s: float
    n_frames: int
    filled: bool
    reason: str | None


def find_gaps(missing: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """Runs of True in a (F,) mask as half-open index ranges ``[start, stop)``.

    Examples
    --------
    >>> find_gaps(np.array([0, 1, 1, 0, 1], dtype=bool))
    [(1, 3), (4, 5)]
    """
    m = np.concatenate(([False], np.asarray(missing, dtype=bool), [False])).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def _end_velocity(t_s: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Velocity at ``t_s[-1]`` of samples x (K, D), from a line (K=2) or a quadratic (K>=3)."""
    if t_s.size < 2:
        return np.zeros(x.shape[1])
    if t_s.size == 2:
        return (x[1] - x[0]) / (t_s[1] - t_s[0])
    tau = t_s - t_s[-1]
    design = np.stack([np.ones_like(tau), tau, tau**2], axis=1)
    coef, *_ = np.linalg.lstsq(design, x, rcond=None)
    return coef[1]


def _valid_run(missing: NDArray[np.bool_], start: int, step: int, k: int) -> NDArray[np.intp]:
    """Up to ``k`` consecutive valid indices from ``start`` walking by ``step`` (+1 or -1)."""
    idx = []
    i = start
    while 0 <= i < missing.size and not missing[i] and len(idx) < k:
        idx.append(i)
        i += step
    return np.asarray(idx, dtype=np.intp)


def bezier_bridge(
    t_s: NDArray[np.float64],
    p0: NDArray[np.float64],
    v0: NDArray[np.float64],
    p3: NDArray[np.float64],
    v3: NDArray[np.float64],
    t_query_s: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Evaluate the cubic Bezier from ``p0`` at ``t_s[0]`` to ``p3`` at ``t_s[1]``.

    Parameters
    ----------
    t_s : ndarray of shape (2,)
        Times of the two end points, s.
    p0, p3 : ndarray of shape (D,)
        End points.
    v0, v3 : ndarray of shape (D,)
        End velocities (units per second); the inner control points are ``p0 + v0 dt / 3`` and
        ``p3 - v3 dt / 3``.
    t_query_s : ndarray of shape (Q,)
        Times inside ``[t_s[0], t_s[1]]``.

    Returns
    -------
    ndarray of shape (Q, D)

    Examples
    --------
    >>> bezier_bridge(np.array([0.0, 1.0]), np.zeros(1), np.ones(1), np.ones(1), np.ones(1),
    ...               np.array([0.5])).tolist()
    [[0.5]]
    """
    dt = t_s[1] - t_s[0]
    p1 = p0 + v0 * dt / 3.0
    p2 = p3 - v3 * dt / 3.0
    s = ((t_query_s - t_s[0]) / dt)[:, None]
    return (1 - s) ** 3 * p0 + 3 * (1 - s) ** 2 * s * p1 + 3 * (1 - s) * s**2 * p2 + s**3 * p3


def fill_gaps(
    t_s: NDArray[np.float64],
    xyz_mm: NDArray[np.float64],
    marker_names: tuple[str, ...],
    *,
    max_gap_s: float,
    long_gap_frames: int,
) -> tuple[NDArray[np.float64], NDArray[np.bool_], list[Gap]]:
    """Fill occlusion gaps of every marker with cubic Bezier segments.

    Parameters
    ----------
    t_s : ndarray of shape (F,)
        Sample times, s.
    xyz_mm : ndarray of shape (F, M, 3)
        Marker positions, NaN = missing (a sample is missing if any coordinate is NaN).
    marker_names : tuple of str, length M
    max_gap_s : float
        Longest gap filled (time from the last sample before to the first after), s.
    long_gap_frames : int
        Gaps of at least this many missing frames take the end velocities from the end sample
        and 4 neighbours, shorter gaps from the end sample and 2 neighbours.

    Returns
    -------
    filled_xyz_mm : ndarray of shape (F, M, 3)
        A new array; unfilled gaps stay NaN.
    filled : ndarray of shape (F, M), bool
        True where a sample was interpolated.
    gaps : list of Gap
        Every gap, filled or not, with the reason when it was not filled.

    Examples
    --------
    >>> t = np.arange(6) / 30.0
    >>> x = np.repeat(t[:, None, None] * 1000.0, 3, axis=2)
    >>> x[2:4] = np.nan
    >>> out, filled, gaps = fill_gaps(t, x, ("A",), max_gap_s=0.2, long_gap_frames=4)
    >>> bool(np.allclose(out, np.repeat(t[:, None, None] * 1000.0, 3, axis=2)))
    True
    """
    t_s = np.asarray(t_s, dtype=np.float64)
    xyz_mm = np.asarray(xyz_mm, dtype=np.float64)
    if xyz_mm.ndim != 3 or xyz_mm.shape[0] != t_s.size or xyz_mm.shape[1] != len(marker_names):
        raise ValueError(
            f"xyz_mm must have shape (F, M, 3) with F = len(t_s) = {t_s.size} and "
            f"M = {len(marker_names)}, got {xyz_mm.shape}"
        )
    out = xyz_mm.copy()
    filled = np.zeros(xyz_mm.shape[:2], dtype=bool)
    gaps: list[Gap] = []
    n_frames = t_s.size
    for m, name in enumerate(marker_names):
        missing = ~np.all(np.isfinite(xyz_mm[:, m]), axis=1)
        out[missing, m] = np.nan
        for a, b in find_gaps(missing):
            n = b - a
            if a == 0 or b == n_frames:
                where = "start" if a == 0 else "end"
                start_s, end_s = float(t_s[a]), float(t_s[b - 1])
                gaps.append(
                    Gap(
                        name,
                        start_s,
                        end_s,
                        n,
                        False,
                        f"gap at the {where} of the recording: not extrapolated",
                    )
                )
                continue
            span_s = float(t_s[b] - t_s[a - 1])
            if span_s > max_gap_s:
                gaps.append(
                    Gap(
                        name,
                        float(t_s[a]),
                        float(t_s[b - 1]),
                        n,
                        False,
                        f"gap of {span_s:.3f} s exceeds max_gap_s = {max_gap_s} s",
                    )
                )
                continue
            k = 5 if n >= long_gap_frames else 3
            before = _valid_run(missing, a - 1, -1, k)[::-1]
            after = _valid_run(missing, b, 1, k)
            v0 = _end_velocity(t_s[before], xyz_mm[before, m])
            v3 = -_end_velocity(-t_s[after][::-1], xyz_mm[after, m][::-1])
            out[a:b, m] = bezier_bridge(
                np.array([t_s[a - 1], t_s[b]]), xyz_mm[a - 1, m], v0, xyz_mm[b, m], v3, t_s[a:b]
            )
            filled[a:b, m] = True
            gaps.append(Gap(name, float(t_s[a]), float(t_s[b - 1]), n, True, None))
    return out, filled, gaps
