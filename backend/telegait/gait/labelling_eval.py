"""Evaluation of Alg. 5 labelling apart from detection: detections made from the simulator's truth.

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
