"""Walking passes: where the subject walks straight, and in which direction (Sec. IV-C).

The pelvis point (the mean of the HIP markers, or of all markers when there are none) is
smoothed over ``_SMOOTH_S`` and differentiated in the floor plane. Samples faster than
``min_pass_speed_m_s`` are walking; a pass grows from the first walking sample while the heading
stays within ``max_heading_change_deg`` of the pass's initial heading, so a turn ends a pass.
Passes shorter than ``min_pass_duration_s`` are dropped. The direction of progression ``e_fwd``
is the pass's horizontal displacement, normalised.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import uniform_filter1d

from telegait.gait.gaps import find_gaps
from telegait.gait.trajectories import MarkerTrajectories, horizontal

_SMOOTH_S = 0.5
_FACING_SPEED_MM_S = 300.0
_HEADING_REF_S = 0.3


@dataclass(frozen=True)
class WalkingPass:
    """One straight walking pass: time span, direction of progression and straightness."""

    start_s: float
    end_s: float
    e_fwd: NDArray[np.float64]
    speed_m_s: float
    max_lateral_mm: float


@dataclass(frozen=True)
class Walkway:
    """The calibrated walking line on the floor (from scene calibration, Alg. 4).

    ``start_mm`` and ``end_mm`` (3,) are its end points; ``half_width_mm`` the corridor half
    width. A pass whose pelvis is outside the corridor for more than half its duration is refused.
    """

    start_mm: NDArray[np.float64]
    end_mm: NDArray[np.float64]
    half_width_mm: float


def _offset_filled(
    t_s: NDArray[np.float64],
    x: NDArray[np.float64],
    ref: NDArray[np.float64],
    facing: NDArray[np.float64],
    floor_normal: NDArray[np.float64],
) -> NDArray[np.float64]:
    """x (F, 3) where measured, else ``ref`` plus the offset x - ref interpolated in time.

    A left-right offset (hip to hip) turns round with the subject: its horizontal part is
    interpolated as seen facing +1 (multiplied by ``facing``, (F,) of +1 / -1) and turned back,
    so a pass never borrows the mirrored offset of the pass before it.
    """
    both = np.all(np.isfinite(x), axis=1) & np.all(np.isfinite(ref), axis=1)
    out = x.copy()
    need = ~np.all(np.isfinite(x), axis=1) & np.all(np.isfinite(ref), axis=1)
    if np.count_nonzero(both) == 0 or not need.any():
        return out
    d = x[both] - ref[both]
    up = (d @ floor_normal)[:, None] * floor_normal
    d = (d - up) * facing[both, None] + up
    off = np.stack([np.interp(t_s[need], t_s[both], d[:, k]) for k in range(3)], axis=1)
    up = (off @ floor_normal)[:, None] * floor_normal
    out[need] = ref[need] + (off - up) * facing[need, None] + up
    return out


def _facing(trajectories: MarkerTrajectories) -> NDArray[np.float64]:
    """+1 / -1 per sample (F,): the sense of the body's motion along its main horizontal axis.

    From the smoothed mean of all seen markers; samples slower than ``_FACING_SPEED_MM_S``
    (standing, turning) take the sense of the nearest faster sample (all +1 if none).
    """
    t, n = trajectories.t_s, trajectories.floor_normal
    seen = np.isfinite(trajectories.xyz_mm).all(axis=2)
    with np.errstate(invalid="ignore"):
        body = np.nansum(np.where(seen[..., None], trajectories.xyz_mm, 0.0), axis=1)
        body = body / seen.sum(axis=1)[:, None]
    p = horizontal(_smooth(t, body), n)
    facing = np.ones(t.size)
    ok = np.all(np.isfinite(p), axis=1)
    if np.count_nonzero(ok) < 3:
        return facing
    centred = p[ok] - p[ok].mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    along = np.full(t.size, np.nan)
    along[ok] = p[ok] @ axis
    v = np.gradient(along, t)
    moving = np.isfinite(v) & (np.abs(v) > _FACING_SPEED_MM_S)
    if not moving.any():
        return facing
    idx = np.flatnonzero(moving)
    nearest = idx[np.clip(np.searchsorted(idx, np.arange(t.size)), 0, idx.size - 1)]
    before = idx[np.clip(np.searchsorted(idx, np.arange(t.size)) - 1, 0, idx.size - 1)]
    k = np.arange(t.size)
    pick = np.where(np.abs(k - before) < np.abs(nearest - k), before, nearest)
    return np.sign(v[pick])


def pelvis_mm(trajectories: MarkerTrajectories) -> NDArray[np.float64]:
    """Pelvis reference point (F, 3): mean of R_HIP and L_HIP, else of all markers, mm.

    A hip marker hidden while the other is seen (the far hip of a side view) is replaced by the
    seen one plus their offset interpolated in time from the samples where both are seen (turned
    round with the subject, see :func:`_offset_filled`), so the point does not jump by half the
    pelvis width when a marker disappears; where neither hip is seen, the shoulders stand in the
    same way.
    """
    t, n = trajectories.t_s, trajectories.floor_normal
    if trajectories.has("R_HIP") and trajectories.has("L_HIP"):
        facing = _facing(trajectories)
        r, left = trajectories.marker("R_HIP"), trajectories.marker("L_HIP")
        mid = 0.5 * (_offset_filled(t, r, left, facing, n) + _offset_filled(t, left, r, facing, n))
        # Where no offset could be learnt (the far hip never seen with the near one), the one
        # seen hip stands in: half a pelvis width sideways, which the pass checks tolerate.
        # This comes before the shoulder fill, which learns its offset from these samples: a
        # far hip that is never seen must not leave the shoulders without an offset.
        alone = ~np.all(np.isfinite(mid), axis=1)
        seen = np.stack([r[alone], left[alone]])
        n_seen = np.isfinite(seen).sum(axis=0)
        mid[alone] = np.where(n_seen > 0, np.nansum(seen, axis=0) / np.maximum(n_seen, 1), np.nan)
        if trajectories.has("R_SHO") and trajectories.has("L_SHO"):
            rs, ls = trajectories.marker("R_SHO"), trajectories.marker("L_SHO")
            sho = 0.5 * (
                _offset_filled(t, rs, ls, facing, n) + _offset_filled(t, ls, rs, facing, n)
            )
            mid = _offset_filled(t, mid, sho, facing, n)
        return mid
    names = [n for n in ("R_HIP", "L_HIP") if trajectories.has(n)]
    cols = [trajectories.index(n) for n in names] or list(range(len(trajectories.marker_names)))
    pts = trajectories.xyz_mm[:, cols]
    count = np.sum(np.all(np.isfinite(pts), axis=2), axis=1)
    total = np.nansum(pts, axis=1)
    out = np.full((trajectories.n_frames, 3), np.nan)
    ok = count > 0
    out[ok] = total[ok] / count[ok, None]
    return out


def _smooth(t_s: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Moving average over about ``_SMOOTH_S`` of (F, 3) samples, NaN-aware."""
    dt = float(np.median(np.diff(t_s)))
    size = max(1, round(_SMOOTH_S / dt))
    ok = np.all(np.isfinite(x), axis=1).astype(np.float64)
    num = uniform_filter1d(np.where(ok[:, None] > 0, x, 0.0), size, axis=0, mode="nearest")
    den = uniform_filter1d(ok, size, mode="nearest")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den[:, None] > 0.5, num / den[:, None], np.nan)


def lateral_axis(
    trajectories: MarkerTrajectories, passes: Sequence[WalkingPass] = ()
) -> NDArray[np.float64]:
    """Unit horizontal vector across the walking direction per sample (F, 3).

    Inside each of ``passes``, across its direction of progression ``e_fwd``: a straight pass
    has one, while the pelvis velocity also carries the step-by-step lateral sway (large in
    hemiparetic gait) and the jumps of a far hip filled in from the near one. Elsewhere (turns,
    or no passes given) from the smoothed pelvis velocity in the floor plane; where the pelvis
    is slower than 50 mm/s or unseen, interpolated from the walking samples (all NaN if the
    subject never walks). The sign is arbitrary (it is used as an axis).
    """
    t = trajectories.t_s
    n = trajectories.floor_normal
    p = horizontal(_smooth(t, pelvis_mm(trajectories)), n)
    v = np.gradient(p, t, axis=0) if t.size > 1 else np.zeros_like(p)
    speed = np.linalg.norm(v, axis=1)
    ok = np.isfinite(speed) & (speed > 50.0)
    out = np.full((t.size, 3), np.nan)
    if not ok.any():
        return out
    lat = np.cross(n, v[ok] / speed[ok, None])
    k = np.arange(t.size)
    idx = np.flatnonzero(ok)
    out = np.stack([np.interp(k, idx, lat[:, j]) for j in range(3)], axis=1)
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    for p in passes:
        across = np.cross(n, p.e_fwd)
        out[(t >= p.start_s) & (t <= p.end_s)] = across / np.linalg.norm(across)
    return out


def find_passes(
    trajectories: MarkerTrajectories,
    *,
    min_speed_m_s: float,
    min_duration_s: float,
    max_heading_change_deg: float,
) -> list[WalkingPass]:
    """Straight walking passes of a session.

    Parameters
    ----------
    trajectories : MarkerTrajectories
    min_speed_m_s, min_duration_s, max_heading_change_deg : float
        See :class:`telegait.params.GaitParams`.

    Returns
    -------
    list of WalkingPass
        In time order; empty when the subject never walks.
    """
    t = trajectories.t_s
    n = trajectories.floor_normal
    p = horizontal(_smooth(t, pelvis_mm(trajectories)), n)
    v = np.gradient(p, t, axis=0)
    speed = np.linalg.norm(v, axis=1) / 1000.0
    walking = np.isfinite(speed) & (speed > min_speed_m_s)
    # Heading as an angle in the floor plane, from two in-plane axes.
    a1 = np.cross(n, [1.0, 0.0, 0.0])
    if np.linalg.norm(a1) < 0.5:
        a1 = np.cross(n, [0.0, 1.0, 0.0])
    a1 /= np.linalg.norm(a1)
    a2 = np.cross(n, a1)
    heading = np.arctan2(v @ a2, v @ a1)
    ref_n = max(1, round(_HEADING_REF_S / float(np.median(np.diff(t)))))
    limit = np.deg2rad(max_heading_change_deg)
    passes = []
    for a, b in find_gaps(walking):
        i = a
        while i < b:
            ref = np.angle(np.mean(np.exp(1j * heading[i : min(b, i + ref_n)])))
            dev = np.abs(np.angle(np.exp(1j * (heading[i:b] - ref))))
            out = np.flatnonzero(dev > limit)
            j = i + (int(out[0]) if out.size else b - i)
            j = max(j, i + 1)
            if t[j - 1] - t[i] >= min_duration_s:
                passes.append(_make_pass(t, p, i, j))
            i = j
    return passes


def _make_pass(t: NDArray[np.float64], p: NDArray[np.float64], i: int, j: int) -> WalkingPass:
    disp = p[j - 1] - p[i]
    e_fwd = disp / np.linalg.norm(disp)
    rel = p[i:j] - p[i]
    lateral = rel - (rel @ e_fwd)[:, None] * e_fwd
    return WalkingPass(
        start_s=float(t[i]),
        end_s=float(t[j - 1]),
        e_fwd=e_fwd,
        speed_m_s=float(np.linalg.norm(disp) / 1000.0 / (t[j - 1] - t[i])),
        max_lateral_mm=float(np.nanmax(np.linalg.norm(lateral, axis=1))),
    )


def outside_walkway_fraction(
    trajectories: MarkerTrajectories, walking_pass: WalkingPass, walkway: Walkway
) -> float:
    """Fraction of a pass's samples whose pelvis is outside the walkway corridor."""
    n = trajectories.floor_normal
    t = trajectories.t_s
    sel = (t >= walking_pass.start_s) & (t <= walking_pass.end_s)
    p = horizontal(pelvis_mm(trajectories)[sel], n)
    a = horizontal(np.asarray(walkway.start_mm, dtype=np.float64), n)
    b = horizontal(np.asarray(walkway.end_mm, dtype=np.float64), n)
    axis = (b - a) / np.linalg.norm(b - a)
    rel = p - a
    along = rel @ axis
    lateral = np.linalg.norm(rel - along[:, None] * axis, axis=1)
    length = float(np.linalg.norm(b - a))
    inside = (lateral <= walkway.half_width_mm) & (along >= 0) & (along <= length)
    return float(1.0 - np.mean(inside)) if inside.size else 1.0
