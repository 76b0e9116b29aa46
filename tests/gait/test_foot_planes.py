"""A swinging foot's excursion from its sagittal plane (telegait.gait.foot_planes), on the
simulator's exact hemiparetic kinematics (the paretic foot circumducts 50 mm)."""

import numpy as np
import pytest

from telegait.gait.foot_planes import foot_excursion_mm, swing_runs, swinging_foot_planes
from telegait.gait.model import MARKER_NAMES, Ground
from telegait.params import LabellingParams
from telegait.simulate import SessionConfig, simulate_session

LP = LabellingParams()
FOOT = ("ANKLE", "HEEL", "TOE")


@pytest.fixture(scope="module")
def hemi():
    """Truth of a hemiparetic session (no rendering), in ground coordinates."""
    sim = simulate_session(SessionConfig(seed=4, gait="hemiparetic", n_passes=3, static_s=1.0))
    tr = sim.truth
    ground = Ground(tr.floor_normal, tr.floor_offset_mm, tr.line_direction)
    t = tr.timestamps_us * 1e-6
    in_pass = np.zeros(t.size, bool)
    for a, b, _ in tr.passes:
        in_pass |= (t >= a) & (t <= b)
    order = [list(tr.marker_names).index(n) for n in MARKER_NAMES]
    xyz = np.where(in_pass[:, None, None], np.asarray(tr.marker_xyz_mm)[:, order], np.nan)
    return sim, ground, t, xyz


def _plane_depth(ground, t, xyz, passes):
    """Each label's plane: its median depth over each pass (the footprint line of a foot)."""
    d = xyz @ ground.depth_direction
    plane = np.full(d.shape, np.nan)
    for a, b, _ in passes:
        sel = (t >= a) & (t <= b)
        plane[sel] = np.nanmedian(d[sel], axis=0)
    return d, plane


def _swings(along, t, max_gap_frames=LP.foot_swing_frames):
    """swing_runs with the default LabellingParams."""
    return swing_runs(
        along, t, min_speed_mm_s=LP.foot_moving_speed_mm_s,
        peak_speed_mm_s=LP.foot_swing_speed_mm_s, min_frames=LP.foot_swing_frames,
        max_gap_frames=max_gap_frames,
    )  # fmt: skip


def _between_the_heels(plane):
    return 0.5 * (plane[:, MARKER_NAMES.index("R_HEEL")] + plane[:, MARKER_NAMES.index("L_HEEL")])


def test_swings_run_from_toe_off_to_heel_strike(hemi):
    sim, ground, t, xyz = hemi
    along = xyz @ ground.line_direction
    for side in "RL":
        cols = [MARKER_NAMES.index(f"{side}_{b}") for b in FOOT]
        runs = _swings(along[:, cols], t)
        to, hs = sim.truth.toe_off_s[side], sim.truth.heel_strike_s[side]
        swings = [(a, hs[hs > a][0]) for a in to if np.any(hs > a)]
        passes = sim.truth.passes
        swings = [(a, b) for a, b in swings if any(p0 <= a and b <= p1 for p0, p1, _ in passes)]
        assert len(swings) >= 6
        for a, b in swings:
            run = [r for r in runs if t[r[0]] < b and t[r[1] - 1] > a]
            assert len(run) == 1, (side, a, b, run)
            # the run's first and last frame within two frames after TO / before HS (one
            # before / after: the speed is a central difference)
            assert -0.034 <= t[run[0][0]] - a <= 0.067
            assert -0.034 <= b - t[run[0][1] - 1] <= 0.067


def test_a_marker_hidden_for_a_few_frames_does_not_split_the_swing(hemi):
    _, ground, t, xyz = hemi
    col = MARKER_NAMES.index("L_HEEL")
    along = (xyz @ ground.line_direction)[:, [col]]
    runs = _swings(along, t, max_gap_frames=4)
    a, b = runs[2]
    hidden = along.copy()
    hidden[(a + b) // 2 - 1 : (a + b) // 2 + 2] = np.nan  # 3 frames mid-swing
    assert _swings(hidden, t, max_gap_frames=4) == runs


def test_the_paretic_foot_s_circumduction_is_recovered_from_poor_depths(hemi):
    sim, ground, t, xyz = hemi
    d, plane = _plane_depth(ground, t, xyz, sim.truth.passes)
    along = xyz @ ground.line_direction
    rng = np.random.default_rng(0)
    # Located depths: 4 mm noise, and a third of them another surface's (100-300 mm nearer).
    located = d + rng.normal(0, 4.0, d.shape)
    other = rng.random(d.shape) < 0.33
    located[other] -= rng.uniform(100, 300, np.count_nonzero(other))
    line = _between_the_heels(plane)
    paretic = sim.config.walking.paretic_side
    for side in "RL":
        cols = [MARKER_NAMES.index(f"{side}_{b}") for b in FOOT]
        runs = _swings(along[:, cols], t)
        outward = np.sign(plane[:, cols[1]] - line)
        shift = foot_excursion_mm(
            located[:, cols] - plane[:, cols], outward, runs,
            max_mm=LP.foot_excursion_max_mm, min_mm=LP.foot_excursion_min_mm,
            n_terms=LP.foot_excursion_terms,
        )  # fmt: skip
        true = d[:, cols[1]] - plane[:, cols[1]]
        swing = np.zeros(t.size, bool)
        for a, b in runs:
            swing[a:b] = True
        if side == paretic:
            assert np.nanmax(np.abs(true[swing])) > 40.0  # the simulator's 50 mm
            err = shift[swing] - true[swing]
            assert np.sqrt(np.nanmean(err**2)) < 8.0
            assert np.sqrt(np.nanmean(true[swing] ** 2)) > 25.0  # the plane alone: off by this
        else:
            assert np.all(shift == 0.0)  # no circumduction: the foot keeps to its plane
        assert np.all(shift[~swing] == 0.0)


def test_planes_of_the_feet_follow_the_swing_and_the_rest_keep_theirs(hemi):
    sim, ground, t, xyz = hemi
    d, plane = _plane_depth(ground, t, xyz, sim.truth.passes)
    line = _between_the_heels(plane)
    out = swinging_foot_planes(plane, xyz, t, line, ground, LP)
    paretic = sim.config.walking.paretic_side
    moved = np.nanmax(np.abs(out - plane), axis=0)
    for k, name in enumerate(MARKER_NAMES):
        if name[0] == paretic and name[2:] in FOOT:
            assert moved[k] > 30.0, name
            err_before = np.nanmean(np.abs(d[:, k] - plane[:, k]))
            err_after = np.nanmean(np.abs(d[:, k] - out[:, k]))
            assert err_after < 0.5 * err_before, name
        else:
            assert moved[k] == 0.0, name


def test_residuals_of_the_wrong_shape_are_refused():
    with pytest.raises(ValueError, match="shape"):
        foot_excursion_mm(np.zeros(5), np.ones(5), [], max_mm=80, min_mm=10, n_terms=3)
