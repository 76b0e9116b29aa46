import numpy as np
import pytest

from telegait.simulate import CalibrationConfig, CalibrationTruth, simulate_calibration


@pytest.fixture(scope="module")
def cal():
    return simulate_calibration(CalibrationConfig(seed=5, empty_s=0.4, placing_s=0.4, still_s=0.3))


def test_floor_markers_lie_on_the_floor(cal):
    tr = cal.truth
    height = tr.floor_marker_xyz_mm @ tr.floor_normal + tr.floor_offset_mm
    np.testing.assert_allclose(height, tr.marker_radius_mm, atol=1e-9)
    assert tr.marker_visible.all()


def test_markers_appear_one_at_a_time_and_the_scene_is_still_afterwards(cal):
    tr = cal.truth
    for c in range(4):
        f = cal.render_frame(int(tr.still_from_frame[c]))
        for k in range(4):
            uv = tr.floor_marker_uv_px[k]
            col, row = round(uv[0]), round(uv[1])
            bright = f.ir[row - 1 : row + 2, col - 1 : col + 2].max() >= 60000
            assert bright == (k <= c)
    first_still = cal.render_frame(int(tr.still_from_frame[0]))
    before_first = cal.render_frame(int(tr.placing_frames[0, 0]) + 3)
    moved = np.abs(before_first.depth_mm.astype(int) - first_still.depth_mm.astype(int)) > 100
    assert moved.sum() > 100  # the hand is in the scene while placing


def test_calibration_truth_round_trips(cal, tmp_path):
    cal.truth.save(tmp_path / "c.npz")
    back = CalibrationTruth.load(tmp_path / "c.npz")
    np.testing.assert_array_equal(back.floor_marker_uv_px, cal.truth.floor_marker_uv_px)
    assert back.depth_bias_mm == cal.truth.depth_bias_mm == 15.0
