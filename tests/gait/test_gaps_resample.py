import numpy as np
import pytest

from telegait.gait.gaps import fill_gaps, find_gaps
from telegait.gait.resample import resample


def _curve(t):
    return np.stack([300 * np.sin(2 * np.pi * 0.9 * t), 100 * t**2, 50 * np.cos(3 * t)], axis=-1)


def test_short_and_long_gaps_on_a_fast_smooth_curve_are_bridged_within_2_mm():
    t = np.arange(0, 3, 1 / 30)
    xyz = _curve(t)[:, None, :]
    holed = xyz.copy()
    holed[20:22] = np.nan  # 2 frames: 2-sample tangents
    holed[50:55] = np.nan  # 5 frames: 4-sample tangents
    out, filled, gaps = fill_gaps(t, holed, ("A",), max_gap_s=0.25, long_gap_frames=4)
    assert [g.filled for g in gaps] == [True, True]
    assert filled[:, 0].sum() == 7
    assert np.max(np.abs(out - xyz)[20:22]) < 0.5
    assert np.max(np.abs(out - xyz)[50:55]) < 2.0
    assert np.array_equal(out[~filled[:, 0]], xyz[~filled[:, 0]])


def test_gaps_too_long_or_at_the_ends_are_reported_not_invented():
    t = np.arange(0, 2, 1 / 30)
    xyz = _curve(t)[:, None, :]
    xyz[:3] = np.nan
    xyz[30:40] = np.nan
    out, filled, gaps = fill_gaps(t, xyz, ("A",), max_gap_s=0.2, long_gap_frames=4)
    assert not filled.any()
    assert np.isnan(out[30:40]).all() and np.isnan(out[:3]).all()
    assert [g.filled for g in gaps] == [False, False]
    assert "start" in gaps[0].reason and "max_gap_s" in gaps[1].reason


def test_find_gaps_runs():
    assert find_gaps(np.array([1, 1, 0, 1], dtype=bool)) == [(0, 2), (3, 4)]


def test_resampling_30_fps_jittered_to_100_hz_follows_the_curve_and_keeps_gaps():
    rng = np.random.default_rng(3)
    t = np.arange(0, 3, 1 / 30) + rng.uniform(-0.004, 0.004, 90)
    x = _curve(t)[:, None, :]
    x[40:50] = np.nan
    t100, x100 = resample(t, x, 100.0)
    assert np.allclose(np.diff(t100), 0.01)
    good = np.all(np.isfinite(x100[:, 0]), axis=1)
    gap = (t100 > t[39]) & (t100 < t[50])
    assert not good[gap].any()
    err = np.abs(x100[good, 0] - _curve(t100[good]))
    assert err.max() < 2.0  # 300 mm amplitude at 0.9 Hz


def test_resample_rejects_bad_shapes():
    with pytest.raises(ValueError, match="shape"):
        resample(np.arange(3.0), np.zeros((4, 1, 3)), 100.0)
