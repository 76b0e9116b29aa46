"""Sphere coverage: what of each marker the camera sees."""

import numpy as np

from telegait.mocap.camera import CameraModel
from telegait.simulate.raster import Instant, sphere_coverage


def _fractions(centres_mm):
    cam = CameraModel.kinect_v2_default()
    none = np.zeros((0, 3))
    inst = Instant(none, none, np.zeros(0), np.asarray(centres_mm, float), np.full(2, 12.5))
    return sphere_coverage(cam, [inst], 4).visible_fraction(cam)[0]


def test_a_marker_straight_behind_another_is_hidden_by_it():
    # The far hip behind the near hip marker, 250 mm further along the same viewing ray.
    ray = np.array([0.1, 0.05, 1.0]) / np.linalg.norm([0.1, 0.05, 1.0])
    near, far = 3000 * ray, 3250 * ray
    np.testing.assert_allclose(_fractions([near, far]), [1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(_fractions([far, near]), [0.0, 1.0], atol=1e-9)


def test_markers_apart_in_the_image_are_both_in_view_and_an_overlap_hides_part():
    apart = _fractions([[0.0, 0.0, 3000.0], [100.0, 0.0, 3250.0]])
    np.testing.assert_allclose(apart, [1.0, 1.0], atol=1e-9)
    # Offset by one marker radius (projected) behind: part of the far disc shows.
    partly = _fractions([[0.0, 0.0, 3000.0], [12.5 * 3250 / 3000, 0.0, 3250.0]])
    assert partly[0] == 1.0 and 0.2 < partly[1] < 0.8
