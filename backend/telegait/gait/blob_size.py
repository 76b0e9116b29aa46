"""Labelled blobs that are not their marker alone, told by their size.

A labelled blob much larger than its marker's blobs in the frames around it holds two
markers: a swinging foot's heel and ankle smeared together by motion blur, a far heel hidden
behind the near toe. Its centroid lies between them or on the other marker, several pixels
(25-40 mm) off the label's marker. A blob much smaller is a fragment: the rim of a marker all
but hidden behind the near leg, its centroid 1-4 px off towards the visible part. A single
marker's blob does neither within a few frames (docs/labelling.md). Such labels are dropped;
the gap filling bridges the frames.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from telegait.params import LabellingParams


def size_outliers(
    index: NDArray[np.int64],
    n_pixels: Sequence[NDArray[np.int64]],
    params: LabellingParams,
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Labels whose blob is too large (merged) or too small (a fragment) for their marker.

    Each labelled blob's pixel count is compared with the median of the same label's blobs in
    up to ``params.blob_size_window_frames`` labelled frames before and as many after (not
    the frame itself).

    Parameters
    ----------
    index : ndarray of shape (F, M), int
        Detection index per label and frame, -1 = not labelled
        (:class:`telegait.gait.labelling_offline.WalkLabels`).
    n_pixels : sequence of F ndarray of shape (K_f,), int
        Each frame's detections' pixel counts.
    params : LabellingParams
        ``blob_size_window_frames``, ``merged_area_ratio``, ``merged_min_extra_px``,
        ``fragment_area_ratio``.

    Returns
    -------
    merged, fragment : ndarray of shape (F, M), bool

    Examples
    --------
    >>> index = np.zeros((6, 1), np.int64)
    >>> n_px = [np.array([n]) for n in (18, 19, 42, 18, 4, 17)]
    >>> merged, fragment = size_outliers(index, n_px, LabellingParams())
    >>> merged[:, 0].tolist(), fragment[:, 0].tolist()
    ([False, False, True, False, False, False], [False, False, False, False, True, False])
    """
    index = np.asarray(index, dtype=np.int64)
    if len(n_pixels) != len(index):
        raise ValueError(f"n_pixels has {len(n_pixels)} frames but index has {len(index)}")
    w = params.blob_size_window_frames
    offsets = np.r_[np.arange(-w, 0), np.arange(1, w + 1)]
    merged = np.zeros(index.shape, dtype=bool)
    fragment = np.zeros(index.shape, dtype=bool)
    for m in range(index.shape[1]):
        frames = np.flatnonzero(index[:, m] >= 0)
        if len(frames) < 2:
            continue
        size = np.array([n_pixels[f][index[f, m]] for f in frames], dtype=np.float64)
        # The w labelled frames before and after each, (n, 2w), NaN past the ends.
        at = np.arange(len(frames))[:, None] + offsets[None, :]
        inside = (at >= 0) & (at < len(frames))
        around = np.where(inside, size[np.clip(at, 0, len(frames) - 1)], np.nan)
        usual = np.nanmedian(around, axis=1)
        merged[frames, m] = (size >= params.merged_area_ratio * usual) & (
            size - usual >= params.merged_min_extra_px
        )
        fragment[frames, m] = size <= params.fragment_area_ratio * usual
    return merged, fragment
