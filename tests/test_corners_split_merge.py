"""Split-and-merge corner extraction (thesis §2.1.2.3) pinned to recorded corners.

The scans are made here, by casting 180 beams in an L-shaped room with a box
in it and adding seeded Gaussian range noise, so that they do not depend on
the simulator. The expected corners were recorded from the extractor before
its speed-ups; any change to the split, the line fits, the merge or the
intersection shows up as a difference in the last bit.
"""

import numpy as np
import pytest

from msslam_teach.io.types import RangeScan
from msslam_teach.sensing.corners import extract_corners, scan_points, to_world

# the L-shaped room (a closed polygon) and a box standing in it, inches
ROOM = np.array([(0, 0), (100, 0), (100, 80), (40, 80), (40, 60), (0, 60)], dtype=float)
BOX = np.array([(60, 20), (72, 20), (72, 30), (60, 30)], dtype=float)
MAX_RANGE = 100.0
BEAMS = np.deg2rad(np.arange(-89.5, 90.0, 1.0))  # 180 beams, as the simulated scanner


def _segments():
    walls = [np.roll(poly, -1, axis=0) for poly in (ROOM, BOX)]
    start = np.vstack([ROOM, BOX])
    return start, np.vstack(walls) - start  # segment starts (S, 2), directions (S, 2)


def room_scan(pose, sigma, seed) -> RangeScan:
    """A 180-beam scan from ``pose`` [x, y, theta], range noise ``sigma`` (in), out of range -> inf."""
    x, y, th = pose
    q, v = _segments()
    u = np.column_stack([np.cos(th + BEAMS), np.sin(th + BEAMS)])  # (B, 2)
    w = q - [x, y]  # (S, 2)
    den = u[:, None, 0] * v[None, :, 1] - u[:, None, 1] * v[None, :, 0]  # cross(u, v), (B, S)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * v[None, :, 1] - w[None, :, 1] * v[None, :, 0]) / den
        s = (w[None, :, 0] * u[:, None, 1] - w[None, :, 1] * u[:, None, 0]) / den
    hit = (np.abs(den) > 1e-12) & (t > 1e-9) & (s >= 0) & (s <= 1)
    r = np.where(hit, t, np.inf).min(axis=1)
    r = r + sigma * np.random.default_rng(seed).standard_normal(r.size)
    r = np.where(r <= MAX_RANGE, np.maximum(r, 0.0), np.inf)
    return RangeScan(BEAMS.copy(), r, MAX_RANGE)


# (pose, range noise, seed, extractor options) -> robot-frame corners recorded before the speed-ups
CASES = [
    ((20.0, 20.0, 0.0), 0.0, 0, {}),
    ((20.0, 20.0, 0.0), 1.0, 1, {}),
    ((80.0, 50.0, 2.4), 0.5, 2, {}),
    ((50.0, 10.0, 1.2), 1.0, 3, {}),
    ((85.0, 70.0, -2.0), 1.5, 4, {}),
    ((30.0, 40.0, 0.6), 1.0, 5, {"split_distance": 1.5}),
    ((65.0, 45.0, -1.4), 0.8, 6, {"min_points": 3, "min_length": 3.0}),
    ((10.0, 50.0, -0.5), 2.0, 7, {"split_distance": 6.0, "min_points": 8}),
]
EXPECTED = [
    [(79.38932050946151, -20.0), (80.0, 59.86850989232785)],
    [(79.62971897380949, 59.91292527546537)],
    [
        (5.7169828268811145, -35.495545639653464),
        (49.70633565869488, 4.868523043923094),
        (36.79577289764124, 19.048401699657173),
        (25.043114890830783, 90.96510066767922),
    ],
    [(12.132148997880147, -5.530763348229894), (65.57093449782836, 26.51964292763282), (28.495063766266977, 63.7733083193874)],
    [(41.00152431916749, 2.673265235695341)],
    [(57.366607734527, -39.8082275193878), (79.75830885791557, -6.306304188339901)],
    [(32.94312945632869, -71.76873629412356), (50.49742125228032, 26.87192477465731)],
    [],
]


@pytest.mark.parametrize("case, expected", list(zip(CASES, EXPECTED)))
def test_split_merge_corners_are_the_recorded_ones(case, expected):
    pose, sigma, seed, options = case
    got = extract_corners(room_scan(pose, sigma, seed), method="split_merge", **options)
    assert got.shape == (len(expected), 2)
    np.testing.assert_array_equal(got, np.array(expected, dtype=float).reshape(-1, 2))


def test_the_noise_free_scan_finds_the_room_corners_it_sees():
    # from (20, 20) looking along +x the scanner sees the far corners (100, 0) and
    # (100, 80); the reflex corner (40, 60) is seen edge-on, as a range jump only
    pose = np.array([20.0, 20.0, 0.0])
    got = to_world(extract_corners(room_scan(pose, 0.0, 0), method="split_merge"), pose)
    assert np.allclose(got, [(100.0, 0.0), (100.0, 80.0)], atol=1.0)


@pytest.mark.parametrize("seed", range(6))
def test_corners_are_independent_of_the_scan_rotation_and_lie_near_map_corners(seed):
    rng = np.random.default_rng(100 + seed)
    pose = np.array([rng.uniform(10, 90), rng.uniform(5, 55), rng.uniform(-np.pi, np.pi)])
    scan = room_scan(pose, 0.5, seed)
    got = to_world(extract_corners(scan, method="split_merge"), pose)
    truth = np.vstack([ROOM, BOX])
    # every corner found lies within a few inches of a true corner of the room or the box
    if len(got):
        near = np.hypot(*(got[:, None, :] - truth[None, :, :]).transpose(2, 0, 1)).min(axis=1)
        assert near.max() < 4.0
    # reversing the beam order (a mirrored scanner) finds the same corners, mirrored
    flipped = RangeScan(-scan.angles[::-1], scan.ranges[::-1], scan.max_range)
    mirrored = extract_corners(flipped, method="split_merge") * [1.0, -1.0]
    direct = extract_corners(scan, method="split_merge")
    assert mirrored.shape == direct.shape
    np.testing.assert_allclose(mirrored[::-1], direct, atol=1e-9)


def test_out_of_range_beams_split_the_runs_and_a_run_too_short_gives_nothing():
    scan = room_scan((20.0, 20.0, 0.0), 0.0, 0)
    _, run = scan_points(scan)
    assert run.max() >= 1  # the box face and the walls are separate runs
    r = np.full(scan.ranges.size, np.inf)
    r[40:49] = 30.0  # 9 samples: fewer than 2 * min_points, never split, no line pair
    assert extract_corners(RangeScan(scan.angles, r, MAX_RANGE), method="split_merge").shape == (0, 2)
