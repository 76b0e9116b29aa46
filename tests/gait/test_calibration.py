"""Alg. 4 scene calibration: constructed recordings with exact answers, then the simulator."""

import math

import numpy as np
import pytest

from telegait.gait.calibration import (
    CalibrationError,
    SceneCalibration,
    calibrate_scene,
    fit_depth_correction,
)
from telegait.gait.plane_status import known_distances_mm
from telegait.mocap.camera import CameraModel, pixel_rays, project_points
from telegait.mocap.pipeline import process_frame
from telegait.params import PipelineParams
from telegait.recording.header import Frame
from telegait.simulate import CalibrationConfig, SceneConfig, simulate_calibration
from telegait.simulate.session import interferer_xyz_mm

CAMERA = CameraModel.kinect_v2_default()
PARAMS = PipelineParams()
RADIUS_MM = PARAMS.calibration.marker_radius_mm
PITCH_DEG = 4.0
HEIGHT_MM = 800.0


def floor_plane(pitch_deg: float = PITCH_DEG) -> tuple[np.ndarray, float]:
    """Up normal and offset of a floor HEIGHT_MM below a camera pitched down."""
    t = math.radians(pitch_deg)
    return np.array([0.0, -math.cos(t), -math.sin(t)]), HEIGHT_MM


def rectangle_on_floor(along_mm=3000.0, across_mm=500.0, distance_mm=3000.0) -> np.ndarray:
    """Marker centres (4, 3): a rectangle on the floor centred ``distance_mm`` ahead."""
    n, d = floor_plane()
    forward = np.cross(np.array([1.0, 0.0, 0.0]), n)  # along the floor, away from the camera
    centre = -d * n + distance_mm * forward / forward[2]
    centre -= (n @ centre + d) * n
    x = np.array([1.0, 0.0, 0.0])
    corners = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
    return np.array(
        [
            centre + a * along_mm / 2 * x + b * across_mm / 2 * forward + RADIUS_MM * n
            for a, b in corners
        ]
    )


def constructed_recording(
    centres_mm: np.ndarray,
    *,
    depth_scale=1.0,
    depth_bias_mm=0.0,
    seed=0,
    moving_frames=3,
    reflector_drift_px_per_frame=None,
) -> list[Frame]:
    """Empty floor, then each marker placed (a moving bright patch) and still frames.

    Markers are Gaussian spots (sigma 1 px, saturated within 1.2 px), leaving a depth
    hole of 2.5 px; the floor's depth is exact, then ``depth_scale * z + depth_bias_mm``.
    With ``reflector_drift_px_per_frame``, a saturated reflector on the wall (present from
    the first frame) drifts sideways by that much per frame.
    """
    rng = np.random.default_rng(seed)
    n, d = floor_plane()
    rays = pixel_rays(CAMERA)
    denom = rays[..., 0] * n[0] + rays[..., 1] * n[1] + n[2]
    with np.errstate(divide="ignore"):
        z = np.where(denom < 0, -d / denom, 0.0)
    z = np.where((z > 500) & (z < 4500), depth_scale * z + depth_bias_mm, 0.0)
    floor_depth = np.rint(z).astype(np.uint16)
    v, u = np.mgrid[0 : CAMERA.height, 0 : CAMERA.width]
    uv = project_points(CAMERA, centres_mm)
    r = np.hypot(u - uv[:, 0, None, None], v - uv[:, 1, None, None])
    spots = np.minimum(90000.0 * np.exp(-0.5 * r**2), 65535.0).astype(np.uint16)
    holes = r <= 2.5

    def frame(k: int, n_placed: int, hand_at: int | None) -> Frame:
        ir = (150 + rng.normal(0, 15, (CAMERA.height, CAMERA.width))).astype(np.uint16)
        depth = floor_depth.copy()
        if n_placed:
            ir = np.maximum(ir, spots[:n_placed].max(axis=0))
            depth[holes[:n_placed].any(axis=0)] = 0
        if reflector_drift_px_per_frame is not None:
            ru = 300.0 + reflector_drift_px_per_frame * k
            spot = 90000.0 * np.exp(-0.5 * ((u - ru) ** 2 + (v - 60.0) ** 2))
            ir = np.maximum(ir, np.minimum(spot, 65535.0).astype(np.uint16))
        if hand_at is not None:
            col = int(uv[hand_at, 0]) + 10
            ir[100 : 100 + 60, col : col + 30] = 3000 + 1000 * k
        return Frame(index=k, timestamp_us=k * 33333, ir=ir, depth_mm=depth)

    frames, k = [], 0
    plan = [(0, None)] * 5
    for c in range(len(centres_mm)):
        plan += [(c + (i == moving_frames - 1), c) for i in range(moving_frames)]
        plan += [(c + 1, None)] * 5
    for n_placed, hand in plan:
        frames.append(frame(k, n_placed, hand))
        k += 1
    return frames


def matched_error_mm(found: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Distance of each found point to its nearest true point, (K,)."""
    return np.min(np.linalg.norm(found[:, None] - truth[None], axis=2), axis=1)


def test_constructed_scene_without_depth_error():
    truth = rectangle_on_floor()
    scene = calibrate_scene(constructed_recording(truth), CAMERA, PARAMS)
    assert np.max(matched_error_mm(scene.marker_xyz_mm, truth)) < 2.0
    assert scene.depth_residual_mm < 1.0
    n, d = floor_plane()
    assert math.degrees(math.acos(scene.floor_normal @ n)) < 0.1
    assert scene.floor_offset_mm == pytest.approx(d, abs=1.5)
    assert scene.walking_line_length_mm == pytest.approx(4000.0)
    assert scene.walking_direction @ [1.0, 0.0, 0.0] > 0.9999
    centre = truth.mean(axis=0) - RADIUS_MM * n
    mid = (scene.walking_line_start_xyz_mm + scene.walking_line_end_xyz_mm) / 2
    assert np.linalg.norm(mid - centre) < 2.0
    # The spots' unsaturated edge (rise > 4096, below 65535) lies in octave 2^12 or 2^13.
    assert scene.initial_threshold_ir in (4096.0, 8192.0)
    assert 1.0 < scene.base_radius_px < 2.0


def test_constructed_scene_depth_error_is_estimated_and_removed():
    truth = rectangle_on_floor()
    frames = constructed_recording(truth, depth_scale=1.01, depth_bias_mm=25.0)
    scene = calibrate_scene(frames, CAMERA, PARAMS)
    assert np.min(matched_error_mm(scene.raw_marker_xyz_mm, truth)) > 40.0
    assert np.max(matched_error_mm(scene.marker_xyz_mm, truth)) < 3.0
    assert scene.raw_depth_residual_mm > 20.0
    assert scene.depth_residual_mm < 1.0
    # Over the rectangle's depths (2.75-3.25 m) the correction matches the true one.
    z_true = np.array([2750.0, 3000.0, 3250.0])
    assert np.allclose(scene.correct_depth(1.01 * z_true + 25.0), z_true, atol=3.0)


def test_fit_depth_correction_recovers_scale_and_bias_of_exact_points():
    truth = rectangle_on_floor()
    measured = truth * ((0.99 * truth[:, 2] - 30.0) / truth[:, 2])[:, None]
    scale, bias = fit_depth_correction(measured, known_distances_mm(3000.0, 500.0))
    assert scale == pytest.approx(0.99, abs=1e-6)
    assert bias == pytest.approx(-30.0, abs=1e-3)


def test_placement_order_does_not_matter():
    truth = rectangle_on_floor()[[0, 2, 1, 3]]
    scene = calibrate_scene(constructed_recording(truth), CAMERA, PARAMS)
    assert np.max(matched_error_mm(scene.marker_xyz_mm, truth)) < 2.0
    assert scene.marker_uv_px[0, 0] < scene.marker_uv_px[1, 0]


@pytest.mark.parametrize(
    ("frames_of", "reason"),
    [
        (lambda f: f[:5], "no_markers"),
        (lambda f: f[: 5 + 3 * 8], "too_few_markers"),
        (lambda f: [f[0], f[6]] * 10, "no_still_scene"),
    ],
)
def test_incomplete_recordings_give_a_reason(frames_of, reason):
    frames = constructed_recording(rectangle_on_floor())
    with pytest.raises(CalibrationError, match=r"\w") as err:
        calibrate_scene(frames_of(frames), CAMERA, PARAMS)
    assert err.value.reason == reason


def test_a_drifting_reflector_of_the_room_is_not_taken_for_a_floor_marker():
    centres = rectangle_on_floor()
    frames = constructed_recording(centres, reflector_drift_px_per_frame=0.1)
    scene = calibrate_scene(frames, CAMERA, PARAMS)
    assert np.max(matched_error_mm(scene.marker_xyz_mm, centres)) < 2.0


def test_five_markers_are_too_many():
    truth = rectangle_on_floor()
    five = np.vstack([truth, truth[:2].mean(axis=0)])
    with pytest.raises(CalibrationError) as err:
        calibrate_scene(constructed_recording(five), CAMERA, PARAMS)
    assert err.value.reason == "too_many_markers"


def test_markers_not_forming_a_rectangle_are_refused():
    truth = rectangle_on_floor()
    centre = truth.mean(axis=0)
    truth[0] = centre + 0.3 * (truth[2] - centre)  # inside the triangle of the others
    with pytest.raises(CalibrationError) as err:
        calibrate_scene(constructed_recording(truth), CAMERA, PARAMS)
    assert err.value.reason == "not_rectangle"


def test_rectangle_of_the_wrong_size_is_refused():
    truth = rectangle_on_floor(across_mm=800.0)
    with pytest.raises(CalibrationError, match="differ from the known 3000 x 500") as err:
        calibrate_scene(constructed_recording(truth), CAMERA, PARAMS)
    assert err.value.reason == "spacing"
    scene = calibrate_scene(
        constructed_recording(truth), CAMERA, PARAMS, marker_spacing_mm=(3000.0, 800.0)
    )
    assert scene.depth_residual_mm < 1.0


def test_bad_arguments_are_refused():
    frames = constructed_recording(rectangle_on_floor())[:3]
    with pytest.raises(CalibrationError, match="marker_spacing_mm"):
        calibrate_scene(frames, CAMERA, PARAMS, marker_spacing_mm=(500.0, 3000.0))
    with pytest.raises(TypeError, match="camera must be a CameraModel"):
        calibrate_scene(frames, None, PARAMS)
    bad = Frame(0, 0, np.zeros((4, 4), np.uint16), np.zeros((4, 4), np.uint16))
    with pytest.raises(ValueError, match=r"frame.ir must have shape \(424, 512\)"):
        calibrate_scene([bad], CAMERA, PARAMS)


def test_progress_is_reported_per_frame_and_save_load_round_trips(tmp_path):
    frames = constructed_recording(rectangle_on_floor())
    progress = []
    scene = calibrate_scene(frames, CAMERA, PARAMS, on_progress=progress.append)
    assert [p.frame_index for p in progress] == [f.index for f in frames]
    assert progress[-1].n_markers == 4 and not progress[-1].moving
    assert any(p.moving for p in progress)
    scene.save(tmp_path / "scene.json")
    loaded = SceneCalibration.load(tmp_path / "scene.json")
    for name in SceneCalibration.__dataclass_fields__:
        assert np.array_equal(getattr(loaded, name), getattr(scene, name)), name
    with pytest.raises(ValueError, match="not a telegait-scene/1"):
        SceneCalibration.from_dict({"format": "other"})


def test_correction_helpers_and_pipeline_params():
    scene = calibrate_scene(
        constructed_recording(rectangle_on_floor(), depth_scale=1.01, depth_bias_mm=25.0),
        CAMERA,
        PARAMS,
    )
    z = np.array([0.0, 3000.0])
    corrected = scene.correct_depth(z)
    assert corrected[0] == 0.0
    p = np.array([[300.0, 600.0, 3000.0], [np.nan, np.nan, np.nan]])
    q = scene.correct_points(p)
    assert q[0, 2] == pytest.approx(corrected[1])
    assert np.allclose(q[0, :2] / q[0, 2], p[0, :2] / p[0, 2])  # same ray
    assert np.all(np.isnan(q[1]))
    updated = scene.pipeline_params(PARAMS)
    assert updated.threshold.initial_threshold_ir == scene.initial_threshold_ir
    assert updated.threshold.base_radius_px == scene.base_radius_px
    assert updated.locate == PARAMS.locate


# --- Integration: a simulated calibration recording (rendered once, ~10 s) ----------------


@pytest.fixture(scope="module")
def simulated():
    cal = simulate_calibration(
        CalibrationConfig(seed=5, fps=15.0, empty_s=0.4, placing_s=0.6, still_s=0.5)
    )
    frames = list(cal.frames())
    return cal, frames, calibrate_scene(frames, cal.header.camera_model(), PARAMS)


def test_simulated_calibration_recovers_the_scene(simulated):
    cal, _, scene = simulated
    truth = cal.truth
    raw_error = matched_error_mm(scene.raw_marker_xyz_mm, truth.floor_marker_xyz_mm)
    error = matched_error_mm(scene.marker_xyz_mm, truth.floor_marker_xyz_mm)
    assert np.min(raw_error) > 25.0  # +15 mm, x1.005 before correction
    assert np.max(error) < 4.0
    assert scene.depth_residual_mm < 3.0
    angle = math.degrees(math.acos(min(1.0, scene.floor_normal @ truth.floor_normal)))
    assert angle < 0.3
    assert scene.floor_offset_mm == pytest.approx(truth.floor_offset_mm, abs=4.0)
    assert scene.walking_line_length_mm == pytest.approx(4000.0)
    for found, true in [
        (scene.walking_line_start_xyz_mm, truth.walking_line_start_xyz_mm),
        (scene.walking_line_end_xyz_mm, truth.walking_line_end_xyz_mm),
    ]:
        assert np.linalg.norm(found - true) < 10.0
    uv_error = matched_error_mm(
        np.c_[scene.marker_uv_px, np.zeros(4)], np.c_[truth.floor_marker_uv_px, np.zeros(4)]
    )
    assert np.max(uv_error) < 0.3


def test_simulated_w_and_r_b_detect_the_markers_in_alg1(simulated):
    cal, frames, scene = simulated
    camera = cal.header.camera_model()
    four = PARAMS.threshold.model_copy(update={"n_markers": 4})
    params = scene.pipeline_params(PARAMS.model_copy(update={"threshold": four}))
    # The empty room's bright pixels (hot pixels, the reflector on the wall) are interferers
    # (docs/mocap.md): the scene keeps them for every later recording.
    state = scene.mocap_state(params)
    for f in frames:
        markers, state = process_frame(f.ir, f.depth_mm, camera, params, state)
    assert len(markers) == 4
    assert (
        np.max(
            matched_error_mm(
                np.c_[markers.uv_px, np.zeros(4)], np.c_[cal.truth.floor_marker_uv_px, np.zeros(4)]
            )
        )
        < 0.5
    )
    assert 1024.0 <= scene.initial_threshold_ir <= 32768.0
    # 25 mm markers at 2.8-3.3 m: 1.4-1.6 px disc radius, r_m about 2/3 of it.
    assert 0.8 < scene.base_radius_px < 1.6


def test_simulated_calibration_with_a_reflector_on_the_wall_finds_the_floor_markers():
    cal = simulate_calibration(
        CalibrationConfig(
            seed=3, empty_s=0.4, placing_s=0.8, still_s=0.5, scene=SceneConfig(interferer=True)
        )
    )
    scene = calibrate_scene(cal.frames(), cal.header.camera_model(), PARAMS)
    uv_error = matched_error_mm(
        np.c_[scene.marker_uv_px, np.zeros(4)], np.c_[cal.truth.floor_marker_uv_px, np.zeros(4)]
    )
    assert np.max(uv_error) < 0.3
    assert np.max(matched_error_mm(scene.marker_xyz_mm, cal.truth.floor_marker_xyz_mm)) < 6.0
    # The empty room (Sec. III-A): the reflector where it was (it drifts), the hot pixels.
    camera = cal.header.camera_model()
    empty_t_s = np.linspace(0.0, cal.config.empty_s, 50)
    reflector_uv = project_points(camera, interferer_xyz_mm(cal.scene, empty_t_s))
    assert len(scene.interferer_uv_px) == 1
    assert np.min(np.linalg.norm(reflector_uv - scene.interferer_uv_px, axis=1)) < 0.5
    assert scene.interferer_radius_px[0] > 1.0 and scene.interferer_area_px[0] > 4
    hot = np.flatnonzero(cal.renderer.defects.hot.ravel())
    assert len(hot) >= 5 and set(scene.hot_pixel_index) == set(hot)
    state = scene.mocap_state(PARAMS)
    assert np.array_equal(state.defect_index, np.sort(hot))
    assert np.array_equal(state.tracks[0].uv_px, scene.interferer_uv_px[0])


def test_a_scene_saved_before_the_empty_room_was_kept_loads_with_nothing_known_of_it():
    scene = calibrate_scene(constructed_recording(rectangle_on_floor()), CAMERA, PARAMS)
    old = {k: v for k, v in scene.to_dict().items() if not k.startswith(("interferer", "hot"))}
    loaded = SceneCalibration.from_dict(old)
    assert loaded.interferer_uv_px.shape == (0, 2) and loaded.hot_pixel_index.size == 0
    state = loaded.mocap_state(PARAMS)
    assert state.tracks == () and state.defect_index.size == 0
    del old["floor_normal"]
    with pytest.raises(ValueError, match="missing \\['floor_normal'\\]"):
        SceneCalibration.from_dict(old)


def test_the_empty_room_is_kept_only_if_seen_still_before_anyone_moves():
    # A saturated reflector on the wall from the first frame (at u 300, v 60), still.
    frames = constructed_recording(rectangle_on_floor(), reflector_drift_px_per_frame=0.0)
    scene = calibrate_scene(frames, CAMERA, PARAMS)
    assert len(scene.interferer_uv_px) == 1
    assert np.allclose(scene.interferer_uv_px[0], [300.0, 60.0], atol=0.05)
    assert scene.hot_pixel_index.size == 0  # the constructed sensor has none
    # Someone passes through from the second frame on (a bright patch moving), then the
    # markers are placed as before: the room was never seen empty and still first.
    passing = []
    for k in range(3):
        ir = frames[0].ir.copy()
        ir[200:260, 100 + 40 * k : 130 + 40 * k] = 3000
        passing.append(Frame(0, 0, ir, frames[0].depth_mm))
    late = [frames[0], *passing, *frames]
    late = [Frame(k, k * 33333, f.ir, f.depth_mm) for k, f in enumerate(late)]
    scene = calibrate_scene(late, CAMERA, PARAMS)
    assert len(scene.marker_uv_px) == 4
    assert scene.interferer_uv_px.shape == (0, 2) and scene.mocap_state(PARAMS).tracks == ()
