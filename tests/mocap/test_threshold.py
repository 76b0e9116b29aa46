import numpy as np
import pytest

from telegait.mocap.detect import find_candidates
from telegait.mocap.threshold import WindowEntry, adaptive_threshold, floor_threshold
from telegait.params import ThresholdParams

from .handmade import SHAPE


def squares(values_and_sizes):
    """Square blobs spaced along a row: (IR value, side in px) each."""
    ir = np.zeros(SHAPE, np.uint16)
    for k, (value, side) in enumerate(values_and_sizes):
        ir[100 : 100 + side, 20 + 30 * k : 20 + 30 * k + side] = value
    return ir


def run(ir, window=(), **kw):
    params = ThresholdParams(**kw)
    return adaptive_threshold(find_candidates(ir, floor_threshold(window, params)), window, params)


def test_right_count_at_w_keeps_w():
    res = run(squares([(60000, 3)] * 4), n_markers=4, initial_threshold_ir=10000.0)
    assert res.threshold_ir == 10000.0
    assert len(res.blobs) == 4 and res.n_iterations == 1


def test_too_many_then_too_few_follows_steps_7_and_11():
    # n = 2: two 3x3 markers (60000, 61000) and two 2x2 glints (20000).
    ir = squares([(60000, 3), (61000, 3), (20000, 2), (20000, 2)])
    w = 10000.0
    res = run(ir, n_markers=2, initial_threshold_ir=w)
    # Pass 1 at w: f = 4 > n; step 7: the 2 largest blobs' means weighted by their (equal)
    # radii -> 60500. Pass 2: f = 1 < n; the scan window now holds pass 1 (e = w, largest
    # blob mean 60000, region radius sqrt 2): h0 = 61000, h1 = 60000, h2 = sqrt 2.
    h0, h1, h2, r_b = 61000.0, 60000.0, np.sqrt(2), 2.0
    want = (h0 * 1 / 2 + h1 * h2 / r_b + w) / (1 / 2 + h2 / r_b + 1)
    assert res.threshold_ir == pytest.approx(want)
    assert len(res.blobs) == 2 and res.n_iterations == 3


def test_too_few_blobs_follow_the_step_11_formula():
    # f = 1 < n = 4, empty window: h1 = h2 = 0, e = (h0 f/n + w) / (f/n + 1).
    ir = squares([(40000, 3), (15000, 3)])
    w = 20000.0
    res = run(ir, n_markers=4, initial_threshold_ir=w, max_iterations=2)
    h0 = 40000.0
    assert res.threshold_ir == pytest.approx((h0 / 4 + w) / (1 / 4 + 1))


def test_step_2_picks_the_window_threshold_nearest_n():
    ir = squares([(60000, 3), (60000, 3), (30000, 3), (30000, 3)])
    window = (
        WindowEntry(50000.0, 60000.0, 1.4),  # 2 blobs
        WindowEntry(20000.0, 45000.0, 1.4),  # 4 blobs
        WindowEntry(62000.0, np.nan, np.nan),  # 0 blobs
    )
    res = run(ir, window, n_markers=4, initial_threshold_ir=25000.0)
    assert res.threshold_ir == 20000.0 and len(res.blobs) == 4
    assert len(res.window) == 3 and res.window[-1].threshold_ir == 20000.0
    assert res.window[-1].largest_mean_ir == pytest.approx(60000.0)  # first of equal radius


def test_no_blobs_returns_w_with_an_empty_result():
    res = run(np.zeros(SHAPE, np.uint16), n_markers=12)
    assert len(res.blobs) == 0
    assert res.threshold_ir == ThresholdParams().initial_threshold_ir


def test_iterations_are_bounded():
    ir = squares([(60000, 3), (61000, 3), (20000, 2), (20000, 2)])
    res = run(ir, n_markers=3, initial_threshold_ir=10000.0, max_iterations=3)
    assert res.n_iterations <= 3
