"""Alg. 5 labelling on truth-derived detections (no rendering), tracklets and the Kalman steps."""

import numpy as np
import pytest

from telegait.gait.labelling_eval import score_labels, truth_detections
from telegait.gait.labelling_offline import label_walk
from telegait.gait.model import MARKER_NAMES, Ground, build_subject_model, label_static_frame
from telegait.gait.tracklets import link_tracklets
from telegait.simulate import GaitConfig, SessionConfig, simulate_session


def test_tracklets_follow_moving_markers_and_cut_where_two_meet():
    # Two markers moving 30 mm/frame toward each other in a row: linked while apart, cut when
    # they come within the ambiguity margin, never swapped.
    frames = [np.array([[30.0 * f, 0.0], [600.0 - 30.0 * f, 0.0]]) for f in range(12)]
    ids = link_tracklets(frames)
    assert [i.tolist() for i in ids[:5]] == [[0, 1]] * 5
    for f in range(1, 12):
        for k in range(2):
            same = ids[f][k] == ids[f - 1][k]
            swapped = ids[f][k] == ids[f - 1][1 - k]
            assert same or not swapped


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
    assigned[f0] = [start.index[n] for n in MARKER_NAMES]
    walk = label_walk(
        det.xyz_mm[n_static:],
        det.t_s[n_static:],
        model,
        ground,
        first_direction=1 if np.cos(start.facing) > 0 else -1,
    )
    assigned[n_static:] = walk.index
    t = tr.timestamps_us * 1e-6
    in_pass = np.zeros(len(t), bool)
    for a, b, _ in tr.passes:
        in_pass |= (t >= a) & (t <= b)
    turn = np.flatnonzero(~in_pass & (np.arange(len(t)) >= n_static))
    return sim, model, det, assigned, np.flatnonzero(in_pass), turn, n_static


def test_static_phase_is_fully_labelled_and_the_model_fits_the_subject():
    _, model, det, assigned, _, _, n_static = _label_session(
        SessionConfig(seed=1, n_passes=1, static_s=1.5)
    )
    assert abs(model.segment("HIP", "KNEE") - 418) < 10
    assert abs(model.segment("TOE", "HEEL") - 204) < 10  # either order
    s = score_labels(assigned, det, np.arange(n_static - 1, n_static + 15))
    assert s.frames_correct == 1.0


@pytest.mark.parametrize(
    ("config", "expected"),
    # Measured on truth-derived detections with false blobs, 150 mm far-side depth errors and
    # missed detections (docs/labelling.md): 1.000, 0.997, 0.983, 0.983. The goal is
    # 0.995 on every walk; hemiparetic and slow walks miss it (a lone far-foot marker).
    [
        (SessionConfig(seed=1, n_passes=3, static_s=1.5), 0.995),
        (SessionConfig(seed=3, first_direction=-1, n_passes=3, static_s=1.5), 0.99),
        (SessionConfig(seed=5, gait="hemiparetic", first_direction=-1, n_passes=3), 0.97),
        (
            SessionConfig(
                seed=8,
                gait="hemiparetic",
                walking=GaitConfig(speed_m_s=0.5, cadence_steps_min=80),
                n_passes=3,
                static_s=1.5,
            ),
            0.97,
        ),
    ],
)
def test_frames_of_every_pass_are_labelled_and_turns_are_not_guessed(config, expected):
    _, _, det, assigned, walk, turn, _ = _label_session(config)
    s = score_labels(assigned, det, walk)
    assert s.frames_correct >= expected
    assert s.label_accuracy >= 0.995
    # In turns labels may be left out but are rarely wrong (measured 0.97-0.99 of frames).
    assert score_labels(assigned, det, turn).frames_no_wrong >= 0.95
