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
        Index of the visible true marker matched to each detection; -1 for a false blob
        (no marker there), -2 for a marker the truth calls not visible (less than half of
        it unoccluded) but that is partly in view and was rightly seen.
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
        return int(np.count_nonzero(self.marker == -1))

    @property
    def n_partial(self) -> int:
        """Detections of partly hidden markers (neither counted as detected nor false)."""
        return int(np.count_nonzero(self.marker == -2))


def match_frame(
    detected_uv_px: NDArray[np.float64],
    true_uv_px: NDArray[np.float64],
    visible: NDArray[np.bool_],
    max_distance_px: float = 3.0,
    visible_fraction: NDArray[np.float64] | None = None,
) -> FrameScore:
    """Match detections to true markers one-to-one (least total distance).

    Parameters
    ----------
    detected_uv_px : ndarray of shape (K, 2)
    true_uv_px : ndarray of shape (M, 2)
    visible : ndarray of shape (M,), bool
        Markers that count (Table II's "visible markers").
    max_distance_px : float
        A pair farther apart is no match.
    visible_fraction : ndarray of shape (M,), optional
        The truth's unoccluded fraction. If given, markers with a fraction > 0 that are not
        ``visible`` take part in the matching too: a detection of one is a partly hidden
        marker (``marker == -2``), not a false blob.

    Returns
    -------
    FrameScore
    """
    k = len(detected_uv_px)
    marker = np.full(k, -1, np.intp)
    error = np.full(k, np.nan)
    candidates = np.asarray(visible, bool)
    if visible_fraction is not None:
        candidates = candidates | (np.nan_to_num(visible_fraction) > 0)
    idx = np.flatnonzero(candidates & np.all(np.isfinite(true_uv_px), axis=1))
    if k and len(idx):
        d = np.linalg.norm(detected_uv_px[:, None, :] - true_uv_px[idx][None], axis=2)
        cost = np.where(d <= max_distance_px, d, 1e6)
        rows, cols = linear_sum_assignment(cost)
        ok = d[rows, cols] <= max_distance_px
        rows, cols = rows[ok], cols[ok]
        counts = visible[idx[cols]]
        marker[rows[counts]] = idx[cols[counts]]
        error[rows[counts]] = d[rows[counts], cols[counts]]
        marker[rows[~counts]] = -2
    return FrameScore(int(np.count_nonzero(visible)), marker, error)
