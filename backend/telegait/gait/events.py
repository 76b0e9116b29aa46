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
* ``"alg6_foot"``: the same, on the heights of the foot's two rocker points instead of the
  markers (:func:`contact_point_heights_mm`). The foot is a rigid body carrying the HEEL and TOE
  markers; it turns about a fixed heel point from heel strike to foot flat and about a fixed
  forefoot point from heel rise to toe off (the heel and forefoot rockers). Both points are
  found from the data (the foot-frame points that stay still during those rotations), so the
  marker placement need not be known. Their heights are flat for the whole contact, with a kink
  at heel strike and toe off, where the markers' own heights are not: the posterior heel marker
  dips while the dorsiflexed foot lands, and a toe marker behind the toe tip rises from heel
  rise on.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import nnls

from telegait.params import EventParams

METHODS = ("alg6", "alg6_contact", "alg6_foot")
_DEFAULT = EventParams()  # the defaults of the public functions' keyword arguments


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


@dataclass(frozen=True)
class FootModel:
    """The rocker points of one foot in its marker frame, and the samples they were fitted on.

    A point ``(a_mm, b_mm)`` of the foot frame is ``heel + a_mm e1 + b_mm e2``, with ``e1`` the
    unit vector from the HEEL to the TOE marker and ``e2`` the unit vector perpendicular to it in
    the vertical plane through both, pointing up (:func:`foot_frame`).
    """

    heel_point_mm: tuple[float, float]
    toe_point_mm: tuple[float, float]
    n_heel_samples: int
    n_toe_samples: int


def foot_frame(
    heel_xyz_mm: NDArray[np.float64],
    toe_xyz_mm: NDArray[np.float64],
    floor_normal: NDArray[np.float64],
    lateral: NDArray[np.float64] | None = None,
    *,
    max_axis_deviation_deg: float | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Axes ``e1`` (heel to toe marker) and ``e2`` (up, in the vertical plane of e1), (K, 3) each.

    With ``lateral`` (K, 3) (unit horizontal vectors across the walking direction, either
    sign), ``e1`` is the heel-to-toe direction projected onto the sagittal plane: a TOE marker
    on the side of the foot (the 5th metatarsal head) is offset laterally from the foot's long
    axis, which otherwise tilts ``e1`` by a pitch-dependent amount and makes the frame
    non-rigid. The projection is only made where ``lateral`` can be the foot's pitch axis: where
    the horizontal heel-to-toe direction is more than ``max_axis_deviation_deg`` (default
    ``EventParams().max_foot_axis_deviation_deg``) off the plane normal to it (a turn, or a
    lateral axis from the pelvis velocity that points along the walk at the start of a pass),
    or ``lateral`` is NaN, projecting would shrink the foot's long axis towards nothing and the
    frame would tumble; there ``e1`` is the heel-to-toe direction itself.

    Examples
    --------
    >>> e1, e2 = foot_frame(np.zeros((1, 3)), np.array([[3.0, 0, 4.0]]), np.array([0, 0, 1.0]))
    >>> e1.round(2).tolist(), e2.round(2).tolist()
    ([[0.6, 0.0, 0.8]], [[-0.8, 0.0, 0.6]])

    A lateral axis along the foot is no pitch axis: the heel-to-toe direction is kept.

    >>> heel, toe = np.zeros((2, 3)), np.array([[200.0, 30, 0], [200.0, 30, 0]])
    >>> lat = np.array([[0.0, 1, 0], [1.0, 0, 0]])
    >>> e1, _ = foot_frame(heel, toe, np.array([0, 0, 1.0]), lat)
    >>> e1.round(2).tolist()
    [[1.0, 0.0, 0.0], [0.99, 0.15, 0.0]]
    """
    if max_axis_deviation_deg is None:
        max_axis_deviation_deg = EventParams().max_foot_axis_deviation_deg
    n = np.asarray(floor_normal, dtype=np.float64)
    d = np.asarray(toe_xyz_mm, dtype=np.float64) - np.asarray(heel_xyz_mm, dtype=np.float64)
    if lateral is not None:
        lat = np.asarray(lateral, dtype=np.float64)
        along = np.sum(d * lat, axis=-1, keepdims=True)
        horizontal_mm = np.linalg.norm(d - (d @ n)[:, None] * n, axis=-1)
        # NaN (a marker or the axis missing) compares False: no projection
        with np.errstate(invalid="ignore"):
            sin_max = np.sin(np.deg2rad(max_axis_deviation_deg))
            pitch_axis = np.abs(along[:, 0]) <= sin_max * horizontal_mm
        d = np.where(pitch_axis[:, None], d - along * lat, d)
    e1 = d / np.linalg.norm(d, axis=-1, keepdims=True)
    up = n - (e1 @ n)[:, None] * e1
    e2 = up / np.linalg.norm(up, axis=-1, keepdims=True)
    return e1, e2


def _fit_still_point(
    feet: list[list[NDArray[np.float64]]],
    windows: list[tuple[int, NDArray[np.int64]]],
) -> tuple[float, float] | None:
    """Foot-frame point (a, b) whose world position is the most constant inside each window.

    ``feet`` holds (heel_xyz_mm, e1, e2) per foot, ``windows`` (foot index, sample indices).
    Least squares of ``heel_k + a e1_k + b e2_k - c_j`` over the samples k of window j, with one
    free position ``c_j`` per window (eliminated by centring each window). Windows the rigid
    rotation does not explain (a contact window that caught swing samples, a foot that slid, a
    mislabelled heel) are left out twice: first those whose residual at the median of the
    windows' own points is over twice the windows' median, then those over twice it at the
    joint fit. (With the joint fit alone, one walk's heel point came out 13.8 mm ahead of the
    HEEL marker against 48.5 on its truth.)
    """
    rows = []
    for i, w in windows:
        heel_xyz_mm, e1, e2 = feet[i]
        ok = w[np.all(np.isfinite(heel_xyz_mm[w]), axis=1) & np.all(np.isfinite(e1[w]), axis=1)]
        if ok.size < 3:
            continue
        h, u, v = heel_xyz_mm[ok], e1[ok], e2[ok]
        design = np.stack([(u - u.mean(0)).ravel(), (v - v.mean(0)).ravel()], axis=1)
        rows.append((design, -(h - h.mean(0)).ravel()))
    own = [np.linalg.lstsq(d, r, rcond=None)[0] for d, r in rows if np.linalg.matrix_rank(d) == 2]
    if len(own) >= 3:
        centre = np.median(np.array(own), axis=0)
        rms = np.array([np.sqrt(np.mean((d @ centre - r) ** 2)) for d, r in rows])
        rows = [row for row, e in zip(rows, rms, strict=True) if e <= 2.0 * np.median(rms)]
    point = None
    for _ in range(2):
        if not rows:
            return None
        design = np.concatenate([d for d, _ in rows])
        y = np.concatenate([r for _, r in rows])
        if np.linalg.matrix_rank(design) < 2:
            return None
        point, *_ = np.linalg.lstsq(design, y, rcond=None)
        rms = np.array([np.sqrt(np.mean((d @ point - r) ** 2)) for d, r in rows])
        rows = [row for row, e in zip(rows, rms, strict=True) if e <= 2.0 * np.median(rms)]
    return float(point[0]), float(point[1])


def _fit_rocker_point(
    feet: list[list[NDArray[np.float64]]],
    windows: list[tuple[int, NDArray[np.int64]]],
    marker_mm: tuple[float, float],
    max_offset_mm: float,
) -> tuple[tuple[float, float], int]:
    """The still point of ``windows`` (:func:`_fit_still_point`) and its sample count, if it
    lies within ``max_offset_mm`` of its marker's foot-frame point ``marker_mm``.

    All feet first; where that point is off (one foot's windows are no rotation about a
    still point: on a hemiparetic bench walk the paretic foot's windows pulled the forefoot
    point of both feet to 43 mm ahead of the HEEL marker), each foot alone, the one with more
    samples first; else the marker itself, with no samples.
    """
    per_foot = sorted(
        ([w for w in windows if w[0] == i] for i in range(len(feet))),
        key=lambda ws: -sum(w.size for _, w in ws),
    )
    for ws in [windows, *per_foot] if len(feet) > 1 else [windows]:
        point = _fit_still_point(feet, ws)
        if point is not None and np.hypot(*np.subtract(point, marker_mm)) <= max_offset_mm:
            return point, sum(w.size for _, w in ws)
    return marker_mm, 0


def _point_height_mm(
    heel_h: NDArray[np.float64],
    e1_h: NDArray[np.float64],
    e2_h: NDArray[np.float64],
    point: tuple[float, float],
) -> NDArray[np.float64]:
    return heel_h + point[0] * e1_h + point[1] * e2_h


def _window(t_s: NDArray[np.float64], lo_s: float, hi_s: float) -> NDArray[np.int64]:
    return np.flatnonzero((t_s >= lo_s) & (t_s <= hi_s))


def _foot_axes(
    heel: NDArray[np.float64],
    toe: NDArray[np.float64],
    n: NDArray[np.float64],
    offset: float,
    lateral: NDArray[np.float64] | None = None,
    max_axis_deviation_deg: float | None = None,
) -> tuple[NDArray[np.float64], ...]:
    with np.errstate(invalid="ignore"):
        e1, e2 = foot_frame(heel, toe, n, lateral, max_axis_deviation_deg=max_axis_deviation_deg)
    return e1, e2, heel @ n + offset, e1 @ n, e2 @ n


def fit_foot_model(
    t_s: NDArray[np.float64],
    feet: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
    floor_normal: NDArray[np.float64],
    floor_offset_mm: float,
    params: EventParams,
    *,
    contact_band_mm: float,
    n_iterations: int = 3,
    lateral: NDArray[np.float64] | None = None,
) -> FootModel:
    """The heel and forefoot rocker points of the feet, shared by all ``feet`` (same markers).

    The heel rocker point is the foot-frame point that stays still from heel strike to foot
    flat, the forefoot rocker point the one that stays still from heel rise to toe off
    (least squares over all those samples, one free position per contact). The windows start
    from Alg. 6 on the heel marker (heel strike at a plateau's start, heel rise at its end) and
    are re-centred on the events of the fitted points ``n_iterations`` times: heel windows
    [HS + 20 ms, min(HS + 250 ms, heel rise)], forefoot windows [heel rise, TO - 20 ms] (at
    first [heel rise, heel rise + 80 ms]). Both feet share the points, so a foot that barely
    rotates (a flat-footed landing) borrows them from the other. Where a point cannot be
    fitted (no rotating samples), or the fitted point lies farther than
    ``params.max_rocker_offset_share`` of the HEEL-TOE distance from its marker (windows that
    are no rotation about a still point) and neither foot alone gives a nearer one, the marker
    itself is used.

    Parameters
    ----------
    t_s : ndarray of shape (K,)
        Uniform sample times, s.
    feet : list of (heel_xyz_mm, toe_xyz_mm)
        HEEL and TOE marker positions of each foot, ndarray of shape (K, 3) each, mm, NaN =
        missing.
    floor_normal : ndarray of shape (3,)
        Unit floor normal, up.
    floor_offset_mm : float
    params : EventParams
    contact_band_mm : float
        As in :func:`detect_events`.
    n_iterations : int
    lateral : ndarray of shape (K, 3), optional
        Unit horizontal vectors across the walking direction (:func:`foot_frame`).

    Returns
    -------
    FootModel

    Examples
    --------
    Without a single locked heel plateau nothing rotates in stance, and the markers themselves
    are the points (tests/gait/test_events.py fits them on a walking foot):

    >>> t = np.arange(50) / 100.0
    >>> heel, toe = np.zeros((50, 3)), np.tile([200.0, 0, 0], (50, 1))
    >>> fit_foot_model(t, [(heel, toe)], np.array([0, 0, 1.0]), 0.0, EventParams(),
    ...                contact_band_mm=30)  # doctest: +NORMALIZE_WHITESPACE
    FootModel(heel_point_mm=(0.0, 0.0), toe_point_mm=(200.0, 0.0), n_heel_samples=0,
              n_toe_samples=0)
    """
    t_s = np.asarray(t_s, dtype=np.float64)
    n = np.asarray(floor_normal, dtype=np.float64)
    data = []
    for heel_xyz, toe_xyz in feet:
        heel = np.asarray(heel_xyz, dtype=np.float64)
        toe = np.asarray(toe_xyz, dtype=np.float64)
        if heel.shape != (t_s.size, 3) or toe.shape != (t_s.size, 3):
            raise ValueError(
                f"feet must hold (heel_xyz_mm, toe_xyz_mm) of shape ({t_s.size}, 3), "
                f"got {heel.shape} and {toe.shape}"
            )
        e1, e2, heel_h, e1_h, e2_h = _foot_axes(
            heel, toe, n, floor_offset_mm, lateral, params.max_foot_axis_deviation_deg
        )
        ps = [p for p in find_plateaus(heel_h, params) if p.start_locked and p.stop_locked]
        hs = [float(t_s[p.start]) for p in ps]
        rise, to = _initial_rise_and_toe_off(t_s, heel_h, toe, hs, params)
        data.append([heel, e1, e2, heel_h, e1_h, e2_h, hs, rise, to])
    marker_len = [np.nanmedian(np.linalg.norm(f[1] - f[0], axis=1)) for f in feet]
    heel_marker = (0.0, 0.0)
    toe_marker = (float(np.nanmedian(marker_len)) if marker_len else 0.0, 0.0)
    heel_pt, toe_pt, n_heel, n_toe = heel_marker, toe_marker, 0, 0
    kw = dict(method="alg6_foot", contact_band_mm=contact_band_mm)
    for _ in range(n_iterations):
        heel_w: list[tuple[int, NDArray[np.int64]]] = []
        toe_w: list[tuple[int, NDArray[np.int64]]] = []
        for i, (_, _, _, _, _, _, hs, rise, to) in enumerate(data):
            heel_w += [
                (i, _window(t_s, h + 0.02, min(h + 0.25, r))) for h, r in zip(hs, rise, strict=True)
            ]
            toe_w += [(i, _window(t_s, r, o - 0.02)) for r, o in zip(rise, to, strict=True)]
        max_offset_mm = params.max_rocker_offset_share * toe_marker[0]
        feet3 = [d[:3] for d in data]
        heel_pt, n_heel = _fit_rocker_point(feet3, heel_w, heel_marker, max_offset_mm)
        toe_pt, n_toe = _fit_rocker_point(feet3, toe_w, toe_marker, max_offset_mm)
        for d in data:
            _, _, _, heel_h, e1_h, e2_h, hs, rise, to = d
            ev = detect_events(
                t_s,
                _point_height_mm(heel_h, e1_h, e2_h, heel_pt),
                _point_height_mm(heel_h, e1_h, e2_h, toe_pt),
                params,
                **kw,
            )
            d[6] = [_nearest(ev.heel_strike_s, h, 0.15) for h in hs]
            d[8] = [_next_after(ev.toe_off_s, r, o) for r, o in zip(rise, to, strict=True)]
    return FootModel(heel_pt, toe_pt, n_heel, n_toe)


def _initial_rise_and_toe_off(
    t_s: NDArray[np.float64],
    heel_h: NDArray[np.float64],
    toe_xyz: NDArray[np.float64],
    hs: list[float],
    params: EventParams,
) -> tuple[list[float], list[float]]:
    """First guesses of heel rise and toe off after each heel strike, from the markers.

    Heel rise: the heel marker first rises ``params.heel_rise_mm`` above its level 150-300 ms
    after the strike (foot flat). Toe off: the TOE marker's speed first exceeds
    ``params.toe_lift_speed_mm_s`` after heel rise (it barely moves while the foot rolls about
    the forefoot), else heel rise + 80 ms.
    """
    speed = np.linalg.norm(np.gradient(toe_xyz, t_s, axis=0), axis=1)
    rise, to = [], []
    for h in hs:
        flat = (t_s >= h + 0.15) & (t_s <= h + 0.3) & np.isfinite(heel_h)
        if np.count_nonzero(flat) < 3:
            rise.append(h + 0.3)
            to.append(h + 0.38)
            continue
        level = float(np.median(heel_h[flat]))
        up = np.flatnonzero((t_s > h + 0.15) & (heel_h > level + params.heel_rise_mm))
        r = float(t_s[up[0]]) if up.size else h + 0.3
        fast = np.flatnonzero((t_s > r) & (speed > params.toe_lift_speed_mm_s))
        rise.append(r)
        to.append(float(t_s[fast[0]]) if fast.size and t_s[fast[0]] < r + 0.6 else r + 0.08)
    return rise, to


def contact_point_heights_mm(
    heel_xyz_mm: NDArray[np.float64],
    toe_xyz_mm: NDArray[np.float64],
    floor_normal: NDArray[np.float64],
    floor_offset_mm: float,
    model: FootModel,
    lateral: NDArray[np.float64] | None = None,
    *,
    max_axis_deviation_deg: float | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Heights of the heel and forefoot rocker points of ``model`` above the floor, mm.

    Parameters
    ----------
    heel_xyz_mm, toe_xyz_mm : ndarray of shape (K, 3)
        HEEL and TOE marker positions, mm; NaN = missing.
    floor_normal : ndarray of shape (3,)
    floor_offset_mm : float
    model : FootModel
    lateral : ndarray of shape (K, 3), optional
    max_axis_deviation_deg : float, optional
        As in :func:`foot_frame`.

    Returns
    -------
    heel_height_mm, toe_height_mm : ndarray of shape (K,)
        NaN where either marker is missing.

    Examples
    --------
    >>> m = FootModel((50.0, 0.0), (250.0, -10.0), 0, 0)
    >>> hh, th = contact_point_heights_mm(np.array([[0, 0, 40.0]]), np.array([[200, 0, 40.0]]),
    ...                                   np.array([0, 0, 1.0]), 0.0, m)
    >>> hh.tolist(), th.tolist()
    ([40.0], [30.0])
    """
    heel = np.asarray(heel_xyz_mm, dtype=np.float64)
    toe = np.asarray(toe_xyz_mm, dtype=np.float64)
    if heel.ndim != 2 or heel.shape[1] != 3 or toe.shape != heel.shape:
        raise ValueError(
            f"heel_xyz_mm and toe_xyz_mm must have the same shape (K, 3), "
            f"got {heel.shape} and {toe.shape}"
        )
    n = np.asarray(floor_normal, dtype=np.float64)
    _, _, heel_h, e1_h, e2_h = _foot_axes(
        heel, toe, n, floor_offset_mm, lateral, max_axis_deviation_deg
    )
    return (
        _point_height_mm(heel_h, e1_h, e2_h, model.heel_point_mm),
        _point_height_mm(heel_h, e1_h, e2_h, model.toe_point_mm),
    )


def rocker_points_xyz_mm(
    heel_xyz_mm: NDArray[np.float64],
    toe_xyz_mm: NDArray[np.float64],
    floor_normal: NDArray[np.float64],
    model: FootModel,
    lateral: NDArray[np.float64] | None = None,
    *,
    max_axis_deviation_deg: float | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World positions (K, 3) of the heel and forefoot rocker points of ``model``, mm.

    NaN where either marker is missing; ``lateral`` and ``max_axis_deviation_deg`` as in
    :func:`foot_frame`.

    Examples
    --------
    >>> m = FootModel((50.0, 0.0), (250.0, -10.0), 0, 0)
    >>> hp, tp = rocker_points_xyz_mm(np.array([[0, 0, 40.0]]), np.array([[200, 0, 40.0]]),
    ...                               np.array([0, 0, 1.0]), m)
    >>> hp.tolist(), tp.tolist()
    ([[50.0, 0.0, 40.0]], [[250.0, 0.0, 30.0]])
    """
    heel = np.asarray(heel_xyz_mm, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        e1, e2 = foot_frame(
            heel, toe_xyz_mm, floor_normal, lateral, max_axis_deviation_deg=max_axis_deviation_deg
        )
    (ha, hb), (ta, tb) = model.heel_point_mm, model.toe_point_mm
    return heel + ha * e1 + hb * e2, heel + ta * e1 + tb * e2


def _nearest_or_none(times: NDArray[np.float64], t: float, max_s: float) -> float | None:
    if times.size == 0:
        return None
    i = int(np.argmin(np.abs(times - t)))
    return float(times[i]) if abs(times[i] - t) <= max_s else None


def _nearest(times: NDArray[np.float64], t: float, max_s: float) -> float:
    if times.size == 0:
        return t
    i = int(np.argmin(np.abs(times - t)))
    return float(times[i]) if abs(times[i] - t) <= max_s else t


def _next_after(times: NDArray[np.float64], t: float, default: float) -> float:
    later = times[(times > t) & (times < t + 0.6)]
    return float(later[0]) if later.size else default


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
    t_s: NDArray[np.float64],
    h: NDArray[np.float64],
    plateau: Plateau,
    side: str,
    band_mm: float,
    window_s: float,
) -> float | None:
    """Floor contact (``side="start"``) or lift-off (``"stop"``) by breakpoint regression.

    Near the plateau boundary the height is modelled as ``L + b s_in + c s_out + a s_out**2``
    with ``s_out`` the time outside the contact (before a strike, after a lift-off) and ``s_in``
    the time inside it, both zero beyond the breakpoint ``t0``; ``a, c >= 0`` (the marker comes
    down to, or goes up from, the floor), ``b`` free (the marker may rise or sink slightly while
    the foot rolls). ``t0`` minimises the squared residual on a 1 ms grid. The window spans
    ``window_s`` either side of the boundary, keeping samples below ``band_mm`` above the
    plateau's floor level on the swing side.
    """
    inner = h[plateau.start : plateau.stop]
    floor = float(np.median(inner[np.isfinite(inner)]))
    b_idx = plateau.start if side == "start" else plateau.stop - 1
    tb = t_s[b_idx]
    mid_s = 0.5 * (t_s[plateau.start] + t_s[plateau.stop - 1])
    if side == "start":
        lo, hi = tb - window_s, min(tb + window_s, mid_s)
    else:
        lo, hi = max(tb - window_s, mid_s), tb + window_s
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


def _kink_s(
    t_s: NDArray[np.float64],
    h: NDArray[np.float64],
    plateau: Plateau,
    side: str,
    band_mm: float,
    window_s: float,
) -> float | None:
    """Floor contact (``side="start"``) or lift-off (``"stop"``) of a point that is still in stance.

    The stance level ``L`` is the median over the 150 ms of the plateau next to the boundary; the
    height is modelled as ``L`` inside the contact and ``L + c s + a s**2`` outside it (``s`` the
    time from the breakpoint, ``a, c >= 0``), fitted to the samples within ``window_s`` of the
    boundary and at most ``band_mm`` above ``L``. The breakpoint minimising the squared residual
    (1 ms grid, within 100 ms of the boundary) is the event.
    """
    tb = t_s[plateau.start] if side == "start" else t_s[plateau.stop - 1]
    near = (t_s >= tb) & (t_s <= tb + 0.15) if side == "start" else (t_s <= tb) & (t_s >= tb - 0.15)
    near &= np.isfinite(h)
    if np.count_nonzero(near) < 3:
        return None
    level = float(np.median(h[near]))
    sel = np.isfinite(h) & (np.abs(t_s - tb) <= window_s) & (h - level <= band_mm)
    idx = np.flatnonzero(sel)
    if idx.size < 6:
        return None
    tt, hh = t_s[idx], h[idx] - level
    t0 = np.arange(tb - 0.1, tb + 0.1, 0.001)
    sign = 1.0 if side == "start" else -1.0
    s_out = np.maximum(sign * (t0[:, None] - tt[None, :]), 0.0)
    fit = np.count_nonzero(s_out > 0, axis=1) >= 2
    if not fit.any():
        return None
    rnorm = nonnegative_two_term_residual(s_out[fit], hh)
    return float(t0[fit][np.argmin(rnorm)])


def nonnegative_two_term_residual(
    s: NDArray[np.float64], y: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Residual norm of ``min ||c s + a s**2 - y||`` over ``c, a >= 0``, for each row of ``s``.

    The two-column non-negative least squares of :func:`_kink_s` in closed form, for many
    breakpoints at once: the unconstrained solution where both coefficients are positive, else
    the better of the two one-term fits (each clipped at zero). Equals
    ``scipy.optimize.nnls(np.stack([s_g, s_g**2], axis=1), y)[1]`` per row to round-off.

    Parameters
    ----------
    s : ndarray of shape (G, N)
        Per breakpoint g, the time from it on the moving side of each sample (0 on the other
        side), s; at least two non-zero entries per row.
    y : ndarray of shape (N,)
        Heights above the stance level, mm.

    Returns
    -------
    ndarray of shape (G,)
        Residual norms, mm.

    Examples
    --------
    >>> s = np.array([[0.0, 0.01, 0.02, 0.03]])
    >>> y = 500 * s[0] + 2000 * s[0] ** 2
    >>> bool(nonnegative_two_term_residual(s, y)[0] < 1e-9)
    True
    """
    s2 = s * s
    g11, g12, g22 = np.sum(s2, axis=1), np.sum(s2 * s, axis=1), np.sum(s2 * s2, axis=1)
    b1, b2 = s @ y, s2 @ y
    det = g11 * g22 - g12 * g12

    def norm(c: NDArray[np.float64], a: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.linalg.norm(y[None, :] - c[:, None] * s - a[:, None] * s2, axis=1)

    with np.errstate(invalid="ignore", divide="ignore"):
        c_both, a_both = (g22 * b1 - g12 * b2) / det, (g11 * b2 - g12 * b1) / det
        c_only, a_only = np.maximum(b1 / g11, 0.0), np.maximum(b2 / g22, 0.0)
        zero = np.zeros_like(c_only)
        best = np.minimum(norm(c_only, zero), norm(zero, a_only))
        interior = (c_both > 0) & (a_both > 0)
        return np.where(interior, norm(c_both, a_both), best)


def plateau_event_s(
    t_s: NDArray[np.float64],
    height_mm: NDArray[np.float64],
    plateau: Plateau,
    side: str,
    *,
    method: str,
    level_resolution: float,
    contact_band_mm: float,
    window_s: float = _DEFAULT.boundary_window_s,
) -> float:
    """Sub-frame time of a plateau boundary (``side`` = "start" or "stop"), s.

    ``method`` is ``"alg6"`` (crossing of the boundary's quantisation level), ``"alg6_contact"``
    (breakpoint regression with a free stance-side slope) or ``"alg6_foot"`` (breakpoint
    regression with a flat stance side, for the heights of points that are still in stance:
    :func:`contact_point_heights_mm`); both regressions fall back to ``"alg6"`` when fewer than
    six samples lie in the fitting window.
    """
    if side not in ("start", "stop"):
        raise ValueError(f"side must be 'start' or 'stop', got {side!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if method != "alg6":
        fit = _contact_s if method == "alg6_contact" else _kink_s
        t = fit(t_s, height_mm, plateau, side, contact_band_mm, window_s)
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


def _on_floor(h: NDArray[np.float64], plateaus: list[Plateau], band_mm: float) -> list[Plateau]:
    """Plateaus whose median height is within ``band_mm`` of the floor level.

    The floor level is the curve's 5th percentile: a swing-phase dip of the curve (a local
    minimum well above the floor) is no stance.
    """
    if not plateaus:
        return []
    med = np.array([np.nanmedian(h[p.start : p.stop]) for p in plateaus])
    floor = float(np.nanpercentile(h, 5))
    return [p for p, m in zip(plateaus, med, strict=True) if m <= floor + 0.5 * band_mm]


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
    method : {"alg6", "alg6_contact", "alg6_foot"}
        ``"alg6_foot"`` expects the heights of the heel and forefoot rocker points
        (:func:`contact_point_heights_mm`) rather than of the markers.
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
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    t_s = np.asarray(t_s, dtype=np.float64)
    heel = np.asarray(heel_height_mm, dtype=np.float64)
    toe = np.asarray(toe_height_mm, dtype=np.float64)
    if heel.shape != t_s.shape or toe.shape != t_s.shape:
        raise ValueError(
            f"heel_height_mm and toe_height_mm must have shape {t_s.shape}, "
            f"got {heel.shape} and {toe.shape}"
        )
    kw = dict(
        method=method,
        level_resolution=params.level_resolution,
        contact_band_mm=contact_band_mm,
        window_s=params.boundary_window_s,
    )
    heel_plateaus = [p for p in find_plateaus(heel, params) if p.start_locked]
    hs = [plateau_event_s(t_s, heel, p, "start", **kw) for p in heel_plateaus]
    rise = [
        plateau_event_s(t_s, heel, p, "stop", **kw) if p.stop_locked else np.nan
        for p in heel_plateaus
    ]
    to = [
        plateau_event_s(t_s, toe, p, "stop", **kw)
        for p in _on_floor(toe, find_plateaus(toe, params), contact_band_mm)
        if p.stop_locked
    ]
    return FootEvents(
        heel_strike_s=np.asarray(hs, dtype=np.float64),
        heel_rise_s=np.asarray(rise, dtype=np.float64),
        heel_plateaus=tuple((p.start, p.stop) for p in heel_plateaus),
        toe_off_s=np.asarray(sorted(to), dtype=np.float64),
    )


# The kink search's schedule: three passes of decreasing half-width around the estimate, s.
_KINK_SEARCH_S = (0.06, 0.03, 0.015)


class KinkFit(NamedTuple):
    """A breakpoint fit of :func:`kink_fit`: the time, the residual sum of squares (mm^2), the
    number of fitted values (samples x coordinates) and of coefficients."""

    t_s: float
    rss_mm2: float
    n_values: int
    n_coefficients: int

    @property
    def bic(self) -> float:
        """Bayesian information criterion of the fit (Gaussian residuals)."""
        n = self.n_values
        return n * np.log(max(self.rss_mm2, 1e-12) / n) + self.n_coefficients * np.log(n)


def kink_time_s(
    t_s: NDArray[np.float64],
    xyz_mm: NDArray[np.float64],
    t_guess_s: float,
    side: str,
    *,
    swing_s: float = _DEFAULT.kink_swing_s,
    stance_s: float = _DEFAULT.kink_stance_s,
    degree: int = _DEFAULT.kink_degree,
    stance: str = "still",
    rolling_max_shift_s: float = np.inf,
) -> float | None:
    """Sub-frame time a point comes to rest (``side="start"``) or starts moving (``"stop"``).

    Two-segment model of the 3D trajectory: constant position ``c`` on the stance side of the
    breakpoint ``t0`` and ``c + v s + a s**2`` on the swing side (``s`` = time from ``t0``, per
    coordinate, ``v`` and ``a`` free), fitted by linear least squares to the samples from
    ``swing_s`` before to ``stance_s`` after the current estimate (mirrored for ``"stop"``); the
    ``t0`` minimising the residual on a 1 ms grid is the next estimate (three passes of
    decreasing search width). Position is continuous at ``t0`` and the velocity jumps, so the
    breakpoint is sharp where the point moves fast next to its contact (a heel or forefoot
    rocker point, whose forward speed is 1-3 m/s 50 ms before a strike or after a lift-off).
    ``stance="rolling"``: the stance side moves at a constant velocity instead of standing
    still (``c + w r``, ``r`` = time to ``t0``: the forefoot rolls over the metatarsal heads
    before it lifts); ``"either"``: both are fitted and the rolling one is kept where its BIC
    is lower and its time within ``rolling_max_shift_s`` of the still one's (a slope can take
    up the first swing samples and move the breakpoint by a frame or more in noise).

    Returns None when fewer than 4 samples lie on either side.

    Examples
    --------
    >>> t = np.arange(0, 0.4, 0.01)
    >>> x = np.where(t < 0.2031, 2000 * (0.2031 - t) ** 2 + 800 * (0.2031 - t), 0.0)
    >>> xyz = np.stack([x, 0 * t, 0 * t], axis=1)
    >>> round(kink_time_s(t, xyz, 0.25, "start"), 3)
    0.203
    """
    if stance not in ("still", "rolling", "either"):
        raise ValueError(f"stance must be 'still', 'rolling' or 'either', got {stance!r}")
    args = (t_s, xyz_mm, t_guess_s, side, swing_s, stance_s, degree)
    still = kink_fit(*args, rolling=False) if stance != "rolling" else None
    rolling = kink_fit(*args, rolling=True) if stance != "still" else None
    if stance == "either" and still is not None and rolling is not None:
        near = abs(rolling.t_s - still.t_s) <= rolling_max_shift_s
        return rolling.t_s if near and rolling.bic < still.bic else still.t_s
    fit = still if still is not None else rolling
    return fit.t_s if fit is not None else None


def kink_fit(
    t_s: NDArray[np.float64],
    xyz_mm: NDArray[np.float64],
    t_guess_s: float,
    side: str,
    swing_s: float,
    stance_s: float,
    degree: int,
    *,
    rolling: bool = False,
) -> KinkFit | None:
    """The breakpoint fit of :func:`kink_time_s`, with a still or a rolling stance side."""
    if side not in ("start", "stop"):
        raise ValueError(f"side must be 'start' or 'stop', got {side!r}")
    t_s = np.asarray(t_s, dtype=np.float64)
    p = np.asarray(xyz_mm, dtype=np.float64)
    ok = np.all(np.isfinite(p), axis=1)
    sign = 1.0 if side == "start" else -1.0
    tc = float(t_guess_s)
    best = None
    for search in _KINK_SEARCH_S:
        if side == "start":
            sel = ok & (t_s >= tc - swing_s - search) & (t_s <= tc + stance_s)
        else:
            sel = ok & (t_s >= tc - stance_s) & (t_s <= tc + swing_s + search)
        tt, pp = t_s[sel], p[sel]
        t0 = np.arange(tc - search, tc + search + 1e-9, 0.001)
        s = np.maximum(sign * (t0[:, None] - tt[None, :]), 0.0)
        n_swing = np.count_nonzero(s > 0, axis=1)
        fit = (n_swing >= 4) & (tt.size - n_swing >= 4)
        if not fit.any():
            return None
        stance_side = np.maximum(-sign * (t0[fit, None] - tt[None, :]), 0.0) if rolling else None
        rss = polynomial_residual_ss(s[fit], pp, degree, stance_side)
        if not np.any(np.isfinite(rss)):
            return None
        j = int(np.nanargmin(rss))
        tc = float(t0[fit][j])
        best = KinkFit(tc, float(rss[j]), pp.size, (degree + 1 + rolling) * pp.shape[1])
    return best


def polynomial_residual_ss(
    s: NDArray[np.float64],
    y: NDArray[np.float64],
    degree: int,
    stance: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """Residual sum of squares of least-squares polynomial fits, one per row of ``s``.

    The fits of :func:`kink_time_s` for many breakpoints at once: per row g, the design
    ``[1, s_g, ..., s_g**degree]`` (and ``stance_g``, if given) and one set of coefficients per
    column of ``y``, solved by SVD with numpy's ``lstsq`` rank rule (singular values below
    ``eps * max(N, columns)`` times the largest are zero). Equals
    ``np.sum(np.linalg.lstsq(design, y)[1])`` per row to round-off; NaN where the design is
    rank-deficient.

    Parameters
    ----------
    s : ndarray of shape (G, N)
        Per breakpoint g, the time from it on the moving side of each sample (0 on the other), s.
    y : ndarray of shape (N, D)
        Positions, mm.
    degree : int
    stance : ndarray of shape (G, N), optional
        Per breakpoint, the time to it on the other (stance) side of each sample (0 on the
        moving side), s: a linear term there.

    Returns
    -------
    ndarray of shape (G,)
        Residual sums of squares, mm^2, summed over the D columns.

    Examples
    --------
    >>> s = np.array([[0.0, 0.0, 0.01, 0.02, 0.03]])
    >>> y = np.stack([1 + 500 * s[0] + 2000 * s[0] ** 2, 0 * s[0]], axis=1)
    >>> bool(polynomial_residual_ss(s, y, 2)[0] < 1e-18)
    True
    """
    design = s[..., None] ** np.arange(degree + 1)
    if stance is not None:
        design = np.concatenate([design, stance[..., None]], axis=2)
    n_cols = design.shape[2]
    u, sv, _ = np.linalg.svd(design, full_matrices=False)
    tol = np.finfo(np.float64).eps * max(s.shape[1], n_cols)
    full = (sv.shape[1] >= n_cols) & (sv[:, -1] > tol * sv[:, 0])
    residual = y[None] - u @ (np.swapaxes(u, 1, 2) @ y[None])
    return np.where(full, np.sum(residual**2, axis=(1, 2)), np.nan)


def _seen_around(t_s: NDArray[np.float64], xyz: NDArray[np.float64], t: float) -> bool:
    """Whether the point is measured on both sides of ``t`` (within 60 ms)."""
    ok = np.all(np.isfinite(xyz), axis=1)
    before = ok & (t_s >= t - 0.06) & (t_s < t)
    after = ok & (t_s >= t) & (t_s <= t + 0.06)
    return bool(np.count_nonzero(before) >= 4 and np.count_nonzero(after) >= 4)


def _refined(
    t_s: NDArray[np.float64], xyz: NDArray[np.float64], t: float, side: str, params: EventParams
) -> float | None:
    if not (np.isfinite(t) and _seen_around(t_s, xyz, t)):
        return None
    k = kink_time_s(
        t_s, xyz, t, side,
        swing_s=params.kink_swing_s, stance_s=params.kink_stance_s, degree=params.kink_degree,
    )  # fmt: skip
    return k if k is not None and abs(k - t) <= params.kink_max_shift_s else None


# Toe off on the measured samples (EventParams.sample_kink_*): at 30 fps the windows must hold
# 4+ samples per side, and a cubic swing side follows the toe's lift (s(1-s)(3-2s)-like). Heel
# strikes stay on the resampled curve: on the samples they came out 10-14 ms early
# (docs/gait.md).


def toe_off_window_s(coarse: FootEvents, params: EventParams) -> float:
    """Swing-side window of a foot's toe-off kinks on the measured samples, s.

    ``params.sample_kink_swing_s``, or ``params.sample_kink_swing_share`` of the foot's median
    swing (each coarse toe off to the next heel strike, under 1 s; three or more) where that is
    shorter: the cubic swing side follows the toe's lift, not the swing's end (a hemiparetic
    walk's non-paretic swing lasts 0.37 s, and a 0.3 s window made its toe offs 5 ms late).

    >>> ev = FootEvents(np.array([1.0, 2.0, 3.0]), np.full(3, np.nan), (),
    ...                 np.array([0.6, 1.6, 2.6]))
    >>> round(toe_off_window_s(ev, EventParams()), 3)
    0.22
    """
    hs = np.sort(np.asarray(coarse.heel_strike_s, dtype=np.float64))
    swings = [float(hs[hs > t][0] - t) for t in coarse.toe_off_s if np.any(hs > t)]
    swings = [x for x in swings if x < 1.0]
    if len(swings) < 3:
        return params.sample_kink_swing_s
    return min(
        params.sample_kink_swing_s, params.sample_kink_swing_share * float(np.median(swings))
    )


def _refined_toe_off(
    t_s: NDArray[np.float64],
    xyz: NDArray[np.float64],
    raw: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
    t: float,
    params: EventParams,
    swing_s: float,
) -> float | None:
    """Toe off re-timed at the forefoot point's kink: on the measured samples ``raw``
    (t_s (N,), xyz (N, 3)) when given and seen around ``t`` (swing-side window ``swing_s``),
    else on the resampled curve."""
    if raw is not None and np.isfinite(t):
        k = kink_time_s(
            *raw, t, "stop",
            swing_s=swing_s,
            stance_s=params.sample_kink_stance_s,
            degree=params.sample_kink_degree,
            stance=params.sample_kink_stance,
            rolling_max_shift_s=params.sample_kink_rolling_max_shift_s,
        )  # fmt: skip
        if k is not None and abs(k - t) <= params.kink_max_shift_s:
            return k
    return _refined(t_s, xyz, t, "stop", params)


@dataclass(frozen=True)
class RockerEvents:
    """Events of both feet refined on the rocker points' 3D trajectories (:func:`rocker_events`).

    ``events`` per side; ``hs_marker_offset_s`` the median (rocker-point HS - HEEL-marker HS)
    applied to strikes seen by the HEEL marker alone; ``rise_to_toe_off_s`` the median (toe off
    - HEEL-marker heel rise) of stances whose toe off is seen, both feet pooled (each foot uses
    its own when it has 3 such stances), added to the heel rise of the others (None where fewer
    than 3 stances gave both); ``opposite_hs_to_toe_off_s`` the same for the interval from the
    other foot's heel strike to the toe off (the terminal double support), preferred when that
    strike exists; ``n_inferred_toe_off`` per side.
    """

    events: dict[str, FootEvents]
    hs_marker_offset_s: float | None
    rise_to_toe_off_s: float | None
    opposite_hs_to_toe_off_s: float | None
    n_inferred_toe_off: dict[str, int]


def rocker_events(
    t_s: NDArray[np.float64],
    coarse: dict[str, FootEvents],
    heel_point_xyz_mm: dict[str, NDArray[np.float64]],
    toe_point_xyz_mm: dict[str, NDArray[np.float64]],
    marker_events: dict[str, FootEvents],
    raw_toe_point_xyz_mm: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] | None = None,
    params: EventParams | None = None,
    offset_sides: Collection[str] | None = None,
) -> RockerEvents:
    """Heel strikes and toe offs timed at the kinks of the rocker points' 3D trajectories.

    Each coarse event (Alg. 6 on the rocker-point heights, :func:`detect_events`) is refined by
    :func:`kink_time_s`: a heel strike where the heel rocker point comes to rest, a toe off
    where the forefoot rocker point starts moving. Where the foot frame is missing (the far foot
    of a side view is seen by its HEEL marker alone), the strike is the one of the HEEL marker's
    own height curve (``marker_events``, same method), shifted by the median offset between the
    two estimates on the strikes where both exist (same walk); the toe off is the other foot's
    first heel strike after this foot's HEEL-marker heel rise plus the median terminal double
    support (other foot's strike to rocker-point toe off) of that foot's stances (else of both
    feet's) where both are seen, else the heel rise (the end of its plateau) plus the median
    interval from heel rise to the rocker-point toe off, chosen the same way; where the foot's
    own stances give both intervals (3 or more each), the two rules are averaged with weights
    the inverse squared spread (scaled MAD) of each interval over them (a hemiparetic foot's
    terminal double support varies more than its heel rise to toe off, or the other way). A
    heel rise without an Alg. 6 toe off seeds the toe-off search at the forefoot point's first
    sample faster than 300 mm/s. Without such stances the events are
    left out (never invented). Refinements moving an event by more than 100 ms are discarded.

    Where both estimates of an event exist they are averaged (independent errors: on the
    simulator this took the near foot's heel strikes from 12.3 to 8.5 ms median |error| and its
    toe offs from 7.0 to 6.0 ms): a strike seen by the heel rocker point and by the HEEL marker
    (+ offset), and a toe off seen on the forefoot point and inferred from the other foot's
    strike (+ the median terminal double support).

    ``raw_toe_point_xyz_mm`` (per side: sample times (N,) and forefoot point (N, 3) at the
    measured, not resampled, samples) re-times toe offs on the measured samples with a cubic
    swing side over 300 ms windows (shorter for a foot with short swings:
    :func:`toe_off_window_s`): resampling through a kink starts the motion before it, so
    the resampled fit is ~10 ms early even without noise (docs/gait.md).

    ``params`` (default ``EventParams()``) gives the kink fits' windows and degrees, the largest
    shift a refinement may make and the forefoot speed that seeds a toe-off search.
    ``offset_sides`` are the feet whose strikes give the marker-to-rocker-point offset
    (:func:`marker_strike_offset_s`; None: both); a foot not among them (a circumducting one)
    averages a strike's two estimates with its own offset (on the hemiparetic bench walks its
    near strikes had come 4-8 ms early with the others', and its swing error was 2.7 %, 1.5 %
    with its own), and only a strike seen by its HEEL marker alone takes the others'.
    """
    params = params or EventParams()
    hs_pt: dict[str, list[float | None]] = {}
    hs_mk: dict[str, list[float | None]] = {}
    for s, ev in coarse.items():
        hs_pt[s] = [
            _refined(t_s, heel_point_xyz_mm[s], t, "start", params) for t in ev.heel_strike_s
        ]
        mk = marker_events[s].heel_strike_s
        hs_mk[s] = [_nearest_or_none(mk, float(t), 0.1) for t in ev.heel_strike_s]
    offset = marker_strike_offset_s(hs_pt, hs_mk, offset_sides)
    # Toe offs seen on the forefoot point: the Alg. 6 ones, and after each heel rise without
    # one, the first sample where the point moves faster than toe_lift_speed_mm_s.
    to_seen: dict[str, list[float]] = {}
    for s, ev in coarse.items():
        guesses = [float(t) for t in ev.toe_off_s]
        pt = toe_point_xyz_mm[s]
        speed = np.linalg.norm(np.gradient(pt, t_s, axis=0), axis=1)
        for r in marker_events[s].heel_rise_s:
            if not np.isfinite(r) or any(r < g < r + 0.4 for g in guesses):
                continue
            fast = (t_s > r) & (t_s < r + 0.4) & (speed > params.toe_lift_speed_mm_s)
            fast = np.flatnonzero(fast)
            if fast.size:
                guesses.append(float(t_s[fast[0]]))
        raw = None if raw_toe_point_xyz_mm is None else raw_toe_point_xyz_mm.get(s)
        window_s = toe_off_window_s(ev, params)
        found = [_refined_toe_off(t_s, pt, raw, g, params, window_s) for g in guesses]
        to_seen[s] = sorted({round(k, 4) for k in found if k is not None})
    hs_all: dict[str, NDArray[np.float64]] = {}
    for s, ev in coarse.items():
        hs = []
        # A foot left out of the offset averages its two estimates of a strike with its own.
        own = offset
        if offset_sides is not None and s not in offset_sides:
            own = marker_strike_offset_s(hs_pt, hs_mk, [s])
        for t, p, m in zip(ev.heel_strike_s, hs_pt[s], hs_mk[s], strict=True):
            if p is not None and m is not None and own is not None:
                hs.append(0.5 * (p + m + own))
            elif p is not None:
                hs.append(p)
            elif m is not None and offset is not None:
                hs.append(m + offset)
            else:
                hs.append(float(t))
        hs_all[s] = np.asarray(hs, dtype=np.float64)
    # Intervals to a seen toe off from two earlier events of the same stance: this foot's
    # HEEL-marker heel rise (a soft onset), and the other foot's heel strike (a sharp kink: the
    # terminal double support), each as the median over the stances where both are seen.
    rise_iv: dict[str, list[float]] = {}
    opp_iv: dict[str, list[float]] = {}
    for s in coarse:
        o = _other(s, coarse)
        rise_iv[s], opp_iv[s] = [], []
        for r in marker_events[s].heel_rise_s:
            later = [t for t in to_seen[s] if r < t < r + 0.4]
            if np.isfinite(r) and later:
                rise_iv[s].append(later[0] - r)
                h = _first_in(hs_all.get(o), r, later[0])
                if h is not None:
                    opp_iv[s].append(later[0] - h)
    interval = _median_of(rise_iv, None)
    opp_interval = _median_of(opp_iv, None)
    events, n_inferred = {}, {}
    for s, ev in coarse.items():
        o = _other(s, coarse)
        to = list(to_seen[s])
        n_inferred[s] = 0
        # the foot's own interval (a hemiparetic side differs), else both feet's
        own_rise = _median_of(rise_iv, s) if len(rise_iv[s]) >= 3 else interval
        own_opp = _median_of(opp_iv, s) if len(opp_iv[s]) >= 3 else opp_interval
        # Where the foot's own stances give both intervals, both rules, weighed by their spread.
        weights = (
            (_inverse_spread(opp_iv[s]), _inverse_spread(rise_iv[s]))
            if len(rise_iv[s]) >= 3 and len(opp_iv[s]) >= 3
            else None
        )
        for r in marker_events[s].heel_rise_s:
            seen = [k for k, t in enumerate(to) if np.isfinite(r) and r < t < r + 0.4]
            if seen and own_opp is not None:
                h = _first_in(hs_all.get(o), r, to[seen[0]])
                if h is not None:
                    to[seen[0]] = 0.5 * (to[seen[0]] + h + own_opp)
            if not np.isfinite(r) or seen:
                continue
            h = _first_in(hs_all.get(o), r, r + 0.4)
            if h is not None and own_opp is not None:
                est = float(h + own_opp)
                if weights is not None and own_rise is not None:
                    w_opp, w_rise = weights
                    est = (w_opp * est + w_rise * float(r + own_rise)) / (w_opp + w_rise)
                to.append(est)
            elif own_rise is not None:
                to.append(float(r + own_rise))
            else:
                continue
            n_inferred[s] += 1
        events[s] = FootEvents(
            heel_strike_s=hs_all[s],
            heel_rise_s=ev.heel_rise_s,
            heel_plateaus=ev.heel_plateaus,
            toe_off_s=np.asarray(sorted(to), dtype=np.float64),
        )
    return RockerEvents(events, offset, interval, opp_interval, n_inferred)


def marker_strike_offset_s(
    rocker_s: dict[str, list[float | None]],
    marker_s: dict[str, list[float | None]],
    sides: Collection[str] | None = None,
) -> float | None:
    """The median (rocker-point strike - HEEL-marker strike) over the strikes both give, s.

    Taken over ``sides`` where those have 3 or more such strikes, else over every side (None
    below 3). A circumducting foot's HEEL marker is put on a plane that swings out with it, and
    its marker strikes shift with that placement: on the hemiparetic bench walks the paretic
    foot's differences were 46-62 ms and the other foot's 32-41 ms, and the median over both
    tipped between the two (s7: 41 -> 55 ms after a labelling change) and moved every strike
    seen by the HEEL marker alone with it; those want 36-47 ms.

    Parameters
    ----------
    rocker_s, marker_s : dict of side to list of (float or None)
        Per side, each strike as timed on the heel rocker point and by the HEEL marker (None =
        not seen), in the same order.
    sides : collection of str, optional

    Examples
    --------
    >>> p = {"R": [1.04, 2.04, 3.04], "L": [1.56, 2.56, 3.56, 4.56]}
    >>> m = {"R": [1.0, 2.0, 3.0], "L": [1.5, 2.5, 3.5, 4.5]}
    >>> round(marker_strike_offset_s(p, m), 3), round(marker_strike_offset_s(p, m, ["R"]), 3)
    (0.06, 0.04)
    """
    diffs = {
        s: [p - m for p, m in zip(rocker_s[s], marker_s[s], strict=True) if p and m]
        for s in rocker_s
    }
    chosen = [d for s, v in diffs.items() if sides is None or s in sides for d in v]
    if len(chosen) < 3:
        chosen = [d for v in diffs.values() for d in v]
    return float(np.median(chosen)) if len(chosen) >= 3 else None


def _other(side: str, sides: dict[str, FootEvents]) -> str | None:
    return next((o for o in sides if o != side), None)


def _first_in(times: NDArray[np.float64] | None, lo: float, hi: float) -> float | None:
    if times is None:
        return None
    sel = np.sort(times[(times > lo) & (times < hi)])
    return float(sel[0]) if sel.size else None


def _inverse_spread(values: list[float]) -> float:
    """1 / (1.4826 MAD)^2 of intervals (s), their spread floored at 1 ms: a weight."""
    x = np.asarray(values, dtype=np.float64)
    spread = 1.4826 * float(np.median(np.abs(x - np.median(x))))
    return 1.0 / max(spread, 1e-3) ** 2


def _median_of(values: dict[str, list[float]], side: str | None) -> float | None:
    """Median of one side's values (``side``) or of both pooled (None); None below 3 values."""
    v = values[side] if side is not None else [x for vs in values.values() for x in vs]
    return float(np.median(v)) if len(v) >= 3 else None
