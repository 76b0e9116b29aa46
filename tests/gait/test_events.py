import numpy as np
import pytest
from scipy.optimize import nnls
from walker import HEEL_RISE, STANCE, _frame, synthetic_walk

from telegait.gait.analyse import prepare_trajectories
from telegait.gait.events import (
    FootEvents,
    _fit_still_point,
    contact_point_heights_mm,
    detect_events,
    find_plateaus,
    fit_foot_model,
    kink_time_s,
    marker_strike_offset_s,
    nonnegative_two_term_residual,
    polynomial_residual_ss,
    quantise,
    rocker_events,
    toe_off_window_s,
)
from telegait.gait.resample import resample
from telegait.params import EventParams, GaitParams

TABLE_I = EventParams()
TEXT = EventParams(left_clip_rate=0.33, right_clip_rate=0.33)


def _errors_ms(got, ref):
    return np.array([(g - ref[np.argmin(np.abs(ref - g))]) * 1000 for g in got])


def test_quantise_levels():
    assert quantise(np.array([10.0, 15.0, 20.0]), 0.1).tolist() == [0, 5, 9]


def _heel_curve(t):
    """Heel on the floor in [0.2, 0.8], [1.3, 1.9] and [2.4, 3) s; parabolic swings of 150 mm."""
    h = np.zeros_like(t)
    for a, b in ((0.8, 1.3), (1.9, 2.4)):
        s = (t - a) / (b - a)
        inside = (s > 0) & (s < 1)
        h[inside] = 600 * s[inside] * (1 - s[inside])
    h[t < 0.2] = 600 * (0.2 - t[t < 0.2])
    return h


@pytest.mark.parametrize("params", [TABLE_I, TEXT], ids=["xi=0.03", "xi=0.33"])
def test_plateaus_of_a_heel_curve_with_known_contacts(params):
    t = np.arange(0, 3, 0.01)
    h = _heel_curve(t)
    found = [(t[p.start], t[p.stop - 1]) for p in find_plateaus(h, params)]
    assert np.allclose(found, [(0.2, 0.8), (1.3, 1.9), (2.4, 2.99)], atol=0.011)
    ev = detect_events(t, h, h, params, method="alg6_contact", contact_band_mm=30)
    assert np.allclose(ev.heel_strike_s, [0.2, 1.3, 2.4], atol=0.006)
    assert np.allclose(ev.toe_off_s, [0.8, 1.9], atol=0.006)


def test_the_breakpoint_window_is_a_parameter():
    # The heel curve above sampled at 30 fps: the breakpoint regression uses the samples within
    # boundary_window_s of each boundary; with 30 ms it has fewer than six and the events are
    # Alg. 6's level crossings (within a frame), not the regression's.
    t = np.arange(0, 3, 1 / 30)
    h = _heel_curve(t)
    narrow = TABLE_I.model_copy(update={"boundary_window_s": 0.03})
    kw = dict(method="alg6_contact", contact_band_mm=30)
    wide = detect_events(t, h, h, TABLE_I, **kw)
    short = detect_events(t, h, h, narrow, **kw)
    level = detect_events(t, h, h, TABLE_I, method="alg6", contact_band_mm=30)
    np.testing.assert_allclose(short.heel_strike_s, level.heel_strike_s)
    np.testing.assert_allclose(short.toe_off_s, level.toe_off_s)
    assert not np.allclose(wide.heel_strike_s, level.heel_strike_s)


def test_plateau_next_to_an_unfilled_gap_gives_no_event():
    t = np.arange(0, 2, 0.01)
    h = np.where((t > 0.5) & (t < 1.0), 100.0, 0.0)
    h[45:50] = np.nan
    ev = detect_events(t, h, h, TABLE_I, method="alg6", contact_band_mm=30)
    assert not np.any(np.abs(ev.toe_off_s - 0.45) < 0.05)
    assert np.any(np.abs(ev.heel_strike_s - 1.0) < 0.02)


@pytest.mark.parametrize(
    ("method", "median_ms", "within_33_ms"),
    # The faithful level crossing fires early on a heel that lands softly; the contact fit's toe
    # offs include spurious swing plateaus, so it is below the bench goal of 95 % within 33 ms
    # (docs/gait.md, "Known shortfalls").
    [("alg6_contact", 15.0, 0.8), ("alg6", 50.0, 0.0)],
)
def test_walker_events_at_30_fps_with_noise(method, median_ms, within_33_ms):
    errors = {"hs": [], "to": []}
    for seed in range(2):
        tr, truth = synthetic_walk(np.random.default_rng(seed), noise_mm=2.0, jitter_s=0.003)
        pr, _ = prepare_trajectories(tr, GaitParams())
        for s in "RL":
            ev = detect_events(
                pr.t_s,
                pr.height_mm(f"{s}_HEEL"),
                pr.height_mm(f"{s}_TOE"),
                TEXT,
                method=method,
                contact_band_mm=30,
            )
            errors["hs"] += _errors_ms(ev.heel_strike_s, truth.heel_strike_s[s]).tolist()
            inner = ev.toe_off_s[(ev.toe_off_s > 0.5) & (ev.toe_off_s < 7.5)]
            errors["to"] += _errors_ms(inner, truth.toe_off_s[s]).tolist()
    for key, e in errors.items():
        assert len(e) >= 24, key
        assert np.median(np.abs(e)) <= median_ms, key
        assert np.mean(np.abs(e) <= 33.0) >= within_33_ms, key


def test_event_method_is_validated():
    with pytest.raises(ValueError, match="method"):
        detect_events(
            np.arange(50) / 100, np.zeros(50), np.zeros(50), TABLE_I, method="x", contact_band_mm=30
        )


@pytest.mark.parametrize("side", ["start", "stop"])
def test_kink_of_a_point_coming_to_rest_or_starting_to_move(side):
    # 100 Hz, 2 mm noise; the point moves at 1.5 m/s forward and 0.1 m/s down into the contact
    # (or out of it) and is still on the other side: the breakpoint is recovered within 5 ms.
    rng = np.random.default_rng(0)
    t = np.arange(0, 0.6, 0.01)
    t0 = 0.3037
    s = np.maximum(t0 - t, 0) if side == "start" else np.maximum(t - t0, 0)
    xyz = np.stack([1500 * s + 4000 * s**2, 0 * s, 100 * s], axis=1)
    errors = []
    for _ in range(20):
        noisy = xyz + rng.normal(0, 2.0, xyz.shape)
        errors.append(kink_time_s(t, noisy, t0 + 0.04, side) - t0)
    assert np.max(np.abs(errors)) < 0.005


@pytest.mark.parametrize("side", ["start", "stop"])
def test_kink_without_four_samples_on_either_side_is_none(side):
    # A heel seen only in a few frames around the guess (its labels dropped on both sides):
    # no breakpoint has 4 samples on each side, so there is no kink, not an exception.
    t = np.arange(0, 0.6, 0.01)
    xyz = np.stack([1000 * t, 0 * t, 0 * t], axis=1)
    xyz[np.abs(t - 0.3) > 0.025] = np.nan
    assert kink_time_s(t, xyz, 0.3, side) is None
    assert kink_time_s(t, np.full_like(xyz, np.nan), 0.3, side) is None


def _breakpoint_rows(rng, n_rows, n_samples):
    """Rows of ``max(t0 - t, 0)`` for breakpoints t0 across 100 Hz samples t, shape (G, N)."""
    t = np.arange(n_samples) * 0.01
    t0 = rng.uniform(0.02, t[-1], n_rows)
    return np.maximum(t0[:, None] - t[None, :], 0.0)


def test_closed_form_two_term_nnls_equals_scipy_nnls_row_by_row():
    # Curves rising or falling out of the breakpoint, so that the interior solution and both
    # one-term fits (and zero) are each the optimum of some rows.
    rng = np.random.default_rng(3)
    s = _breakpoint_rows(rng, 400, 30)
    for c, a in ((900.0, 3000.0), (900.0, -3000.0), (-900.0, 3000.0), (-900.0, -3000.0)):
        y = c * s[7] + a * s[7] ** 2 + rng.normal(0, 2.0, s.shape[1])
        got = nonnegative_two_term_residual(s, y)
        ref = [nnls(np.stack([row, row**2], axis=1), y)[1] for row in s]
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9 * np.linalg.norm(y))


@pytest.mark.parametrize("degree", [2, 3])
def test_batched_polynomial_residual_equals_lstsq_row_by_row(degree):
    rng = np.random.default_rng(4)
    s = _breakpoint_rows(rng, 200, 25)
    y = np.stack([1500 * s[3] + 4000 * s[3] ** 2, 0 * s[3], 100 * s[3]], axis=1)
    y = y + rng.normal(0, 2.0, y.shape)
    got = polynomial_residual_ss(s, y, degree)
    ref = [
        np.sum(np.linalg.lstsq(row[:, None] ** np.arange(degree + 1), y, rcond=None)[1])
        for row in s
    ]
    np.testing.assert_allclose(got, ref, rtol=1e-9)
    # two distinct values, fewer than the coefficients: rank-deficient, as lstsq's rank says
    flat = np.zeros((1, 25))
    flat[0, :2] = 0.02
    assert np.linalg.lstsq(flat[0][:, None] ** np.arange(degree + 1), y)[2] < degree + 1
    assert np.isnan(polynomial_residual_ss(flat, y, degree)[0])
    # With a linear stance-side term (the rolling stance of kink_time_s): the time to each
    # breakpoint on the other side, t0 - t where the row is 0.
    t = np.arange(25) * 0.01
    t0 = s[:, 0]  # the rows are max(t0 - t, 0): t = 0 gives t0
    stance = np.maximum(t[None, :] - t0[:, None], 0.0)
    got = polynomial_residual_ss(s, y, degree, stance)
    ref = [
        np.sum(np.linalg.lstsq(np.column_stack([row[:, None] ** np.arange(degree + 1), r]), y,
                               rcond=None)[1])
        for row, r in zip(s, stance, strict=True)
    ]  # fmt: skip
    np.testing.assert_allclose(got, ref, rtol=1e-9)


def _lifting_toe(t_s, t_to_s, swing_s=0.45, lift_mm=20.0):
    """A forefoot point still until ``t_to_s``, then lifting like the simulator's toe centre
    (height lift * s(1-s)(3-2s) / 0.528, forward 1.5 m/s^2 from rest), shape (K, 3)."""
    s = np.clip((t_s - t_to_s) / swing_s, 0.0, 1.0)
    dt = np.maximum(t_s - t_to_s, 0.0)
    return np.stack([750.0 * dt**2, lift_mm * s * (1 - s) * (3 - 2 * s) / 0.528, 0 * s], axis=1)


def _toe_off_errors_ms(noise_mm, rng):
    """Toe-off errors (ms) of the kink on the measured 30 fps samples and on the 100 Hz
    resampled curve, over 30 lift-offs at sub-frame offsets, 3 ms time-stamp jitter."""
    raw_err, resampled_err = [], []
    none = FootEvents(np.array([]), np.array([]), (), np.array([]))
    for k in range(30):
        t_to = 1.0 + k * 0.0071
        t_raw = np.arange(0, 2.0, 1 / 30) + rng.uniform(-0.003, 0.003, 60)
        pt_raw = _lifting_toe(t_raw, t_to) + rng.normal(0, noise_mm, (60, 3))
        t_100, pt_100 = resample(t_raw, pt_raw[:, None, :], 100.0)
        pt_100 = pt_100[:, 0]
        coarse = FootEvents(np.array([]), np.array([]), (), np.array([t_to + 0.03]))
        for raw, out in (({"R": (t_raw, pt_raw)}, raw_err), (None, resampled_err)):
            ev = rocker_events(
                t_100, {"R": coarse}, {"R": pt_100}, {"R": pt_100}, {"R": none}, raw
            ).events["R"]
            assert ev.toe_off_s.size == 1
            out.append(1000.0 * (ev.toe_off_s[0] - t_to))
    return np.array(raw_err), np.array(resampled_err)


def test_toe_off_on_the_measured_samples_is_exact_where_the_resampled_curve_is_early():
    raw, resampled = _toe_off_errors_ms(0.0, np.random.default_rng(1))
    assert np.max(np.abs(raw)) <= 1.0
    # Catmull-Rom through the kink moves it by up to ~8 ms with the sub-frame phase (docs/gait.md)
    assert np.max(np.abs(resampled)) >= 5.0
    raw, resampled = _toe_off_errors_ms(2.0, np.random.default_rng(1))
    assert np.median(np.abs(raw)) <= 10.0
    assert np.max(np.abs(raw)) <= 35.0
    assert np.median(np.abs(raw)) < np.median(np.abs(resampled))


def _rolling_toe(t_s, t_to_s, roll_mm_s):
    """:func:`_lifting_toe` whose point rolls forward at ``roll_mm_s`` before and after the
    lift-off (a rocker of finite radius: its centre moves as the foot rotates over it)."""
    return _lifting_toe(t_s, t_to_s) + np.outer(t_s - t_to_s, [roll_mm_s, 0.0, 0.0])


def _kink_errors_ms(points, noise_mm, stance, seed=2):
    """Toe-off kink errors (ms) on 30 fps samples over 30 lift-offs at sub-frame offsets."""
    rng = np.random.default_rng(seed)
    errors = []
    for k in range(30):
        t_to = 1.0 + k * 0.0071
        t = np.arange(0, 2.0, 1 / 30) + rng.uniform(-0.003, 0.003, 60)
        p = points(t, t_to) + rng.normal(0, noise_mm, (60, 3))
        t0 = kink_time_s(t, p, t_to + 0.03, "stop", swing_s=0.22, stance_s=0.3, degree=3,
                         stance=stance, rolling_max_shift_s=0.010)  # fmt: skip
        errors.append(1000.0 * (t0 - t_to))
    return np.array(errors)


def test_a_rolling_stance_side_finds_the_lift_off_of_a_rolling_forefoot():
    def roll(t, t_to):
        return _rolling_toe(t, t_to, 20.0)

    # Noise-free: the rolling model is exact, the still one is pulled early.
    assert np.max(np.abs(_kink_errors_ms(roll, 0.0, "rolling"))) <= 1.0
    assert np.mean(_kink_errors_ms(roll, 0.0, "still")) < -5.0
    # With 0.5 mm noise: unbiased rolling, still 13 ms early; "either" between them (it keeps
    # a rolling fit only within 10 ms of the still one).
    rolling, still = _kink_errors_ms(roll, 0.5, "rolling"), _kink_errors_ms(roll, 0.5, "still")
    either = _kink_errors_ms(roll, 0.5, "either")
    assert abs(np.mean(rolling)) < 2.0 and np.mean(still) < -10.0
    assert np.mean(still) < np.mean(either) < 0.0


def test_kink_stance_is_validated():
    # (A still forefoot in 2 mm noise under the default "either":
    # test_toe_off_on_the_measured_samples_is_exact_where_the_resampled_curve_is_early; without
    # sample_kink_rolling_max_shift_s one of its rolling fits came out 50 ms early.)
    with pytest.raises(ValueError, match="stance must be"):
        kink_time_s(np.arange(10.0), np.zeros((10, 3)), 5.0, "stop", stance="sliding")


def test_far_foot_toe_off_follows_the_other_foots_strike_by_the_seen_double_support():
    # Foot R is seen at four toe offs, each 0.12 s after an L strike; at a fifth stance only its
    # heel rise is seen (no forefoot point): the toe off is that L strike + 0.12 s, not heel rise
    # + the (noisier, here deliberately varying) heel-rise interval.
    to_true, got = _far_toe_off_case([0.2, 0.3, 0.25, 0.35, 0.3], [0.12] * 5)
    assert got.opposite_hs_to_toe_off_s == pytest.approx(0.12, abs=0.008)
    assert got.n_inferred_toe_off["R"] == 1
    assert np.abs(got.events["R"].toe_off_s - to_true).max() < 0.01


def _far_toe_off_case(rise_to_toe_off_s, double_support_s):
    """Foot R seen at four toe offs, with the given heel-rise-to-toe-off and L-strike-to-toe-off
    intervals (5 each: the fifth stance's); at the fifth only its heel rise is seen. Returns
    the true toe offs and what rocker_events gives."""
    t = np.arange(0, 8.0, 0.01)
    to_true = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    rises = to_true - np.asarray(rise_to_toe_off_s)
    hs_l = to_true - np.asarray(double_support_s)
    pt = np.full((t.size, 3), np.nan)
    for t0 in to_true[:4]:
        near = np.abs(t - t0) < 0.3
        pt[near] = _lifting_toe(t[near], t0)
    none = np.array([])
    coarse = {
        "R": FootEvents(none, none, (), to_true[:4] + 0.02),
        "L": FootEvents(hs_l, np.full(5, np.nan), (), none),
    }
    marker = {
        "R": FootEvents(none, rises, (), none),
        "L": FootEvents(hs_l, np.full(5, np.nan), (), none),
    }
    still = np.zeros((t.size, 3))
    return to_true, rocker_events(t, coarse, {"R": pt, "L": still}, {"R": pt, "L": still}, marker)


def test_far_foot_toe_off_weighs_the_two_rules_by_their_spread():
    # The double support varies (SD ~ 30 ms over the seen stances), heel rise to toe off
    # barely (3 ms): the fifth toe off follows the heel rise. The unweighted rules would put it
    # at L strike + median double support, 30 ms off.
    ds = [0.10, 0.16, 0.12, 0.08, 0.15]
    rise = [0.250, 0.253, 0.247, 0.251, 0.250]
    to_true, got = _far_toe_off_case(rise, ds)
    assert got.n_inferred_toe_off["R"] == 1
    inferred = got.events["R"].toe_off_s[4]
    assert abs(inferred - to_true[4]) < 0.008
    assert abs((to_true[4] - ds[4] + got.opposite_hs_to_toe_off_s) - to_true[4]) > 0.02
    # Both equally consistent: the mean of the two.
    ds = [0.12, 0.13, 0.11, 0.12, 0.10]
    rise = [0.25, 0.26, 0.24, 0.25, 0.23]
    to_true, got = _far_toe_off_case(rise, ds)
    both = 0.5 * ((to_true[4] - ds[4] + 0.12) + (to_true[4] - rise[4] + 0.25))
    assert got.events["R"].toe_off_s[4] == pytest.approx(both, abs=0.006)


def test_forefoot_point_stays_on_its_path_when_the_lateral_axis_points_along_the_walk():
    # The lateral axis from the pelvis velocity rotates through the walking direction in a
    # turn and at the start of a pass (the pelvis moves towards the camera while turning):
    # projecting the heel-to-toe vector onto the plane normal to it collapsed the foot's long
    # axis, the forefoot point swung 120 mm below the floor, and Alg. 6, normalising the height
    # over the whole recording, lost every toe off of that foot (the demo's left foot).
    tr, _ = synthetic_walk(np.random.default_rng(0), noise_mm=1.0)
    pr, _ = prepare_trajectories(tr, GaitParams())
    up, fwd, across = _frame()
    turning = np.deg2rad(90.0) * np.clip(1.0 - pr.t_s / 0.8, 0.0, 1.0)
    lateral = np.cos(turning)[:, None] * across + np.sin(turning)[:, None] * fwd
    feet = [(pr.marker(f"{s}_HEEL"), pr.marker(f"{s}_TOE")) for s in "RL"]
    steady = np.tile(across, (pr.t_s.size, 1))
    model = fit_foot_model(
        pr.t_s, feet, up, pr.floor_offset_mm, TEXT, contact_band_mm=30, lateral=steady
    )
    for heel, toe in feet:
        _, toe_h = contact_point_heights_mm(heel, toe, up, pr.floor_offset_mm, model, lateral)
        _, ref_h = contact_point_heights_mm(heel, toe, up, pr.floor_offset_mm, model, steady)
        assert np.nanmin(toe_h) > -5.0
        assert np.nanmax(np.abs(toe_h - ref_h)[pr.t_s > 0.8]) < 1e-9
        # a lateral axis up to 35 deg off the foot's normal is still used: small tilt only
        assert np.nanmax(np.abs(toe_h - ref_h)) < 15.0


def _rolling_about(heel, toe, up, point_mm, during):
    """The foot (HEEL, TOE) moved, at the samples ``during``, so that its foot-frame point
    ``point_mm`` (a, b) is where the TOE marker was: it rolls about that point instead."""
    e1 = (toe - heel) / np.linalg.norm(toe - heel, axis=1, keepdims=True)
    e2 = up - (e1 @ up)[:, None] * e1
    e2 /= np.linalg.norm(e2, axis=1, keepdims=True)
    shift = np.where(during[:, None], toe - heel - point_mm[0] * e1 - point_mm[1] * e2, 0.0)
    return heel + shift, toe + shift


def test_a_foot_rolling_about_its_heel_does_not_pull_the_forefoot_rocker_of_both_feet():
    # A paretic foot that lifts off flat, turning about a point 40 mm ahead of its heel: its
    # roll windows are no rotation about a forefoot point. Fitted with the other foot, it
    # pulled the shared forefoot point to 40 mm ahead of the heel (a hemiparetic bench walk:
    # every toe off of both feet 160 ms early, no stride accepted).
    tr, _ = synthetic_walk(np.random.default_rng(0), noise_mm=1.0)
    pr, _ = prepare_trajectories(tr, GaitParams())
    up, _, across = _frame()
    lateral = np.tile(across, (pr.t_s.size, 1))
    phase = (pr.t_s / 1.1 - 0.5) % 1.0  # the walker's left foot (stride 1.1 s)
    roll = (phase > HEEL_RISE - 0.02) & (phase < STANCE + 0.1)
    right = (pr.marker("R_HEEL"), pr.marker("R_TOE"))
    flat = _rolling_about(pr.marker("L_HEEL"), pr.marker("L_TOE"), up, (40.0, -20.0), roll)

    def fit(feet):
        return fit_foot_model(
            pr.t_s, feet, up, pr.floor_offset_mm, TEXT, contact_band_mm=30, lateral=lateral
        )

    alone, both = fit([right]), fit([right, flat])
    assert np.hypot(*np.subtract(both.toe_point_mm, alone.toe_point_mm)) < 2.0
    assert both.n_toe_samples == alone.n_toe_samples > 0
    # the flat foot alone has no forefoot rocker: its TOE marker is used
    own = fit([flat])
    assert own.n_toe_samples == 0 and abs(own.toe_point_mm[1]) < 1e-9


def _short_swing_toe(t_s, t_to_s, swing_s, lift_mm=20.0, accel_mm_s2=15000.0):
    """A forefoot point at rest, lifting at each of ``t_to_s`` and landing ``swing_s`` later:
    forward from rest at ``accel_mm_s2`` for half the swing, braking to rest for the other half;
    height as :func:`_lifting_toe`'s. Shape (K, 3)."""
    fwd, up = np.zeros_like(t_s), np.zeros_like(t_s)
    half = swing_s / 2
    for t0 in t_to_s:
        dt = np.clip(t_s - t0, 0.0, swing_s)
        rise = 0.5 * accel_mm_s2 * np.minimum(dt, half) ** 2
        late = np.maximum(dt - half, 0.0)
        brake = accel_mm_s2 * half * late - 0.5 * accel_mm_s2 * late**2
        fwd += np.where(t_s >= t0, rise + brake, 0.0)
        s = dt / swing_s
        up += np.where(
            (t_s > t0) & (t_s < t0 + swing_s), lift_mm * s * (1 - s) * (3 - 2 * s) / 0.528, 0
        )
    return np.stack([fwd, up, 0 * fwd], axis=1)


def _short_swing_toe_off_errors_ms(params, rng):
    """Toe-off errors (ms) on the 30 fps samples of a foot with 0.37 s swings (a hemiparetic
    walk's non-paretic foot), 3 ms time-stamp jitter, 0.5 mm noise."""
    swing = 0.37
    to = 0.8 + np.arange(6) * 1.15 + rng.uniform(0, 0.033, 6)
    hs = to + swing
    t_raw = np.sort(np.arange(0, 8.0, 1 / 30) + rng.uniform(-0.003, 0.003, 240))
    pt_raw = _short_swing_toe(t_raw, to, swing) + rng.normal(0, 0.5, (240, 3))
    t_100, pt_100 = resample(t_raw, pt_raw[:, None, :], 100.0)
    pt_100 = pt_100[:, 0]
    coarse = FootEvents(hs, np.full(6, np.nan), (), to + 0.03)
    none = FootEvents(np.array([]), np.array([]), (), np.array([]))
    ev = rocker_events(
        t_100, {"R": coarse}, {"R": pt_100}, {"R": pt_100}, {"R": none},
        {"R": (t_raw, pt_raw)}, params,
    ).events["R"]  # fmt: skip
    assert ev.toe_off_s.size == to.size
    return 1000.0 * (ev.toe_off_s - to)


def test_toe_off_window_on_the_samples_fits_inside_a_short_swing():
    # The cubic swing side of the toe-off kink follows the lift, not the landing: the window is
    # at most sample_kink_swing_share of the foot's median swing.
    rng = np.random.default_rng(3)
    short = _short_swing_toe_off_errors_ms(EventParams(), rng)
    rng = np.random.default_rng(3)
    fixed = _short_swing_toe_off_errors_ms(EventParams(sample_kink_swing_share=1.0), rng)
    # measured: -2..3 ms with the window at 0.55 of the swing (0.2 s), 17-20 ms late with the
    # fixed 0.3 s window (the braking before the landing is in it)
    assert np.max(np.abs(short)) <= 5.0
    assert np.median(fixed) >= 10.0
    assert toe_off_window_s(
        FootEvents(
            np.array([1.37, 2.52, 3.67]), np.full(3, np.nan), (), np.array([1.0, 2.15, 3.3])
        ),
        EventParams(),
    ) == pytest.approx(0.55 * 0.37)


def _rocking_foot(point_mm, theta_deg, slide_mm=0.0):
    """(heel_xyz, e1, e2) of a foot turning about the foot-frame point ``point_mm`` held still
    in the world (pitch ``theta_deg`` per sample), its heel also sliding ``slide_mm`` forward
    over the window."""
    th = np.deg2rad(np.asarray(theta_deg, dtype=np.float64))
    e1 = np.stack([np.cos(th), 0 * th, np.sin(th)], axis=1)
    e2 = np.stack([-np.sin(th), 0 * th, np.cos(th)], axis=1)
    a, b = point_mm
    heel = np.array([500.0, 0.0, 40.0]) - a * e1 - b * e2
    heel[:, 0] += np.linspace(0.0, slide_mm, th.size)
    return [heel, e1, e2]


def test_heel_rocker_point_is_found_past_windows_that_are_no_rotation_about_it():
    # 9 heel-rocker windows turning 18 -> 0 deg about the point 48 mm ahead of the HEEL marker,
    # and 5 that are no rotation about it (a mislabelled heel: another point, sliding 60 mm).
    # The joint fit with one refit alone gave (13.0, -63.7) mm here (4 such windows: exact);
    # a bench walk's heel point came out 13.8 mm ahead against 48.5 on its truth. The median
    # of the windows' own points now sets the first cut.
    rng = np.random.default_rng(0)
    feet, windows = [], []
    for j in range(14):
        theta = np.linspace(18.0, 0.0, 20) + rng.normal(0, 0.3, 20)
        good = j >= 5
        foot = _rocking_foot((48.0, 0.0) if good else (-20.0, 10.0), theta, 0 if good else 60)
        feet.append(foot)
        windows.append((j, np.arange(20)))
    a, b = _fit_still_point(feet, windows)
    assert abs(a - 48.0) < 1.5 and abs(b) < 1.5


def test_the_marker_to_rocker_strike_offset_comes_from_the_feet_on_their_lines():
    # A circumducting foot's HEEL marker strikes shift with its swinging plane: its
    # differences (60 ms here) are not the other foot's (40 ms). The median over both tips
    # between the two with the counts; from the foot on its line it is that foot's.
    rocker = {"R": [1.04, 2.04, None, 3.04, 4.04], "L": [1.56, 2.56, 3.56, 4.56, 5.56, 6.56]}
    marker = {"R": [1.0, 2.0, 2.5, 3.0, 4.0], "L": [1.5, 2.5, 3.5, 4.5, 5.5, 6.5]}
    assert marker_strike_offset_s(rocker, marker) == pytest.approx(0.06)
    assert marker_strike_offset_s(rocker, marker, ["R"]) == pytest.approx(0.04)
    # Too few strikes on the chosen feet: both feet's; too few on both: none.
    assert marker_strike_offset_s(rocker, marker, []) == pytest.approx(0.06)
    short = {"R": [1.04, 2.04], "L": [None]}
    assert marker_strike_offset_s(short, {"R": [1.0, 2.0], "L": [1.5]}, ["R"]) is None


def _landing_heel(t, hs):
    """A heel rocker point coming to rest at ``hs`` (moving forward and down before it)."""
    d = np.maximum(hs - t, 0.0)
    x = 800.0 * d + 2000.0 * d**2
    return np.stack([x, 0.0 * t, 0.4 * x], axis=1)


def test_a_circumducting_foot_s_strikes_take_its_own_offset_and_its_far_ones_the_others():
    # Foot L circumducts: its HEEL-marker strikes come 60 ms before its rocker point comes to
    # rest where both are seen, 40 ms in its far view (seen by the marker alone), as the
    # other foot's always do.
    t = np.arange(0, 7.0, 0.01)
    hs = {"R": np.array([1.0, 2.0, 3.0, 4.0]), "L": np.array([1.5, 2.5, 3.5, 4.5, 5.5])}
    pts = {}
    for s, times in hs.items():
        p = np.full((t.size, 3), np.nan)
        for h in times[:4]:  # L's fifth strike: no foot frame (the far view)
            win = np.abs(t - h) < 0.3
            p[win] = _landing_heel(t[win], h)
        pts[s] = p
    mk = {"R": hs["R"] - 0.04, "L": np.r_[hs["L"][:4] - 0.06, hs["L"][4] - 0.04]}
    none = np.array([])
    coarse = {s: FootEvents(hs[s] + 0.01, np.full(hs[s].size, np.nan), (), none) for s in hs}
    marker = {s: FootEvents(mk[s], np.full(hs[s].size, np.nan), (), none) for s in hs}

    def strikes(offset_sides):
        ev = rocker_events(t, coarse, pts, pts, marker, offset_sides=offset_sides).events
        return {s: ev[s].heel_strike_s - hs[s] for s in hs}

    err = strikes(["R"])
    assert np.abs(err["L"]).max() < 0.002 and np.abs(err["R"]).max() < 0.002
    pooled = strikes(None)  # the median over both feet: 50 ms
    assert abs(pooled["L"][4] - 0.01) < 0.002
    assert np.all(np.abs(pooled["L"][:4] + 0.005) < 0.002)
