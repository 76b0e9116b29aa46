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
    the frames up to ``params.blob_size_window_frames`` before and after (not the frame
    itself; a label seen in none of them is kept). Frames across a turn are far apart: a
    marker near the camera in one pass and far in the next is not compared across them.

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
    n_f, n_m = index.shape
    size = np.full((n_f + 2 * w, n_m), np.nan)  # padded by w frames at both ends
    for f, (idx, n_px) in enumerate(zip(index, n_pixels, strict=True)):
        ok = idx >= 0
        size[w + f, ok] = np.asarray(n_px)[idx[ok]]
    # The label's blobs in the w frames before and after each frame, (F, M, 2w).
    around = np.lib.stride_tricks.sliding_window_view(size, 2 * w + 1, axis=0)
    around = np.delete(around, w, axis=2)
    seen = np.any(np.isfinite(around), axis=2)
    usual = np.full((n_f, n_m), np.nan)
    usual[seen] = np.nanmedian(around[seen], axis=1)
    own = size[w : w + n_f]
    with np.errstate(invalid="ignore"):
        merged = (own >= params.merged_area_ratio * usual) & (
            own - usual >= params.merged_min_extra_px
        )
        fragment = own <= params.fragment_area_ratio * usual
    return merged, fragment
