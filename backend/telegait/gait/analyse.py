"""The entry point of the trajectory-level gait analysis: labelled trajectories -> GaitReport.

Steps (Sec. IV-C; docs/gait.md): Bezier gap filling, resampling to 100 Hz, walking passes,
events per foot (Alg. 6), strides with spatiotemporal values and Perry's phases, stride quality
and rejection, sagittal angles, cycle normalisation, ROM, gait profile, session statistics.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from telegait.gait.cycles import CYCLE_PCT, normalise_cycle, range_of_motion_deg
from telegait.gait.events import (
    FootEvents,
    contact_point_heights_mm,
    detect_events,
    fit_foot_model,
    rocker_events,
    rocker_points_xyz_mm,
)
from telegait.gait.gaps import fill_gaps
from telegait.gait.kinematics import ANGLES, sagittal_angles_deg, segment_angles_rad
from telegait.gait.passes import (
    WalkingPass,
    Walkway,
    find_passes,
    lateral_axis,
    outside_walkway_fraction,
)
from telegait.gait.profile import (
    NORMATIVE_FILE,
    gait_profile_score_deg,
    gait_variable_score_deg,
    normative_reference,
)
from telegait.gait.quality import stride_quality
from telegait.gait.report import (
    CycleCurve,
    GaitReport,
    GapReport,
    PassReport,
    SideReport,
    Statistic,
    StrideResult,
)
from telegait.gait.resample import resample
from telegait.gait.spatiotemporal import Contact, Stride, build_strides, stable_position_mm
from telegait.gait.trajectories import SEGMENT_MARKERS, SIDES, MarkerTrajectories
from telegait.params import GaitParams, PipelineParams

_SI_METRICS = ("step_length_mm", "stride_length_mm", "step_time_s", "stance_pct", "swing_pct")
_STAT_UNITS = {
    "stride_time_s": "s",
    "stance_s": "s",
    "swing_s": "s",
    "stance_pct": "% cycle",
    "swing_pct": "% cycle",
    "initial_double_support_s": "s",
    "terminal_double_support_s": "s",
    "double_support_s": "s",
    "double_support_pct": "% cycle",
    "step_length_mm": "mm",
    "step_time_s": "s",
    "stride_length_mm": "mm",
    "speed_m_s": "m/s",
}


def prepare_trajectories(
    trajectories: MarkerTrajectories, params: GaitParams
) -> tuple[MarkerTrajectories, list[GapReport]]:
    """Fill gaps (Bezier) and resample to ``params.resample_rate_hz``.

    Returns the resampled trajectories (``filled`` True where a sample depends on a filled one)
    and the gap list.
    """
    xyz, filled, gaps = fill_gaps(
        trajectories.t_s,
        trajectories.xyz_mm,
        trajectories.marker_names,
        max_gap_s=params.max_gap_s,
        long_gap_frames=params.long_gap_frames,
    )
    filled |= trajectories.filled
    t_out, xyz_out = resample(trajectories.t_s, xyz, params.resample_rate_hz)
    f_out = np.stack(
        [
            np.interp(t_out, trajectories.t_s, filled[:, m].astype(float)) > 1e-6
            for m in range(filled.shape[1])
        ],
        axis=1,
    )
    report = [
        GapReport(
            marker=g.marker,
            start_s=g.start_s,
            end_s=g.end_s,
            n_frames=g.n_frames,
            filled=g.filled,
            reason=g.reason,
        )
        for g in gaps
    ]
    return trajectories.with_xyz(t_out, xyz_out, f_out), report


def _statistic(values: list[float], unit: str, reason_if_empty: str) -> Statistic:
    v = [float(x) for x in values if x is not None and np.isfinite(x)]
    if not v:
        return Statistic(unit=unit, reason=reason_if_empty)
    mean = float(np.mean(v))
    sd = float(np.std(v, ddof=1)) if len(v) > 1 else None
    cv = 100.0 * sd / abs(mean) if sd is not None and mean != 0 else None
    return Statistic(
        unit=unit,
        n=len(v),
        mean=mean,
        sd=sd,
        cv_pct=cv,
        values=v,
        reason=None if len(v) > 1 else "one value: no SD",
    )


def _failed(
    params: PipelineParams,
    subject: str | None,
    reason: str,
    gaps: list[GapReport] | None = None,
    passes: list[PassReport] | None = None,
) -> GaitReport:
    return GaitReport(
        params=params,
        subject=subject,
        status="failed",
        reasons=[reason],
        event_method=params.gait.event_method,
        gaps=gaps or [],
        passes=passes or [],
    )


def analyse_trajectories(
    trajectories: MarkerTrajectories,
    *,
    params: PipelineParams | None = None,
    subject: str | None = None,
    walkway: Walkway | None = None,
) -> GaitReport:
    """Gait analysis of labelled marker trajectories.

    Parameters
    ----------
    trajectories : MarkerTrajectories
        Labelled sagittal-12 markers (at least R_/L_ HEEL and TOE; all six per side for angles),
        any frame rate, NaN = missing.
    params : PipelineParams, optional
        Defaults to ``PipelineParams()``; stored in the report.
    subject : str, optional
    walkway : Walkway, optional
        The calibrated walking line; passes outside it are refused.

    Returns
    -------
    GaitReport
        ``status`` "ok", "insufficient" (fewer than ``min_strides_per_side`` strides on a side)
        or "failed" (nothing measurable), with the reasons.
    """
    params = params or PipelineParams()
    if not isinstance(trajectories, MarkerTrajectories):
        raise TypeError("trajectories must be a MarkerTrajectories")
    gp = params.gait
    missing = [
        f"{s}_{m}" for s in SIDES for m in ("HEEL", "TOE") if not trajectories.has(f"{s}_{m}")
    ]
    if missing:
        return _failed(params, subject, f"markers needed for gait events are missing: {missing}")
    tr, gaps = prepare_trajectories(trajectories, gp)
    passes = find_passes(
        tr,
        min_speed_m_s=gp.min_pass_speed_m_s,
        min_duration_s=gp.min_pass_duration_s,
        max_heading_change_deg=gp.max_heading_change_deg,
    )
    pass_reports = []
    usable: list[tuple[int, WalkingPass]] = []
    for i, p in enumerate(passes):
        reason = None
        if walkway is not None:
            frac = outside_walkway_fraction(tr, p, walkway)
            if frac > 0.5:
                reason = f"subject outside the calibrated walking line for {100 * frac:.0f}% "
                reason += "of the pass"
        pass_reports.append(
            PassReport(
                index=i,
                start_s=p.start_s,
                end_s=p.end_s,
                direction=p.e_fwd.tolist(),
                speed_m_s=p.speed_m_s,
                max_lateral_mm=p.max_lateral_mm,
                used=reason is None,
                reason=reason,
            )
        )
        if reason is None:
            usable.append((i, p))
    if not passes:
        return _failed(
            params,
            subject,
            "no walking pass found (the subject never walked "
            f"faster than {gp.min_pass_speed_m_s} m/s for {gp.min_pass_duration_s} s)",
            gaps,
        )
    if not usable:
        return _failed(
            params,
            subject,
            "no usable walking pass: " + "; ".join(r.reason or "" for r in pass_reports),
            gaps,
            pass_reports,
        )

    events = _foot_events(tr, params, trajectories, passes)
    has_angles = _has_angle_markers(tr)
    results: list[StrideResult] = []
    for i, p in usable:
        per_side = {s: _contacts(tr, events[s], p, s, gp) for s in SIDES}
        pass_strides: dict[str, list[Stride]] = {}
        for s in SIDES:
            o = "L" if s == "R" else "R"
            kin = {}
            if has_angles:
                ankle = {x: tr.marker(f"{x}_ANKLE") @ p.e_fwd for x in SIDES}
                kin = dict(
                    t_s=tr.t_s,
                    ankle_lead_mm=ankle[s] - ankle[o],
                    shank_rad=segment_angles_rad(tr, s, p.e_fwd)["shank"],
                )
            strides = build_strides(
                s,
                i,
                per_side[s],
                events[s].toe_off_s,
                per_side[o],
                events[o].toe_off_s,
                **kin,
                params=gp,
            )
            pass_strides[s] = strides
        for s in SIDES:
            o = "L" if s == "R" else "R"
            other_hs = np.array([c.hs_s for c in per_side[o]])
            to = events[s].toe_off_s
            own_to = to[(to >= p.start_s) & (to <= p.end_s)]
            for st in pass_strides[s]:
                first, last = initiation_termination(st.hs_s, st.next_hs_s, other_hs, own_to)
                results.append(_judge(tr, st, p, first, last, gp))
    cycles = angle_cycles(
        tr,
        [r.side for r in results],
        np.array([(r.heel_strike_s, r.next_heel_strike_s) for r in results]).reshape(-1, 2),
        np.array([pass_reports[r.pass_index].direction for r in results]).reshape(-1, 3),
        np.array([r.accepted for r in results], dtype=bool),
    )
    results = [
        r.model_copy(update={"rom_deg": rom})
        for r, rom in zip(results, cycles.stride_rom_deg, strict=True)
    ]
    return _summarise(params, subject, gaps, pass_reports, results, cycles)


def _has_angle_markers(tr: MarkerTrajectories) -> bool:
    return all(tr.has(f"{s}_{m}") for s in SIDES for m in SEGMENT_MARKERS)


@dataclass(frozen=True)
class SideCycles:
    """One side's angle summary over its accepted strides (the fields of a SideReport)."""

    curves: dict[str, CycleCurve]
    rom_deg: dict[str, Statistic]
    gvs_deg: dict[str, float | None]
    gps_deg: float | None
    gps_reason: str | None


@dataclass(frozen=True)
class AngleCycles:
    """What :func:`angle_cycles` gives: per-stride ROM, per-side summaries, the session GPS."""

    stride_rom_deg: list[dict[str, float | None]]
    sides: dict[str, SideCycles]
    gps_deg: float | None
    gps_reason: str | None


def angle_cycles(
    trajectories: MarkerTrajectories,
    side: Sequence[str],
    heel_strikes_s: NDArray[np.float64],
    e_fwd: NDArray[np.float64],
    accepted: NDArray[np.bool_],
) -> AngleCycles:
    """Gait-cycle angle curves, ROM and gait profile of strides (the one code path for these).

    Every stride's sagittal angles (:func:`telegait.gait.kinematics.sagittal_angles_deg` in its
    pass's sagittal plane) are normalised to the cycle; a stride's ROM is that of its curves.
    Per side, over the accepted strides with a complete curve, in the given order: mean and SD
    curve, ROM statistic and GVS of each angle, and the side's GPS; then the session GPS.
    :func:`analyse_trajectories` calls it on its strides, a clinician's correction on the
    corrected ones.

    Parameters
    ----------
    trajectories : MarkerTrajectories
        Gap-filled, resampled trajectories (:func:`prepare_trajectories`).
    side : sequence of str, length S
        "R" or "L" per stride.
    heel_strikes_s : ndarray of shape (S, 2)
        Each stride's heel strike and next heel strike, s.
    e_fwd : ndarray of shape (S, 3)
        The direction of progression of each stride's pass (unit, in the floor plane).
    accepted : ndarray of shape (S,), bool
        The strides that enter the curves, ROM statistics and scores.

    Returns
    -------
    AngleCycles
        ``stride_rom_deg`` per stride (empty dicts without the angle markers), ``sides`` "R"
        and "L", ``gps_deg`` (None with ``gps_reason`` when a side lacks a curve).

    Examples
    --------
    >>> names = tuple(f"{s}_{m}" for s in SIDES for m in SEGMENT_MARKERS)
    >>> tr = MarkerTrajectories(np.array([0.0, 1.0]), names, np.zeros((2, 12, 3)),
    ...                         np.array([0, 0, 1.0]), 0.0)
    >>> c = angle_cycles(tr, [], np.zeros((0, 2)), np.zeros((0, 3)), np.zeros(0, bool))
    >>> c.sides["R"].curves["knee_flexion"].reason, c.gps_deg
    ('no accepted stride with a complete angle curve', None)
    """
    hs = np.asarray(heel_strikes_s, dtype=np.float64)
    e = np.asarray(e_fwd, dtype=np.float64)
    ok = np.asarray(accepted, dtype=bool)
    n = len(side)
    if hs.shape != (n, 2) or e.shape != (n, 3) or ok.shape != (n,):
        raise ValueError(
            f"heel_strikes_s (S, 2), e_fwd (S, 3) and accepted (S,) must match side (S={n}), "
            f"got {hs.shape}, {e.shape}, {ok.shape}"
        )
    has_angles = _has_angle_markers(trajectories)
    angles: dict[tuple[str, tuple[float, ...]], dict[str, NDArray[np.float64]]] = {}
    stride_rom: list[dict[str, float | None]] = []
    curves: dict[str, dict[str, list[NDArray[np.float64]]]] = {
        s: {a: [] for a in ANGLES} for s in SIDES
    }
    for k in range(n):
        rom: dict[str, float | None] = {}
        if has_angles:
            key = (side[k], tuple(e[k]))
            if key not in angles:
                angles[key] = sagittal_angles_deg(trajectories, side[k], e[k])
            for a in ANGLES:
                c = normalise_cycle(trajectories.t_s, angles[key][a], hs[k, 0], hs[k, 1])
                rom[a] = None if c is None else range_of_motion_deg(c)
                if c is not None and ok[k]:
                    curves[side[k]][a].append(c)
        stride_rom.append(rom)
    if not has_angles:
        why = "SHO/HIP/KNEE/ANKLE/HEEL/TOE markers needed for angles are missing"
    else:
        why = "no accepted stride with a complete angle curve"
    sides, all_gvs = {}, []
    for s in SIDES:
        side_curves, rom_stats, gvs = {}, {}, {}
        for a in ANGLES:
            cs = curves[s][a]
            if cs:
                arr = np.stack(cs)
                side_curves[a] = CycleCurve(
                    n_strides=len(cs),
                    mean_deg=arr.mean(0).tolist(),
                    sd_deg=(arr.std(0, ddof=1) if len(cs) > 1 else np.zeros(51)).tolist(),
                )
                gvs[a] = gait_variable_score_deg(arr, a)
                all_gvs.append(gvs[a])
            else:
                side_curves[a] = CycleCurve(n_strides=0, reason=why)
                gvs[a] = None
            rom_stats[a] = _statistic([range_of_motion_deg(c) for c in cs], "deg", why)
        vals = [v for v in gvs.values() if v is not None]
        full = len(vals) == len(ANGLES)
        sides[s] = SideCycles(
            curves=side_curves,
            rom_deg=rom_stats,
            gvs_deg=gvs,
            gps_deg=gait_profile_score_deg(vals) if full else None,
            gps_reason=None if full else "angle curves missing",
        )
    gps_ok = len(all_gvs) == 2 * len(ANGLES)
    return AngleCycles(
        stride_rom_deg=stride_rom,
        sides=sides,
        gps_deg=gait_profile_score_deg(all_gvs) if gps_ok else None,
        gps_reason=None if gps_ok else "angle curves missing on a side",
    )


def initiation_termination(
    hs_s: float,
    next_hs_s: float,
    other_hs_s: NDArray[np.float64],
    own_to_s: NDArray[np.float64],
) -> tuple[bool, bool]:
    """Whether a stride is gait initiation or termination of its pass (Sec. IV-C).

    Initiation: the other foot has no heel strike in the pass before ``hs_s`` (the stride
    starts with the first step from standing: the other foot stood since before the pass).
    Termination: this foot does not lift off again in the pass after ``next_hs_s`` (the stride
    ends with the closing step, or with the step before it, after which the other foot is
    brought alongside). These are the simulator's unsteady steps (the first, the second last
    and the closing step); a pass gives its middle strides on both sides, and a missed heel
    strike of one foot removes no stride of the other.

    Parameters
    ----------
    hs_s, next_hs_s : float
        The stride's heel strikes, s.
    other_hs_s : ndarray of shape (N,)
        The other foot's heel strikes inside the pass, s.
    own_to_s : ndarray of shape (P,)
        This foot's toe offs inside the pass, s.

    Returns
    -------
    initiation, termination : bool

    Examples
    --------
    Right strikes at 1.0, 2.1, 3.2, 4.3 (the closing step), left strikes at 1.6, 2.7, 3.8:

    >>> hs_l, to_r = np.array([1.6, 2.7, 3.8]), np.array([0.5, 1.7, 2.8, 3.9])
    >>> [initiation_termination(a, b, hs_l, to_r) for a, b in [(1.0, 2.1), (2.1, 3.2), (3.2, 4.3)]]
    [(True, False), (False, False), (False, True)]
    """
    other_hs = np.asarray(other_hs_s, dtype=np.float64)
    own_to = np.asarray(own_to_s, dtype=np.float64)
    return bool(not np.any(other_hs < hs_s)), bool(not np.any(own_to > next_hs_s))


def stride_cadences_steps_min(stride_time_s: Sequence[float | None]) -> list[float]:
    """Cadence of each stride, steps/min: two steps per stride, 120 / stride time (strides
    without a time left out).

    The mean of 60 / step time would over-count an asymmetric gait (short and long steps) and
    follow one foot's heel-strike bias. Also used by the service's re-summary of a corrected
    report (``telegait.server.analyses.corrections``).

    >>> stride_cadences_steps_min([1.2, None, 1.0])
    [100.0, 120.0]
    """
    return [120.0 / t for t in stride_time_s if t]


def _foot_events(
    tr: MarkerTrajectories,
    params: PipelineParams,
    raw: MarkerTrajectories | None = None,
    passes: Sequence[WalkingPass] = (),
) -> dict[str, FootEvents]:
    """Events of both feet with ``params.gait.event_method`` (docs/gait.md, step 4).

    ``tr`` are the gap-filled, resampled trajectories; ``raw`` the measured ones (toe offs are
    re-timed on their samples, see :func:`telegait.gait.events.rocker_events`); the foot
    frames' pitch axis is across each of ``passes`` (:func:`telegait.gait.passes.lateral_axis`),
    and where the lateral coordinate is the planes' the rocker points' kinks are timed in the
    sagittal plane (:func:`sagittal_mm`).
    """
    gp = params.gait
    heights = {s: (tr.height_mm(f"{s}_HEEL"), tr.height_mm(f"{s}_TOE")) for s in SIDES}
    kw = dict(method=gp.event_method, contact_band_mm=gp.contact_band_mm)
    if gp.event_method != "alg6_foot":
        return {s: detect_events(tr.t_s, *heights[s], params.events, **kw) for s in SIDES}
    feet = {s: (tr.marker(f"{s}_HEEL"), tr.marker(f"{s}_TOE")) for s in SIDES}
    lat = lateral_axis(tr, passes)
    model = fit_foot_model(
        tr.t_s,
        list(feet.values()),
        tr.floor_normal,
        tr.floor_offset_mm,
        params.events,
        contact_band_mm=gp.contact_band_mm,
        lateral=lat,
    )
    coarse, heel_pt, toe_pt, marker = {}, {}, {}, {}
    for s in SIDES:
        hh, th = contact_point_heights_mm(*feet[s], tr.floor_normal, tr.floor_offset_mm, model, lat)
        coarse[s] = detect_events(
            tr.t_s, _marker_fallback(hh, heights[s][0]), th, params.events, **kw
        )
        heel_pt[s], toe_pt[s] = (
            _timing_axes(q, lat, tr.lateral_from_planes)
            for q in rocker_points_xyz_mm(*feet[s], tr.floor_normal, model, lat)
        )
        marker[s] = detect_events(tr.t_s, heights[s][0], heights[s][0], params.events, **kw)
    raw_toe = None
    if raw is not None:
        lat_raw = np.stack([np.interp(raw.t_s, tr.t_s, lat[:, k]) for k in range(3)], axis=1)
        lat_raw /= np.linalg.norm(lat_raw, axis=1, keepdims=True)
        raw_toe = {
            s: (
                raw.t_s,
                _timing_axes(
                    rocker_points_xyz_mm(
                        raw.marker(f"{s}_HEEL"),
                        raw.marker(f"{s}_TOE"),
                        raw.floor_normal,
                        model,
                        lat_raw,
                    )[1],
                    lat_raw,
                    raw.lateral_from_planes,
                ),
            )
            for s in SIDES
        }
    offset_sides = [s for s in SIDES if s not in tr.circumducting_sides]
    return rocker_events(
        tr.t_s, coarse, heel_pt, toe_pt, marker, raw_toe, params.events, offset_sides
    ).events


def sagittal_mm(xyz_mm: NDArray[np.float64], lateral: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points (K, 3) without their component along the unit ``lateral`` axes (K, 3), mm.

    Where the trajectories' lateral coordinate comes from sagittal planes
    (``MarkerTrajectories.lateral_from_planes``: the product pipeline puts the labelled markers
    on their planes, :func:`telegait.gait.pipeline.place_on_planes`), the rocker points' kinks
    are timed on their motion in the sagittal plane (along and up): a kink in the plane model
    is no event. On the 16 rendered bench walks (2026-12-13) the hemiparetic per-stride stance
    / swing errors went 1.26 / 2.12 -> 1.17 / 2.00 % (normal 0.75 / 0.97 -> 0.76 / 0.96). Where
    it is measured it is kept: on the simulator's truth trajectories with 2 mm noise
    (bench_events.py) dropping it took the heel strikes' median error from 7.4 to 13.0 ms and
    the toe offs' from 7.1 to 18.2 ms.

    >>> sagittal_mm(np.array([[1.0, 2.0, 3.0]]), np.array([[0.0, 1.0, 0.0]])).tolist()
    [[1.0, 0.0, 3.0]]
    """
    with np.errstate(invalid="ignore"):
        return xyz_mm - np.sum(xyz_mm * lateral, axis=1, keepdims=True) * lateral


def _timing_axes(
    xyz_mm: NDArray[np.float64], lateral: NDArray[np.float64], lateral_from_planes: bool
) -> NDArray[np.float64]:
    return sagittal_mm(xyz_mm, lateral) if lateral_from_planes else xyz_mm


def _marker_fallback(
    point_h: NDArray[np.float64], marker_h: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The rocker point's height, else (TOE hidden: no foot frame) the HEEL marker's height
    shifted by their median difference, so a foot seen by its heel alone still has heel strikes
    (timed on the marker, less accurately: docs/gait.md)."""
    both = np.isfinite(point_h) & np.isfinite(marker_h)
    if not both.any():
        return marker_h.copy()
    out = point_h.copy()
    only = ~np.isfinite(point_h) & np.isfinite(marker_h)
    out[only] = marker_h[only] + float(np.median(point_h[both] - marker_h[both]))
    return out


def _contacts(
    tr: MarkerTrajectories, ev: FootEvents, p: WalkingPass, side: str, gp: GaitParams
) -> list[Contact]:
    heel = tr.marker(f"{side}_HEEL")
    out = []
    for hs, rise, (a, b) in zip(ev.heel_strike_s, ev.heel_rise_s, ev.heel_plateaus, strict=True):
        if p.start_s <= hs <= p.end_s:
            out.append(
                Contact(
                    float(hs),
                    float(rise),
                    stable_position_mm(tr.t_s, heel, a, b, p.e_fwd, gp.heel_still_mm_s),
                )
            )
    # A heel plateau that broke up gives two strikes of one contact (the refinement may even
    # move them past each other): keep time order and the first strike of each contact.
    out.sort(key=lambda c: c.hs_s)
    kept: list[Contact] = []
    for c in out:
        if not kept or c.hs_s - kept[-1].hs_s >= gp.min_stride_time_s:
            kept.append(c)
    return kept


def _judge(
    tr: MarkerTrajectories,
    st: Stride,
    p: WalkingPass,
    first: bool,
    last: bool,
    gp: GaitParams,
) -> StrideResult:
    """The stride's result with its rejection reasons (its ROM is set by :func:`angle_cycles`)."""
    reasons = list(st.reasons)
    if gp.exclude_end_strides and first:
        reasons.insert(0, "first stride of the pass")
    if gp.exclude_end_strides and last:
        reasons.insert(0, "last stride of the pass")
    comps, problems = stride_quality(tr, st.side, st.hs_s, st.next_hs_s, p.e_fwd, gp)
    score = min(comps.values())
    if score < gp.min_stride_quality:
        low = gp.min_stride_quality
        weak = [problems[k] for k, v in comps.items() if v < low]
        reasons.append(f"low quality: {score:.2f} < {gp.min_stride_quality}; " + "; ".join(weak))
    return StrideResult(
        side=st.side,
        pass_index=st.pass_index,
        heel_strike_s=st.hs_s,
        next_heel_strike_s=st.next_hs_s,
        toe_off_s=st.to_s,
        opposite_toe_off_s=st.opp_to_s,
        opposite_heel_strike_s=st.opp_hs_s,
        values=st.values,
        phases_start_pct=st.phases_pct,
        phase_notes=st.phase_notes,
        quality=score,
        quality_components=comps,
        accepted=not reasons,
        rejection_reasons=reasons,
    )


def _summarise(
    params: PipelineParams,
    subject: str | None,
    gaps: list[GapReport],
    pass_reports: list[PassReport],
    results: list[StrideResult],
    cycles: AngleCycles,
) -> GaitReport:
    gp = params.gait
    sides: dict[str, SideReport] = {}
    reasons: list[str] = []
    for s in SIDES:
        mine = [r for r in results if r.side == s]
        used = [r for r in mine if r.accepted]
        counts = Counter(reason.split(":")[0] for r in mine for reason in r.rejection_reasons)
        none_reason = "no accepted stride" if not used else "not measured in accepted strides"
        stats = {
            k: _statistic([r.values.get(k) for r in used], u, none_reason)
            for k, u in _STAT_UNITS.items()
        }
        cyc = cycles.sides[s]
        sufficient = len(used) >= gp.min_strides_per_side
        if not sufficient:
            reasons.append(
                f"{s}: {len(used)} strides used, fewer than "
                f"{gp.min_strides_per_side} (min_strides_per_side)"
            )
        sides[s] = SideReport(
            side=s,
            heel_strike_s=sorted(
                {r.heel_strike_s for r in mine} | {r.next_heel_strike_s for r in mine}
            ),
            toe_off_s=sorted({r.toe_off_s for r in mine if r.toe_off_s is not None}),
            n_strides_detected=len(mine),
            n_strides_used=len(used),
            n_strides_rejected=len(mine) - len(used),
            rejection_counts=dict(counts),
            sufficient=sufficient,
            statistics=stats,
            curves=cyc.curves,
            rom_deg=cyc.rom_deg,
            gvs_deg=cyc.gvs_deg,
            gps_deg=cyc.gps_deg,
            gps_reason=cyc.gps_reason,
        )
    used_all = [r for r in results if r.accepted]
    cadence = _statistic(
        stride_cadences_steps_min([r.values.get("stride_time_s") for r in used_all]),
        "steps/min",
        "no stride time measured",
    )
    speed = _statistic(
        [r.values.get("speed_m_s") for r in used_all], "m/s", "no stride speed measured"
    )
    si: dict[str, float | None] = {}
    for k in _SI_METRICS:
        rm, lm = sides["R"].statistics[k].mean, sides["L"].statistics[k].mean
        si[k] = (
            200.0 * abs(rm - lm) / (rm + lm)
            if rm is not None and lm is not None and (rm + lm) != 0
            else None
        )
    if not used_all:
        status = "failed"
        reasons.insert(0, "no stride passed the checks (see strides[].rejection_reasons)")
    else:
        status = "ok" if all(sides[s].sufficient for s in SIDES) else "insufficient"
    return GaitReport(
        params=params,
        subject=subject,
        status=status,
        reasons=reasons,
        event_method=gp.event_method,
        normative_reference=NORMATIVE_FILE + ": " + normative_reference()["citation"],
        cycle_pct=CYCLE_PCT.tolist(),
        passes=pass_reports,
        gaps=gaps,
        strides=results,
        sides=sides,
        cadence_steps_min=cadence,
        walking_speed_m_s=speed,
        symmetry_index_pct=si,
        gps_deg=cycles.gps_deg,
        gps_reason=cycles.gps_reason,
    )
