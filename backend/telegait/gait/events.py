"""Gait events from a foot marker's height: Alg. 6 (inflection-point search) and its refinement.

Alg. 6 of Ye et al. (2016), as we read it (docs/gait.md, "Alg. 6"):

1. normalise the marker height to [0, 1] over the valid samples and quantise it in steps of
   ``gamma`` (level ``q = floor(u / gamma)``);
2. for the levels ``k = 0, 1, ...`` up to half the range, take the runs of samples with
   ``q <= k`` (the "ranges"); a run containing ranges of the previous level absorbs them (step 7-8:
   ranges inside the pool are merged), a run containing none seeds a new range;
3. an unlocked range end grows with the level; when growing it by one level would lengthen the
   range by less than ``xi`` (left) or ``phi`` (right) of its length, the curve is steep there and
   the end is locked where it is (steps 12-15): it is an inflection point;
4. a range whose two ends are locked (or one locked and the other at the start or end of the
   recording), longer than ``tau`` samples and satisfying step 18's level condition is a stance
   plateau; its boundaries are the inflection points, the highest sample between two plateaus
   is the local peak.

On the heel's height a plateau's start is the heel strike; on the toe's height its end is the toe
off (the toe stays on the floor during heel rise). Event times are sub-frame:

* ``"alg6"``: the time the curve crosses the boundary's quantisation level, linearly interpolated
  between the samples either side of the boundary;
* ``"alg6_contact"``: breakpoint regression around the Alg. 6 boundary: the height is modelled
  as the plateau's floor level plus a linear and quadratic rise on the swing side of a breakpoint
  and a free slope on the stance side; the breakpoint minimising the squared residual is the
  event. The marker sits a radius above the contact point, and so does the floor level, so the
  radius cancels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import nnls

from telegait.params import EventParams

_WINDOW_S = 0.25


@dataclass(frozen=True)
class Plateau:
    """A stance plateau of a marker height curve found by Alg. 6.

    ``start`` and ``stop`` are sample indices (half-open); ``*_locked`` says whether that end is an
    inflection point (False at the edge of the recording or next to a gap); ``*_level`` is the
    quantisation level the end was locked at.
    """

    start: int
    stop: int
    start_locked: bool
    stop_locked: bool
    start_level: int
    stop_level: int
    seed_level: int


@dataclass
class _Range:
    start: int
    stop: int
    seed_level: int
    start_locked: bool = False
    stop_locked: bool = False
    start_level: int = 0
    stop_level: int = 0


def quantise(height: NDArray[np.float64], level_resolution: float) -> NDArray[np.int64]:
    """Alg. 6 step 1: quantisation levels of the normalised curve, shape (K,); NaN -> -1.

    Examples
    --------
    >>> quantise(np.array([0.0, 5.0, 10.0, np.nan]), 0.25).tolist()
    [0, 2, 3, -1]
    """
    h = np.asarray(height, dtype=np.float64)
    valid = np.isfinite(h)
    lo, hi = np.min(h[valid]), np.max(h[valid])
    n_levels = int(np.ceil(1.0 / level_resolution - 1e-9))
    u = (h - lo) / max(hi - lo, 1e-12)
    q = np.full(h.shape, -1, dtype=np.int64)
    q[valid] = np.minimum(np.floor(u[valid] / level_resolution + 1e-9), n_levels - 1)
    return q


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    m = np.concatenate(([0], mask.astype(np.int8), [0]))
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def _grow(r: _Range, lo: int, hi: int, level: int, params: EventParams) -> None:
    """Steps 12-15: extend r's unlocked ends to [lo, hi), or lock an end that barely moves."""
    length = r.stop - r.start
    if not r.start_locked:
        if (r.start - lo) < params.left_clip_rate * length:
            r.start_locked, r.start_level = True, level - 1
        else:
            r.start = lo
    if not r.stop_locked:
        if (hi - r.stop) < params.right_clip_rate * length:
            r.stop_locked, r.stop_level = True, level - 1
        else:
            r.stop = hi


def find_plateaus(height: NDArray[np.float64], params: EventParams) -> list[Plateau]:
    """Alg. 6: stance plateaus of a marker's height above the floor.

    Parameters
    ----------
    height : ndarray of shape (K,)
        Marker height (any unit; it is normalised), uniformly sampled; NaN = missing.
    params : EventParams
        ``level_resolution`` (gamma), ``left_clip_rate`` (xi), ``right_clip_rate`` (phi),
        ``local_range_length`` (tau, samples).

    Returns
    -------
    list of Plateau
        In time order.

    Examples
    --------
    >>> h = np.r_[np.zeros(20), np.linspace(0, 100, 10), np.full(5, 100), np.linspace(100, 0, 10),
    ...           np.zeros(20)]
    >>> [(p.start, p.stop) for p in find_plateaus(h, EventParams())]
    [(0, 21), (44, 65)]
    """
    h = np.asarray(height, dtype=np.float64)
    if h.ndim != 1:
        raise ValueError(f"height must have shape (K,), got {h.shape}")
    if np.count_nonzero(np.isfinite(h)) < 2 * params.local_range_length + 2:
        return []
    q = quantise(h, params.level_resolution)
    valid = q >= 0
    n = h.size
    max_level = int(np.floor(0.5 / params.level_resolution))
    pool: list[_Range] = []
    for k in range(max_level + 1):
        new_pool: list[_Range] = []
        for a, b in _runs(valid & (q <= k)):
            inside = [r for r in pool if a <= r.start and r.stop <= b]
            if not inside:
                new_pool.append(_Range(a, b, seed_level=k))
                continue
            clusters = [[inside[0]]]
            for nxt in inside[1:]:
                if clusters[-1][-1].stop_locked or nxt.start_locked:
                    clusters.append([nxt])
                else:
                    clusters[-1].append(nxt)
            merged = [
                _Range(
                    c[0].start,
                    c[-1].stop,
                    min(x.seed_level for x in c),
                    c[0].start_locked,
                    c[-1].stop_locked,
                    c[0].start_level,
                    c[-1].stop_level,
                )
                for c in clusters
            ]
            for n_c, r in enumerate(merged):
                lo = a if n_c == 0 else merged[n_c - 1].stop
                hi = b if n_c == len(merged) - 1 else merged[n_c + 1].start
                _grow(r, lo, hi, k, params)
            new_pool.extend(merged)
        pool = new_pool
    plateaus = []
    for r in pool:
        at_start = r.start == 0
        at_end = r.stop == n
        left_ok = r.start_locked and not at_start and valid[r.start - 1]
        right_ok = r.stop_locked and not at_end and valid[r.stop]
        edge_ok = (at_start and right_ok) or (at_end and left_ok)
        if not ((left_ok and right_ok) or edge_ok):
            continue
        if r.stop - r.start <= params.local_range_length:
            continue
        # Step 18: min(lock levels) < 2 max(lock levels) - initial local peak (seed level).
        levels = (q[r.start], q[r.stop - 1])
        if not min(levels) < 2 * max(levels) - r.seed_level + 1:
            continue
        plateaus.append(
            Plateau(
                r.start,
                r.stop,
                bool(left_ok),
                bool(right_ok),
                r.start_level,
                r.stop_level,
                r.seed_level,
            )
        )
    return sorted(plateaus, key=lambda p: p.start)


def _crossing_s(
    t_s: NDArray[np.float64], h: NDArray[np.float64], i0: int, i1: int, level: float
) -> float:
    """Time the segment from sample i0 to i1 crosses ``level`` (linear interpolation)."""
    h0, h1 = h[i0], h[i1]
    if not (np.isfinite(h0) and np.isfinite(h1)) or h0 == h1:
        return float(t_s[i1] if abs(h1 - level) < abs(h0 - level) else t_s[i0])
    f = float(np.clip((level - h0) / (h1 - h0), 0.0, 1.0))
    return float(t_s[i0] + f * (t_s[i1] - t_s[i0]))


def _contact_s(
    t_s: NDArray[np.float64], h: NDArray[np.float64], plateau: Plateau, side: str, band_mm: float
) -> float | None:
    """Floor contact (``side="start"``) or lift-off (``"stop"``) by breakpoint regression.

    Near the plateau boundary the height is modelled as ``L + b s_in + c s_out + a s_out**2``
    with ``s_out`` the time outside the contact (before a strike, after a lift-off) and ``s_in``
    the time inside it, both zero beyond the breakpoint ``t0``; ``a, c >= 0`` (the marker comes
    down to, or goes up from, the floor), ``b`` free (the marker may rise or sink slightly while
    the foot rolls). ``t0`` minimises the squared residual on a 1 ms grid. The window spans
    ``_WINDOW_S`` either side of the boundary, keeping samples below ``band_mm`` above the
    plateau's floor level on the swing side.
    """
    inner = h[plateau.start : plateau.stop]
    floor = float(np.median(inner[np.isfinite(inner)]))
    b_idx = plateau.start if side == "start" else plateau.stop - 1
    tb = t_s[b_idx]
    mid_s = 0.5 * (t_s[plateau.start] + t_s[plateau.stop - 1])
    if side == "start":
        lo, hi = tb - _WINDOW_S, min(tb + _WINDOW_S, mid_s)
    else:
        lo, hi = max(tb - _WINDOW_S, mid_s), tb + _WINDOW_S
    sel = (t_s >= lo) & (t_s <= hi) & np.isfinite(h)
    swing_side = (t_s < tb) if side == "start" else (t_s > tb)
    sel &= ~swing_side | (h - floor <= band_mm)
    idx = np.flatnonzero(sel)
    if idx.size < 6:
        return None
    tt, hh = t_s[idx], h[idx] - np.min(h[idx])
    best, best_t0 = np.inf, None
    for t0 in np.arange(tt[0], tt[-1], 0.001):
        before, after = np.maximum(t0 - tt, 0.0), np.maximum(tt - t0, 0.0)
        s_out, s_in = (before, after) if side == "start" else (after, before)
        design = np.stack([np.ones_like(tt), s_in, -s_in, s_out, s_out**2], axis=1)
        coef, rnorm = nnls(design, hh)
        if coef[3] + coef[4] <= 0:
            continue
        if rnorm < best:
            best, best_t0 = rnorm, float(t0)
    return best_t0


def plateau_event_s(
    t_s: NDArray[np.float64],
    height_mm: NDArray[np.float64],
    plateau: Plateau,
    side: str,
    *,
    method: str,
    level_resolution: float,
    contact_band_mm: float,
) -> float:
    """Sub-frame time of a plateau boundary (``side`` = "start" or "stop"), s.

    ``method`` is ``"alg6"`` (crossing of the boundary's quantisation level) or
    ``"alg6_contact"`` (breakpoint regression, falling back to ``"alg6"`` when fewer than six
    samples lie in the fitting window).
    """
    if side not in ("start", "stop"):
        raise ValueError(f"side must be 'start' or 'stop', got {side!r}")
    if method not in ("alg6", "alg6_contact"):
        raise ValueError(f"method must be 'alg6' or 'alg6_contact', got {method!r}")
    if method == "alg6_contact":
        t = _contact_s(t_s, height_mm, plateau, side, contact_band_mm)
        if t is not None:
            return t
    valid = np.isfinite(height_mm)
    lo = float(np.min(height_mm[valid]))
    span = float(np.max(height_mm[valid])) - lo
    if side == "start":
        i_in, i_out = plateau.start, plateau.start - 1
    else:
        i_in, i_out = plateau.stop - 1, plateau.stop
    level = lo + (quantise(height_mm, level_resolution)[i_in] + 1) * level_resolution * span
    return _crossing_s(t_s, height_mm, i_out, i_in, level)


@dataclass(frozen=True)
class FootEvents:
    """Events of one foot: heel strikes with their heel plateau, and toe offs (s)."""

    heel_strike_s: NDArray[np.float64]
    heel_rise_s: NDArray[np.float64]
    heel_plateaus: tuple[tuple[int, int], ...]
    toe_off_s: NDArray[np.float64]


def detect_events(
    t_s: NDArray[np.float64],
    heel_height_mm: NDArray[np.float64],
    toe_height_mm: NDArray[np.float64],
    params: EventParams,
    *,
    method: str,
    contact_band_mm: float,
) -> FootEvents:
    """Heel strikes and toe offs of one foot from its marker heights.

    Parameters
    ----------
    t_s : ndarray of shape (K,)
        Uniform sample times (the 100 Hz resampled grid), s.
    heel_height_mm, toe_height_mm : ndarray of shape (K,)
        Heights above the floor, mm.
    params : EventParams
    method : {"alg6", "alg6_contact"}
    contact_band_mm : float

    Returns
    -------
    FootEvents
        Heel strikes (starts of heel plateaus, with the plateau's end as heel rise, NaN when the
        end is not an inflection point) and toe offs (ends of toe plateaus), in time order. Only
        inflection points (locked plateau ends next to measured samples) produce events.

    Examples
    --------
    >>> t = np.arange(300) / 100.0
    >>> h = 100.0 * np.clip(np.sin(2 * np.pi * (t - 0.2)), 0, None)
    >>> ev = detect_events(t, h, h, EventParams(), method="alg6_contact", contact_band_mm=5)
    >>> np.round(ev.heel_strike_s, 1).tolist(), np.round(ev.toe_off_s, 1).tolist()
    ([0.7, 1.7, 2.7], [0.2, 1.2, 2.2])
    """
    if method not in ("alg6", "alg6_contact"):
        raise ValueError(f"method must be 'alg6' or 'alg6_contact', got {method!r}")
    t_s = np.asarray(t_s, dtype=np.float64)
    heel = np.asarray(heel_height_mm, dtype=np.float64)
    toe = np.asarray(toe_height_mm, dtype=np.float64)
    if heel.shape != t_s.shape or toe.shape != t_s.shape:
        raise ValueError(
            f"heel_height_mm and toe_height_mm must have shape {t_s.shape}, "
            f"got {heel.shape} and {toe.shape}"
        )
    kw = dict(
        method=method, level_resolution=params.level_resolution, contact_band_mm=contact_band_mm
    )
    heel_plateaus = [p for p in find_plateaus(heel, params) if p.start_locked]
    hs = [plateau_event_s(t_s, heel, p, "start", **kw) for p in heel_plateaus]
    rise = [
        plateau_event_s(t_s, heel, p, "stop", **kw) if p.stop_locked else np.nan
        for p in heel_plateaus
    ]
    to = [
        plateau_event_s(t_s, toe, p, "stop", **kw)
        for p in find_plateaus(toe, params)
        if p.stop_locked
    ]
    return FootEvents(
        heel_strike_s=np.asarray(hs, dtype=np.float64),
        heel_rise_s=np.asarray(rise, dtype=np.float64),
        heel_plateaus=tuple((p.start, p.stop) for p in heel_plateaus),
        toe_off_s=np.asarray(sorted(to), dtype=np.float64),
    )
