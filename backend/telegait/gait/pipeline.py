"""The end-to-end analysis a worker calls: recording + scene calibration + model -> GaitReport.

Steps: motion capture of every frame (cleaning, Algs. 1-3, :mod:`telegait.mocap.pipeline`),
depth correction from the scene calibration (Alg. 4), the subject model from the static phase
(Sec. IV-B), a check of that model against the stored one, labelling of the walking phase
(Alg. 5), re-location of the labelled markers with their protocol cluster modes (Alg. 5
step 11 -> Alg. 3), then :func:`telegait.gait.analyse_trajectories`. Whatever cannot be
computed gives a ``failed`` report with the reason, never a number.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from telegait.gait.analyse import analyse_trajectories
from telegait.gait.labelling_offline import label_walk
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
from telegait.mocap.pipeline import MarkerStream
from telegait.params import PipelineParams
from telegait.protocols import load_protocol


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


@dataclass
class SessionAnalysis:
    """Everything :func:`analyse_session` found: the report, the session's model, the labels."""

    report: GaitReport
    model: SubjectModel | None = None
    trajectories: MarkerTrajectories | None = None
    n_labelled: NDArray[np.int64] | None = None
    notes: list[str] = field(default_factory=list)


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
    lp = params.labelling
    header = recording.header
    camera: CameraModel = header.camera.to_model()
    phases = {p.name: p for p in header.phases}
    if "static" not in phases or "walk" not in phases:
        return SessionAnalysis(
            _failed(params, f"recording needs 'static' and 'walk' phases, has {sorted(phases)}")
        )
    ground, walkway = scene_ground(scene)
    frames = recording.iter_frames() if hasattr(recording, "iter_frames") else recording.frames()
    stream = MarkerStream(camera, params)
    modes = tuple(m.cluster_mode for m in load_protocol("sagittal-12").markers)
    static_end = phases["static"].end_frame
    static_xyz: list[NDArray[np.float64]] = []
    walk: list[tuple[Any, Any, NDArray[np.float64], float]] = []  # (detections, depth, xyz, t)
    subject = header.subject
    for frame in frames:
        det = stream.push(frame)
        xyz = scene.correct_points(det.centre_xyz_mm) if len(det) else np.zeros((0, 3))
        if frame.index <= static_end:
            static_xyz.append(xyz)
        else:
            walk.append((det, frame.depth_mm, xyz, frame.timestamp_us * 1e-6))
    if len(walk) < 2:
        return SessionAnalysis(_failed(params, "the recording has no walking frames"))
    try:
        session_model = build_subject_model(
            static_xyz,
            ground,
            subject_height_mm=subject.height_mm if subject else None,
            leg_length_mm=subject.leg_length_mm if subject else None,
            params=lp,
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
    xyz_list: list[NDArray[np.float64]] = []
    for (det, depth_mm, _, _), idx in zip(walk, labels.index, strict=True):
        out = np.full((len(MARKER_NAMES), 3), np.nan)
        ok = idx >= 0
        if ok.any():
            # Alg. 5 step 11: Alg. 3 again with each labelled marker's cluster mode.
            sel = idx[ok]
            pos = locate_markers(
                depth_mm,
                det.uv_px[sel],
                det.radius_px[sel],
                det.region_radius_px[sel],
                tuple(m for m, k in zip(modes, ok, strict=True) if k),
                camera,
                params.locate,
            )
            out[ok] = scene.correct_points(pos.centre_xyz_mm)
        xyz_list.append(out)
    t_list = t_arr
    tr = MarkerTrajectories(
        np.array(t_list),
        MARKER_NAMES,
        np.stack(xyz_list),
        ground.floor_normal,
        ground.floor_offset_mm,
    )
    report = analyse_trajectories(tr, params=params, walkway=walkway)
    n_lab = np.sum(np.isfinite(tr.xyz_mm[..., 0]), axis=0)
    return SessionAnalysis(report, session_model, tr, n_lab)
