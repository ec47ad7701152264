import numpy as np
import pytest

from msslam_teach.world import point_segment_distance, ray_cast, segments_intersect, wrap_angle

BOX = np.array([[0, 0, 10, 0], [10, 0, 10, 10], [10, 10, 0, 10], [0, 10, 0, 0]], dtype=float)


def test_ray_cast_hand_computed_distances():
    # from (2, 3): east wall at x=10 is 8 away, north wall 7, west 2, south 3
    d = ray_cast([2, 3], [0, np.pi / 2, np.pi, -np.pi / 2], BOX)
    np.testing.assert_allclose(d, [8, 7, 2, 3], atol=1e-12)


def test_ray_cast_diagonal_and_corner():
    # 45 degrees from (2, 2) hits the corner (10, 10) at 8*sqrt(2)
    d = ray_cast([2, 2], [np.pi / 4], BOX)
    np.testing.assert_allclose(d, [8 * np.sqrt(2)], atol=1e-9)
    # 30 degrees from (0.5, 5): hits x=10 at y = 5 + 9.5 tan(30) = 10.48 > 10, so the top wall
    d = ray_cast([0.5, 5], [np.deg2rad(30)], BOX)
    np.testing.assert_allclose(d, [5 / np.sin(np.deg2rad(30))], atol=1e-9)


def test_ray_cast_max_range_and_miss():
    d = ray_cast([2, 3], [0, np.pi / 2], BOX, max_range=7.5)
    assert d[0] == np.inf and d[1] == pytest.approx(7.0)
    # nothing outside the box in that direction
    assert ray_cast([20, 20], [0.0], BOX)[0] == np.inf


def test_ray_cast_per_beam_origins_match_single_origin():
    angles = np.linspace(-np.pi, np.pi, 37)
    one = ray_cast([3, 4], angles, BOX)
    many = ray_cast(np.tile([3, 4], (37, 1)), angles, BOX)
    np.testing.assert_array_equal(one, many)


def test_wrap_angle():
    np.testing.assert_allclose(wrap_angle([0, np.pi, -np.pi, 3 * np.pi, 7.0]), [0, -np.pi, -np.pi, -np.pi, 7.0 - 2 * np.pi])


def test_segments_intersect_and_distance():
    assert segments_intersect([5, 5], [15, 5], BOX)
    assert not segments_intersect([2, 2], [8, 8], BOX)
    np.testing.assert_allclose(point_segment_distance([[5, 5], [1, 2], [12, 5]], BOX), [5, 1, 2])
