"""The downward magnetometer (book chapter *Adding a sensor*): field, model, filters, CLI, record and twin."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from msslam_teach.io.types import Reading
from msslam_teach.sensing import GridSpec, get_sensor, sensor_names
from msslam_teach.sensing.magnetic import LearnedMagneticMap, MagneticModel
from msslam_teach.world import builtin_map
from msslam_teach.world.magnetic_field import MagneticField, field_for, magnetic_reading

WORLD = builtin_map("default")


def reading(z):
    return Reading("magnetic", 0.0, z)


def dipole_sum(field, x, y):
    """The anomaly, source by source with a Python loop (the independent computation)."""
    total = np.zeros(np.shape(x))
    for (cx, cy), a, d in zip(field.centres, field.peaks, field.depths):
        r2 = (np.asarray(x) - cx) ** 2 + (np.asarray(y) - cy) ** 2
        total = total + a * d**3 * (2 * d**2 - r2) / (2 * (r2 + d**2) ** 2.5)
    return total


# -- the field ------------------------------------------------------------------------
def test_field_is_deterministic_per_map_and_differs_between_maps():
    a, b = field_for(builtin_map("default")), field_for(builtin_map("default"))
    assert np.array_equal(a.centres, b.centres) and np.array_equal(a.peaks, b.peaks)
    code = (
        "from msslam_teach.world import builtin_map; from msslam_teach.world.magnetic_field import field_for; "
        "f = field_for(builtin_map('default')); print(repr(float(f.value(37.5, 61.25))))"
    )
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=dict(os.environ, PYTHONHASHSEED="123"))
    assert float(other.stdout) == float(a.value(37.5, 61.25))
    grid = GridSpec.for_world(WORLD)
    fields = [field_for(builtin_map(n)).on_grid(grid) for n in ("default", "tight", "rotated")]
    assert not np.allclose(fields[0], fields[1]) and not np.allclose(fields[0], fields[2])
    # a few strong bumps, most of the floor near zero: the chapter's premise
    f = fields[0]
    assert np.abs(f).max() > 15 and np.median(np.abs(f)) < 2


def test_one_dipole_has_its_peak_above_it_and_changes_sign_at_sqrt2_depth():
    f = MagneticField([[50.0, 50.0]], [20.0], [6.0])
    assert f.value(50.0, 50.0) == pytest.approx(20.0)
    assert f.value(50.0 + np.sqrt(2) * 6.0, 50.0) == pytest.approx(0.0, abs=1e-12)
    assert f.value(50.0 + 12.0, 50.0) < 0 and f.value(50.0, 50.0 + 40.0) > -0.2
    with pytest.raises(ValueError, match="depths"):
        MagneticField([[0, 0]], [1.0], [0.0])


def test_simulated_reading_is_the_field_plus_its_noise():
    pose = np.array([30.0, 40.0, 1.0])
    z = np.array([magnetic_reading(pose, WORLD, 2.0, np.random.default_rng(s)) for s in range(4000)])
    assert z.mean() == pytest.approx(float(field_for(WORLD).value(30.0, 40.0)), abs=0.15)
    assert z.std() == pytest.approx(2.0, rel=0.05)


# -- the model --------------------------------------------------------------------------
def test_model_is_at_most_50_lines():
    from msslam_teach.experiments.magnetic import code_lines, model_lines

    n = model_lines()
    assert n["code"] <= 50, n
    assert n["code"] >= 30 and n["total"] > n["code"]
    assert code_lines('"""doc"""\n\n# c\nx = 1\n\ndef f():\n    """d\n    e"""\n    return (1 +\n            2)\n') == 4


def test_known_field_likelihood_against_an_independent_computation():
    model = MagneticModel(WORLD, sigma=1.5, floor=0.01)
    rng = np.random.default_rng(3)
    poses = np.column_stack([rng.uniform(0, 100, 300), rng.uniform(0, 100, 300), rng.uniform(-np.pi, np.pi, 300)])
    for z in (0.2, 11.0, -7.5):
        b = dipole_sum(model.field, poses[:, 0], poses[:, 1])
        want = 0.01 + 0.99 * np.exp(-0.5 * ((z - b) / 1.5) ** 2)
        assert np.allclose(model.weight(reading(z), poses), want, rtol=1e-12, atol=1e-15)
    # heading plays no part; the grid map is the weight at the cell centres, the same for every heading bin
    turned = poses.copy()
    turned[:, 2] += 2.0
    assert np.array_equal(model.weight(reading(3.0), poses), model.weight(reading(3.0), turned))
    grid = GridSpec(nx=10, ny=8, cell=10.0, n_theta=4)
    m = model.likelihood_grid(reading(3.0), grid)
    assert m.shape == (4, 8, 10) and np.allclose(m[0], m[3])
    assert np.allclose(m[0], 0.01 + 0.99 * np.exp(-0.5 * ((3.0 - dipole_sum(model.field, *np.meshgrid(grid.xs, grid.ys))) / 1.5) ** 2))


def test_bad_readings_and_poses_are_refused():
    model = MagneticModel(WORLD)
    with pytest.raises(ValueError, match="magnetic reading"):
        model.weight(reading(float("nan")), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="'magnetic' readings"):
        model.weight(Reading("joist", 0.0, 1.0), np.zeros((2, 3)))
    learned = LearnedMagneticMap(WORLD, 4)
    with pytest.raises(ValueError, match="4 particles"):
        learned.log_weight(reading(1.0), np.zeros((3, 3)))


def test_learned_map_converges_on_the_field_along_a_route():
    """Readings along the route, five laps with 1 µT noise: each cell's mean is the field it was read over."""
    from msslam_teach.world.route import plan_route

    field = field_for(WORLD)
    poses = np.asarray(plan_route(WORLD.route, WORLD.start, 2.5).poses)
    rng = np.random.default_rng(11)
    P = 3
    learned = LearnedMagneticMap(WORLD, P, sigma=1.0)
    truth_sum, truth_n = {}, {}
    for _lap in range(5):
        for pose in poses:
            z = float(field.value(pose[0], pose[1]) + rng.normal(0, 1.0))
            learned.update(reading(z), np.repeat(pose[None], P, axis=0))
            c = int(learned.cells(pose[None].repeat(P, 0))[1][0])
            truth_sum[c] = truth_sum.get(c, 0.0) + float(field.value(pose[0], pose[1]))
            truth_n[c] = truth_n.get(c, 0) + 1
    m = learned.field(0).ravel()
    visited = np.array(sorted(truth_sum))
    want = np.array([truth_sum[c] / truth_n[c] for c in visited])
    counts = np.array([truth_n[c] for c in visited])
    err = np.abs(m[visited] - want)
    assert np.all(err < 4.0 / np.sqrt(counts)), (err.max(), counts.min())  # 4 standard errors of 1 µT noise
    assert np.isnan(np.delete(m, visited)).all()
    assert np.allclose(learned.field(0), learned.field(2), equal_nan=True)
    # the learned map now scores like the field: a reading a visited cell explains > a never-read cell (NaN, 0) > one it contradicts
    c = visited[np.argmax(np.abs(want))]
    iy, ix = divmod(int(c), learned.nx)
    here = np.array([[(ix + 0.5) * 5.0, (iy + 0.5) * 5.0, 0.0], [2.5, 97.5, 0.0], [(ix + 0.5) * 5.0, (iy + 0.5) * 5.0, 0.0]])
    good = learned.log_weight(reading(float(m[c])), here)
    bad = learned.log_weight(reading(-float(m[c])), here)  # the opposite sign: no spread within the cell explains it
    assert good[0] > 0 and np.isnan(good[1]) and bad[0] < 0


def test_learned_map_resamples_by_copy():
    learned = LearnedMagneticMap(WORLD, 3)
    pose = np.array([[12.0, 12.0, 0.0]] * 3)
    learned.update(reading(4.0), pose)
    learned.resample(np.array([0, 0, 1]))
    learned.update(reading(8.0), np.array([[12.0, 12.0, 0.0], [52.0, 52.0, 0.0], [12.0, 12.0, 0.0]]))
    f0, f1 = learned.field(0), learned.field(1)
    assert f0[2, 2] == pytest.approx(6.0) and np.isnan(f0[10, 10])
    assert f1[2, 2] == pytest.approx(4.0) and f1[10, 10] == pytest.approx(8.0)


def test_registered_with_three_roles():
    assert "magnetic" in sensor_names()
    spec = get_sensor("magnetic")
    assert set(spec.roles()) >= {"model", "simulate", "slam"}
    assert isinstance(spec.build_model(WORLD), MagneticModel)


# -- the three filters and the command line -------------------------------------------
@pytest.fixture(scope="module")
def runs():
    from msslam_teach.experiments.magnetic import run_setting, setting

    out = {}
    for key in ("grid_joist", "pf_ir_failed", "slam_ir_failed"):
        out[key] = {m: run_setting(setting(key), 0, m) for m in (False, True)}
    return out


def test_three_filters_use_it_with_no_change_to_their_code(runs):
    for key, pair in runs.items():
        without, with_ = pair[False], pair[True]
        # the same seed, the same truth: only the magnetometer differs, and it changes the estimate
        assert np.array_equal(without.truth, with_.truth), key
        assert not np.array_equal(without.estimates, with_.estimates), key
    slam = runs["slam_ir_failed"][True].extras["algorithm"]
    assert isinstance(slam.sensors["magnetic"], LearnedMagneticMap)
    best = int(np.argmax(slam.particles.log_w))
    assert np.isfinite(slam.sensors["magnetic"].field(best)).sum() >= 30
    # where the chapter says it matters, it does (seed 0): IR gone, the field holds the particle filter and FastSLAM
    assert runs["pf_ir_failed"][True].metrics["mse"] < runs["pf_ir_failed"][False].metrics["mse"]
    assert runs["slam_ir_failed"][True].metrics["mse"] < runs["slam_ir_failed"][False].metrics["mse"]


CLI = [
    ["localize", "--method", "grid", "--sensors", "joist,magnetic", "--seed", "1", "--json"],
    ["localize", "--method", "pf", "--sensors", "ir,magnetic", "--seed", "1", "--json"],
    ["slam", "--sensors", "ir,magnetic", "--seed", "1", "--json"],
    ["simulate", "--sensors", "ir,magnetic", "--seed", "1", "--json"],
]


@pytest.fixture(scope="module")
def short_map(tmp_path_factory):
    """The default room (and so its field) with a short route: the commands run a few steps, as a user's quick try would."""
    data = WORLD.to_dict()
    data["route"] = [[10.0, 10.0], [10.0, 60.0], [30.0, 60.0]]
    path = tmp_path_factory.mktemp("maps") / "short.json"
    path.write_text(json.dumps(data))
    return str(path)


def cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "msslam_teach", *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("args", CLI, ids=[a[0] + ("-" + a[2] if a[1] == "--method" else "") for a in CLI])
def test_cli_takes_the_magnetometer(args, short_map):
    done = cli(*args, "--map", short_map)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert "magnetic" in json.dumps(out.get("config", out))


def test_cli_logs_and_replays_the_magnetometer(tmp_path, short_map):
    log = tmp_path / "run.jsonl"
    done = cli("simulate", "--map", short_map, "--sensors", "ir,magnetic", "--seed", "2", "--log", str(log))
    assert done.returncode == 0, done.stderr
    assert '"magnetic"' in log.read_text()
    done = cli("replay", str(log), "--method", "pf", "--sensors", "magnetic,ir", "--json")
    assert done.returncode == 0, done.stderr
    assert "magnetic" in json.loads(done.stdout)["config"]["sensors"]


def test_cli_names_a_misspelt_sensor():
    done = cli("localize", "--sensors", "ir,magnetc", timeout=120)
    assert done.returncode == 2
    assert "--sensors" in done.stderr and "magnetc" in done.stderr and "magnetic" in done.stderr


# -- the recorded table -------------------------------------------------------------------
def test_record_covers_20_seeds_and_a_rerun_seed_matches_exactly():
    from msslam_teach.experiments.magnetic import RECORD, SEEDS, SETTINGS, MagneticTask, magnetic_table

    record = json.loads(RECORD.read_text())
    assert record["seeds"] == list(SEEDS) == list(range(20))
    assert record["settings"] == [s.key for s in SETTINGS]
    seed = 7
    fresh = MagneticTask()(seed)
    recorded = next(r for r in record["rows"] if r["seed"] == seed)
    assert set(fresh) == set(recorded) - {"seed"}
    for key, value in fresh.items():
        assert value == recorded[key], key
    table = {r["key"]: r for r in magnetic_table()}
    for s in SETTINGS:
        diffs = np.array([r[f"{s.key}/with"] - r[f"{s.key}/without"] for r in record["rows"]])
        d = table[s.key]["difference"]
        assert d["mean"] == pytest.approx(diffs.mean())
        from scipy import stats

        half = stats.t.ppf(0.975, 19) * diffs.std(ddof=1) / np.sqrt(20)
        assert d["ci_low"] == pytest.approx(diffs.mean() - half) and d["ci_high"] == pytest.approx(diffs.mean() + half)
        assert table[s.key]["better"] == int((diffs < 0).sum())


# -- the panel and its twin -----------------------------------------------------------
def test_twin_grid_and_frames_differ_per_control():
    from msslam_teach.viz.magnetic_panels import learned_map_twin

    twin = learned_map_twin(seed=0, sigmas=(0.5, 3.0), every=32)
    assert [c.name for c in twin.controls] == ["sigma", "magnetic", "step"]
    assert twin.controls[0].values == (0.5, 3.0) and twin.controls[1].values == (False, True)
    frames = twin.frames()
    assert len(frames) == 2 * 2 * 4
    png = {}
    for i, combo in enumerate(twin.combinations()):
        for k in range(4):
            png[(combo["sigma"], combo["magnetic"], k)] = frames[i * 4 + k]
    for k in range(4):
        assert png[(0.5, True, k)].png != png[(3.0, True, k)].png  # the noise changes the run
        assert png[(0.5, True, k)].png != png[(0.5, False, k)].png  # on / off
    assert png[(0.5, True, 0)].png != png[(0.5, True, 3)].png  # the player steps
    alts = [f.alt for f in frames]
    assert all(len(a) > 150 and "µT" in a for a in alts)
    assert len(set(alts)) == len(alts)
    assert "no learned map" in png[(0.5, False, 2)].alt and "cells read" in png[(0.5, True, 2)].alt
    # the book's twin is 3 noise levels x 2 x 16 steps; at this size it stays well within the page budget of 4 MB
    per_frame = np.mean([len(f.png) for f in frames])
    assert per_frame * 3 * 2 * 16 < 3.0e6, per_frame


def test_live_panel_redraws():
    from msslam_teach.viz.magnetic_panels import REDRAW_CASES, learned_map_panel

    box = learned_map_panel(seed=0)
    first = box.output.outputs[0]["data"]["image/png"]
    box.controls["step"].value = 40
    box.controls["magnetic"].value = False
    assert box.redraws == 3
    assert box.output.outputs[0]["data"]["image/png"] != first
    assert {name for name, _, _ in REDRAW_CASES} == {"magnetic step", "magnetic sigma"}
