"""Pictures agree with the truth."""

import numpy as np
import pytest

from telegait.mocap.camera import project_points
from telegait.simulate import SessionConfig, SessionTruth, simulate_session
from telegait.simulate.sensor import MIN_DEPTH_MM

FRAMES = (10, 60, 95, 130)


def _window(img, uv, half=1):
    c, r = round(uv[0]), round(uv[1])
    return img[max(r - half, 0) : r + half + 1, max(c - half, 0) : c + half + 1]


@pytest.mark.parametrize("i", FRAMES)
def test_bright_blob_and_depth_hole_at_every_visible_marker(short_session, i):
    tr = short_session.truth
    f = short_session.render_frame(i)
    visible = np.flatnonzero(tr.marker_visible[i])
    assert visible.size >= 4
    for m in visible:
        uv = tr.marker_uv_px[i, m]
        assert _window(f.ir, uv).max() >= 60000, tr.marker_names[m]
        assert (_window(f.depth_mm, uv) == 0).any(), tr.marker_names[m]


@pytest.mark.parametrize("i", FRAMES)
def test_hidden_markers_are_behind_the_body_in_depth(ideal_session, i):
    tr = ideal_session.truth
    z = ideal_session.zbuffer_mm(i)
    hidden = np.flatnonzero(~tr.marker_visible[i] & (tr.marker_visible_fraction[i] == 0))
    for m in hidden:
        uv = tr.marker_uv_px[i, m]
        c, r = round(uv[0]), round(uv[1])
        if 0 <= r < z.shape[0] and 0 <= c < z.shape[1]:
            front = tr.marker_xyz_mm[i, m, 2] - tr.marker_radius_mm
            assert z[r, c] < front, tr.marker_names[m]


def test_far_side_markers_are_often_hidden(short_session):
    tr = short_session.truth
    t = tr.timestamps_us / 1e6
    walking = (t > tr.passes[0][0]) & (t < tr.passes[0][1])
    near = "R" if tr.passes[0][2] == 1 else "L"
    far = "L" if near == "R" else "R"
    vis = dict(zip(tr.marker_names, tr.marker_visible[walking].mean(axis=0), strict=True))
    assert vis[f"{far}_HIP"] < 0.2 and vis[f"{near}_HIP"] > 0.5


def test_ideal_depth_equals_geometric_zbuffer(ideal_session):
    for i in (20, 90):
        f = ideal_session.render_frame(i)
        z = ideal_session.zbuffer_mm(i)
        saturated = f.ir == 65535
        assert saturated.any()
        np.testing.assert_array_equal(f.depth_mm[saturated], 0)
        ok = ~saturated & (z >= MIN_DEPTH_MM)
        np.testing.assert_array_equal(f.depth_mm[ok], np.rint(z[ok]).astype(np.uint16))


def test_truth_uv_is_the_projection_of_truth_xyz(short_session):
    tr = short_session.truth
    cam = short_session.header.camera_model()
    np.testing.assert_allclose(project_points(cam, tr.marker_xyz_mm), tr.marker_uv_px, atol=1e-9)


def test_markers_sit_on_the_skin_above_the_floor(short_session):
    tr = short_session.truth
    gap = np.linalg.norm(tr.marker_xyz_mm - tr.marker_base_xyz_mm, axis=-1)
    np.testing.assert_allclose(gap, tr.marker_radius_mm, atol=1e-9)
    height = tr.marker_xyz_mm @ tr.floor_normal + tr.floor_offset_mm
    assert height.min() > tr.marker_radius_mm


def test_same_seed_same_frames_and_iterating_twice_is_identical():
    cfg = SessionConfig(seed=11, n_passes=1, static_s=0.5)
    a, b = simulate_session(cfg), simulate_session(cfg)
    for i in (5, 40):
        fa, fb = a.render_frame(i), b.render_frame(i)
        np.testing.assert_array_equal(fa.ir, fb.ir)
        np.testing.assert_array_equal(fa.depth_mm, fb.depth_mm)
    np.testing.assert_array_equal(a.render_frame(40).ir, a.render_frame(40).ir)
    c = simulate_session(cfg.model_copy(update={"seed": 12}))
    assert not np.array_equal(c.render_frame(5).ir, a.render_frame(5).ir)


def test_header_phases_cover_the_frames(short_session):
    h = short_session.header
    assert [p.name for p in h.phases] == ["static", "walk"]
    assert h.phases[-1].end_frame == short_session.n_frames - 1
    assert h.phases[0].end_frame + 1 == h.phases[1].start_frame
    assert h.fps == 30.0


def test_truth_round_trips_through_npz(short_session, tmp_path):
    tr = short_session.truth
    tr.save(tmp_path / "t.npz")
    back = SessionTruth.load(tmp_path / "t.npz")
    assert back.marker_names == tr.marker_names
    np.testing.assert_array_equal(back.marker_uv_px, tr.marker_uv_px)
    np.testing.assert_array_equal(back.heel_strike_s["L"], tr.heel_strike_s["L"])
    assert back.steps == tr.steps and back.passes == tr.passes
    assert back.angles_deg.keys() == tr.angles_deg.keys()


def test_the_sensor_defects_belong_to_the_camera_not_to_the_recording():
    """One home's camera: its calibration and every session share the hot and dead pixels
    (so a scene calibration's empty room tells the sessions where they are)."""
    from telegait.simulate import CalibrationConfig, SceneConfig, simulate_calibration

    home = SceneConfig(sensor_seed=3)
    session = simulate_session(SessionConfig(seed=1, scene=home)).renderer.defects
    calibration = simulate_calibration(CalibrationConfig(seed=100, scene=home)).renderer.defects
    assert session.hot.sum() >= 5 and session.dead.sum() >= 5
    assert np.array_equal(session.hot, calibration.hot)
    assert np.array_equal(session.dead, calibration.dead)
    other = simulate_session(SessionConfig(seed=1, scene=SceneConfig(sensor_seed=4))).renderer
    assert not np.array_equal(session.hot, other.defects.hot)
    f = simulate_session(SessionConfig(seed=2, scene=home)).render_frame(0)
    assert np.all(f.ir[session.hot] == 65535) and np.all(f.depth_mm[session.hot] == 0)
