import cv2
import numpy as np
import pytest

from telegait.mocap.detect import (
    InputFrameError,
    SplitRule,
    SplitTracks,
    check_frame,
    detect_blobs,
    find_candidates,
)

from .handmade import SHAPE, disc_coverage, ir_frame


def reference_blobs(ir, threshold):
    """Alg. 2 on the full frame, written plainly: one blob at a time."""
    n, labels = cv2.connectedComponents((ir > threshold).astype(np.uint8), connectivity=8)
    out = []
    for k in range(1, n):
        rows, cols = np.nonzero(labels == k)
        weight = ir[rows, cols].astype(float) - threshold
        p = np.sum(cols * weight) / weight.sum()
        q = np.sum(rows * weight) / weight.sum()
        dist = np.hypot(cols - p, rows - q)
        out.append((p, q, np.sum(dist * weight) / weight.sum(), dist.max(), len(rows)))
    return sorted(out, key=lambda b: -b[2])


def test_square_blob_has_its_exact_centre():
    ir = np.zeros(SHAPE, np.uint16)
    ir[100:103, 200:204] = 60000
    blobs = detect_blobs(find_candidates(ir, 1000.0), 1000.0)
    assert blobs.uv_px.tolist() == [[201.5, 101.0]]
    assert blobs.n_pixels.tolist() == [12]
    assert blobs.region_radius_px[0] == pytest.approx(np.hypot(1.5, 1.0))


def test_weights_are_ir_minus_threshold():
    ir = np.zeros(SHAPE, np.uint16)
    ir[50, 60] = 3000  # weight 2000
    ir[50, 61] = 2000  # weight 1000
    blobs = detect_blobs(find_candidates(ir, 1000.0), 1000.0)
    assert blobs.uv_px[0, 0] == pytest.approx((60 * 2000 + 61 * 1000) / 3000)
    plain = detect_blobs(find_candidates(ir, 1000.0), 1000.0, plain_centroids=True)
    assert plain.uv_px[0, 0] == pytest.approx(60.5)


def test_soft_edges_recover_a_sub_pixel_disc_centre():
    u, v, r = 200.37, 150.81, 2.2
    ir = ir_frame([(u, v, r)])
    candidates = find_candidates(ir, 1000.0)
    hard = detect_blobs(candidates, 50000.0)
    soft = detect_blobs(candidates, 50000.0, soft_edges=True)
    soft_err = np.hypot(*(soft.uv_px[0] - (u, v)))
    assert soft_err < 0.02
    assert soft_err < np.hypot(*(hard.uv_px[0] - (u, v)))


def test_mosaic_matches_the_full_frame():
    rng = np.random.default_rng(3)
    discs = [(rng.uniform(5, 506), rng.uniform(5, 418), rng.uniform(0.6, 4.0)) for _ in range(40)]
    ir = ir_frame(discs, background=500.0)
    for threshold in (2000.0, 30000.0, 64000.0):
        got = detect_blobs(find_candidates(ir, 2000.0), threshold)
        want = np.array(reference_blobs(ir, threshold))
        assert len(got) == len(want)
        np.testing.assert_allclose(got.uv_px, want[:, :2], atol=1e-9)
        np.testing.assert_allclose(got.radius_px, want[:, 2], atol=1e-9)
        np.testing.assert_allclose(got.region_radius_px, want[:, 3], atol=1e-9)
        np.testing.assert_array_equal(got.n_pixels, want[:, 4])


def test_excluded_disc_is_left_out():
    ir = ir_frame([(100.0, 100.0, 2.0), (300.0, 200.0, 2.0)])
    candidates = find_candidates(ir, 1000.0, np.array([[300.0, 200.0]]), np.array([4.0]))
    blobs = detect_blobs(candidates, 1000.0)
    assert len(blobs) == 1
    assert np.hypot(*(blobs.uv_px[0] - (100, 100))) < 0.05


def test_empty_frame_gives_no_blobs():
    blobs = detect_blobs(find_candidates(np.zeros(SHAPE, np.uint16), 1000.0), 1000.0)
    assert len(blobs) == 0 and blobs.uv_px.shape == (0, 2)


@pytest.mark.parametrize(
    ("image", "message"),
    [
        (np.zeros((424, 511), np.uint16), "shape"),
        (np.zeros(SHAPE, np.float32), "dtype"),
        ([[0]], "numpy array"),
    ],
)
def test_bad_frames_are_named(image, message):
    with pytest.raises(InputFrameError, match=f"ir.*{message}"):
        check_frame("ir", image, SHAPE)


def test_disc_coverage_area():
    assert disc_coverage(100.2, 80.6, 3.0).sum() == pytest.approx(np.pi * 9, rel=1e-2)


# Three single markers (r = 1.5 px) and a pair 3.6 px apart that merges into one blob.
SINGLES = [(100.3, 100.6, 1.5), (200.7, 150.2, 1.5), (300.1, 250.9, 1.5)]
PAIR = [(400.2, 200.4, 1.5), (403.4, 202.1, 1.5)]
RULE = SplitRule(expected_blobs=5, min_area_ratio=1.4, min_separation_px=2.0)


def test_merged_pair_is_split_into_its_two_markers():
    ir = ir_frame(SINGLES + PAIR)
    candidates = find_candidates(ir, 1000.0)
    assert len(detect_blobs(candidates, 1000.0)) == 4  # the pair is one blob
    blobs = detect_blobs(candidates, 1000.0, split=RULE, soft_edges=True)
    assert len(blobs) == 5
    for u, v, _ in PAIR:
        assert np.min(np.hypot(blobs.uv_px[:, 0] - u, blobs.uv_px[:, 1] - v)) < 0.6
    for u, v, _ in SINGLES:  # the others are untouched (and keep their soft-edge centroid)
        assert np.min(np.hypot(blobs.uv_px[:, 0] - u, blobs.uv_px[:, 1] - v)) < 0.05


def test_no_split_when_the_frame_already_has_n_blobs():
    ir = ir_frame(SINGLES + PAIR)
    rule = SplitRule(expected_blobs=4, min_area_ratio=1.4, min_separation_px=2.0)
    assert len(detect_blobs(find_candidates(ir, 1000.0), 1000.0, split=rule)) == 4


def test_a_large_round_marker_is_not_split():
    # One near marker twice the others' area but round: the elongation test keeps it whole.
    ir = ir_frame([*SINGLES, (400.2, 200.4, 2.2)])
    blobs = detect_blobs(find_candidates(ir, 1000.0), 1000.0, split=RULE)
    assert len(blobs) == 4


def smear(u, v, du, dv, radius_px, steps=19):
    """A marker moving by (du, dv) px during the exposure: discs along the path."""
    return [(u + du * s, v + dv * s, radius_px) for s in np.linspace(0.0, 1.0, steps)]


# One marker blurred over 4.5 px: as long as the merged pair and at least as elongated.
BLURRED = smear(400.2, 200.4, 4.2, 1.6, 1.5)


def test_a_blurred_single_marker_is_split_by_its_shape_alone():
    blobs = detect_blobs(find_candidates(ir_frame(SINGLES + BLURRED), 1000.0), 1000.0, split=RULE)
    assert len(blobs) == 5


def tracked_rule(predicted_uv_px, speed_px):
    """RULE with marker tracks at ``predicted_uv_px``, all moving at ``speed_px`` per frame."""
    predicted_uv_px = np.asarray(predicted_uv_px, float)
    speed = np.full(len(predicted_uv_px), speed_px)
    return SplitRule(5, 1.4, 2.0, SplitTracks(predicted_uv_px, speed, 1.5, 5.0))


def test_a_blurred_marker_with_one_fast_track_predicted_into_it_is_not_split():
    candidates = find_candidates(ir_frame(SINGLES + BLURRED), 1000.0)
    predicted = [[u, v] for u, v, _ in SINGLES] + [[402.3, 201.2]]
    blobs = detect_blobs(candidates, 1000.0, split=tracked_rule(predicted, 12.0))
    assert len(blobs) == 4
    assert np.min(np.hypot(blobs.uv_px[:, 0] - 402.3, blobs.uv_px[:, 1] - 201.2)) < 0.1
    # A marker moving at 2 px per frame cannot smear this far: the shape decides again.
    assert len(detect_blobs(candidates, 1000.0, split=tracked_rule(predicted, 2.0))) == 5


def test_one_slow_track_splits_a_blob_only_with_another_track_near():
    # A merged pair of a foot whose first marker alone was tracked: the foot's third marker
    # (tracked) lies 9 px away. The same blob with no other track within 20 px is a lone
    # elongated marker (a knee accelerating into swing, its track still slow): kept whole.
    third = (409.0, 206.5, 1.5)
    foot = find_candidates(ir_frame([*SINGLES[:2], *PAIR, third]), 1000.0)
    lone = find_candidates(ir_frame(SINGLES + PAIR), 1000.0)

    def rule(tracks_at, neighbour_px):
        tracks_at = np.asarray(tracks_at, float)
        speed = np.full(len(tracks_at), 1.0)
        return SplitRule(5, 1.4, 2.0, SplitTracks(tracks_at, speed, 1.5, 5.0, np.inf, neighbour_px))

    at_foot = [[u, v] for u, v, _ in [*SINGLES[:2], PAIR[0], third]]
    at_lone = [[u, v] for u, v, _ in [*SINGLES, PAIR[0]]]
    assert len(detect_blobs(foot, 1000.0, split=rule(at_foot, 20.0))) == 5
    assert len(detect_blobs(lone, 1000.0, split=rule(at_lone, 20.0))) == 4
    # Without the neighbour test (the default), one slow track is enough.
    assert len(detect_blobs(lone, 1000.0, split=rule(at_lone, np.inf))) == 5


def test_a_merged_pair_with_two_tracks_predicted_into_it_is_split():
    candidates = find_candidates(ir_frame(SINGLES + PAIR), 1000.0)
    # The predictions are a frame's motion off the markers, still within the gate of a pixel.
    predicted = np.array([[u, v] for u, v, _ in SINGLES + PAIR]) + np.array([0.8, -0.6])
    blobs = detect_blobs(candidates, 1000.0, split=tracked_rule(predicted, 12.0))
    assert len(blobs) == 5
    for u, v, _ in PAIR:
        assert np.min(np.hypot(blobs.uv_px[:, 0] - u, blobs.uv_px[:, 1] - v)) < 0.6
    # Only one fast track predicted near the pair: taken for one blurred marker.
    assert len(detect_blobs(candidates, 1000.0, split=tracked_rule(predicted[:4], 12.0))) == 4


def test_a_pair_smaller_than_the_area_ratio_is_split_when_two_tracks_expect_it():
    # The other markers are nearer the camera (larger): the pair's blob has 27 pixels, the
    # frame's median 19.5, a ratio of 1.38, below RULE's 1.4.
    near_singles = [(u, v, 1.9) for u, v, _ in SINGLES]
    pair = [(400.2, 200.4, 1.5), (400.2 + 3.6 * 0.88, 200.4 + 3.6 * 0.47, 1.5)]
    candidates = find_candidates(ir_frame(near_singles + pair), 1000.0)
    plain = detect_blobs(candidates, 1000.0)
    merged = int(np.argmax(plain.n_pixels))
    assert 1.3 <= plain.n_pixels[merged] / np.median(plain.n_pixels) < RULE.min_area_ratio
    predicted = np.array([[u, v] for u, v, _ in near_singles + pair]) + np.array([0.8, -0.6])

    def rule(pair_ratio, tracks_at, speed_px=1.0):
        speed = np.full(len(tracks_at), speed_px)
        tracks = SplitTracks(tracks_at, speed, 1.5, 5.0, pair_ratio)
        return SplitRule(5, RULE.min_area_ratio, 2.0, tracks)

    blobs = detect_blobs(candidates, 1000.0, split=rule(1.3, predicted))
    assert len(blobs) == 5
    for u, v, _ in pair:
        assert np.min(np.hypot(blobs.uv_px[:, 0] - u, blobs.uv_px[:, 1] - v)) < 0.6
    # Without the pair ratio, or with one track only, the area test refuses it.
    assert len(detect_blobs(candidates, 1000.0, split=rule(np.inf, predicted))) == 4
    assert len(detect_blobs(candidates, 1000.0, split=rule(1.3, predicted[:4]))) == 4
    assert len(detect_blobs(candidates, 1000.0, split=RULE)) == 4
    # Fast tracks (a foot in swing, blurred) or tracks not measured last frame (speed 0:
    # new or unseen) are no evidence for the pair ratio either.
    assert len(detect_blobs(candidates, 1000.0, split=rule(1.3, predicted, 12.0))) == 4
    assert len(detect_blobs(candidates, 1000.0, split=rule(1.3, predicted, 0.0))) == 4
