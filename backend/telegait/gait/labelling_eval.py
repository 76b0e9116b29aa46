"""Evaluation of Alg. 5 labelling apart from detection: detections made from the simulator's truth.

:func:`truth_trajectories` gives the simulator's labelled truth as measured trajectories
(visible samples only, with noise), for the trajectory-level analysis alone.
:func:`truth_detections` turns a :class:`telegait.simulate.truth.SessionTruth` into what the
motion capture would give per frame (visible markers only, shuffled, with noise) plus the
corruptions seen on rendered sessions: false blobs, far-side markers given the near leg's depth
(Alg. 3 taking the nearest surface around the hole) and missed detections. :func:`score_labels`
counts the frames whose every visible marker is labelled correctly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from telegait.gait.model import Ground
from telegait.gait.trajectories import MarkerTrajectories


def truth_trajectories(
    truth: object, rng: np.random.Generator, *, noise_mm: float = 2.0
) -> MarkerTrajectories:
    """The truth's marker trajectories as a labelling would give them: Gaussian noise of
    ``noise_mm`` on every coordinate and NaN where the marker is not visible.

    ``truth`` is a :class:`telegait.simulate.truth.SessionTruth` (``marker_xyz_mm`` (F, M, 3),
    ``marker_visible`` (F, M), ``timestamps_us``, ``marker_names``, ``floor_normal``,
    ``floor_offset_mm``).
    """
    xyz = np.asarray(truth.marker_xyz_mm, dtype=np.float64)  # type: ignore[attr-defined]
    xyz = xyz + rng.normal(0.0, noise_mm, xyz.shape)
    xyz[~np.asarray(truth.marker_visible)] = np.nan  # type: ignore[attr-defined]
    return MarkerTrajectories(
        np.asarray(truth.timestamps_us) * 1e-6,  # type: ignore[attr-defined]
        tuple(truth.marker_names),  # type: ignore[attr-defined]
        xyz,
        np.asarray(truth.floor_normal),  # type: ignore[attr-defined]
        float(truth.floor_offset_mm),  # type: ignore[attr-defined]
    )


@dataclass(frozen=True)
class TruthDetections:
    """Per-frame unlabelled detections with their truth identity (-1 = false blob)."""

    xyz_mm: list[NDArray[np.float64]]
    truth_index: list[NDArray[np.int64]]
    t_s: NDArray[np.float64]
    visible: NDArray[np.bool_]  # (F, M) detected (visible and not missed)


def truth_detections(
    truth: object,
    ground: Ground,
    rng: np.random.Generator,
    *,
    noise_mm: float = 2.0,
    false_blob_rate: float = 0.03,
    depth_error_rate: float = 0.1,
    depth_error_mm: float = 150.0,
    miss_rate: float = 0.01,
) -> TruthDetections:
    """Detections of every frame of a simulated session's truth.

    Parameters
    ----------
    truth : SessionTruth
    ground : Ground
        Used to place false blobs inside the walking corridor and to find far-side markers.
    rng : numpy.random.Generator
    noise_mm : float
        Isotropic noise of each centre.
    false_blob_rate : float
        Expected false blobs per frame (a floor glint or reflection inside the corridor).
    depth_error_rate : float
        Probability that a visible marker behind the body midline has its depth off by
        ``depth_error_mm`` (mostly toward the camera, along its viewing ray).
    miss_rate : float
        Probability that a visible marker is not detected.

    Returns
    -------
    TruthDetections
    """
    xyz_all = np.asarray(truth.marker_xyz_mm, dtype=np.float64)  # type: ignore[attr-defined]
    vis_all = np.asarray(truth.marker_visible, dtype=bool)  # type: ignore[attr-defined]
    t_s = np.asarray(truth.timestamps_us, dtype=np.float64) * 1e-6  # type: ignore[attr-defined]
    n_frames, n_markers, _ = xyz_all.shape
    frames, ids = [], []
    detected = np.zeros_like(vis_all)
    d_dir = ground.depth_direction
    for f in range(n_frames):
        v = np.flatnonzero(vis_all[f] & (rng.random(n_markers) >= miss_rate))
        detected[f, v] = True
        x = xyz_all[f, v] + rng.normal(0.0, noise_mm, (v.size, 3))
        depth = x @ d_dir
        mid = np.median(xyz_all[f] @ d_dir)
        far = depth > mid + 30.0
        hit = far & (rng.random(v.size) < depth_error_rate)
        if hit.any():
            sign = np.where(rng.random(hit.sum()) < 0.8, -1.0, 1.0)
            new_depth = depth[hit] + sign * depth_error_mm
            x[hit] *= (new_depth / depth[hit])[:, None]
        n_false = rng.poisson(false_blob_rate)
        if n_false:
            centre = np.nanmean(xyz_all[f], axis=0)
            c_adh = ground.coordinates(centre)
            fb = np.column_stack(
                [
                    c_adh[0] + rng.uniform(-900, 900, n_false),
                    c_adh[1] + rng.uniform(-300, 300, n_false),
                    rng.uniform(0.0, 1500.0, n_false),
                ]
            )
            x = np.vstack([x, _camera_from_adh(ground, fb)])
            v = np.concatenate([v, np.full(n_false, -1)])
        perm = rng.permutation(len(v))
        frames.append(x[perm])
        ids.append(v[perm].astype(np.int64))
    return TruthDetections(frames, ids, t_s, detected)


def _camera_from_adh(ground: Ground, adh: NDArray[np.float64]) -> NDArray[np.float64]:
    basis = np.stack([ground.line_direction, ground.depth_direction, ground.floor_normal])
    rhs = adh - np.array([0.0, 0.0, ground.floor_offset_mm])
    return np.linalg.solve(basis, rhs.T).T


@dataclass(frozen=True)
class LabelScore:
    """Share of frames fully correct and per-label accuracy."""

    frames_correct: float  # every detected marker labelled, and correctly, no wrong label
    frames_no_wrong: float  # no label on a wrong detection (missing labels allowed)
    label_accuracy: float  # correct / assigned labels
    label_recall: float  # correctly labelled / detected markers
    n_frames: int
    bad_frames: NDArray[np.int64]


def score_labels(
    assigned: NDArray[np.int64],
    det: TruthDetections,
    frames: NDArray[np.int64] | None = None,
) -> LabelScore:
    """Score per-frame label assignments (F, M) (detection index, -1 = none) against truth.

    Parameters
    ----------
    assigned : ndarray of shape (F, M), int
    det : TruthDetections
    frames : ndarray of int, optional
        The frames to score (default all).
    """
    frames = np.arange(len(det.xyz_mm)) if frames is None else np.asarray(frames)
    ok_frames, no_wrong, n_assigned, n_right, n_det = 0, 0, 0, 0, 0
    bad = []
    for f in frames:
        ids = det.truth_index[f]
        a = assigned[f]
        got = a >= 0
        right = np.zeros(len(a), bool)
        right[got] = ids[a[got]] == np.flatnonzero(got)
        wrong = got & ~right
        vis = det.visible[f]
        n_assigned += int(got.sum())
        n_right += int(right.sum())
        n_det += int(vis.sum())
        full = not wrong.any() and bool(np.all(right[vis]))
        ok_frames += full
        no_wrong += not wrong.any()
        if not full:
            bad.append(int(f))
    n = max(len(frames), 1)
    return LabelScore(
        ok_frames / n,
        no_wrong / n,
        n_right / max(n_assigned, 1),
        n_right / max(n_det, 1),
        len(frames),
        np.array(bad, np.int64),
    )


def match_detections(
    uv_px: NDArray[np.float64],
    truth_uv_px: NDArray[np.float64],
    max_px: float = 3.0,
    visible_fraction: NDArray[np.float64] | None = None,
) -> NDArray[np.int64]:
    """Truth marker of each rendered detection: one to one, nearest first, within ``max_px``.

    Every truth marker takes part, visible or not: a detection of a marker less than half
    visible is that marker, not a false blob (docs/labelling.md, scoring note). With
    ``visible_fraction``, the markers at least half visible are matched first, then those
    partly visible, then the hidden ones: a blob within reach of a marker in view and of one
    hidden behind it (the far hip behind the near hip, the far heel behind the near toe) is
    the one in view's.

    Parameters
    ----------
    uv_px : ndarray of shape (K, 2)
        Detections' centroids, px.
    truth_uv_px : ndarray of shape (M, 2)
        Truth markers' projected centres, px (NaN = outside the image).
    max_px : float
    visible_fraction : ndarray of shape (M,), optional
        Share of each marker's projected disc in view (the simulator's truth).

    Returns
    -------
    ndarray of shape (K,), int
        Truth marker index, -1 = no marker within ``max_px`` (a false blob).

    Examples
    --------
    >>> match_detections(np.array([[10.0, 10], [50, 50]]), np.array([[49.0, 50], [11, 10]]))
    array([1, 0])
    """
    uv = np.asarray(uv_px, dtype=np.float64).reshape(-1, 2)
    tr = np.asarray(truth_uv_px, dtype=np.float64).reshape(-1, 2)
    out = np.full(len(uv), -1, np.int64)
    d = np.linalg.norm(uv[:, None, :] - tr[None, :, :], axis=2)
    d = np.where(np.isfinite(d), d, np.inf)
    d = np.where(d <= max_px, d, np.inf)
    if visible_fraction is not None:
        # Tiers 0 (>= half in view), 1 (partly), 2 (hidden), each 4 max_px after the last.
        frac = np.asarray(visible_fraction, dtype=np.float64)
        tier = np.where(frac >= 0.5, 0.0, np.where(frac > 0.0, 1.0, 2.0))
        d = d + 4.0 * max_px * tier[None, :]
    for flat in np.argsort(d, axis=None):
        k, m = np.unravel_index(flat, d.shape)
        if not np.isfinite(d[k, m]):
            break
        if out[k] < 0 and m not in out:
            out[k] = m
    return out


def label_errors(
    assigned: NDArray[np.int64],
    truth_index: NDArray[np.int64],
    required: NDArray[np.bool_],
    names: tuple[str, ...],
    merged: NDArray[np.bool_] | None = None,
) -> list[tuple[str, str]]:
    """What is wrong with one frame's labels: (label, cause) per error (empty = fully correct).

    Causes: ``"merged blob"`` (the detection also covers the label's own marker, which has no
    detection of its own: two markers seen as one blob), ``"side swap"`` (the label holds the
    other side's same marker), ``"same side"`` (another marker of the label's side),
    ``"other side"`` (another marker of the other side), ``"false blob"`` (a detection of no
    marker) and ``"missed"`` (a required marker without its label; only counted when its
    detection is not already counted under another label).

    Parameters
    ----------
    assigned : ndarray of shape (M,), int
        Detection index per label (``names`` order), -1 = none.
    truth_index : ndarray of shape (K,), int
        Truth marker of each detection (:func:`match_detections`), -1 = false blob.
    required : ndarray of shape (M,), bool
        Markers that must carry their label (visible and detected).
    names : tuple of str
        Marker names ``"R_HEEL"``-style, in label order.
    merged : ndarray of shape (K, M), bool, optional
        Which markers each detection covers besides its own (:func:`merged_markers`).

    Returns
    -------
    list of (str, str)

    Examples
    --------
    >>> names = ("R_HEEL", "L_HEEL")
    >>> label_errors(np.array([1, -1]), np.array([0, 1]), np.array([True, True]), names)
    [('R_HEEL', 'side swap'), ('R_HEEL', 'missed')]
    """
    out: list[tuple[str, str]] = []
    a = np.asarray(assigned, dtype=np.int64)
    ids = np.asarray(truth_index, dtype=np.int64)
    taken = set()
    for m, k in enumerate(a):
        if k < 0:
            continue
        t = int(ids[k])
        if t == m:
            continue
        taken.add(t)
        if merged is not None and merged[k, m]:
            cause = "merged blob"
        elif t < 0:
            cause = "false blob"
        elif names[t][2:] == names[m][2:]:
            cause = "side swap"
        elif names[t][0] == names[m][0]:
            cause = "same side"
        else:
            cause = "other side"
        out.append((names[m], cause))
    for m in np.flatnonzero(np.asarray(required, dtype=bool)):
        k = a[m]
        if (k < 0 or ids[k] != m) and m not in taken:
            out.append((names[m], "missed"))
    return out


def merged_markers(
    uv_px: NDArray[np.float64],
    truth_uv_px: NDArray[np.float64],
    truth_index: NDArray[np.int64],
    max_px: float = 3.0,
) -> NDArray[np.bool_]:
    """Markers without a detection of their own that lie within ``2 max_px`` of a detection.

    Two markers a few pixels apart in the image (the heel and ankle of a foot seen obliquely)
    give one blob whose centroid lies between them: that detection covers both.

    Parameters
    ----------
    uv_px : ndarray of shape (K, 2)
    truth_uv_px : ndarray of shape (M, 2)
    truth_index : ndarray of shape (K,), int
        From :func:`match_detections`.
    max_px : float

    Returns
    -------
    ndarray of shape (K, M), bool

    Examples
    --------
    >>> uv = np.array([[10.0, 10.0]])
    >>> tr = np.array([[9.0, 10.0], [13.0, 10.0], [40.0, 10.0]])
    >>> merged_markers(uv, tr, match_detections(uv, tr)).astype(int).tolist()
    [[0, 1, 0]]
    """
    uv = np.asarray(uv_px, dtype=np.float64).reshape(-1, 2)
    tr = np.asarray(truth_uv_px, dtype=np.float64).reshape(-1, 2)
    ids = np.asarray(truth_index, dtype=np.int64)
    with np.errstate(invalid="ignore"):
        near = np.linalg.norm(uv[:, None, :] - tr[None, :, :], axis=2) <= 2.0 * max_px
    near[:, ids[ids >= 0]] = False
    return near
