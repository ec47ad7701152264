"""The one sensor contract: a sensor from outside the package plugs into the simulator, the
grid filter, the particle filter, FastSLAM and every command's ``--sensors``, with no change
to their code (thesis §6.3: switching sensors is "only 1 line of code").

The outside sensor is ``tests/plugins/ext_sensor.py``: an (x, y) position fix with
2-in noise and a bias east taken from ``EXT_FIX_BIAS``. It counts the calls of its model,
so the tests see that the readings were weighed, and with a bias of 3 in the estimate must
sit about 3 in east of the truth, which only a filter that weighs the fix can do.
"""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from msslam_teach.io.types import Control, Reading, Scan
from msslam_teach.sensing import SensorModel, check_poses, get_sensor, register_sensor, sensor_names, unregister_sensor
from msslam_teach.sensing.registry import ENTRY_POINT_GROUP, PLUGIN_ENV
from msslam_teach.world import builtin_map

PLUGIN = Path(__file__).parent / "plugins" / "ext_sensor.py"
WORLD = builtin_map("default")
STEPS = 40
BIAS = 3.0


def _load_plugin():
    spec = importlib.util.spec_from_file_location("ext_sensor_in_process", PLUGIN)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # registers "ext_fix"
    return module


def _run(method, sensors, seed=3, **options):
    """``STEPS`` steps of ``method`` on the simulated route; (filter, estimates, truths)."""
    from msslam_teach.experiments.methods import get_method
    from msslam_teach.sim.robot import Simulator
    from msslam_teach.simconfig import SimConfig

    sim = Simulator(WORLD, SimConfig(sensors=tuple(sensors) + ("gyro", "encoder")), seed=seed)
    algo = get_method(method)(WORLD, WORLD.start.copy(), sensors=tuple(sensors), rng=np.random.default_rng(seed), **options)
    est, truth = [], []
    for turn_req, drive_req in sim.planned_controls()[:STEPS]:
        turn, drive = sim.turn(turn_req), sim.drive(drive_req)
        algo.step(Control(turn, drive, turn_req, drive_req), sim.scan())
        est.append(np.asarray(algo.estimate(), dtype=float))
        truth.append(sim.true_pose())
    return algo, np.array(est), np.array(truth)


@pytest.fixture(scope="module")
def plugin():
    old = os.environ.get("EXT_FIX_BIAS")
    os.environ["EXT_FIX_BIAS"] = str(BIAS)
    module = _load_plugin()
    yield module
    unregister_sensor("ext_fix")
    if old is None:
        os.environ.pop("EXT_FIX_BIAS", None)
    else:
        os.environ["EXT_FIX_BIAS"] = old


@pytest.fixture(scope="module")
def runs(plugin):
    out = {}
    for method in ("grid", "pf", "slam"):
        before = plugin.CALLS["weight"]
        algo, est, truth = _run(method, ("ext_fix",))
        out[method] = (algo, est, truth, plugin.CALLS["weight"] - before)
    return out


# -- the outside sensor in all three filters ------------------------------------------------
@pytest.mark.parametrize("method", ["grid", "pf", "slam"])
def test_an_outside_sensor_plugs_into_every_filter(method, runs, plugin):
    algo, est, truth, calls = runs[method]
    models = algo.models if method != "slam" else {k: s.model for k, s in algo.sensors.items()}
    assert isinstance(models["ext_fix"], plugin.PositionFix)  # the filter built the plugin's model from the registry
    assert calls == STEPS  # one weighing per step (the grid's map is the model's weight at every cell)
    err = est[10:, :2] - truth[10:, :2]
    # the fix is all the filter has: the estimate follows it, 3 in east of the truth
    assert 1.8 < err[:, 0].mean() < 4.2, err[:, 0].mean()
    assert abs(err[:, 1].mean()) < 1.2, err[:, 1].mean()
    assert np.hypot(*err.T).max() < 9.0


def test_the_simulator_draws_the_outside_sensor_from_its_own_stream(plugin):
    from msslam_teach.sim.robot import Simulator
    from msslam_teach.simconfig import SimConfig

    builtin = ("ir", "joist", "light", "compass", "gyro", "encoder")
    a = Simulator(WORLD, SimConfig(sensors=builtin), seed=5)
    b = Simulator(WORLD, SimConfig(sensors=builtin + ("ext_fix",)), seed=5)
    c = Simulator(WORLD, SimConfig(sensors=builtin + ("ext_fix",), failures={"ext_fix": (2, 3)}), seed=5)
    fixes = []
    for step, (turn, drive) in enumerate(a.planned_controls()[:6]):
        for s in (a, b, c):
            s.turn(turn), s.drive(drive)
        sa, sb, sc = a.scan(), b.scan(), c.scan()
        # the built-in readings are the same with the outside sensor on: paired runs stay paired
        assert [r.sensor for r in sb] == [r.sensor for r in sa] + ["ext_fix"]
        assert all(x == y for x, y in zip(sa, sb))
        fix = sb.get("ext_fix").data
        fixes.append(fix)
        assert abs(fix[0] - BIAS - b.true_pose()[0]) < 8 and abs(fix[1] - b.true_pose()[1]) < 8
        # a failure window silences it without shifting its stream
        assert (sc.get("ext_fix") is None) == (2 <= step <= 3)
        if sc.get("ext_fix") is not None:
            assert sc.get("ext_fix").data == fix
    assert len(set(fixes)) == 6
    other = Simulator(WORLD, SimConfig(sensors=("ext_fix",)), seed=6)
    other.turn(a.planned_controls()[0][0]), other.drive(a.planned_controls()[0][1])
    assert other.scan().get("ext_fix").data != fixes[0]  # another seed, other noise


# -- the contract -------------------------------------------------------------------------
def test_a_model_writes_weight_or_log_weight_and_gets_the_other():
    poses = np.array([[1.0, 2.0, 0.0], [3.0, 4.0, 0.5]])

    class Log(SensorModel):
        sensor = "t_log"

        def log_weight(self, reading, poses):
            return -check_poses(poses)[:, 0]

    class Lin(SensorModel):
        sensor = "t_lin"

        def weight(self, reading, poses):
            return np.where(check_poses(poses)[:, 0] > 2, 0.5, np.nan)

    class Neither(SensorModel):
        sensor = "t_none"

    np.testing.assert_allclose(Log().weight(None, poses), np.exp([-1.0, -3.0]))
    w = Lin().log_weight(None, poses)
    assert np.isnan(w[0]) and w[1] == pytest.approx(np.log(0.5))
    with pytest.raises(NotImplementedError, match="must define weight"):
        Neither().weight(None, poses)
    with pytest.raises(NotImplementedError, match="must define weight"):
        Neither().log_weight(None, poses)
    # a known map has no per-particle state: update and resample do nothing
    m = Log()
    assert m.update(None, poses) is None and m.resample(np.array([1, 1])) is None and m.stats() == {}


def test_fastslam_trains_and_resamples_a_learned_map_by_the_registry():
    """A sensor with a ``slam`` role keeps per-particle state: FastSLAM trains it and copies it by the resampling index."""

    class Learned(SensorModel):
        sensor = "t_learned"

        def __init__(self, particles):
            self.seen = np.zeros(particles)  # per particle: the x it last read at
            self.indices = []

        def log_weight(self, reading, poses):
            return np.where(self.seen > 0, -0.5 * ((check_poses(poses)[:, 0] - self.seen) / 3.0) ** 2, np.nan)

        def update(self, reading, poses):
            self.seen = check_poses(poses)[:, 0].copy()

        def resample(self, index):
            self.indices.append(np.asarray(index).copy())
            self.seen = self.seen[index]

    register_sensor("t_learned", slam=lambda world, particles, options: Learned(particles))
    try:
        from msslam_teach.slam.fastslam import FastSLAM, FastSLAMConfig

        slam = FastSLAM(WORLD, WORLD.start, FastSLAMConfig(particles=30, start_sigma_xy=2.0), sensors=("t_learned",), rng=0)
        for _ in range(3):
            slam.step(Control(0.0, 5.0), Scan([Reading("t_learned", 0.0, None)]))
        algo = slam.sensors["t_learned"]
        assert len(algo.indices) == 3 and np.array_equal(algo.indices[-1], slam.last_index)
        assert algo.seen.shape == (30,) and np.isfinite(slam.last_fused).all()  # it weighed from step 2 on
    finally:
        unregister_sensor("t_learned")


def test_registering_checks_its_input():
    f = lambda *a, **k: None  # noqa: E731
    for bad in ("Sonar", "1sonar", "so-nar", "", "none", "all"):
        with pytest.raises(ValueError, match="sensor name"):
            register_sensor(bad, model=f)
    with pytest.raises(ValueError, match="needs at least one of model="):
        register_sensor("t_empty")
    with pytest.raises(ValueError, match="simulate must be callable"):
        register_sensor("t_bad", simulate=3)
    with pytest.raises(ValueError, match="kind must be one of scan, control"):
        register_sensor("t_bad", model=f, kind="odometry")
    with pytest.raises(ValueError, match="'ir' already has a model role; pass replace=True"):
        register_sensor("ir", model=f)
    with pytest.raises(ValueError, match="built in and cannot be unregistered"):
        unregister_sensor("ir")
    with pytest.raises(ValueError, match="unknown sensor 'sonar'; expected one of ir, joist, light, compass"):
        get_sensor("sonar")
    register_sensor("t_roles", model=f)
    try:
        register_sensor("t_roles", simulate=f)  # a role added by a second call
        assert get_sensor("t_roles").roles() == ("model", "simulate")
        g = lambda *a, **k: 1  # noqa: E731
        register_sensor("t_roles", model=g, replace=True)
        assert get_sensor("t_roles").model is g
        assert "t_roles" in sensor_names() and "t_roles" not in sensor_names(role="slam")
    finally:
        unregister_sensor("t_roles")
    assert "t_roles" not in sensor_names()


def test_the_built_in_sensors_are_registered_with_their_roles():
    import msslam_teach.sim.sensors  # noqa: F401 - the simulator's roles
    import msslam_teach.slam.sensors  # noqa: F401 - FastSLAM's roles

    assert sensor_names()[:4] == ("ir", "joist", "light", "compass")
    assert sensor_names("control") == ("gyro", "encoder")
    assert get_sensor("ir").roles() == ("model", "simulate", "slam")
    assert get_sensor("light").roles() == ("model", "simulate", "check")  # FastSLAM uses its model as a known map
    with pytest.raises(ValueError, match="needs a beacon"):
        get_sensor("light").check(_no_beacon())


def _no_beacon():
    from msslam_teach.world import map_from_dict

    data = WORLD.to_dict()
    data["beacon"] = None
    return map_from_dict(data)


def test_a_registered_sensor_without_a_simulator_is_refused_by_the_simulator():
    from msslam_teach.sim.robot import Simulator
    from msslam_teach.simconfig import SimConfig

    register_sensor("t_nosim", model=lambda world, noise=None: None)
    try:
        config = SimConfig(sensors=("ir", "t_nosim"))  # a registered sensor is a sensor
        with pytest.raises(ValueError, match="cannot produce 't_nosim' readings: no simulate role"):
            Simulator(WORLD, config)
    finally:
        unregister_sensor("t_nosim")
    with pytest.raises(ValueError, match="unknown sensor 't_nosim'"):
        SimConfig(sensors=("ir", "t_nosim"))


# -- the command line, in a fresh process as a user runs it ---------------------------------
def _cli(args, tmp_path, plugins=None, bias=BIAS, extra_env=None):
    count = tmp_path / f"count_{len(list(tmp_path.iterdir()))}.json"
    env = {k: v for k, v in os.environ.items() if k not in (PLUGIN_ENV, "EXT_FIX_BIAS", "EXT_FIX_COUNT_FILE")}
    env.update({"EXT_FIX_BIAS": str(bias), "EXT_FIX_COUNT_FILE": str(count)})
    if plugins is not None:
        env[PLUGIN_ENV] = plugins
    env.update(extra_env or {})
    done = subprocess.run([sys.executable, "-m", "msslam_teach", *args], capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)
    calls = json.loads(count.read_text())["weight"] if count.exists() else None
    return done, calls


def _entry_point_dist(tmp_path) -> Path:
    """A distribution on the path that declares the plugin under the entry-point group (as an installed package would)."""
    site = tmp_path / "site"
    info = site / "ext_sensor_plugin-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ext-sensor-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\next_fix = ext_sensor\n")
    return site


@pytest.mark.slow  # fresh processes that run whole routes
def test_cli_localize_weighs_the_outside_sensor(tmp_path):
    # the plugin named by file in the environment variable, as a user would
    done, calls = _cli(["localize", "--method", "pf", "--particles", "50", "--sensors", "ext_fix", "--json"], tmp_path, plugins=str(PLUGIN), bias=0.0)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["config"]["sensors"] == ["ext_fix"] and calls == out["steps"] == 64
    assert out["mse"] < 5.0  # the fix alone holds the particle filter within a couple of inches
    # the same run without it is dead reckoning, which drifts
    none, calls_none = _cli(["localize", "--method", "pf", "--particles", "50", "--sensors", "none", "--json"], tmp_path, plugins=str(PLUGIN), bias=0.0)
    assert none.returncode == 0, none.stderr
    assert calls_none == 0 and json.loads(none.stdout)["mse"] > 15.0


@pytest.mark.slow  # fresh processes that run whole routes
@pytest.mark.parametrize(
    "args",
    [
        ["localize", "--method", "grid", "--sensors", "ext_fix"],
        ["slam", "--sensors", "ext_fix", "--particles", "50"],
        ["simulate", "--method", "pf", "--sensors", "ext_fix,ir", "--fail", "ext_fix@60"],
    ],
    ids=["localize-grid-entry-point", "slam-module-name", "simulate-pf-file"],
)
def test_every_command_with_sensors_takes_the_outside_sensor(args, tmp_path):
    if args[0] == "localize":  # found through an installed distribution's entry point
        site = _entry_point_dist(tmp_path)
        env = {"PYTHONPATH": os.pathsep.join([str(site), str(PLUGIN.parent), os.environ.get("PYTHONPATH", "")])}
        done, calls = _cli([*args, "--json"], tmp_path, extra_env=env)
    elif args[0] == "slam":  # a module name in the environment variable
        env = {"PYTHONPATH": os.pathsep.join([str(PLUGIN.parent), os.environ.get("PYTHONPATH", "")])}
        done, calls = _cli([*args, "--json"], tmp_path, plugins="ext_sensor", extra_env=env)
    else:
        done, calls = _cli([*args, "--json"], tmp_path, plugins=str(PLUGIN))
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert "ext_fix" in out["config"]["sensors"]
    steps = out["steps"]
    assert calls == (60 if args[0] == "simulate" else steps)  # --fail ext_fix@60: no reading from step index 60 of the 64
    if args[0] != "simulate":  # the fix alone: the estimate sits about the bias (3 in) off the truth
        assert 4.0 < out["mse"] < 16.0, out["mse"]


@pytest.mark.slow  # fresh processes that run whole routes
def test_cli_replays_a_logged_outside_sensor(tmp_path):
    log = tmp_path / "run.jsonl"
    done, _ = _cli(["simulate", "--sensors", "ir,ext_fix", "--log", str(log), "--json"], tmp_path, plugins=str(PLUGIN))
    assert done.returncode == 0, done.stderr
    done, calls = _cli(["replay", str(log), "--method", "grid", "--sensors", "ext_fix", "--json"], tmp_path, plugins=str(PLUGIN))
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["config"]["sensors"] == ["ext_fix"] and calls == out["steps"] == 64
    assert 4.0 < out["mse"] < 16.0


@pytest.mark.parametrize(
    "plugins, sensors, expected",
    [
        (None, "ir,ext_fix", ["--sensors ir,ext_fix", "unknown sensor 'ext_fix'", "expected a comma list of ir, joist, light, compass"]),
        ("no_such_sensor_module", "ir", [PLUGIN_ENV, "no_such_sensor_module", "failed to import", "ModuleNotFoundError", "expected an importable module"]),
        ("no_such_sensor_module", None, [PLUGIN_ENV, "no_such_sensor_module", "failed to import", "expected an importable module"]),
        ("broken", "ir", [PLUGIN_ENV, "broken.py", "failed to import", "ZeroDivisionError", "expected an importable module"]),
    ],
    ids=["unknown-sensor", "missing-plugin", "missing-plugin-default-sensors", "plugin-that-raises"],
)
def test_bad_sensor_input_is_one_line_naming_it(plugins, sensors, expected, tmp_path):
    if plugins == "broken":
        bad = tmp_path / "broken.py"
        bad.write_text("import msslam_teach.sensing\n1 / 0\n")
        plugins = str(bad)
    args = ["localize", "--method", "pf"] + (["--sensors", sensors] if sensors else [])
    done, _ = _cli(args, tmp_path, plugins=plugins)
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("msslam-teach: error:"), done.stderr
    for text in expected:
        assert text in lines[0], (text, lines[0])
    assert "Traceback" not in done.stderr and done.stdout == ""
