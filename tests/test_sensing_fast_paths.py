"""The sensor models' fast paths give exactly the numbers of the plain ones.

The particle filter's speed (benchmark ``bench_pf``) rests on a few
rearrangements of the same arithmetic; these tests hold them to equality
(up to the order of floating-point additions), so a speed-up cannot change a
localization result.
"""

import numpy as np
import pytest

from msslam_teach.io.types import Reading
from msslam_teach.sensing import IRCornerModel
from msslam_teach.sensing.ir import _POSE_MAJOR
from msslam_teach.sim.config import NoiseConfig
from msslam_teach.sim.sensors import ir_scan
from msslam_teach.world.builtin import builtin_map

WORLD = builtin_map("default")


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
    # the same sums, taken along the other axis: equal up to the order of the additions
    np.testing.assert_allclose(many, few, rtol=1e-12, atol=0)
    assert many[:50].max() > 0.5 > model.config.floor + 1e-9 > many.min() - 1e-9  # the weights vary
