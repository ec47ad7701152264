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
from msslam_teach.sim.sensors import ir_scan
from msslam_teach.simconfig import NoiseConfig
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


@pytest.mark.parametrize("n_corners, seed", [(1, 0), (1, 1), (2, 2), (3, 3)])
def test_ir_weight_is_alg4_written_out(n_corners, seed):
    """The quadratic form with per-corner constants (one detected corner on plain
    columns, several broadcast) is Alg. 4's sum of Gaussians along / across each beam."""
    rng = np.random.default_rng(10 + seed)
    model = IRCornerModel.from_world(WORLD, NoiseConfig())
    cfg = model.config
    corners = rng.uniform(-40, 40, (n_corners, 2))
    poses = np.column_stack([rng.uniform(0, 100, 60), rng.uniform(0, 100, 60), rng.uniform(-np.pi, np.pi, 60)])
    poses[:20] = WORLD.start + rng.normal(0, [2, 2, 0.05], (20, 3))
    got = model._weight_corners(corners, poses)
    # the module docstring's formula, one (pose, detected corner, map corner) at a time
    want = np.empty(len(poses))
    for i, (x, y, th) in enumerate(poses):
        total = 0.0
        for cx, cy in corners:
            d = np.hypot(cx, cy)
            s_along, s_across = cfg.along0 + cfg.along_slope * d, cfg.across0 + cfg.across_slope * d
            psi = th + np.arctan2(cy, cx)
            u, n = np.array([np.cos(psi), np.sin(psi)]), np.array([-np.sin(psi), np.cos(psi)])
            seen = np.array([x + np.cos(th) * cx - np.sin(th) * cy, y + np.sin(th) * cx + np.cos(th) * cy])
            for m in model.map_corners:
                e = seen - m
                total += np.exp(-0.5 * ((e @ u / s_along) ** 2 + (e @ n / s_across) ** 2))
        want[i] = cfg.floor + total / len(corners)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-300)
    assert got.max() > 0.1 + cfg.floor  # some pose puts a corner near a map corner: not just the floor
    # one pose at a time and all together: the same numbers
    np.testing.assert_array_equal(np.concatenate([model._weight_corners(corners, poses[i : i + 1]) for i in range(len(poses))]), got)


def test_exp_raises_hopeless_exponents_to_the_fast_range():
    """Exponents below -700 are raised to -700; every other one is np.exp's number; NaN stays NaN."""
    from msslam_teach.sensing.ir import _exp_in_place

    g = np.concatenate([np.linspace(-800.0, 0.0, 40_001), [-745.13, -745.9, -746.0, -np.inf, np.nan]])
    got = _exp_in_place(g.copy())
    keep = g >= -700.0
    np.testing.assert_array_equal(got[keep], np.exp(g[keep]))
    assert np.all(got[g < -700.0] == np.exp(-700.0))
    assert np.isnan(got[-1]) and np.isfinite(got[:-1]).all()
    near = np.linspace(-50.0, 0.0, 101)
    np.testing.assert_array_equal(_exp_in_place(near.copy()), np.exp(near))


@pytest.mark.parametrize("n_poses", [100, 2_000])
def test_ir_weights_are_those_of_plain_exp_bit_for_bit(monkeypatch, n_poses):
    """With the default floor the raised exponents change no weight at all, at
    either array layout (pose-major from 512 poses on)."""
    import msslam_teach.sensing.ir as ir

    world = builtin_map("default")
    model = ir.IRCornerModel(world)
    rng = np.random.default_rng(7)
    poses = np.column_stack([rng.uniform(0, 100, n_poses), rng.uniform(0, 100, n_poses), rng.uniform(-np.pi, np.pi, n_poses)])
    corners = np.array([[30.0, 5.0], [45.0, -20.0], [80.0, 30.0]])  # far corners: many hopeless pairs
    got = model._weight_corners(corners, poses)
    monkeypatch.setattr(ir, "_exp_in_place", lambda g: np.exp(g, out=g))
    plain = model._weight_corners(corners, poses)
    np.testing.assert_array_equal(got, plain)
    assert (plain > model.config.floor).mean() > 0.05  # some poses explain a corner: not just the floor
