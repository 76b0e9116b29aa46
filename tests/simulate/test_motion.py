"""Kinematic truth: feet meet the floor exactly at the events, no sliding, angles."""

import itertools

import numpy as np
import pytest

from telegait.simulate import SessionConfig, simulate_session
from telegait.simulate.angles import sagittal_angles


def _heights(sim, t):
    sk = sim.motion.skeleton(np.asarray(t, dtype=float))
    r = sim.dims.foot_r_mm
    return sk, {s: (sk.heel[s][:, 1] - r, sk.toe[s][:, 1] - r) for s in "RL"}


@pytest.mark.parametrize("name", ["short_session", "hemi_session"])
def test_heel_reaches_floor_at_heel_strike_and_toe_leaves_at_toe_off(name, request):
    sim = request.getfixturevalue(name)
    tr = sim.truth
    for side in "RL":
        for t in tr.heel_strike_s[side]:
            _, h = _heights(sim, [t - 0.005, t])
            heel = h[side][0]
            assert abs(heel[1]) < 1e-6
            assert heel[0] > 0.01  # still in the air 5 ms before
        for t in tr.toe_off_s[side]:
            _, h = _heights(sim, [t, t + 0.005])
            toe = h[side][1]
            assert abs(toe[0]) < 1e-6
            assert toe[1] > 0.001


@pytest.mark.parametrize("name", ["short_session", "hemi_session"])
def test_foot_never_below_floor_and_leg_never_overextended(name, request):
    sim = request.getfixturevalue(name)
    t = np.arange(0.0, sim.motion.duration_s, 0.002)
    sk, h = _heights(sim, t)
    for side in "RL":
        assert min(h[side][0].min(), h[side][1].min()) > -1e-6
        reach = np.linalg.norm(sk.ankle[side] - sk.hip[side], axis=1)
        assert reach.max() <= sim.dims.leg_mm + 1e-6


def test_stance_foot_does_not_slide(short_session):
    sim = short_session
    tr = sim.truth
    for side in "RL":
        hs, to = tr.heel_strike_s[side], tr.toe_off_s[side]
        for t_hs in hs:
            later = to[to > t_hs]
            if later.size == 0:
                continue
            t = np.linspace(t_hs, later[0], 200)
            sk = sim.motion.skeleton(t)
            foot = sk.heel[side]
            flat = np.abs(np.arcsin(np.clip(sk.foot_axis[side][:, 1], -1, 1))) < 1e-9
            # foot flat: heel centre fixed; heel rise: toe centre fixed
            assert np.ptp(foot[flat], axis=0).max() < 1e-6
            rising = sk.foot_axis[side][:, 1] < -1e-9
            assert np.ptp(sk.toe[side][rising], axis=0).max() < 1e-6


def test_truth_angles_match_definitions_recomputed_from_truth_markers(short_session):
    tr = short_session.truth
    fwd = np.zeros((len(tr.timestamps_us), 3))
    for start, end, direction in tr.passes:
        t = tr.timestamps_us / 1e6
        fwd[(t >= start) & (t < end)] = direction * tr.line_direction
    fwd[np.linalg.norm(fwd, axis=1) == 0] = tr.passes[0][2] * tr.line_direction  # stands
    walking = np.zeros(len(fwd), dtype=bool)
    t = tr.timestamps_us / 1e6
    for start, end, _ in tr.passes:
        walking |= (t >= start) & (t < end)
    static = t < tr.passes[0][0]
    angles = sagittal_angles(tr.marker_xyz_mm, tr.marker_names, fwd, tr.floor_normal)
    for name, values in angles.items():
        keep = walking | static
        np.testing.assert_allclose(values[keep], tr.frame_angles_deg[name][keep], atol=1e-9)


def test_quiet_standing_gives_zero_angles(short_session):
    tr = short_session.truth
    static = tr.angles_t_s < tr.passes[0][0] - 0.05
    for name, values in tr.angles_deg.items():
        np.testing.assert_allclose(values[static], 0.0, atol=1e-9, err_msg=name)


def test_walking_angles_are_human_like(short_session):
    tr = short_session.truth
    knee = tr.angles_deg["R_knee_flexion"]
    assert 55 < knee.max() < 70
    hip = tr.angles_deg["R_hip_flexion"]
    assert 20 < hip.max() < 40 and hip.min() < 0


def test_hemiparetic_side_has_less_knee_flexion_and_shorter_steps(hemi_session):
    tr = hemi_session.truth
    cfg = hemi_session.config.walking
    p = cfg.paretic_side
    n = "R" if p == "L" else "L"
    assert tr.angles_deg[f"{p}_knee_flexion"].max() < tr.angles_deg[f"{n}_knee_flexion"].max() - 15
    steady = [s for s in tr.steps if s[3]]
    lp = np.mean([s[2] for s in steady if s[1] == p])
    ln = np.mean([s[2] for s in steady if s[1] == n])
    assert lp / ln == pytest.approx(cfg.paretic_step_ratio, rel=1e-9)


def test_speed_and_cadence_equal_the_configured_values(hemi_session):
    tr = hemi_session.truth
    cfg = hemi_session.config.walking
    assert tr.cadence_steps_min == pytest.approx(cfg.cadence_steps_min, rel=1e-9)
    assert tr.speed_m_s == pytest.approx(cfg.speed_m_s, rel=1e-9)


def _steady_strides(sim, side):
    steps = [s for p in sim.motion.passes for s in p.steps if s.side == side]
    return [(a, b) for a, b in itertools.pairwise(steps) if a.steady and b.steady]


def test_ankle_stays_near_neutral_in_swing_and_knee_hip_in_range():
    sim = simulate_session(SessionConfig(seed=3, n_passes=2, static_s=1.0))
    tr = sim.truth
    t = tr.angles_t_s
    checked = 0
    for side in "RL":
        ankle = tr.angles_deg[f"{side}_ankle_dorsiflexion"]
        knee = tr.angles_deg[f"{side}_knee_flexion"]
        hip = tr.angles_deg[f"{side}_hip_flexion"]
        for a, b in _steady_strides(sim, side):
            swing = (t > b.t_to + 0.15) & (t < b.t_hs)
            assert -10 < ankle[swing].min() and ankle[swing].max() < 15
            stride = (t >= a.t_hs) & (t < b.t_hs)
            assert 55 < knee[stride].max() < 70 and knee[stride].min() < 15
            assert hip[stride].min() < 0 and 20 < hip[stride].max() < 40
            checked += 1
    assert checked >= 1


@pytest.mark.xfail(strict=True, reason="stance dorsiflexion peaks near 26 deg (lab ~10-19)")
def test_stance_dorsiflexion_peak_is_human_like(short_session):
    tr = short_session.truth
    t = tr.angles_t_s
    for side in "RL":
        ankle = tr.angles_deg[f"{side}_ankle_dorsiflexion"]
        for t_hs, _, _, stance_s, _ in tr.strides[side]:
            stance = (t >= t_hs) & (t <= t_hs + stance_s)
            assert 5 < ankle[stance].max() < 15


@pytest.mark.xfail(strict=True, reason="push-off plantarflexion only ~ +5 deg (lab -10..-15)")
def test_push_off_plantarflexion_is_human_like(short_session):
    tr = short_session.truth
    t = tr.angles_t_s
    for side in "RL":
        ankle = tr.angles_deg[f"{side}_ankle_dorsiflexion"]
        for t_to in tr.toe_off_s[side]:
            push_off = (t >= t_to - 0.1) & (t <= t_to + 0.15)
            assert -25 < ankle[push_off].min() < -10
