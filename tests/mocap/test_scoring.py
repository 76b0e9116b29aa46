import numpy as np

from telegait.mocap.scoring import match_frame


def test_partly_hidden_marker_seen_is_not_a_false_blob():
    true_uv = np.array([[100.0, 100.0], [200.0, 100.0], [300.0, 100.0]])
    visible = np.array([True, False, False])
    fraction = np.array([1.0, 0.3, 0.0])
    detected = np.array([[100.2, 100.0], [200.5, 100.0], [300.0, 100.0], [50.0, 50.0]])
    plain = match_frame(detected, true_uv, visible)
    assert (plain.n_detected, plain.n_false, plain.n_partial) == (1, 3, 0)
    score = match_frame(detected, true_uv, visible, visible_fraction=fraction)
    assert score.n_visible == 1
    # Marker 1 is partly in view (0.3): seen, not false. Marker 2 is fully hidden: the
    # detection at its place is false, like the one far from any marker.
    assert (score.n_detected, score.n_false, score.n_partial) == (1, 2, 1)
    assert score.marker.tolist() == [0, -2, -1, -1]
    np.testing.assert_allclose(score.centroid_error_px[0], 0.2)
