"""`analyse` end to end on a rendered simulated session: bad input gives reasons."""

from types import SimpleNamespace

import numpy as np

from telegait.gait.pipeline import SceneGeometry, analyse, analyse_session
from telegait.simulate import SessionConfig, simulate_session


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
