"""The end-to-end analysis a worker calls: recording + scene calibration + model -> GaitReport.

Steps: motion capture of every frame (cleaning, Algs. 1-3, :mod:`telegait.mocap.pipeline`),
depth correction from the scene calibration (Alg. 4), the subject model from the static phase
(Sec. IV-B), a check of that model against the stored one, labelling of the walking phase
(Alg. 5), re-location of the labelled markers with their protocol cluster modes (Alg. 5
step 11 -> Alg. 3) and their placement on their sagittal planes (a swinging foot's following
its circumduction, :mod:`telegait.gait.foot_planes`), then
:func:`telegait.gait.analyse_trajectories`. Whatever cannot be
computed gives a ``failed`` report with the reason, never a number.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from telegait.gait.analyse import analyse_trajectories
from telegait.gait.blob_size import size_outliers
from telegait.gait.foot_planes import swinging_foot_planes
from telegait.gait.labelling_offline import WalkLabels, label_walk
from telegait.gait.model import (
    MARKER_NAMES,
    Ground,
    ModelError,
    SubjectModel,
    build_subject_model,
    label_static_frame,
    measurement_misfit,
    model_misfit,
)
from telegait.gait.passes import Walkway
from telegait.gait.report import GaitReport
from telegait.gait.trajectories import MarkerTrajectories
from telegait.mocap.camera import CameraModel
from telegait.mocap.locate import locate_markers
from telegait.mocap.pipeline import FrameMarkers, MarkerStream, MocapState
from telegait.params import PipelineParams
from telegait.protocols import load_protocol

# Frames whose detections Alg. 3 locates in one call (locate_in_modes): the per-call cost is
# shared (0.62 -> ~0.3 ms per frame measured at 8 frames) for 16 depth frames (7 MB) held.
LOCATE_BATCH_FRAMES = 16


@dataclass(frozen=True)
class SceneGeometry:
    """The parts of a scene calibration ``analyse`` uses (a stand-in for Alg. 4's result).

    :class:`telegait.gait.calibration.SceneCalibration` has the same attributes; this class
    lets tests and the simulator's truth feed ``analyse`` without Alg. 4.
    """

    floor_normal: NDArray[np.float64]
    floor_offset_mm: float
    walking_line_start_xyz_mm: NDArray[np.float64]
    walking_line_end_xyz_mm: NDArray[np.float64]
    depth_scale: float = 1.0
    depth_bias_mm: float = 0.0

    def correct_points(self, xyz_mm: NDArray[np.float64]) -> NDArray[np.float64]:
        """Points moved along their rays to ``(z - bias) / scale``."""
        p = np.asarray(xyz_mm, dtype=np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            factor = (p[..., 2] - self.depth_bias_mm) / self.depth_scale / p[..., 2]
        return p * factor[..., None]

    def pipeline_params(self, params: PipelineParams) -> PipelineParams:
        return params

    def mocap_state(self, params: PipelineParams) -> MocapState:
        """Nothing known of the empty room: no interferer tracks, no hot pixels."""
        return MocapState()


@dataclass
class SessionAnalysis:
    """Everything :func:`analyse_session` found: the report, the session's model, the labels.

    ``labels.index[i]`` indexes the detections of ``walk_markers[i]`` (the walking frames);
    ``markers`` is the motion capture of every recording frame (static trial and walk, in
    frame order; empty when the recording was refused before motion capture), with the
    detections labelling left unlabelled (interferers, merged blobs, far-side fragments).
    """

    report: GaitReport
    model: SubjectModel | None = None
    trajectories: MarkerTrajectories | None = None
    n_labelled: NDArray[np.int64] | None = None
    notes: list[str] = field(default_factory=list)
    labels: WalkLabels | None = None
    walk_markers: list[FrameMarkers] = field(default_factory=list)
    markers: list[FrameMarkers] = field(default_factory=list)


def scene_ground(scene: Any) -> tuple[Ground, Walkway]:
    """Ground and walkway (half-width 500 mm) of a scene calibration."""
    start = np.asarray(scene.walking_line_start_xyz_mm, dtype=np.float64)
    end = np.asarray(scene.walking_line_end_xyz_mm, dtype=np.float64)
    ground = Ground(
        np.asarray(scene.floor_normal),
        float(scene.floor_offset_mm),
        end - start,
        0.5 * (start + end),
    )
    return ground, Walkway(start_mm=start, end_mm=end, half_width_mm=500.0)


def fixed_image_points(
    markers: Sequence[FrameMarkers], *, max_pixels: int = 2, min_share: float = 0.5
) -> list[NDArray[np.bool_]]:
    """Which detections of each frame are fixed points of the image (hot pixels).

    A sensor defect is a tiny blob at the same pixel in most frames; where it falls on the
    subject it takes the body's depth and lands inside the walking corridor, at any height. A
    detection of at most ``max_pixels`` pixels whose rounded centroid is such a blob's in at
    least ``min_share`` of the frames is one (a walking subject's markers never stay put that
    long).

    Parameters
    ----------
    markers : sequence of FrameMarkers
    max_pixels : int
    min_share : float

    Returns
    -------
    list of ndarray of shape (K_f,), bool
        True for the detections to drop.

    Examples
    --------
    >>> from telegait.mocap.pipeline import empty_markers
    >>> fixed_image_points([empty_markers(0, 0, np.nan, 0, 0)])[0].shape
    (0,)
    """
    cells: list[NDArray[np.int64]] = []
    counts: dict[tuple[int, int], int] = {}
    for det in markers:
        c = np.rint(det.uv_px).astype(np.int64).reshape(-1, 2)
        cells.append(c)
        for key in {tuple(x) for x in c[det.n_pixels <= max_pixels].tolist()}:
            counts[key] = counts.get(key, 0) + 1
    fixed = {k for k, n in counts.items() if n >= min_share * len(markers)}
    return [
        np.array([tuple(x) in fixed for x in c.tolist()], bool) & (det.n_pixels <= max_pixels)
        for c, det in zip(cells, markers, strict=True)
    ]


def background_image_points(
    uv_px: Sequence[NDArray[np.float64]],
    behind: Sequence[NDArray[np.bool_]],
    *,
    radius_px: float = 2.0,
    window_frames: int = 45,
    min_frames: int = 20,
) -> list[NDArray[np.bool_]]:
    """Which detections are a background reflector seen where the subject passes in front.

    A reflective object behind the walking corridor (Fig. 2's interferer) is detected in
    nearly every frame at nearly the same pixel; when the subject passes in front of it, its
    blob takes the body's depth and lands inside the corridor, at hip or knee height. A
    detection behind the corridor is such an object when detections behind the corridor lie
    within ``radius_px`` of it in at least ``min_frames`` frames of the ``window_frames`` on
    either side (a subject's marker reads the wall's depth only now and then, on the
    silhouette). A detection inside the corridor within ``radius_px`` of such an object in a
    frame at most ``window_frames`` away is dropped.

    Parameters
    ----------
    uv_px : sequence of ndarray of shape (K_f, 2)
        Each frame's detections in the image, px (the sensor's one-pixel defects left out:
        :func:`fixed_image_points` handles them).
    behind : sequence of ndarray of shape (K_f,), bool
        Which of them lie behind the walking corridor (depth beyond it).
    radius_px : float
    window_frames, min_frames : int

    Returns
    -------
    list of ndarray of shape (K_f,), bool
        True for the detections to drop (those behind the corridor are not flagged).

    Examples
    --------
    >>> uv = [np.array([[100.0, 50.0]])] * 30 + [np.array([[100.5, 50.2], [300.0, 80.0]])]
    >>> behind = [np.array([True])] * 30 + [np.array([False, False])]
    >>> background_image_points(uv, behind)[-1].tolist()
    [True, False]
    """
    if len(uv_px) != len(behind):
        raise ValueError(f"uv_px has {len(uv_px)} frames but behind has {len(behind)}")
    uv_f = [np.asarray(u, np.float64).reshape(-1, 2) for u in uv_px]
    bh_f = [np.asarray(b, bool).reshape(-1) for b in behind]
    frame_of = np.concatenate([np.full(int(b.sum()), f) for f, b in enumerate(bh_f)] + [[]])
    bg = np.concatenate([u[b] for u, b in zip(uv_f, bh_f, strict=True)] + [np.zeros((0, 2))])
    r2 = radius_px**2

    def window(f: int) -> slice:
        lo, hi = np.searchsorted(frame_of, [f - window_frames, f + window_frames + 1])
        return slice(int(lo), int(hi))

    # Persistent background detections: seen (behind) near the same pixel in many frames.
    persistent = np.zeros(len(bg), bool)
    for f in np.unique(frame_of).astype(np.int64):
        mine = np.flatnonzero(frame_of == f)
        w = window(f)
        near = np.sum((bg[mine, None, :] - bg[None, w, :]) ** 2, axis=2) <= r2
        n_frames = [len(np.unique(frame_of[w][row])) for row in near]
        persistent[mine] = np.array(n_frames) >= min_frames
    frame_of, bg = frame_of[persistent], bg[persistent]
    out = []
    for f, (uv, b) in enumerate(zip(uv_f, bh_f, strict=True)):
        w = window(f)
        if w.stop <= w.start or not len(uv):
            out.append(np.zeros(len(uv), bool))
            continue
        d2 = np.sum((uv[:, None, :] - bg[None, w, :]) ** 2, axis=2)
        out.append(np.any(d2 <= r2, axis=1) & ~b)
    return out


def place_on_planes(
    located_xyz_mm: NDArray[np.float64],
    detected_xyz_mm: NDArray[np.float64],
    plane_depth_mm: NDArray[np.float64],
    ground: Ground,
    tolerance_mm: float,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Labelled markers' positions checked against their sagittal planes (Alg. 5 step 11).

    The re-location with the label's cluster mode is kept where its depth lies within
    ``tolerance_mm`` of the label's plane, else the first location (Alg. 3 in normal mode)
    if that does; otherwise the marker is put where its viewing ray meets the plane. The image
    position (the ray) is precise; Alg. 3's depth is not for a marker seen past the body's
    edge (a far-side marker between the legs gets the near leg's depth, a shoulder marker on
    the silhouette the background's).

    Parameters
    ----------
    located_xyz_mm, detected_xyz_mm : ndarray of shape (K, 3)
        Re-located and first positions of K labelled markers, camera space (same rays).
    plane_depth_mm : ndarray of shape (K,)
        Depth (``Ground.coordinates``' ``d``) of each label's plane; NaN keeps the location.
    ground : Ground
    tolerance_mm : float

    Returns
    -------
    xyz_mm : ndarray of shape (K, 3)
    moved : ndarray of shape (K,), bool
        Which markers were put on their plane.

    Examples
    --------
    >>> g = Ground(np.array([0, -1.0, 0]), 800.0, np.array([1.0, 0, 0]))
    >>> p = np.array([[100.0, 0.0, 2700.0]])
    >>> xyz, moved = place_on_planes(p, p, np.array([3000.0]), g, 60.0)
    >>> xyz.round().tolist(), moved.tolist()
    ([[111.0, 0.0, 3000.0]], [True])
    """
    loc = np.asarray(located_xyz_mm, dtype=np.float64).reshape(-1, 3)
    first = np.asarray(detected_xyz_mm, dtype=np.float64).reshape(-1, 3)
    d_exp = np.asarray(plane_depth_mm, dtype=np.float64).reshape(-1)
    n_d = ground.depth_direction

    def fits(p: NDArray[np.float64]) -> NDArray[np.bool_]:
        with np.errstate(invalid="ignore"):
            return ~(np.abs(p @ n_d - d_exp) > tolerance_mm)  # NaN plane or point: no test

    out = np.where(fits(loc)[:, None] & np.isfinite(loc), loc, first)
    ray = np.where(np.isfinite(loc), loc, first)
    with np.errstate(invalid="ignore", divide="ignore"):
        on_plane = ray * (d_exp / (ray @ n_d))[:, None]
    moved = ~fits(out) & np.all(np.isfinite(on_plane), axis=1)
    out[moved] = on_plane[moved]
    return out, moved


def _cluster_modes() -> tuple[str, ...]:
    return tuple(m.cluster_mode for m in load_protocol("sagittal-12").markers)


def locate_in_modes(
    markers: Sequence[FrameMarkers],
    depth_mm: NDArray[np.uint16],
    camera: CameraModel,
    params: PipelineParams,
    modes: Sequence[str],
    *,
    min_pixels: int = 3,
) -> list[dict[str, NDArray[np.float64]]]:
    """Every detection of F frames located in each cluster mode (Alg. 3; Alg. 5 step 11).

    The labels are only known once the whole walk is labelled; locating every detection in
    each mode the protocol uses while the depth frames are at hand lets the depth frames go
    (a 30 s session's depth alone is 390 MB). Alg. 3 treats each marker on its own, so this
    equals locating the labelled markers afterwards; the F frames go to Alg. 3 in one call,
    which shares its per-call cost. ``"normal"`` is the motion capture's own location
    (``markers.centre_xyz_mm``); so is every mode's for a detection of fewer than
    ``min_pixels`` pixels (mostly the sensor's one-pixel defects, more than half of a frame's
    detections; a marker's hole that small leaves no layers to choose from).

    Parameters
    ----------
    markers : sequence of F FrameMarkers
        K_f detections of frame f.
    depth_mm : ndarray of shape (F, H, W), uint16
        The frames' depth.
    camera : CameraModel
    params : PipelineParams
    modes : sequence of str
        Cluster modes.
    min_pixels : int

    Returns
    -------
    list of F dicts of str to ndarray of shape (K_f, 3)
        Sphere centres in camera space, mm (not depth-corrected), per mode.
    """
    others = sorted(set(modes) - {"normal"})
    out = []
    for m in markers:
        located = {mode: m.centre_xyz_mm.copy() for mode in others}
        located["normal"] = m.centre_xyz_mm
        out.append(located)
    big = [np.flatnonzero(m.n_pixels >= min_pixels) for m in markers]
    k = sum(len(b) for b in big)
    if not others or not k:
        return out
    frame_of = np.concatenate([np.full(len(b), f) for f, b in enumerate(big)])
    uv = np.concatenate([m.uv_px[b] for m, b in zip(markers, big, strict=True)])
    radius = np.concatenate([m.radius_px[b] for m, b in zip(markers, big, strict=True)])
    region = np.concatenate([m.region_radius_px[b] for m, b in zip(markers, big, strict=True)])
    n = len(others)
    pos = locate_markers(
        depth_mm,
        np.tile(uv, (n, 1)),
        np.tile(radius, n),
        np.tile(region, n),
        tuple(mode for mode in others for _ in range(k)),
        camera,
        params.locate,
        frame_of=np.tile(frame_of, n),
    )
    for j, mode in enumerate(others):
        centres = pos.centre_xyz_mm[j * k : (j + 1) * k]
        start = 0
        for located, b in zip(out, big, strict=True):
            located[mode][b] = centres[start : start + len(b)]
            start += len(b)
    return out


def _failed(params: PipelineParams, reason: str) -> GaitReport:
    return GaitReport(
        params=params, status="failed", reasons=[reason], event_method=params.gait.event_method
    )


def analyse(
    recording: Any,
    scene: Any,
    model: SubjectModel | None = None,
    *,
    params: PipelineParams | None = None,
) -> GaitReport:
    """Analyse a session recording: the report of :func:`analyse_session`.

    Parameters
    ----------
    recording : Recording or SimulatedSession
        Anything with ``header`` (phases "static" and "walk") and ``iter_frames()`` or
        ``frames()``.
    scene : SceneCalibration or SceneGeometry
        Floor plane, walking line, depth correction (Alg. 4).
    model : SubjectModel, optional
        The patient's stored model; a session that does not fit it is refused.
    params : PipelineParams, optional

    Returns
    -------
    GaitReport
    """
    return analyse_session(recording, scene, model, params=params).report


def analyse_session(
    recording: Any,
    scene: Any,
    model: SubjectModel | None = None,
    *,
    params: PipelineParams | None = None,
) -> SessionAnalysis:
    """:func:`analyse` with the session's subject model and labelled trajectories."""
    params = scene.pipeline_params(params or PipelineParams())
    header = recording.header
    phases = {p.name for p in header.phases}
    if not {"static", "walk"} <= phases:
        return SessionAnalysis(
            _failed(params, f"recording needs 'static' and 'walk' phases, has {sorted(phases)}")
        )
    camera: CameraModel = header.camera.to_model()
    # The scene's empty room: its interferers and hot pixels are left out from frame 0.
    stream = MarkerStream(camera, params, scene.mocap_state(params))
    frames = recording.iter_frames() if hasattr(recording, "iter_frames") else recording.frames()
    modes = _cluster_modes()
    markers: list[FrameMarkers] = []
    located: list[dict[str, NDArray[np.float64]]] = []
    depth: list[NDArray[np.uint16]] = []

    def locate_batch() -> None:
        located.extend(
            locate_in_modes(markers[-len(depth) :], np.stack(depth), camera, params, modes)
        )
        depth.clear()

    # Decoded once; the depth frames are dropped after each batch of LOCATE_BATCH_FRAMES.
    for frame in frames:
        markers.append(stream.push(frame))
        depth.append(frame.depth_mm)
        if len(depth) == LOCATE_BATCH_FRAMES:
            locate_batch()
    if depth:
        locate_batch()
    return analyse_markers(header, markers, located, scene, model, params=params)


def analyse_markers(
    header: Any,
    markers: Sequence[FrameMarkers],
    located_xyz_mm: Sequence[dict[str, NDArray[np.float64]]],
    scene: Any,
    model: SubjectModel | None = None,
    *,
    params: PipelineParams | None = None,
) -> SessionAnalysis:
    """:func:`analyse_session` after motion capture: from every frame's markers to the report.

    Parameters
    ----------
    header : RecordingHeader
        Camera and phases ("static", "walk") of the recording.
    markers : sequence of FrameMarkers
        Motion capture of every frame (:func:`telegait.mocap.pipeline.detect_recording`).
    located_xyz_mm : sequence of dict of str to ndarray of shape (K_f, 3)
        Every frame's detections located in each cluster mode (:func:`locate_in_modes`), for
        the re-location of the labelled markers (Alg. 5 step 11).
    scene, model, params
        As for :func:`analyse`.

    Returns
    -------
    SessionAnalysis
        With ``markers`` the given ones, whatever the outcome.
    """
    result = _analyse_markers(header, markers, located_xyz_mm, scene, model, params=params)
    return replace(result, markers=list(markers))


def _analyse_markers(
    header: Any,
    markers: Sequence[FrameMarkers],
    located_xyz_mm: Sequence[dict[str, NDArray[np.float64]]],
    scene: Any,
    model: SubjectModel | None,
    *,
    params: PipelineParams | None,
) -> SessionAnalysis:
    params = scene.pipeline_params(params or PipelineParams())
    if len(markers) != len(located_xyz_mm):
        raise ValueError(
            f"markers has {len(markers)} frames but located_xyz_mm has {len(located_xyz_mm)}"
        )
    lp = params.labelling
    phases = {p.name: p for p in header.phases}
    if "static" not in phases or "walk" not in phases:
        return SessionAnalysis(
            _failed(params, f"recording needs 'static' and 'walk' phases, has {sorted(phases)}")
        )
    ground, walkway = scene_ground(scene)
    modes = _cluster_modes()
    static_end = phases["static"].end_frame
    static_xyz: list[NDArray[np.float64]] = []
    static_hip: list[NDArray[np.float64]] = []
    hip_mode = modes[MARKER_NAMES.index("R_HIP")]
    walk: list[tuple[FrameMarkers, Any, NDArray[np.float64], float]] = []  # (det, located, xyz, t)
    subject = header.subject
    corrected = [
        scene.correct_points(det.centre_xyz_mm) if len(det) else np.zeros((0, 3)) for det in markers
    ]
    d_far = float(ground.line_point_mm @ ground.depth_direction) + ground.corridor_mm
    with np.errstate(invalid="ignore"):
        behind = [x @ ground.depth_direction > d_far for x in corrected]
    fixed = fixed_image_points(markers)
    background = background_image_points(
        [det.uv_px for det in markers], [b & ~d for b, d in zip(behind, fixed, strict=True)]
    )
    for det, loc, xyz, drop, bg in zip(
        markers, located_xyz_mm, corrected, fixed, background, strict=True
    ):
        xyz[drop | bg] = np.nan  # left out of labelling (NaN rows are ignored)
        if det.index <= static_end:
            static_xyz.append(xyz)
            static_hip.append(scene.correct_points(loc[hip_mode]) if len(det) else xyz)
        else:
            walk.append((det, loc, xyz, det.timestamp_us * 1e-6))
    if len(walk) < 2:
        return SessionAnalysis(_failed(params, "the recording has no walking frames"))
    try:
        session_model = build_subject_model(
            static_xyz,
            ground,
            subject_height_mm=subject.height_mm if subject else None,
            leg_length_mm=subject.leg_length_mm if subject else None,
            params=lp,
            hip_xyz_mm=static_hip,
        )
    except ModelError as e:
        return SessionAnalysis(_failed(params, f"no subject model: {e}"))
    reasons = model_misfit(model, session_model, lp) if model is not None else []
    reasons += measurement_misfit(session_model, lp)
    if reasons:
        return SessionAnalysis(
            _failed(params, "markers do not fit the subject model: " + "; ".join(reasons)),
            model=session_model,
        )
    use = model or session_model
    start = next(
        (s for s in (label_static_frame(x, ground) for x in reversed(static_xyz)) if s), None
    )
    if start is None:
        return SessionAnalysis(_failed(params, "static trial: no labelled frame"))
    t_arr = np.array([w[3] for w in walk])
    labels = label_walk(
        [w[2] for w in walk],
        t_arr,
        use,
        ground,
        lp,
        first_direction=1 if np.cos(start.facing) > 0 else -1,
    )
    merged, fragment = size_outliers(labels.index, [w[0].n_pixels for w in walk], lp)
    labels = replace(labels, index=np.where(merged | fragment, -1, labels.index))
    plane_d = labels.plane_depth_mm(ground)
    n_lab_m = len(MARKER_NAMES)
    relocated = np.full((len(walk), n_lab_m, 3), np.nan)
    first = np.full((len(walk), n_lab_m, 3), np.nan)
    for f, ((_, loc, first_xyz, _), idx) in enumerate(zip(walk, labels.index, strict=True)):
        ok = idx >= 0
        if ok.any():
            # Alg. 5 step 11: each labelled marker as located with its cluster mode.
            relocated[f, ok] = scene.correct_points(
                np.stack([loc[m][k] for m, k in zip(modes, idx, strict=True) if k >= 0])
            )
            first[f, ok] = first_xyz[idx[ok]]
    swung = swinging_foot_planes(
        plane_d, relocated, t_arr, labels.mid_depth_mm - labels.trunk_sway_mm, ground, lp
    )
    with np.errstate(invalid="ignore"):
        circumducting = tuple(
            s for s in "RL"
            if np.any(np.nan_to_num(swung - plane_d)[:, [n[0] == s for n in MARKER_NAMES]])
        )  # fmt: skip
    plane_d = swung
    xyz_list: list[NDArray[np.float64]] = []
    n_moved = 0
    for f, (idx, d_exp) in enumerate(zip(labels.index, plane_d, strict=True)):
        out = np.full((n_lab_m, 3), np.nan)
        ok = idx >= 0
        if ok.any():
            placed, moved = place_on_planes(
                relocated[f, ok], first[f, ok], d_exp[ok], ground, lp.plane_tolerance_mm
            )
            out[ok] = placed
            n_moved += int(moved.sum())
        xyz_list.append(out)
    t_list = t_arr
    tr = MarkerTrajectories(
        np.array(t_list),
        MARKER_NAMES,
        np.stack(xyz_list),
        ground.floor_normal,
        ground.floor_offset_mm,
        lateral_from_planes=True,
        circumducting_sides=circumducting,
    )
    report = analyse_trajectories(tr, params=params, walkway=walkway)
    n_lab = np.sum(np.isfinite(tr.xyz_mm[..., 0]), axis=0)
    notes = [
        f"{int(merged.sum())} labels dropped as merged blobs (two markers in one blob), "
        f"{int(fragment.sum())} as fragments of markers all but hidden",
        f"{n_moved} of {int(n_lab.sum())} labelled marker positions put on their sagittal plane "
        "(located depth off the plane)",
    ]
    return SessionAnalysis(report, session_model, tr, n_lab, notes, labels, [w[0] for w in walk])
