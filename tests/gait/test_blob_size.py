"""Labels dropped by their blob's size: merged markers and fragments (telegait.gait.blob_size)."""

import numpy as np
import pytest

from telegait.gait.blob_size import size_outliers
from telegait.params import LabellingParams

P = LabellingParams()


def _one_label(sizes, other_px=30):
    """Frames of two detections, the label on the second; the first is another marker."""
    index = np.ones((len(sizes), 1), np.int64)
    n_px = [np.array([other_px, n]) for n in sizes]
    return index, n_px


def test_a_run_of_merged_heel_ankle_blobs_is_found():
    # As on a rendered hemiparetic walk (s4, frames 335-338): a swinging ankle at 16-19 px,
    # then four frames merged with the heel (44, 41, 39, 35 px), then alone again.
    sizes = [17, 18, 18, 19, 17, 44, 41, 39, 35, 18, 16, 18, 17, 18]
    merged, fragment = size_outliers(*_one_label(sizes), P)
    assert merged[:, 0].tolist() == [False] * 5 + [True] * 4 + [False] * 5
    assert not fragment.any()


def test_a_blob_growing_with_blur_is_not_merged():
    # A marker speeding up in swing: its blob grows by a few pixels a frame, never doubling
    # against the frames around it.
    sizes = [15, 16, 18, 20, 22, 25, 27, 29, 30, 28, 24, 20, 17, 15]
    merged, fragment = size_outliers(*_one_label(sizes), P)
    assert not merged.any() and not fragment.any()


def test_small_blobs_doubling_by_a_few_pixels_are_not_merged():
    # A far shoulder at 2-4 px.
    sizes = [2, 3, 2, 4, 2, 2, 4, 3, 2]
    merged, _ = size_outliers(*_one_label(sizes), P)
    assert not merged.any()


def test_the_rim_of_a_marker_going_behind_the_leg_is_a_fragment():
    # A far heel of ~12 px whose last two frames before it is hidden are its rim.
    sizes = [12, 13, 11, 12, 12, 3, 1]
    merged, fragment = size_outliers(*_one_label(sizes), P)
    assert fragment[:, 0].tolist() == [False] * 5 + [True, True]
    assert not merged.any()


def test_unlabelled_frames_and_other_detections_are_ignored():
    index = np.array([[1, -1], [1, 0], [-1, 0], [1, 0], [1, 0], [1, 0]])
    n_px = [np.array([5, 20]), np.array([40, 20]), np.array([19]), np.array([18, 21]),
            np.array([18, 43]), np.array([17, 19])]  # fmt: skip
    merged, fragment = size_outliers(index, n_px, P)
    # Label 0 is detection 1 where labelled (20, 20, 21, 43, 19): the 43 is merged; label 1
    # is detection 0 (40, 19, 18, 18, 17): the 40 is merged. The 5 px of frame 0 is no label's.
    assert np.flatnonzero(merged[:, 0]).tolist() == [4]
    assert np.flatnonzero(merged[:, 1]).tolist() == [1]
    assert not merged[index < 0].any() and not fragment.any()


def test_a_marker_is_not_compared_across_a_turn():
    # A heel far from the camera in one pass (10 px), unlabelled through the turn, near in the
    # next (19 px: 1.9 times and 9 px more); and a label seen once, alone in its window.
    sizes = [10] * 8 + [None] * 40 + [19] * 8 + [None] * 10 + [25] + [None] * 10
    index = np.array([[1 if n else -1] for n in sizes])
    n_px = [np.array([30, n or 0]) for n in sizes]
    merged, fragment = size_outliers(index, n_px, P)
    assert not merged.any() and not fragment.any()


def test_the_window_and_ratios_are_the_parameters():
    sizes = [17, 19, 18, 30, 18, 17]
    assert not size_outliers(*_one_label(sizes), P)[0].any()
    looser = P.model_copy(update={"merged_area_ratio": 1.5})
    assert size_outliers(*_one_label(sizes), looser)[0][:, 0].tolist() == [0, 0, 0, 1, 0, 0]


def test_frames_must_agree():
    with pytest.raises(ValueError, match="n_pixels has 2 frames but index has 3"):
        size_outliers(np.zeros((3, 1), np.int64), [np.array([1]), np.array([1])], P)
