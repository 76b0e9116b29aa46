"""Scoring detections against a simulator's ground truth (Tables II and III of the paper).

Used by the integration test and ``bench/bench_mocap.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment


@dataclass(frozen=True)
class FrameScore:
    """One frame's detections matched to its visible true markers.

    Attributes
    ----------
    n_visible : int
        Visible true markers.
    marker : ndarray of shape (K,), int
        Index of the true marker matched to each detection, -1 for a false blob.
    centroid_error_px : ndarray of shape (K,)
        Distance to the matched true centroid (NaN for false blobs).
    """

    n_visible: int
    marker: NDArray[np.intp]
    centroid_error_px: NDArray[np.float64]

    @property
    def n_detected(self) -> int:
        return int(np.count_nonzero(self.marker >= 0))

    @property
    def n_false(self) -> int:
        return int(np.count_nonzero(self.marker < 0))


def match_frame(
    detected_uv_px: NDArray[np.float64],
    true_uv_px: NDArray[np.float64],
    visible: NDArray[np.bool_],
    max_distance_px: float = 3.0,
) -> FrameScore:
    """Match detections to visible true markers one-to-one (least total distance).

    Parameters
    ----------
    detected_uv_px : ndarray of shape (K, 2)
    true_uv_px : ndarray of shape (M, 2)
    visible : ndarray of shape (M,), bool
    max_distance_px : float
        A pair farther apart is no match.

    Returns
    -------
    FrameScore
    """
    k = len(detected_uv_px)
    marker = np.full(k, -1, np.intp)
    error = np.full(k, np.nan)
    idx = np.flatnonzero(visible)
    if k and len(idx):
        d = np.linalg.norm(detected_uv_px[:, None, :] - true_uv_px[idx][None], axis=2)
        cost = np.where(d <= max_distance_px, d, 1e6)
        rows, cols = linear_sum_assignment(cost)
        ok = d[rows, cols] <= max_distance_px
        marker[rows[ok]] = idx[cols[ok]]
        error[rows[ok]] = d[rows[ok], cols[ok]]
    return FrameScore(len(idx), marker, error)
