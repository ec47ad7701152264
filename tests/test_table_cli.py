"""``msslam-teach table`` and ``msslam-teach slam``: output contract and bad input."""

import json

import numpy as np
import pytest

from msslam_teach.cli import main
from msslam_teach.experiments.slam_runs import table
from msslam_teach.slam.experiments import TABLES, THESIS
from msslam_teach.world import builtin_map, save_map_file


def run_json(capsys, argv):
    code = main(argv)
    out = capsys.readouterr()
    assert code == 0, out.err
    return json.loads(out.out)


def test_table_6_1_reports_every_row_beside_the_thesis(capsys):
    out = run_json(capsys, ["table", "6.1", "--seeds", "2", "--workers", "1", "--json"])
    assert out["config"]["seeds"] == [0, 1] and out["config"]["particles"] == 100
    assert list(out["rows"]) == [e.name for e in TABLES["6.1"]]
    for name, row in out["rows"].items():
        assert row["thesis"] == THESIS["6.1"][name]
        s = row["summary"]["mse"]
        assert s["n"] == 2 and s["ci_low"] <= s["mean"] <= s["ci_high"]
        assert s["mean"] == pytest.approx(np.mean(row["values"]["mse"]))
        assert row["summary"]["max_error"]["mean"] > 0
    # no sensors is the worst row even on two seeds
    means = {k: r["summary"]["mse"]["mean"] for k, r in out["rows"].items()}
    assert max(means, key=means.get) == "none"
    pairs = {(d["a"], d["b"]): d for d in out["comparisons"]}
    d = pairs[("all", "distance")]
    a, b = np.array(out["rows"]["all"]["values"]["mse"]), np.array(out["rows"]["distance"]["values"]["mse"])
    assert d["mean"] == pytest.approx(np.mean(a - b))


def test_table_c2_splits_before_and_after_the_failure():
    out = table("C.2", seeds=[0], executor="serial")
    for name in ("distance", "all"):
        s = out["rows"][name]["summary"]
        assert {"mse_before", "max_before", "mse_after", "max_after"} <= set(s)
    # after the distance sensor fails, joist and light keep the fused run far closer
    assert out["rows"]["all"]["summary"]["mse_after"]["mean"] < out["rows"]["distance"]["summary"]["mse_after"]["mean"]
    assert out["comparisons"][0]["metric"] == "mse_after"


def test_slam_command_with_failure_and_kidnap(capsys):
    out = run_json(capsys, ["slam", "--sensors", "ir", "--fail", "ir@30", "--seed", "2", "--json"])
    assert out["config"]["failures"] == {"ir": [30, None]}
    assert out["mse_after"] > out["mse_before"]
    out = run_json(capsys, ["slam", "--kidnap", "60", "--json"])
    assert out["config"]["kidnap"] == [60, 28] and "compass" in out["config"]["sensors"]
    assert out["config"]["added_sensors"] == ["compass"] and out["config"]["steps"] == out["steps"] == 96
    k = out["kidnap"]
    assert k["detected"] and k["detections"][0] >= 60 and k["recovered"] and k["steps_to_converge"] is not None


@pytest.mark.parametrize(
    "argv, message",
    [
        (["table", "9.9"], "invalid choice: '9.9'"),
        (["table", "6.1", "--seeds", "1000000000"], "--seeds 1000000000: expected a number of seeds from 1 to 10,000"),
        (["table", "6.1", "--seeds", "0"], "--seeds"),
        (["slam", "--sensors", "ir,sonar"], "unknown sensor"),
        (["slam", "--particles", "0"], "particles"),
        (["slam", "--fusion", "vote"], "fusion"),
        (["slam", "--sensors", "joist", "--fail", "ir@20"], "not among the sensors"),
        (["slam", "--kidnap", "500"], "--kidnap"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_light_on_a_map_without_beacon_is_a_clear_error(tmp_path, capsys):
    world = builtin_map("default")
    data = world.to_dict()
    data["beacon"] = None
    from msslam_teach.world import map_from_dict

    path = tmp_path / "dark.json"
    save_map_file(map_from_dict(data), path)
    assert main(["slam", "--map", str(path), "--sensors", "ir,light"]) == 2
    assert "beacon" in capsys.readouterr().err


def test_resampling_specs_parse_and_bad_ones_are_named():
    from msslam_teach.slam.experiments import parse_resampling

    p = parse_resampling("interval:3:0.5")
    assert (p.mode, p.interval, p.memory) == ("interval", 3, 0.5)
    assert parse_resampling("ess:0.3").ess_fraction == 0.3
    assert parse_resampling("every").mode == "every" and parse_resampling(None) is None
    for bad in ("interval:0", "sometimes", "ess:2"):
        with pytest.raises(ValueError, match="resampling"):
            parse_resampling(bad)
