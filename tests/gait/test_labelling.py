"""Alg. 5 labelling on truth-derived detections (no rendering), tracklets and the Kalman steps."""

import numpy as np
import pytest
from scipy.ndimage import median_filter

from telegait.gait.labelling_eval import match_detections, score_labels, truth_detections
from telegait.gait.labelling_offline import label_walk
from telegait.gait.model import MARKER_NAMES, Ground, build_subject_model, label_static_frame
from telegait.gait.tracklets import link_tracklets
from telegait.params import LabellingParams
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


def _label_walk(config, seed=0, lateral_bias_mm=0.0, params=None):
    """Truth-derived detections of a session, its static-trial model (lateral offsets moved
    out by ``lateral_bias_mm``) and the walk's labels (``params``: LabellingParams)."""
    sim = simulate_session(config)
    tr = sim.truth
    ground = Ground(
        tr.floor_normal, tr.floor_offset_mm, tr.line_direction, sim.scene.to_camera(np.zeros(3))
    )
    det = truth_detections(tr, ground, np.random.default_rng(seed))
    n_static = sim.header.phases[0].end_frame + 1
    model = build_subject_model(det.xyz_mm[:n_static], ground)
    if lateral_bias_mm:
        biased = {b: v + lateral_bias_mm for b, v in model.lateral_offset_mm.items()}
        model = model.model_copy(update={"lateral_offset_mm": biased})
    start = label_static_frame(det.xyz_mm[n_static - 1], ground)
    assert start is not None
    walk = label_walk(
        det.xyz_mm[n_static:],
        det.t_s[n_static:],
        model,
        ground,
        params,
        first_direction=1 if np.cos(start.facing) > 0 else -1,
    )
    return sim, ground, det, model, start, walk, n_static


def test_the_labelling_costs_are_its_parameters():
    # Table I's group decides, not constants in the module: with candidates allowed only
    # 1 mm from the trunk along the line, few are labelled (the trunk's position is the median
    # of its detections' along-line positions: one of them lies on it); with a pass needing
    # longer than the whole walk, no frame is walking and none is labelled.
    config = SessionConfig(seed=1, n_passes=1, static_s=1.5)
    walk = _label_walk(config)[5]
    near = LabellingParams(upper_along_mm=1.0, knee_along_mm=1.0, foot_along_mm=1.0)
    close = _label_walk(config, params=near)[5]
    never = _label_walk(config, params=LabellingParams(min_pass_s=60.0))[5]
    n = (walk.index >= 0).sum()
    assert n > 0.5 * walk.index.size  # most labels in most frames
    assert (close.index >= 0).sum() < 0.25 * n
    assert (never.index >= 0).sum() == 0 and not never.direction.any()


def _label_session(config, seed=0):
    sim, _, det, model, start, walk, n_static = _label_walk(config, seed)
    tr = sim.truth
    f0 = n_static - 1
    assigned = np.full((len(det.xyz_mm), len(MARKER_NAMES)), -1)
    assigned[f0] = [start.index[n] for n in MARKER_NAMES]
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
    # missed detections (docs/labelling.md): 1.000, 0.997, 1.000, 0.997 since far-side lateral
    # markers cost extra (was 1.000, 0.997, 0.983, 0.983: a lone far-foot marker named ANKLE
    # or TOE). The goal, 0.995, on every walk.
    [
        (SessionConfig(seed=1, n_passes=3, static_s=1.5), 0.995),
        (SessionConfig(seed=3, first_direction=-1, n_passes=3, static_s=1.5), 0.995),
        (SessionConfig(seed=5, gait="hemiparetic", first_direction=-1, n_passes=3), 0.995),
        (
            SessionConfig(
                seed=8,
                gait="hemiparetic",
                walking=GaitConfig(speed_m_s=0.5, cadence_steps_min=80),
                n_passes=3,
                static_s=1.5,
            ),
            0.995,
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


def _clean_detections(config, seed):
    """A session's truth detections without misses or false blobs, and its static model.

    Returns
    -------
    tr : SessionTruth
    ground : Ground
    det : TruthDetections
    model : SubjectModel
    n_static : int
        Frames of the static trial.
    """
    sim = simulate_session(config)
    tr = sim.truth
    ground = Ground(
        tr.floor_normal, tr.floor_offset_mm, tr.line_direction, sim.scene.to_camera(np.zeros(3))
    )
    det = truth_detections(tr, ground, np.random.default_rng(seed), miss_rate=0, false_blob_rate=0)
    n_static = sim.header.phases[0].end_frame + 1
    model = build_subject_model(det.xyz_mm[:n_static], ground)
    return tr, ground, det, model, n_static


def _label_frames(frames, tr, ground, model, n_static, params=None):
    """label_walk on the walking frames (detections (K_f, 3) per frame), facing as the last
    static frame's."""
    start = label_static_frame(frames[n_static - 1], ground)
    return label_walk(
        frames[n_static:], tr.timestamps_us[n_static:] * 1e-6, model, ground, params,
        first_direction=1 if np.cos(start.facing) > 0 else -1,
    )  # fmt: skip


def _side_view_walk(far_heel_shift_mm=0.0, near_heel_shift_mm=0.0, params=None):
    """A walk labelled from truth detections as rendered side views give them: the far foot's
    ANKLE and TOE left out (they face away from the camera), the far HEEL's depth shifted by
    ``far_heel_shift_mm`` in every frame and the near HEEL's by ``near_heel_shift_mm`` in the
    walking frames.

    Returns
    -------
    walk : WalkLabels
    ids : list of ndarray
        Truth marker index of every kept detection, per frame.
    near_heel : list of int
        Truth index of the near HEEL per frame (-1 where not detected).
    n_static : int
    names : list of str
        Truth marker names.
    """
    tr, ground, det, model, n_static = _clean_detections(
        SessionConfig(seed=2, n_passes=2, static_s=1.5), 0
    )
    names = list(tr.marker_names)
    ankle_toe = [names.index(n) for n in names if n[2:] in ("ANKLE", "TOE")]
    heels = [names.index(n) for n in names if n[2:] == "HEEL"]
    frames, ids, near_heel = [], [], []
    for f, (x, i) in enumerate(zip(det.xyz_mm, det.truth_index, strict=True)):
        d = x @ ground.depth_direction
        far = d > np.median(np.asarray(tr.marker_xyz_mm[f]) @ ground.depth_direction)
        x = x.copy()
        far_heel = far & np.isin(i, heels)
        x[far_heel] *= ((d[far_heel] + far_heel_shift_mm) / d[far_heel])[:, None]
        nh = ~far & np.isin(i, heels)
        if f >= n_static:
            x[nh] *= ((d[nh] + near_heel_shift_mm) / d[nh])[:, None]
        keep = ~(far & np.isin(i, ankle_toe))
        frames.append(x[keep])
        ids.append(i[keep])
        near_heel.append(int(i[nh][0]) if nh.any() else -1)
    walk = _label_frames(frames, tr, ground, model, n_static, params)
    return walk, ids, near_heel, n_static, names


@pytest.mark.parametrize("depth_shift_mm", [-150.0, 50.0])
def test_lone_far_heel_is_still_the_heel(depth_shift_mm):
    # Rendered side views show only the far foot's HEEL (its ANKLE and TOE face away from the
    # camera), often read at the near foot's depth (Alg. 3's nearest layer, ~150 mm in front)
    # or a little deep. With no other far-foot marker to fit, it was named ANKLE (-150 mm:
    # 235 of 494 frames before the ANKLE's height floor, 12 after) or TOE (+50 mm: 235 of 494);
    # with the far-lateral cost, 0 of 494 in both.
    walk, ids, _, n_static, names = _side_view_walk(far_heel_shift_mm=depth_shift_mm)
    heels = [names.index(n) for n in names if n[2:] == "HEEL"]
    heel_labels = [
        MARKER_NAMES[m][2:]
        for j, f in enumerate(range(n_static, len(ids)))
        for m, k in enumerate(walk.index[j])
        if k >= 0 and ids[f][k] in heels
    ]
    assert len(heel_labels) > 400
    assert np.mean(np.array(heel_labels) != "HEEL") < 0.01


def test_a_pass_straight_after_another_is_labelled_with_its_own_facing():
    # A walk whose trunk never slows between two passes has no turn frames: the facing runs
    # must still split where the direction changes (they were one run, labelled with the first
    # pass' facing: the second pass came out side-swapped on a rendered walk).
    from telegait.gait.labelling_offline import _facing_runs

    assert _facing_runs(np.array([1, 1, -1, -1, -1, 0, 0, 1])) == [(0, 2), (2, 5), (7, 8)]
    assert _facing_runs(np.array([0, 0])) == []


def test_near_shoulder_read_behind_its_plane_is_never_named_far():
    # The motion capture can read the near SHO on the layer behind it (+140 mm, seen on
    # rendered sessions for the first seconds): alone in its band it looked like the far SHO
    # (capped far cost 4 < near cost 16) and was named so. A lone far-named detection in an
    # upper band now costs 6 more and a near marker read behind its plane at most 8.
    tr, ground, det, model, n_static = _clean_detections(
        SessionConfig(seed=1, n_passes=2, static_s=1.5), 1
    )
    names = list(tr.marker_names)
    sho = [names.index("R_SHO"), names.index("L_SHO")]
    t = tr.timestamps_us * 1e-6
    frames = []
    for f, (x, i) in enumerate(zip(det.xyz_mm, det.truth_index, strict=True)):
        d = x @ ground.depth_direction
        mid = np.median(np.asarray(tr.marker_xyz_mm[f]) @ ground.depth_direction)
        x = x[~(np.isin(i, sho) & (d > mid))].copy()  # the far SHO hidden
        i = i[~(np.isin(i, sho) & (d > mid))]
        near_sho = np.isin(i, sho)
        if t[f] < t[n_static] + 2.0:
            dn = x[near_sho] @ ground.depth_direction
            x[near_sho] *= ((dn + 140.0) / dn)[:, None]
        frames.append((x, i))
    walk = _label_frames([x for x, _ in frames], tr, ground, model, n_static)
    named = [
        (MARKER_NAMES[m], names[i[k]])
        for j, (x, i) in enumerate(frames[n_static:])
        for m, k in enumerate(walk.index[j])
        if k >= 0 and i[k] in sho
    ]
    assert len(named) > 100
    assert all(label == true for label, true in named)


def test_a_lost_near_shoulder_is_not_a_turn():
    # At a line end the near SHO can drop out while the far one is seen: the nearest shoulder
    # depth jumps ~450 mm in one frame. That is not the trunk turning (a turn passes through
    # the depths between), so the pass keeps its facing for its closing step (up to 0.6 s);
    # on a rendered 1.3 m/s walk the labels ended 0.55 s before each pass did.
    from telegait.gait.labelling_offline import _rotated

    p = LabellingParams()
    assert _rotated(30.0, 0.1, p)  # the shoulder turning away
    assert not _rotated(10.0, 2.0, p)  # sway
    assert not _rotated(470.0, 0.3, p)  # the near shoulder lost
    assert _rotated(470.0, 0.9, p)  # ... for longer than a closing step
    assert not _rotated(470.0, 0.9, p.model_copy(update={"closing_step_s": 1.0}))


def test_mid_plane_is_a_line_per_pass_that_the_turns_do_not_pull():
    # Two passes, 150 frames each, a 20-frame turn between. The trunk's mid-plane depth is a
    # straight line per pass (a 30 mm drift over 3 m) with a 1.1 s sway of 10 mm; its
    # per-frame estimates are noisy (5 mm) and, for the first half second of each pass (the
    # trunk still rotating out of the turn), 80 mm in front. A 1 s running median kept the
    # 80 mm for those frames (85 mm plane errors on rendered walks); the fitted line does not.
    from telegait.gait.labelling_offline import _mid_plane

    rng = np.random.default_rng(0)
    t = np.arange(320) / 30.0
    direction = np.r_[np.ones(150), np.zeros(20), -np.ones(150)].astype(np.int64)
    along = np.r_[np.linspace(0, 3000, 150), np.full(20, 3000.0), np.linspace(3000, 0, 150)]
    line = np.where(np.arange(320) < 160, 3000 + 0.01 * along, 3040 - 0.01 * along)
    sway = 10.0 * np.sin(2 * np.pi * t / 1.1)
    raw = line + sway + rng.normal(0, 5.0, 320)
    raw[:15] -= 80.0
    raw[170:185] -= 80.0
    raw[direction == 0] = np.nan
    fit, fit_sway = _mid_plane(raw, along, direction, 9, 3000.0)
    walking = direction != 0
    assert np.max(np.abs(fit - line)[walking]) < 10.0  # Theil-Sen's slope: a few mm
    running = median_filter(np.interp(t, t[walking], raw[walking]), 31, mode="nearest")
    assert np.max(np.abs(running - line)[walking]) > 50.0
    # Where the estimates are good, the sway is followed (it alone is up to 10 mm).
    good = walking.copy()
    good[:15] = good[170:185] = False
    assert np.percentile(np.abs(fit + fit_sway - line - sway)[good], 95) < 6.0
    assert np.percentile(np.abs(fit - line - sway)[good], 95) > 8.0


def test_sagittal_planes_are_re_measured_when_the_static_trial_misjudged_the_midline():
    # The static trial measures the lateral offsets from the heels' midpoint: a far heel read
    # 80 mm deep there puts the model's midline 40 mm off, and every far-side plane 80-90 mm
    # (rendered bench walk). Walking, the far foot's markers seen on their own skin give the
    # midline back: each label's plane within 15 mm of the true marker depth, far side too.
    sim, ground, det, _, _, walk, n_static = _label_walk(
        SessionConfig(seed=1, n_passes=3, static_s=1.5), seed=2, lateral_bias_mm=40.0
    )
    tr = sim.truth
    plane = walk.plane_depth_mm(ground)
    order = [list(tr.marker_names).index(n) for n in MARKER_NAMES]
    true_d = np.asarray(tr.marker_xyz_mm)[n_static:, order] @ ground.depth_direction
    t = det.t_s[n_static:]
    in_pass = np.zeros(len(t), bool)
    for a, b, _ in tr.passes:
        in_pass |= (t >= a + 0.5) & (t <= b - 0.5)
    median_err = np.median(np.abs(plane - true_d)[in_pass & (walk.direction != 0)], axis=0)
    assert np.all(median_err < 15.0), dict(zip(MARKER_NAMES, median_err, strict=True))


def _heel_labels(**side_view):
    """Every heel detection of a :func:`_side_view_walk` (``side_view`` its arguments) in the
    walking frames: (near?, the labels it got, its true name)."""
    walk, ids, near_heel, n_static, names = _side_view_walk(**side_view)
    heels = {names.index(n) for n in names if n[2:] == "HEEL"}
    out = []
    for j, f in enumerate(range(n_static, len(ids))):
        if walk.direction[j] == 0:
            continue
        for k, t in enumerate(ids[f]):
            if t in heels:
                labels = [MARKER_NAMES[m] for m, kk in enumerate(walk.index[j]) if kk == k]
                out.append((t == near_heel[f], labels, names[t]))
    return out


def _near_heel_named_far(cap):
    """(detections labelled, share named far) of the near heel of a side-view walk whose near
    heel is read 220 mm deep (on the floor behind it), labelled with ``near_far_foot_cap``."""
    named = [
        labels[0][0] != true[0]
        for near, labels, true in _heel_labels(
            near_heel_shift_mm=220.0, params=LabellingParams(near_far_foot_cap=cap)
        )
        if near and labels
    ]
    return len(named), float(np.mean(named))


def test_near_heel_read_on_the_floor_behind_it_is_still_the_near_heel():
    # On rendered walks a near heel's depth track follows the floor behind it (120-280 mm deep)
    # for up to 1.5 s. At the general near_far_cap (8) the near heel was named the far heel and
    # the far heel left out (hemiparetic bench walk s3: 45 frames in a row); the foot's own cap
    # lets the rigid near foot keep it. Measured here: 0 of 259 frames named far, 20 of 257
    # with the cap at 8.
    named, far = _near_heel_named_far(LabellingParams().near_far_foot_cap)
    assert named > 200 and far <= 0.01
    assert _near_heel_named_far(8.0)[1] > 0.05


def _far_heel_labelled(far_far_foot_cap):
    """Share of the far HEEL's walking detections labelled as it, its depth read 250 mm deep."""
    right = [
        labels == [true]
        for near, labels, true in _heel_labels(
            far_heel_shift_mm=250.0, params=LabellingParams(far_far_foot_cap=far_far_foot_cap)
        )
        if not near
    ]
    return len(right), float(np.mean(right))


def test_far_heel_read_on_the_floor_behind_it_is_still_the_far_heel():
    # On rendered walks a far heel's depth track follows the floor behind it in swing
    # (150-400 mm deep, hemiparetic bench walk s7: 69 frames in a row). At side_cap (16) it
    # cost more than leaving it out (none_cost 9): 10 of 234 detections labelled here; at the
    # far foot's own cap (8), 225 of 234.
    found, share = _far_heel_labelled(LabellingParams().far_far_foot_cap)
    assert found > 200 and share > 0.95
    assert _far_heel_labelled(LabellingParams().side_cap)[1] < 0.2


def test_a_blob_is_the_marker_in_view_before_one_hidden_behind_it():
    # The near hip in view and the far hip behind it project 0.4 px apart: the blob is the
    # near hip's even where its centre lies nearer the far hip's projection.
    blob = np.array([[100.0, 50.0]])
    markers = np.array([[100.3, 50.0], [100.1, 50.0]])  # near (in view), far (behind)
    assert match_detections(blob, markers).tolist() == [1]
    assert match_detections(blob, markers, 3.0, np.array([0.9, 0.0])).tolist() == [0]
    assert match_detections(blob, markers, 3.0, np.array([0.3, 0.0])).tolist() == [0]
    # A hidden marker still takes a blob that nothing in view is near.
    assert match_detections(blob, markers[1:], 3.0, np.array([0.0])).tolist() == [0]


def test_legs_are_labelled_in_frames_without_a_shoulder_or_hip_detection():
    # A missed near shoulder with the hand over the near hip leaves a frame with no SHO or
    # HIP detection: the trunk's position along the line is then its neighbours', and the
    # legs keep their labels (such a frame was left wholly unlabelled).
    tr, ground, det, model, n_static = _clean_detections(
        SessionConfig(seed=1, n_passes=1, static_s=1.5), 0
    )
    names = list(tr.marker_names)
    t = tr.timestamps_us * 1e-6
    a, b, _ = tr.passes[0]
    in_pass = np.flatnonzero((t > a) & (t < b))
    gutted = in_pass[len(in_pass) // 3 :: 7][:8]
    upper = [names.index(n) for n in names if n[2:] in ("SHO", "HIP")]
    frames, ids = [], []
    for f, (x, i) in enumerate(zip(det.xyz_mm, det.truth_index, strict=True)):
        keep = ~np.isin(i, upper) if f in gutted else np.ones(len(i), bool)
        frames.append(x[keep])
        ids.append(i[keep])
    walk = _label_frames(frames, tr, ground, model, n_static)
    right = total = 0
    for f in gutted:
        for m, k in enumerate(walk.index[f - n_static]):
            if k >= 0:
                total += 1
                right += names[ids[f][k]] == MARKER_NAMES[m]
        assert total > 0, f"frame {f} left unlabelled"
    assert right == total and total >= 4 * len(gutted)


def _heels_named(near_foot_missing_cost):
    """Near heels named otherwise and far heels named right, both heels read 150 mm deep."""
    heels = _heel_labels(
        far_heel_shift_mm=150.0,
        near_heel_shift_mm=150.0,
        params=LabellingParams(near_foot_missing_cost=near_foot_missing_cost),
    )
    near_wrong = [bool(labels) and labels != [true] for near, labels, true in heels if near]
    far_right = [labels == [true] for near, labels, true in heels if not near]
    return float(np.mean(near_wrong)), float(np.mean(far_right))


def test_a_near_heel_read_deep_beside_its_ankle_and_toe_is_not_named_the_far_heel():
    # Hemiparetic bench walk s7: the near heel's depth track lay 100-320 mm behind its plane
    # for a second, and with the standing far heel also read deep, naming the near heel the
    # far heel (and leaving the far heel out) cost 0.4 less than the truth. A near foot shows
    # all three markers, so leaving one unnamed now costs. Measured here: 248 of 259 near
    # heels named the far heel without that cost, 22 with it (far heels right: 0 / 230 of 235).
    near_wrong, far_right = _heels_named(LabellingParams().near_foot_missing_cost)
    assert near_wrong < 0.15 and far_right > 0.95
    near_wrong, far_right = _heels_named(0.0)
    assert near_wrong > 0.8 and far_right < 0.1
