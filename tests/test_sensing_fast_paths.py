"""The sensor models' fast paths give exactly the numbers of the plain ones.

The particle filter's speed (benchmark ``bench_pf``) rests on a few
rearrangements of the same arithmetic; these tests hold them to bit-for-bit
equality, so a speed-up can never change a localization result.
"""

import numpy as np
import pytest

from msslam_teach.io.types import Reading
from msslam_teach.sensing import IRCornerModel
from msslam_teach.sensing.ir import _POSE_MAJOR, _pairwise_rows
from msslam_teach.sim.config import NoiseConfig
from msslam_teach.sim.sensors import ir_scan
from msslam_teach.world.builtin import builtin_map

WORLD = builtin_map("default")


@pytest.mark.parametrize("n", [1, 2, 7, 8, 9, 15, 16, 22, 33, 64, 127, 128, 129, 200, 300])
def test_pairwise_rows_is_numpys_sum_bit_for_bit(n):
    rng = np.random.default_rng(n)
    g = np.exp(rng.normal(-3.0, 4.0, (257, n)))  # values over many orders of magnitude
    g[rng.random(g.shape) < 0.3] = 0.0
    ref = g.sum(axis=1)
    got = _pairwise_rows(np.ascontiguousarray(g.T))
    assert np.array_equal(got, ref)
    # and a plain sequential sum really is different for some column (the test can tell)
    if n >= 9:
        seq = np.zeros(g.shape[0])
        for j in range(n):
            seq += g[:, j]
        assert not np.array_equal(seq, ref)


@pytest.mark.parametrize("pose", [[30.0, 20.0, 0.3], [80.0, 15.0, -0.8], [50.0, 70.0, 2.5]])
def test_ir_weight_pose_major_equals_pose_minor(pose):
    """Many poses (pose-major layout) give the numbers that a few at a time (pose-minor) give."""
    rng = np.random.default_rng(1)
    scan = ir_scan(np.asarray(pose), WORLD, NoiseConfig(), rng)
    reading = Reading("ir", 0.0, scan)
    model = IRCornerModel.from_world(WORLD, NoiseConfig())
    assert len(model.corners(reading)) >= 1
    n = 3 * _POSE_MAJOR + 17
    poses = np.column_stack([rng.uniform(-20, 120, n), rng.uniform(-20, 120, n), rng.uniform(-np.pi, np.pi, n)])
    poses[:50, :2] = np.asarray(pose[:2]) + rng.normal(0, 2, (50, 2))  # some near the truth: large weights
    many = model.weight(reading, poses)
    few = np.concatenate([model.weight(reading, poses[i : i + 100]) for i in range(0, n, 100)])
    assert np.array_equal(many, few)
    assert many[:50].max() > 0.5 > model.config.floor + 1e-9 > many.min() - 1e-9  # the weights vary


def test_split_and_merge_short_pieces_on_floats_equal_numpy(monkeypatch):
    """Short pieces measured on Python floats give the corners NumPy gives, on scans of every map."""
    from msslam_teach.sensing import corners as C

    rng = np.random.default_rng(7)
    scans = []
    for name in ("default", "tight", "rotated"):
        world = builtin_map(name)
        while len(scans) < 40 * ("default", "tight", "rotated").index(name) + 40:
            pose = np.array([rng.uniform(3, world.width - 3), rng.uniform(3, world.height - 3), rng.uniform(-np.pi, np.pi)])
            if world.clearance(pose[None, :2])[0] >= 2:
                scans.append(ir_scan(pose, world, NoiseConfig().with_(ir_sigma=float(rng.choice([0.0, 0.5, 2.0]))), rng))
    fast = [C.extract_corners(s, method="split_merge") for s in scans]
    monkeypatch.setattr(C, "_SHORT", -1)  # every piece through NumPy
    plain = [C.extract_corners(s, method="split_merge") for s in scans]
    assert all(np.array_equal(a, b) for a, b in zip(fast, plain))
    assert sum(len(a) for a in fast) >= 40  # the scans do show corners
