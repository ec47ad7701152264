import numpy as np
import pytest

from msslam_teach.io.types import RangeScan
from msslam_teach.sim import Simulator, compass_heading, ir_scan, joist_reading, light_bearing
from msslam_teach.simconfig import NoiseConfig, SimConfig
from msslam_teach.world import builtin_map, ray_cast
from msslam_teach.world.route import plan_route

WORLD = builtin_map("default")


def _run(seed, config=None):
    sim = Simulator(WORLD, config or SimConfig(), seed=seed)
    out = []
    for turn, drive in sim.planned_controls():
        out.append((sim.turn(turn), sim.drive(drive), sim.scan(), sim.true_pose()))
    return out


def test_same_seed_same_run_bit_for_bit():
    a, b = _run(3), _run(3)
    for (ta, da, sa, pa), (tb, db, sb, pb) in zip(a, b):
        assert ta == tb and da == db
        np.testing.assert_array_equal(pa, pb)
        assert sa == sb
    c = _run(4)
    assert any(x[1] != y[1] for x, y in zip(a, c))


def test_switching_a_sensor_off_leaves_other_noise_unchanged():
    full = _run(5)
    no_light = _run(5, SimConfig(sensors=("ir", "joist", "compass", "gyro", "encoder")))
    for (_, d1, s1, _), (_, d2, s2, _) in zip(full, no_light):
        assert d1 == d2
        assert s1.get("ir") == s2.get("ir")
        assert s2.get("light") is None


def test_exact_actuation_follows_the_route():
    plan = plan_route(WORLD.route, WORLD.start)
    poses = np.array([p for *_, p in _run(0)])
    np.testing.assert_allclose(poses, plan.poses[1:], atol=1e-9)


def _draws(fn, n, seed=0):
    rng = np.random.default_rng(seed)
    return np.array([fn(rng) for _ in range(n)])


def test_encoder_and_gyro_noise_match_sigma():
    n = 4000
    enc, gyr = [], []
    for seed in range(n // 64 + 1):
        sim = Simulator(WORLD, SimConfig(), seed=seed)
        for turn, drive in sim.planned_controls():
            gyr.append(sim.turn(turn) - turn)
            enc.append((sim.drive(drive) - drive) / np.sqrt(drive / 5.0))
            sim.scan()
    enc, gyr = np.array(enc), np.array(gyr)
    assert enc.size > n
    # sample std of N draws is within ~4/sqrt(2N) relative of sigma
    assert np.std(enc) == pytest.approx(1.0, rel=0.05)
    assert np.std(gyr) == pytest.approx(0.005, rel=0.05)
    assert abs(np.mean(enc)) < 0.06 and abs(np.mean(gyr)) < 0.0003


def test_ir_noise_statistics_and_out_of_range():
    noise = NoiseConfig()
    pose = np.array([30.0, 50.0, 0.3])
    truth = ray_cast(pose[:2], pose[2] + noise.beam_angles(), WORLD.walls, noise.ir_max_range)
    rng = np.random.default_rng(1)
    scans = [ir_scan(pose, WORLD, noise, rng) for _ in range(40)]
    ok = np.isfinite(truth)
    resid = np.concatenate([s.ranges[ok] - truth[ok] for s in scans])
    assert resid.size > 4000
    assert np.std(resid) == pytest.approx(1.0, rel=0.05)
    assert scans[0].angles.size == 180
    np.testing.assert_allclose(np.diff(scans[0].angles), np.deg2rad(1.0))
    assert scans[0].angles[0] == pytest.approx(-np.deg2rad(89.5))
    # short max range: far beams are reported out of range (inf), never as the max
    short = NoiseConfig(ir_max_range=20.0)
    s = ir_scan(pose, WORLD, short, rng)
    far = ray_cast(pose[:2], pose[2] + short.beam_angles(), WORLD.walls) > 20.0
    assert far.any() and np.all(np.isinf(s.ranges[far]))
    assert not np.any(s.ranges == 20.0)


def test_light_compass_joist_noise_statistics():
    noise = NoiseConfig(joist_sigma=0.5, compass_sigma=0.05)
    pose = np.array([50.0, 50.0, 0.7])
    true_bearing = np.arctan2(80 - 50, 80 - 50) - 0.7
    b = _draws(lambda r: light_bearing(pose, WORLD, noise, r), 4000)
    assert np.std(b - true_bearing) == pytest.approx(0.1, rel=0.05)
    c = _draws(lambda r: compass_heading(pose, WORLD, noise, r), 4000)
    assert np.std(c - 0.7) == pytest.approx(0.05, rel=0.05)
    j = _draws(lambda r: joist_reading(pose, WORLD, noise, r), 4000)
    assert np.std(j) == pytest.approx(0.5, rel=0.05)
    assert np.mean(j) == pytest.approx(float(WORLD.joists.is_joist(50, 50)), abs=0.03)
    ideal = _draws(lambda r: joist_reading(np.array([10.0, 10.0, 0]), WORLD, NoiseConfig(), r), 10)
    np.testing.assert_array_equal(ideal, 1.0)


def test_light_out_of_range_and_compass_interference():
    rng = np.random.default_rng(0)
    far = np.array([2.0, 2.0, 0.0])  # 110 in from the beacon
    assert light_bearing(far, WORLD, NoiseConfig(), rng) is None
    assert light_bearing(far, WORLD, NoiseConfig(light_max_range=200), rng) is not None
    noise = NoiseConfig(compass_sigma=0.0, compass_interference=(0, 0, 20, 20, 0.5))
    assert compass_heading(np.array([10.0, 10.0, 0.1]), WORLD, noise, rng) == pytest.approx(0.6)
    assert compass_heading(np.array([50.0, 50.0, 0.1]), WORLD, noise, rng) == pytest.approx(0.1)


def test_sensor_off_and_failure_windows():
    config = SimConfig(sensors=("ir", "joist", "light", "gyro", "encoder"), failures={"ir": (10, 19), "joist": 30})
    run = _run(0, config)
    for step, (_, _, scan, _) in enumerate(run):
        assert scan.get("compass") is None
        assert (scan.get("ir") is None) == (10 <= step <= 19)
        assert (scan.get("joist") is None) == (step >= 30)
    # failed encoder / gyro: the robot reports only what it was asked
    run = _run(0, SimConfig(failures={"encoder": 0, "gyro": 0}))
    plan = plan_route(WORLD.route, WORLD.start)
    np.testing.assert_array_equal([d for _, d, _, _ in run], plan.drives)
    np.testing.assert_array_equal([t for t, _, _, _ in run], plan.turns)


def test_kidnap_moves_the_robot_without_telling():
    plan = plan_route(WORLD.route, WORLD.start)
    sim = Simulator(WORLD, SimConfig(kidnap=(20, 50)), seed=0)
    controls = sim.planned_controls()
    assert len(controls) == 20 + plan.steps - 50
    poses = []
    for turn, drive in controls:
        sim.turn(turn)
        sim.drive(drive)
        sim.scan()
        poses.append(sim.true_pose())
    np.testing.assert_allclose(poses[19], plan.poses[20])
    np.testing.assert_allclose(poses[20], plan.poses[51])
    assert sim.kidnapped_at == 20


@pytest.mark.parametrize(
    "kwargs,needle",
    [
        (dict(sensors=("ir", "sonar")), "sonar"),
        (dict(sensors=("ir", "ir")), "twice"),
        (dict(failures={"ir": (5, 2)}), "failures"),
        (dict(failures={"lidar": 3}), "lidar"),
        (dict(kidnap=(0, 5)), "kidnap"),
        (dict(step_length=0), "step_length"),
    ],
)
def test_sim_config_validation(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        SimConfig(**kwargs)


@pytest.mark.parametrize("field", ["ir_sigma", "encoder_sigma", "light_sigma", "gyro_sigma"])
def test_noise_config_rejects_negative_sigma(field):
    with pytest.raises(ValueError, match=field):
        NoiseConfig(**{field: -0.1})


def test_simulator_rejects_non_finite_commands():
    sim = Simulator(WORLD)
    with pytest.raises(ValueError, match="drive distance"):
        sim.drive(float("nan"))
    with pytest.raises(ValueError, match="turn angle"):
        sim.turn(float("inf"))


def test_range_scan_endpoints():
    scan = RangeScan(angles=np.array([0.0, np.pi / 2, 0.1]), ranges=np.array([2.0, 3.0, np.inf]), max_range=100)
    np.testing.assert_allclose(scan.endpoints([1.0, 1.0, np.pi / 2]), [[1, 3], [-2, 1]], atol=1e-12)


def test_simulator_streams_are_the_seed_children_by_index():
    """Stream i of a run is child (i,) of its seed (seeds.child), as the earlier spawn recipe drew them."""
    from msslam_teach import seeds
    from msslam_teach.sim.robot import _STREAMS
    from msslam_teach.sim.sensors import sensor_stream

    sim = Simulator(builtin_map("default"), SimConfig(), seed=11)
    spawned = np.random.SeedSequence(11).spawn(len(_STREAMS))
    for i, name in enumerate(_STREAMS):
        assert np.array_equal(sim._rng[name].random(4), np.random.default_rng(spawned[i]).random(4)), name
    # a two-level key is the spawn of a spawn; a SeedSequence seed is extended below its own key
    assert np.array_equal(
        np.random.default_rng(seeds.child(5, (0, 0))).random(3), np.random.default_rng(np.random.SeedSequence(5).spawn(1)[0].spawn(1)[0]).random(3)
    )
    parent = np.random.SeedSequence(5).spawn(3)[2]
    assert np.array_equal(
        np.random.default_rng(seeds.child(parent, (1,))).random(3), np.random.default_rng(np.random.SeedSequence(5).spawn(3)[2].spawn(2)[1]).random(3)
    )
    assert parent.n_children_spawned == 0
    # a plug-in sensor's stream depends on its name only, and differs from every built-in stream
    a, b = sensor_stream(11, "east_range").random(4), sensor_stream(11, "east_range").random(4)
    assert np.array_equal(a, b) and not np.array_equal(a, sensor_stream(11, "west_range").random(4))


def test_light_noise_without_a_generator_is_seed_zero():
    from msslam_teach.sim.light_scan import LightScanConfig, default_sources, light_scan

    cfg = LightScanConfig(noise_sigma=2.0)
    pose = [40.0, 40.0, 0.0]
    assert np.array_equal(light_scan(pose, default_sources(), cfg), light_scan(pose, default_sources(), cfg, rng=np.random.default_rng(0)))
    assert not np.array_equal(light_scan(pose, default_sources(), cfg), light_scan(pose, default_sources(), cfg, rng=np.random.default_rng(1)))
