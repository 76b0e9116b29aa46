"""Alg. 5 labelling on truth-derived detections (no rendering) and the Kalman steps."""

import numpy as np

from telegait.gait import labelling_kalman as kf
from telegait.gait.labelling import MarkerLabeller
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


def _truth_detections(seed=0, noise_mm=5.0):
    sim = simulate_session(SessionConfig(seed=1, n_passes=1, static_s=1.5))
    tr = sim.truth
    rng = np.random.default_rng(seed)
    frames, ids = [], []
    for i in range(len(tr.timestamps_us)):
        v = np.flatnonzero(tr.marker_visible[i])
        x = tr.marker_xyz_mm[i][v] + rng.normal(0, noise_mm, (v.size, 3))
        perm = rng.permutation(v.size)
        frames.append(x[perm])
        ids.append(v[perm])
    mid = 0.5 * (tr.marker_xyz_mm[0, 1] + tr.marker_xyz_mm[0, 7])
    ground = Ground(tr.floor_normal, tr.floor_offset_mm, tr.line_direction, mid)
    return sim, frames, ids, ground


def test_static_phase_is_labelled_correctly_and_walking_labels_are_mostly_right():
    sim, frames, ids, ground = _truth_detections()
    tr = sim.truth
    n_static = sim.header.phases[0].end_frame + 1
    model = build_subject_model(frames[:n_static], ground)
    assert abs(model.segment("HIP", "KNEE") - 418) < 10
    assert abs(model.segment("HEEL", "TOE") - 204) < 10
    t = tr.timestamps_us * 1e-6
    start = label_static_frame(frames[0], ground)
    assert start is not None and start.near_side == "R"
    lab = MarkerLabeller(model, ground)
    lab.start(frames[0], start, t[0])
    right = wrong = 0
    static_ok = True
    for f in range(1, len(frames)):
        idx = lab.push(frames[f], t[f])
        for m, j in enumerate(idx):
            if j < 0:
                continue
            ok = ids[f][j] == m
            right += ok
            wrong += not ok
            if f < n_static and not ok:
                static_ok = False
        if f < n_static:
            # Every visible marker of the standing subject is labelled.
            assert np.all(idx[tr.marker_visible[f]] >= 0), (f, MARKER_NAMES)
    assert static_ok
    # Measured on this session (docs/labelling.md): far below the bench goal of 99.5 %.
    assert right / (right + wrong) > 0.8
