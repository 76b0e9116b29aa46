"""Integration: the core on a short simulated session with default realism."""

import numpy as np
import pytest

simulate = pytest.importorskip("telegait.simulate")
if not hasattr(simulate, "simulate_session"):
    pytest.skip("telegait.simulate.simulate_session is not available yet", allow_module_level=True)

from telegait.mocap.pipeline import empty_scene_state, process_frame  # noqa: E402
from telegait.mocap.scoring import match_frame  # noqa: E402
from telegait.params import PipelineParams  # noqa: E402

N_FRAMES = 60


def test_short_session_meets_detection_and_3d_accuracy():
    from telegait.simulate.config import SceneConfig

    scene = SceneConfig(interferer=True)
    sim = simulate.simulate_session(simulate.SessionConfig(seed=1, scene=scene, static_s=0.5))
    calib = simulate.simulate_calibration(simulate.CalibrationConfig(seed=1, scene=scene))
    camera = sim.header.camera_model()
    params = PipelineParams()
    state = empty_scene_state([calib.render_frame(i).ir for i in range(5)], camera, params)
    truth = sim.truth
    # Frames from the start of walking, where blur and motion are present.
    walk = next(p for p in sim.header.phases if p.name == "walk")
    visible = detected = false = 0
    errors = []
    for i in range(walk.start_frame, walk.start_frame + N_FRAMES):
        frame = sim.render_frame(i)
        markers, state = process_frame(frame.ir, frame.depth_mm, camera, params, state)
        score = match_frame(markers.uv_px, truth.marker_uv_px[i], truth.marker_visible[i])
        visible += score.n_visible
        detected += score.n_detected
        false += score.n_false
        ok = score.marker >= 0
        errors.extend(
            np.linalg.norm(
                markers.centre_xyz_mm[ok] - truth.marker_xyz_mm[i][score.marker[ok]], axis=1
            )
        )
    errors = np.array(errors)
    assert detected / visible >= 0.98
    assert false / N_FRAMES <= 0.1
    assert np.nanmedian(errors) <= 7.0
    assert np.nanpercentile(errors, 95) <= 20.0
