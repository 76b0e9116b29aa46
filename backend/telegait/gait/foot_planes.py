"""A swinging foot's departure from its sagittal plane (circumduction), from the located depths.

The labelled markers are put on their sagittal planes where the located depth is off them
(:func:`telegait.gait.pipeline.place_on_planes`): Alg. 3's depth of a marker seen past the
body's edge is another surface's. A foot's plane is the line of its footprints, so in stance
it is exact; in swing a hemiparetic foot circumducts (swings 40-60 mm outward and back), and
a marker put on the footprint line along its viewing ray is then off in height too (the ray
is not horizontal). On the bench's paretic heels that was -10 mm (near side) / +11 mm (far
side) of height 200 ms before heel strike, going to zero at the strike: heel strikes 18 ms
early on the near side and 15 ms late on the far side.

Per-frame located depths are too poor to follow the swing directly (a heel seen edge-on, a far
foot behind the near leg: 20-150 mm off for several frames; on the normal bench walks that
doubled the stance-time error). A circumduction is a pattern of the foot, the same in every
stride, so it is measured as one profile per foot over the swing: the outward residuals
(located depth minus plane, signed away from the body's mid-plane) of all the foot's
markers in all its swings, in reach of the plane, fitted by least squares with the basis
``sin(k pi s)``, ``k = 1..n`` (``s`` from 0 at the swing's start to 1 at its end; the
profile is zero at both ends, where the foot is on its line), with one robust refit.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from telegait.gait.gaps import find_gaps
from telegait.gait.model import MARKER_NAMES, Ground
from telegait.params import LabellingParams

_FOOT = ("ANKLE", "HEEL", "TOE")  # the markers that circumduct with the foot (HEEL second)
# Robust refit: residuals farther than this many (scaled) median absolute deviations from the
# first fit are left out of the second.
_REFIT_MADS = 3.0


def swing_runs(
    along_mm: NDArray[np.float64],
    t_s: NDArray[np.float64],
    *,
    min_speed_mm_s: float,
    peak_speed_mm_s: float,
    min_frames: int,
    max_gap_frames: int,
) -> list[tuple[int, int]]:
    """Frames (start, end-exclusive) where a foot swings: all its seen markers move along the
    walking line faster than ``min_speed_mm_s`` for at least ``min_frames`` frames, and all
    faster than ``peak_speed_mm_s`` in one of those frames.

    The slowest marker marks the contacts: the TOE starts moving at toe off (the HEEL and
    ANKLE already move in heel rise), the HEEL stops at heel strike (the heel rocker). A
    marker missing for up to ``max_gap_frames`` frames between two seen ones (behind the other
    leg) is interpolated linearly; a longer gap leaves it out.

    Parameters
    ----------
    along_mm : ndarray of shape (F, N)
        The foot's N markers' positions along the walking line, mm; NaN = missing.
    t_s : ndarray of shape (F,)

    Examples
    --------
    >>> t = np.arange(8) / 30.0
    >>> a = np.array([0, 0, 0, 90, 180, 270, 270, 270.0])[:, None]
    >>> swing_runs(a, t, min_speed_mm_s=300.0, peak_speed_mm_s=2000.0, min_frames=3,
    ...            max_gap_frames=4)
    [(2, 6)]
    """
    t = np.asarray(t_s, dtype=np.float64)
    a = np.array(along_mm, dtype=np.float64)
    for col in a.T:  # a marker hidden for a few frames (behind the other leg) still moves
        for g0, g1 in find_gaps(~np.isfinite(col)):
            if g0 > 0 and g1 < col.size and g1 - g0 <= max_gap_frames:
                col[g0:g1] = np.interp(t[g0:g1], t[[g0 - 1, g1]], col[[g0 - 1, g1]])
    with np.errstate(invalid="ignore"):
        speed = np.abs(np.gradient(a, t, axis=0))
    seen = np.isfinite(speed).any(axis=1)
    slowest = np.full(a.shape[0], 0.0)
    slowest[seen] = np.nanmin(speed[seen], axis=1)
    return [
        (a0, b0)
        for a0, b0 in find_gaps(slowest >= min_speed_mm_s)
        if b0 - a0 >= min_frames and slowest[a0:b0].max() >= peak_speed_mm_s
    ]


def foot_excursion_mm(
    residual_mm: NDArray[np.float64],
    outward: NDArray[np.float64],
    runs: Sequence[tuple[int, int]],
    *,
    max_mm: float,
    min_mm: float,
    n_terms: int,
) -> NDArray[np.float64]:
    """One foot's excursion from its plane per frame, mm (0 outside its swings).

    Parameters
    ----------
    residual_mm : ndarray of shape (F, N)
        The foot's N markers' located depth minus their plane's depth, mm; NaN = not located
        or no plane.
    outward : ndarray of shape (F,)
        +1 where the foot's outward side is the deeper one (far side), -1 where it is the
        nearer (near side), NaN where the foot has no plane (turns).
    runs : sequence of (start, end)
        The foot's swings (:func:`swing_runs`).
    max_mm : float
        Residuals farther than this from the plane are another surface's depth, left out.
    min_mm : float
        A profile whose peak is smaller than this is within the located depths' bias: the
        foot keeps to its plane (zero returned).
    n_terms : int
        Terms ``sin(k pi s)`` of the profile.

    Returns
    -------
    ndarray of shape (F,)
        The depth shift of the foot's plane (``outward`` times the profile inside the swings).

    Examples
    --------
    Four swings 50 sin(pi s) outward (near side, so to smaller depths), one marker's depth the
    other leg's (200 mm off):

    >>> s = (np.arange(9) + 0.5) / 9
    >>> r = np.tile(np.r_[0.0, -50 * np.sin(np.pi * s), 0.0], 4)[:, None]
    >>> r[5] = -200.0
    >>> ex = foot_excursion_mm(r, -np.ones(44), [(1, 10), (12, 21), (23, 32), (34, 43)],
    ...                        max_mm=80.0, min_mm=10.0, n_terms=3)
    >>> float(np.abs(ex - r[:, 0])[6:].max()) < 1e-6, float(ex[5].round(1))
    (True, -50.0)
    """
    r = np.asarray(residual_mm, dtype=np.float64)
    sign = np.asarray(outward, dtype=np.float64)
    if r.ndim != 2 or sign.shape != (r.shape[0],):
        raise ValueError(
            f"residual_mm must have shape (F, N) and outward (F,), got {r.shape}, {sign.shape}"
        )
    k = np.arange(1, n_terms + 1)
    phase = np.full(r.shape[0], np.nan)
    for a, b in runs:
        phase[a:b] = (np.arange(a, b) - a + 0.5) / (b - a)
    basis = np.sin(np.pi * phase[:, None] * k[None, :])  # (F, n_terms), NaN outside swings
    y = r * sign[:, None]  # outward residuals
    with np.errstate(invalid="ignore"):
        use = np.isfinite(y) & (np.abs(y) <= max_mm) & np.isfinite(phase)[:, None]
    rows, cols = np.nonzero(use)
    out = np.zeros(r.shape[0])
    if rows.size < 2 * n_terms:
        return out
    design, target = basis[rows], y[rows, cols]
    coef = np.linalg.lstsq(design, target, rcond=None)[0]
    dev = target - design @ coef
    mad = 1.4826 * float(np.median(np.abs(dev - np.median(dev))))
    keep = np.abs(dev) <= _REFIT_MADS * max(mad, 1e-9)
    if np.count_nonzero(keep) >= 2 * n_terms:
        coef = np.linalg.lstsq(design[keep], target[keep], rcond=None)[0]
    peak_mm = np.max(np.abs(np.sin(np.pi * np.linspace(0, 1, 101)[:, None] * k) @ coef))
    if peak_mm < min_mm:
        return out
    inside = np.isfinite(phase) & np.isfinite(sign)
    out[inside] = sign[inside] * (basis[inside] @ coef)
    return out


def swinging_foot_planes(
    plane_depth_mm: NDArray[np.float64],
    located_xyz_mm: NDArray[np.float64],
    t_s: NDArray[np.float64],
    line_depth_mm: NDArray[np.float64],
    ground: Ground,
    params: LabellingParams,
) -> NDArray[np.float64]:
    """The labels' plane depths with each foot's swing excursion added, (F, 12).

    The swings are those of :func:`swing_runs` that lie inside one pass from
    ``foot_swing_frames`` frames before to a frame after (the first step out of a turn, begun
    before the pass's facing is known, is a turning step).

    Parameters
    ----------
    plane_depth_mm : ndarray of shape (F, 12)
        Each label's plane depth (``WalkLabels.plane_depth_mm``), ``MARKER_NAMES`` order.
    located_xyz_mm : ndarray of shape (F, 12, 3)
        The labelled markers as located (Alg. 3 in their cluster modes, depth-corrected).
    t_s : ndarray of shape (F,)
    line_depth_mm : ndarray of shape (F,)
        Depth of the pass's line (the mid-plane without the trunk's sway), which the feet's
        planes lie either side of.
    ground : Ground
    params : LabellingParams
        ``foot_excursion_max_mm``, ``foot_excursion_min_mm``, ``foot_excursion_terms``,
        ``foot_moving_speed_mm_s``, ``foot_swing_speed_mm_s``, ``foot_swing_frames``.
    """
    plane = np.array(plane_depth_mm, dtype=np.float64)
    xyz = np.asarray(located_xyz_mm, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        depth = xyz @ ground.depth_direction
        along = xyz @ ground.line_direction
    for side in ("R", "L"):
        cols = [MARKER_NAMES.index(f"{side}_{b}") for b in _FOOT]
        runs = swing_runs(
            along[:, cols],
            t_s,
            min_speed_mm_s=params.foot_moving_speed_mm_s,
            peak_speed_mm_s=params.foot_swing_speed_mm_s,
            min_frames=params.foot_swing_frames,
            max_gap_frames=params.foot_swing_frames,
        )
        outward = np.sign(plane[:, cols[1]] - np.asarray(line_depth_mm, dtype=np.float64))
        # swings from a stance in the pass to the next (the first step out of a turn is a
        # turning step)
        before = params.foot_swing_frames
        runs = [
            (a, b)
            for a, b in runs
            if a >= before
            and b < len(outward)
            and np.all(outward[a - before : b + 1] == outward[a])
        ]
        shift = foot_excursion_mm(
            depth[:, cols] - plane[:, cols],
            outward,
            runs,
            max_mm=params.foot_excursion_max_mm,
            min_mm=params.foot_excursion_min_mm,
            n_terms=params.foot_excursion_terms,
        )
        plane[:, cols] += shift[:, None]
    return plane
