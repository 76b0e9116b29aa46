"""`analyse` end to end on a rendered simulated session: bad input gives reasons."""

from types import SimpleNamespace

import numpy as np

from telegait.gait.model import Ground
from telegait.gait.pipeline import (
    SceneGeometry,
    analyse,
    analyse_session,
    background_image_points,
    fixed_image_points,
    locate_in_modes,
    place_on_planes,
)
from telegait.mocap.camera import CameraModel
from telegait.mocap.locate import locate_markers
from telegait.mocap.pipeline import FrameFlag, FrameMarkers
from telegait.params import PipelineParams
from telegait.simulate import (
    CalibrationConfig,
    SceneConfig,
    SessionConfig,
    simulate_calibration,
    simulate_session,
)


def _scene(sim):
    tr = sim.truth
    half = 0.5 * sim.config.scene.line_length_mm
    return SceneGeometry(
        tr.floor_normal,
        tr.floor_offset_mm,
        sim.scene.to_camera(np.array([-half, 0, 0.0])),
        sim.scene.to_camera(np.array([half, 0, 0.0])),
        tr.depth_scale,
        tr.depth_bias_mm,
    )


def test_recording_without_phases_fails_with_the_reason():
    sim = simulate_session(SessionConfig(seed=3, n_passes=1, static_s=1.0))
    header = sim.header.model_copy(update={"phases": ()})
    rec = SimpleNamespace(header=header, frames=sim.frames)
    rep = analyse(rec, _scene(sim))
    assert rep.status == "failed" and "'static' and 'walk' phases" in rep.reasons[0]


def test_session_not_fitting_the_stored_model_is_flagged_not_analysed():
    sim = simulate_session(SessionConfig(seed=3, n_passes=1, static_s=1.0))
    scene = _scene(sim)
    # Stop rendering once the walk has started: the model check happens at its first frame.
    n = sim.header.phases[0].end_frame + 3
    rec = SimpleNamespace(header=sim.header, frames=lambda: (sim.render_frame(i) for i in range(n)))
    first = analyse_session(rec, scene)
    assert first.model is not None
    assert abs(first.model.marker_height_mm["HIP"] - 901) < 25
    stored = first.model.model_copy(
        update={"segment_length_mm": {**first.model.segment_length_mm, "HIP-KNEE": 500.0}}
    )
    rep = analyse(rec, scene, stored)
    assert rep.status == "failed"
    assert "do not fit the subject model" in rep.reasons[0] and "HIP-KNEE" in rep.reasons[0]


def test_the_scene_calibration_s_empty_room_is_left_out_of_the_session_from_its_first_frame():
    # One home: the calibration's empty room shows the wall reflector and the camera's hot
    # pixels; the session, recorded later with the subject in view from its first frame,
    # leaves them out of detection (without the scene's empty room each is a blob per frame).
    from telegait.gait.calibration import calibrate_scene

    home = SceneConfig(interferer=True)
    cal = simulate_calibration(CalibrationConfig(seed=3, scene=home, empty_s=0.4,
                                                 placing_s=0.8, still_s=0.5))  # fmt: skip
    scene = calibrate_scene(cal.frames(), cal.header.camera_model(), PipelineParams())
    sim = simulate_session(SessionConfig(seed=3, n_passes=1, static_s=0.5, scene=home))
    n = sim.header.phases[0].end_frame + 3
    rec = SimpleNamespace(header=sim.header, frames=lambda: (sim.render_frame(i) for i in range(n)))
    hot = np.argwhere(sim.renderer.defects.hot)[:, ::-1]  # (u, v)
    reflector = sim.truth.interferer_uv_px[:n]

    def bright_points(found) -> tuple[int, int]:
        """(hot pixels, reflector) detected over the frames."""
        n_hot = n_reflector = 0
        for m in found.markers:
            uv = m.uv_px.reshape(-1, 1, 2)
            n_hot += int((np.linalg.norm(uv - hot[None], axis=2) < 0.5).sum())
            n_reflector += int((np.linalg.norm(uv[:, 0] - reflector[m.index], axis=1) < 3).sum())
        return n_hot, n_reflector

    with_room = analyse_session(rec, scene)
    assert len(with_room.markers) == n
    assert bright_points(with_room) == (0, 0)
    without = analyse_session(rec, _scene(sim))
    assert bright_points(without) == (len(hot) * n, n)


def _markers(i, uv, n_pixels):
    uv = np.asarray(uv, float).reshape(-1, 2)
    k = len(uv)
    return FrameMarkers(
        i, i * 33_333, 0.0, 1, FrameFlag(0), uv, np.ones(k), np.ones(k) * 2,
        np.asarray(n_pixels, np.int64), np.ones((k, 3)), np.ones((k, 3)),
        np.zeros(k, np.int64), np.zeros((0, 2)),
    )  # fmt: skip


def test_fixed_image_points_are_the_hot_pixels_not_the_markers():
    # A one-pixel defect at (100, 50) in every frame; a marker moving 5 px a frame; a marker
    # standing still for 3 of 10 frames (the static trial) and one big blob always there.
    frames = [
        _markers(i, [[100.2, 50.1], [10 + 5 * i, 200], [300, 100 + 5 * max(0, i - 2)], [400, 9]],
                 [1, 1, 2, 30])
        for i in range(10)
    ]  # fmt: skip
    drop = fixed_image_points(frames)
    assert all(d.tolist() == [True, False, False, False] for d in drop)


def test_markers_off_their_plane_go_onto_it_along_the_ray():
    g = Ground(np.array([0, -1.0, 0]), 800.0, np.array([1.0, 0, 0]))
    ray = np.array([200.0, 100.0, 3000.0])
    located = np.stack([ray, ray * 1.5, ray * 0.9])  # on its plane, background, near surface
    first = np.stack([ray, ray, ray * 0.9])
    xyz, moved = place_on_planes(located, first, np.array([3020.0, 3000.0, 3000.0]), g, 60.0)
    assert moved.tolist() == [False, False, True]
    np.testing.assert_allclose(xyz[0], ray)  # the re-location fits: kept
    np.testing.assert_allclose(xyz[1], ray)  # the re-location is off, the first fits
    np.testing.assert_allclose(xyz[2], ray)  # both off: the ray meets the plane at 3000 mm


def test_reflector_behind_the_corridor_is_dropped_where_the_subject_passes_in_front():
    # A wall reflector at (330, 151) drifting 0.02 px a frame, behind the corridor for 60
    # frames, then for 10 frames inside it (the body in front gives it the body's depth), then
    # behind again. A marker reads the wall's depth for 3 frames (on the silhouette) and is
    # inside the corridor otherwise: it is not a reflector.
    n = 80
    uv = [np.array([[330 + 0.02 * f, 151.0], [100.0 + 4 * f, 200.0]]) for f in range(n)]
    behind = [np.array([not 60 <= f < 70, f in (20, 21, 22)]) for f in range(n)]
    drop = background_image_points(uv, behind)
    assert all(d[0] for d in drop[60:70])  # the reflector in the corridor
    assert not any(d[0] for f, d in enumerate(drop) if not 60 <= f < 70)  # behind: not flagged
    assert not any(d[1] for d in drop)  # the marker


def test_locating_every_detection_in_each_mode_equals_locating_the_labelled_ones():
    # Alg. 5 step 11 used to re-locate the labelled markers from the kept depth frames; now
    # every detection is located in each cluster mode while the frame is at hand.
    rng = np.random.default_rng(0)
    depth = np.full((424, 512), 3000, np.uint16)
    depth[150:190, 200:260] = 2700  # a near surface over part of the markers' windows
    uv = np.array([[205.3, 152.1], [230.0, 170.4], [300.2, 250.9], [258.8, 188.6]])
    for u, v in uv.astype(int):
        depth[v - 1 : v + 2, u - 1 : u + 2] = 0  # the markers' holes
    depth = (depth + rng.integers(0, 5, depth.shape)).astype(np.uint16)
    k = len(uv)
    det = FrameMarkers(
        0, 0, 0.0, 1, FrameFlag(0), uv, np.full(k, 1.5), np.full(k, 3.0),
        np.array([12, 10, 9, 2]), np.zeros((k, 3)), np.zeros((k, 3)), np.zeros(k, np.int64),
        np.zeros((0, 2)),
    )  # fmt: skip
    camera = CameraModel.kinect_v2_default()
    params = PipelineParams()
    (out,) = locate_in_modes([det], depth[None], camera, params, ("normal", "top", "bottom"))
    assert out["normal"] is det.centre_xyz_mm
    for mode in ("top", "bottom"):
        alone = locate_markers(
            depth, uv[:3], det.radius_px[:3], det.region_radius_px[:3], mode, camera,
            params.locate,
        ).centre_xyz_mm  # fmt: skip
        np.testing.assert_allclose(out[mode][:3], alone)
        np.testing.assert_array_equal(out[mode][3], det.centre_xyz_mm[3])  # a 2-px blob


def test_locating_frames_in_one_batch_equals_locating_each_frame_alone():
    # Each detection reads only its own frame's depth: the same markers over two different
    # depth frames, and a frame with no detection big enough to locate, in one call.
    rng = np.random.default_rng(1)
    uv = np.array([[205.3, 152.1], [230.0, 170.4], [300.2, 250.9]])
    depths = []
    for near_mm in (2700, 2400, 2500):
        depth = np.full((424, 512), 3000, np.uint16)
        depth[150:190, 200:260] = near_mm
        for u, v in uv.astype(int):
            depth[v - 1 : v + 2, u - 1 : u + 2] = 0
        depths.append((depth + rng.integers(0, 5, depth.shape)).astype(np.uint16))
    k = len(uv)

    def det(n_pixels):
        return FrameMarkers(
            0, 0, 0.0, 1, FrameFlag(0), uv, np.full(k, 1.5), np.full(k, 3.0),
            np.array(n_pixels), np.zeros((k, 3)), np.zeros((k, 3)), np.zeros(k, np.int64),
            np.zeros((0, 2)),
        )  # fmt: skip

    dets = [det([12, 10, 9]), det([2, 1, 2]), det([9, 2, 11])]
    camera, params = CameraModel.kinect_v2_default(), PipelineParams()
    modes = ("normal", "top", "bottom")
    batch = locate_in_modes(dets, np.stack(depths), camera, params, modes)
    for d, depth, out in zip(dets, depths, batch, strict=True):
        (alone,) = locate_in_modes([d], depth[None], camera, params, modes)
        for mode in ("top", "bottom"):
            np.testing.assert_array_equal(out[mode], alone[mode])
    assert not np.array_equal(batch[0]["top"], batch[2]["top"][[0, 1, 2]])  # other depth


def test_the_circumducting_paretic_foot_is_named_in_the_trajectories():
    # The paretic foot swings 50 mm out; its planes follow (telegait.gait.foot_planes) and the
    # trajectories say so, so its HEEL-marker strikes do not give the marker-to-rocker offset.
    sim = simulate_session(SessionConfig(seed=4, gait="hemiparetic", n_passes=3, static_s=1.0))
    rec = SimpleNamespace(header=sim.header, frames=sim.frames)
    result = analyse_session(rec, _scene(sim))
    assert result.trajectories is not None
    assert result.trajectories.circumducting_sides == (sim.config.walking.paretic_side,)
