import json

import numpy as np
import pytest

from msslam_teach.world import BUILTIN_MAPS, JoistLayout, builtin_map, load_map, load_map_file, map_from_dict, save_map_file
from msslam_teach.world.geometry import point_segment_distance
from msslam_teach.world.route import plan_route


def test_is_joist_follows_alg3_by_hand():
    j = JoistLayout(spacing=16, width=2, offset=0, angle=0)
    # angle 0: the test coordinate is y; period 18, first 2 inches are joist
    assert j.is_joist(50, 0.5) and j.is_joist(50, 1.99) and not j.is_joist(50, 2.0)
    assert j.is_joist(3, 18.5) and not j.is_joist(3, 17.9)
    # rotated by 90 degrees: the test coordinate is x
    r = JoistLayout(spacing=16, width=2, offset=0, angle=np.pi / 2)
    assert r.is_joist(19.0, 7.0) and not r.is_joist(7.0, 19.0)


def test_is_joist_vectorized_matches_scalar():
    j = JoistLayout(spacing=12, width=2, offset=3, angle=np.pi / 4)
    xs, ys = np.meshgrid(np.linspace(0, 100, 31), np.linspace(0, 100, 29))
    grid = j.is_joist(xs, ys)
    assert grid.shape == xs.shape and grid.dtype == bool
    scalar = np.array([[bool(j.is_joist(float(x), float(y))) for x, y in zip(rx, ry)] for rx, ry in zip(xs, ys)])
    np.testing.assert_array_equal(grid, scalar)
    # fraction of joist area is width / period
    x, y = np.random.default_rng(0).uniform(0, 1000, (2, 200_000))
    assert j.is_joist(x, y).mean() == pytest.approx(2 / 14, abs=0.005)


@pytest.mark.parametrize("field,value", [("spacing", 0), ("width", -1), ("angle", float("nan")), ("offset", "x")])
def test_joist_layout_rejects_bad_values(field, value):
    kwargs = dict(spacing=16, width=2, offset=0, angle=0)
    kwargs[field] = value
    with pytest.raises(ValueError, match=field):
        JoistLayout(**kwargs)


def test_builtin_maps_have_the_promised_properties():
    assert set(BUILTIN_MAPS) == {"default", "tight", "rotated"}
    d = builtin_map("default")
    assert d.size == (100.0, 100.0)
    assert (d.joists.spacing, d.joists.width) == (16, 2)
    assert builtin_map("tight").joists.spacing == 9 and builtin_map("tight").joists.width == 1
    r = builtin_map("rotated").joists
    assert (r.spacing, r.width, r.angle) == (12, 2, pytest.approx(np.pi / 4))
    np.testing.assert_array_equal(d.beacon, [80, 80])
    plan = plan_route(d.route, d.start)
    assert 60 <= plan.steps <= 150
    np.testing.assert_allclose(plan.poses[-1][:2], d.start[:2], atol=1e-9)  # closed route
    # every pose on the route keeps clear of the walls (the robot is 6 in square)
    assert point_segment_distance(plan.poses[:, :2], d.walls).min() >= 5.0
    # vertical legs cross the (horizontal) joists at right angles; one leg runs along a joist
    headings = plan.poses[1:, 2]
    assert np.any(np.isclose(np.abs(np.sin(headings)), 1.0))
    on_joist = d.joists.is_joist(plan.poses[:, 0], plan.poses[:, 1])
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, on_joist.astype(int), 0])))[::2]
    assert runs.max() >= 10  # at least ten consecutive steps over one joist


def test_corners_are_derived_from_walls():
    d = builtin_map("default")
    corners = {tuple(c) for c in d.corners.tolist()}
    # the room's four corners, the box's four, the L's joint and its junction, the V's apex
    for c in [(0, 0), (100, 0), (100, 100), (0, 100), (58, 28), (72, 42), (25, 72), (0, 72), (30, 30)]:
        assert c in corners
    # free ends of a wall are not corners
    assert (25, 82) not in corners and (20, 40) not in corners
    assert len(corners) == 11


def test_map_file_round_trip(tmp_path):
    for name in BUILTIN_MAPS:
        world = builtin_map(name)
        path = tmp_path / f"{name}.json"
        save_map_file(world, path)
        back = load_map(str(path))
        np.testing.assert_array_equal(back.walls, world.walls)
        np.testing.assert_array_equal(back.corners, world.corners)
        np.testing.assert_array_equal(back.route, world.route)
        np.testing.assert_array_equal(back.start, world.start)
        assert back.joists == world.joists
        assert back.to_dict() == world.to_dict()


def _good():
    return builtin_map("default").to_dict()


@pytest.mark.parametrize(
    "mutate,needle",
    [
        (lambda d: d.update(colour="red"), "'colour' is not known"),
        (lambda d: d.pop("walls"), "'walls' is missing"),
        (lambda d: d.update(size=[100]), "'size'"),
        (lambda d: d.update(size=[100, -5]), "'size'"),
        (lambda d: d.update(walls=[[0, 0, 0, 0]]), "walls[0]"),
        (lambda d: d.update(walls=[[0, 0, "a", 1]]), "walls[0]"),
        (lambda d: d.update(walls=[]), "'walls'"),
        (lambda d: d.update(joists={"spacing": 16, "width": 2, "offset": 0, "angle": 0, "depth": 3}), "joists.depth"),
        (lambda d: d["joists"].update(spacing=0), "joists.spacing"),
        (lambda d: d.update(joists=[16, 2]), "'joists'"),
        (lambda d: d.update(beacon=[150, 50]), "'beacon'"),
        (lambda d: d.update(beacon=[1, 2, 3]), "'beacon'"),
        (lambda d: d.update(start=[-5, 5, 0]), "'start'"),
        (lambda d: d.update(start=[5, 5]), "'start'"),
        (lambda d: d.update(route=[[10, 10]]), "'route'"),
        (lambda d: d.update(route=[[10, 10], [120, 10]]), "route[1]"),
        (lambda d: d.update(route=[[10, 35], [90, 35]]), "crosses a wall"),
        (lambda d: d.update(name=5), "'name'"),
        (lambda d: d.update(size=[float("inf"), 100]), "'size'"),
    ],
)
def test_map_validation_names_the_key(mutate, needle):
    data = _good()
    mutate(data)
    with pytest.raises(ValueError) as info:
        map_from_dict(data)
    assert needle in str(info.value)


def test_map_file_errors_name_the_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_map_file(tmp_path / "nope.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="bad.json.*not valid JSON"):
        load_map_file(bad)
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps({"size": [10, 10]}))
    with pytest.raises(ValueError, match="wrong.json.*'walls' is missing"):
        load_map_file(wrong)
    with pytest.raises(ValueError, match="neither a built-in map"):
        load_map("nope")
