"""Alg. 5 labelling on truth-derived detections (no rendering) and the Kalman steps (2D use)."""

import numpy as np
import pytest

from telegait.gait import labelling_kalman as kf
from telegait.gait.labelling import label_frames
from telegait.gait.labelling_eval import score_labels, truth_detections
from telegait.gait.model import MARKER_NAMES, Ground, build_subject_model, label_static_frame
from telegait.simulate import SessionConfig, simulate_session


def test_kalman_steps_match_the_matrix_form():
    rng = np.random.default_rng(0)
    pos, vel = rng.normal(size=(2, 3)), rng.normal(size=(2, 3))
    cov = kf.initial_covariance(2, 10.0, 100.0)
    p1, v1, c1 = kf.predict(pos, vel, cov, 0.033, 2000.0)
    f = np.array([[1, 0.033], [0, 1]])
    q = 2000.0**2 * np.array([[0.033**4 / 4, 0.033**3 / 2], [0.033**3 / 2, 0.033**2]])
    np.testing.assert_allclose(c1[0], f @ cov[0] @ f.T + q)
    np.testing.assert_allclose(p1, pos + 0.033 * vel)
    z = rng.normal(size=(2, 3))
    p2, v2, c2 = kf.update(p1, v1, c1, z, 5.0)
    h = np.array([[1.0, 0.0]])
    k = c1[1] @ h.T / (h @ c1[1] @ h.T + 25.0)
    np.testing.assert_allclose(p2[1], p1[1] + k[0, 0] * (z[1] - p1[1]))
    np.testing.assert_allclose(v2[1], v1[1] + k[1, 0] * (z[1] - p1[1]))
    np.testing.assert_allclose(c2[1], (np.eye(2) - k @ h) @ c1[1])


def _label_session(config, seed=0):
    sim = simulate_session(config)
    tr = sim.truth
    ground = Ground(
        tr.floor_normal, tr.floor_offset_mm, tr.line_direction, sim.scene.to_camera(np.zeros(3))
    )
    det = truth_detections(tr, ground, np.random.default_rng(seed))
    n_static = sim.header.phases[0].end_frame + 1
    model = build_subject_model(det.xyz_mm[:n_static], ground)
    f0 = n_static - 1
    start = label_static_frame(det.xyz_mm[f0], ground)
    assert start is not None
    assigned = np.full((len(det.xyz_mm), len(MARKER_NAMES)), -1)
    assigned[f0:] = label_frames(det.xyz_mm[f0:], det.t_s[f0:], model, ground, start)
    t = tr.timestamps_us * 1e-6
    in_pass = np.zeros(len(t), bool)
    for a, b, _ in tr.passes:
        in_pass |= (t >= a) & (t <= b)
    return sim, model, det, assigned, np.flatnonzero(in_pass), n_static


def test_static_phase_is_fully_labelled_and_the_model_fits_the_subject():
    _, model, det, assigned, _, n_static = _label_session(
        SessionConfig(seed=1, n_passes=1, static_s=1.5)
    )
    assert abs(model.segment("HIP", "KNEE") - 418) < 10
    assert abs(model.segment("TOE", "HEEL") - 204) < 10  # either order
    # Labelling starts at the last static frame; the subject then starts walking.
    s = score_labels(assigned, det, np.arange(n_static - 1, n_static + 15))
    assert s.frames_correct == 1.0


@pytest.mark.parametrize(
    ("gait", "direction", "expected"),
    # Measured on truth-derived detections with false blobs, 150 mm far-side depth errors and
    # missed detections (docs/labelling.md); the goal is 0.995 on every walk.
    [("normal", 1, 0.99), ("normal", -1, 0.97), ("hemiparetic", 1, 0.95)],
)
def test_first_pass_frames_are_fully_labelled(gait, direction, expected):
    _, _, det, assigned, walk, _ = _label_session(
        SessionConfig(seed=1, gait=gait, first_direction=direction, n_passes=1, static_s=1.5)
    )
    s = score_labels(assigned, det, walk)
    assert s.frames_correct >= expected
    assert s.label_accuracy >= 0.99


def test_passes_after_a_turn_are_labelled_less_well_than_the_goal():
    # Known shortfall (issue #4 open): after a turn the far-side foot labels are often lost
    # or wrong. Measured 0.39 of in-pass frames fully correct, 0.85 of labels right.
    _, _, det, assigned, walk, _ = _label_session(SessionConfig(seed=1, static_s=1.5))
    s = score_labels(assigned, det, walk)
    assert s.frames_correct > 0.35
    assert s.label_accuracy > 0.8
