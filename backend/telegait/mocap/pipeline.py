"""The motion-capture core per frame and over a recording: cleaning, Algs. 1-3.

:func:`process_frame` is the per-frame API (the live agent calls it with the state it got
back last time); :class:`MarkerStream` and :func:`detect_recording` carry that state over a
whole recording. Both give identical results for the same frames.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from enum import IntFlag

import numpy as np
from numpy.typing import NDArray

from telegait.mocap import cleaning
from telegait.mocap import tracks as marker_tracks
from telegait.mocap.camera import CameraModel
from telegait.mocap.detect import (
    Blobs,
    SplitRule,
    SplitTracks,
    check_frame,
    detect_blobs,
    find_candidates,
)
from telegait.mocap.locate import ClusterMode, locate_markers
from telegait.mocap.threshold import WindowEntry, adaptive_threshold, floor_threshold
from telegait.params import PipelineParams
from telegait.recording.header import Frame


class FrameFlag(IntFlag):
    """Per-frame flags (a bit set; 0 means a normal frame)."""

    NO_BLOBS = 1
    """No blob above the threshold."""
    TOO_MANY_BLOBS = 2
    """More than ``ThresholdParams.max_blobs`` blobs: no markers are reported."""
    NOT_CONVERGED = 4
    """Alg. 1 stopped at ``ThresholdParams.max_iterations``."""
    INITIALISING = 8
    """One of the first ``CleaningParams.initial_frames``: its blobs became interferers."""


@dataclass(frozen=True)
class FrameMarkers:
    """The markers found in one frame (K of them, in decreasing order of radius).

    Attributes
    ----------
    index, timestamp_us : int
        Of the frame.
    threshold_ir : float
        Alg. 1's ``e_d`` (NaN for the baseline's frames, which use ``w``).
    n_iterations : int
        Alg. 1 passes.
    flags : FrameFlag
    uv_px : ndarray of shape (K, 2)
        2D centroid ``(p, q)`` in the distorted image, px.
    radius_px, region_radius_px : ndarray of shape (K,)
        Alg. 2's ``r_m`` and ``r_r``, px.
    n_pixels : ndarray of shape (K,), int
        Blob pixel count.
    centre_xyz_mm : ndarray of shape (K, 3)
        The marker sphere's **centre** in camera space, mm (radius corrected); NaN rows
        where the depth is unknown.
    surface_xyz_mm : ndarray of shape (K, 3)
        Alg. 3's raw estimate: the skin point on the centroid's viewing ray, mm.
    marker_flags : ndarray of shape (K,), int
        :class:`telegait.mocap.locate.MarkerFlag` bits.
    interferer_uv_px : ndarray of shape (T, 2)
        Predicted positions of the excluded interferers, px.
    """

    index: int
    timestamp_us: int
    threshold_ir: float
    n_iterations: int
    flags: FrameFlag
    uv_px: NDArray[np.float64]
    radius_px: NDArray[np.float64]
    region_radius_px: NDArray[np.float64]
    n_pixels: NDArray[np.int64]
    centre_xyz_mm: NDArray[np.float64]
    surface_xyz_mm: NDArray[np.float64]
    marker_flags: NDArray[np.int64]
    interferer_uv_px: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.radius_px)


@dataclass(frozen=True)
class MocapState:
    """What one frame hands to the next: Alg. 1's scan window, the interferers' Kalman
    tracks, the hot pixels and the marker tracks (Alg. 3's depth prior)."""

    window: tuple[WindowEntry, ...] = ()
    tracks: tuple[cleaning.Track, ...] = ()
    n_frames: int = 0
    defect_index: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    """Sorted flat indices (``v * width + u``) of single bright pixels of the empty scene
    (hot pixels): left out of detection, no tracking needed."""
    markers: marker_tracks.MarkerTracks = field(default_factory=marker_tracks.MarkerTracks)
    """The blobs of the last frames with their skin depths (:mod:`telegait.mocap.tracks`)."""


def empty_scene_state(
    ir_frames: Iterable[NDArray[np.uint16]], camera: CameraModel, params: PipelineParams
) -> MocapState:
    """A starting state that excludes every blob of frames of the empty scene.

    Scene calibration (Alg. 4) records the room before any marker is placed; whatever is
    bright there (reflective objects, glints, hot pixels) is an interferer. One-pixel blobs
    seen in every frame (hot pixels) become fixed excluded pixels, the others Kalman tracks
    (:mod:`telegait.mocap.cleaning`). Pass the state
    returned here as the first ``state`` of :func:`process_frame` or to
    :func:`detect_recording`.

    Parameters
    ----------
    ir_frames : iterable of ndarray of shape (H, W), uint16
        Consecutive IR frames without the subject or markers.
    camera : CameraModel
    params : PipelineParams

    Returns
    -------
    MocapState
        Empty scan window, the interferer tracks and hot pixels, ``n_frames`` 0.
    """
    camera = check_camera(camera)
    tp, cp = params.threshold, params.cleaning
    w = tp.initial_threshold_ir
    singles: list[set[int]] = []
    tracks: tuple[cleaning.Track, ...] = ()
    for k, ir in enumerate(ir_frames):
        ir = check_frame(f"ir_frames[{k}]", ir, (camera.height, camera.width))
        blobs = detect_blobs(find_candidates(ir, w), w)
        one = blobs.n_pixels == 1
        uv = np.rint(blobs.uv_px[one]).astype(np.int64)
        singles.append(set((uv[:, 1] * camera.width + uv[:, 0]).tolist()))
        tracks = cleaning.measure_tracks(ir, w, tracks, cp)
        tracks = cleaning.start_tracks(blobs.take(np.flatnonzero(~one)), tracks, cp)
    defects = set.intersection(*singles) if singles else set()
    # A one-pixel blob that was not there in every frame is tracked like any interferer.
    for s in singles:
        for idx in sorted(s - defects):
            uv = np.array([idx % camera.width, idx // camera.width], np.float64)
            if all(np.hypot(*(uv - t.uv_px)) > cp.gate_px for t in tracks):
                tracks = (*tracks, cleaning.new_track(uv, 0.0, cp, 1.0))
    return MocapState(tracks=tracks, defect_index=np.array(sorted(defects), np.int64))


def check_camera(camera: object) -> CameraModel:
    """The camera, if it is a :class:`CameraModel` (whose constructor validated it)."""
    if not isinstance(camera, CameraModel):
        raise TypeError(f"camera must be a CameraModel, got {type(camera).__name__}")
    return camera


def process_frame(
    ir: NDArray[np.uint16],
    depth_mm: NDArray[np.uint16],
    camera: CameraModel,
    params: PipelineParams,
    state: MocapState | None = None,
    *,
    modes: tuple[ClusterMode, ...] | ClusterMode = "normal",
    index: int = 0,
    timestamp_us: int = 0,
) -> tuple[FrameMarkers, MocapState]:
    """Clean, detect (Algs. 1-2) and locate (Alg. 3) the markers of one frame.

    Parameters
    ----------
    ir, depth_mm : ndarray of shape (H, W), uint16
        The frame's IR and depth images (``(camera.height, camera.width)``).
    camera : CameraModel
    params : PipelineParams
        Uses ``threshold``, ``locate`` and ``cleaning``.
    state : MocapState, optional
        As returned for the previous frame; ``None`` for the first.
    modes : cluster mode or tuple of them
        Alg. 3's ``m``; a tuple must match the number of blobs (labelling, a later stage,
        knows it); unlabelled blobs use ``"normal"``.
    index, timestamp_us : int
        Copied to the result.

    Returns
    -------
    markers : FrameMarkers
    state : MocapState
        To pass with the next frame.

    Raises
    ------
    InputFrameError
        If ``ir`` or ``depth_mm`` is not a uint16 array of the camera's image shape.
    TypeError
        If ``camera`` is not a CameraModel.
    """
    camera = check_camera(camera)
    shape = (camera.height, camera.width)
    ir = check_frame("ir", ir, shape)
    depth_mm = check_frame("depth_mm", depth_mm, shape)
    state = state or MocapState()
    tp, cp = params.threshold, params.cleaning
    initialising = state.n_frames < cp.initial_frames
    # Sec. III-A: each interferer's track is predicted and measured on this frame first,
    # so its disc is left out where the object is now (a scene calibration recorded
    # earlier seeds the tracks; the object may have moved since). Measured at w, the
    # threshold the tracks were started with.
    tracks = cleaning.measure_tracks(ir, tp.initial_threshold_ir, state.tracks, cp)
    exclude_uv, exclude_radius = cleaning.exclusion_discs(tracks, cp)
    candidates = find_candidates(
        ir, floor_threshold(state.window, tp), exclude_uv, exclude_radius, state.defect_index
    )
    flags = FrameFlag(0)
    if candidates.n_regions > tp.max_blobs:
        markers = empty_markers(index, timestamp_us, np.nan, 0, FrameFlag.TOO_MANY_BLOBS)
        followed = _follow(state.markers, markers, params)
        next_state = MocapState(
            state.window, tracks, state.n_frames + 1, state.defect_index, followed
        )
        return markers, next_state
    # A merged blob is split only where two tracks expect a marker, or one slow track (a
    # single marker elongated by motion blur has one fast track); without tracks yet, by
    # its shape alone.
    split = (
        SplitRule(
            tp.n_markers,
            tp.split_min_area_ratio,
            tp.split_min_separation_px,
            SplitTracks(
                state.markers.uv_px + state.markers.velocity_px,
                np.hypot(*state.markers.velocity_px.T),
                tp.split_track_gate_px,
                tp.split_blur_min_speed_px,
                tp.split_pair_min_area_ratio,
                tp.split_single_neighbour_px,
            ),
        )
        if tp.split_merged_blobs
        else None
    )
    result = adaptive_threshold(
        candidates, state.window, tp, soft_edges=tp.soft_edge_centroids, split=split
    )
    blobs = result.blobs
    if result.n_iterations >= tp.max_iterations:
        flags |= FrameFlag.NOT_CONVERGED
    if initialising:
        tracks = cleaning.start_tracks(blobs, tracks, cp)
        flags |= FrameFlag.INITIALISING
        blobs = Blobs.empty()
    match = marker_tracks.match_tracks(state.markers, blobs.uv_px, params.locate)
    prior = marker_tracks.prior_depths(state.markers, match) if params.locate.track_depth else None
    markers = locate_frame(
        blobs,
        depth_mm,
        camera,
        params,
        modes,
        flags,
        index=index,
        timestamp_us=timestamp_us,
        threshold_ir=result.threshold_ir,
        n_iterations=result.n_iterations,
        interferer_uv_px=exclude_uv,
        prior_mm=prior,
    )
    followed = _follow(state.markers, markers, params, match)
    next_state = MocapState(result.window, tracks, state.n_frames + 1, state.defect_index, followed)
    return markers, next_state


def _follow(
    tracks: marker_tracks.MarkerTracks,
    markers: FrameMarkers,
    params: PipelineParams,
    match: NDArray[np.intp] | None = None,
) -> marker_tracks.MarkerTracks:
    """The marker tracks after a frame (the raw skin depth from the surface point's z)."""
    if match is None or len(match) != len(markers):
        match = np.full(len(markers), -1, np.intp)
    lp = params.locate
    skin_mm = markers.surface_xyz_mm[:, 2] * lp.depth_scale + lp.depth_bias_mm
    return marker_tracks.update_tracks(tracks, match, markers.uv_px, skin_mm, lp)


def locate_frame(
    blobs: Blobs,
    depth_mm: NDArray[np.uint16],
    camera: CameraModel,
    params: PipelineParams,
    modes: tuple[ClusterMode, ...] | ClusterMode,
    flags: FrameFlag,
    *,
    index: int,
    timestamp_us: int,
    threshold_ir: float,
    n_iterations: int,
    interferer_uv_px: NDArray[np.float64] | None = None,
    prior_mm: NDArray[np.float64] | None = None,
) -> FrameMarkers:
    """Alg. 3 on a frame's blobs, packed as :class:`FrameMarkers` (shared with the baseline).

    ``prior_mm``: each blob's expected skin depth (its track's, NaN = none), see
    :func:`telegait.mocap.locate.recover_depths`."""
    if len(blobs) > params.threshold.max_blobs:
        return empty_markers(
            index, timestamp_us, threshold_ir, n_iterations, flags | FrameFlag.TOO_MANY_BLOBS
        )
    if len(blobs) == 0:
        return empty_markers(
            index,
            timestamp_us,
            threshold_ir,
            n_iterations,
            flags | (FrameFlag(0) if flags & FrameFlag.INITIALISING else FrameFlag.NO_BLOBS),
            interferer_uv_px,
        )
    positions = locate_markers(
        depth_mm,
        blobs.uv_px,
        blobs.radius_px,
        blobs.region_radius_px,
        modes,
        camera,
        params.locate,
        prior_mm=prior_mm,
    )
    return FrameMarkers(
        index=index,
        timestamp_us=timestamp_us,
        threshold_ir=threshold_ir,
        n_iterations=n_iterations,
        flags=flags,
        uv_px=blobs.uv_px,
        radius_px=blobs.radius_px,
        region_radius_px=blobs.region_radius_px,
        n_pixels=blobs.n_pixels,
        centre_xyz_mm=positions.centre_xyz_mm,
        surface_xyz_mm=positions.surface_xyz_mm,
        marker_flags=positions.flags,
        interferer_uv_px=np.zeros((0, 2)) if interferer_uv_px is None else interferer_uv_px,
    )


def empty_markers(
    index: int,
    timestamp_us: int,
    threshold_ir: float,
    n_iterations: int,
    flags: FrameFlag,
    interferer_uv_px: NDArray[np.float64] | None = None,
) -> FrameMarkers:
    """An empty result carrying the frame's flags."""
    none = np.zeros(0)
    return FrameMarkers(
        index,
        timestamp_us,
        threshold_ir,
        n_iterations,
        flags,
        np.zeros((0, 2)),
        none,
        none,
        np.zeros(0, np.int64),
        np.zeros((0, 3)),
        np.zeros((0, 3)),
        np.zeros(0, np.int64),
        np.zeros((0, 2)) if interferer_uv_px is None else interferer_uv_px,
    )


@dataclass
class MarkerStream:
    """The streaming API: feed frames in order, get each frame's markers.

    Examples
    --------
    >>> from telegait.mocap.camera import CameraModel
    >>> stream = MarkerStream(CameraModel.kinect_v2_default(), PipelineParams())
    >>> frame = Frame(0, 0, np.zeros((424, 512), np.uint16), np.zeros((424, 512), np.uint16))
    >>> len(stream.push(frame))
    0
    """

    camera: CameraModel
    params: PipelineParams = field(default_factory=PipelineParams)
    state: MocapState = field(default_factory=MocapState)

    def __post_init__(self) -> None:
        check_camera(self.camera)

    def push(self, frame: Frame) -> FrameMarkers:
        """Process the next frame and keep the state for the one after."""
        markers, self.state = process_frame(
            frame.ir,
            frame.depth_mm,
            self.camera,
            self.params,
            self.state,
            index=frame.index,
            timestamp_us=frame.timestamp_us,
        )
        return markers


def detect_recording(
    frames: Iterable[Frame],
    camera: CameraModel,
    params: PipelineParams | None = None,
    *,
    state: MocapState | None = None,
    on_progress: Callable[[int], None] | None = None,
) -> Iterator[FrameMarkers]:
    """Every frame's markers, in order, with the state carried between frames.

    Parameters
    ----------
    frames : iterable of Frame
    camera : CameraModel
    params : PipelineParams, optional
        Defaults to Table I.
    state : MocapState, optional
        Starting state, e.g. from :func:`empty_scene_state`.
    on_progress : callable, optional
        Called with the number of frames done after each frame.

    Yields
    ------
    FrameMarkers
    """
    stream = MarkerStream(camera, params or PipelineParams(), state or MocapState())
    for done, frame in enumerate(frames, start=1):
        yield stream.push(frame)
        if on_progress is not None:
            on_progress(done)
