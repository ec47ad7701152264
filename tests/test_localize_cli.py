"""``msslam-teach localize``: the JSON contract, options, and one-line errors."""

import json

import pytest

from msslam_teach.cli import main


def _json(capsys):
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_localize_grid_json(capsys):
    assert main(["localize", "--method", "grid", "--sensors", "ir,joist,light", "--seed", "0", "--json"]) == 0
    out = _json(capsys)
    assert out["config"]["method"] == "grid" and out["config"]["sensors"] == ["ir", "joist", "light"]
    assert out["steps"] == 64 and out["rmse"] < 3.0 and out["mse"] == pytest.approx(out["rmse"] ** 2)
    assert out["max_error"] >= out["rmse"] and out["collapses"] == 0


def test_localize_unknown_start_and_options(capsys):
    assert main(["localize", "--sensors", "ir,joist,light", "--seed", "2", "--unknown-start", "--fusion", "product", "--estimate", "argmax", "--json"]) == 0
    out = _json(capsys)
    assert out["config"]["method_options"] == {"unknown_start": True, "fusion": "product", "estimate": "argmax"}
    assert out["converged_step"] is not None and out["converged_step"] <= 20
    assert out["rmse_after_20"] < 3.0


def test_localize_seeds_summary(capsys):
    assert main(["localize", "--sensors", "joist,light", "--seeds", "2", "--json"]) == 0
    out = _json(capsys)
    assert [r["seed"] for r in out["rows"]] == [0, 1]
    assert out["rmse"] == pytest.approx(sum(r["rmse"] for r in out["rows"]) / 2)
    assert out["rmse_ci"][0] <= out["rmse"] <= out["rmse_ci"][1]


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["localize", "--particles", "100"], "does not take option 'particles'"),
        (["localize", "--resample", "systematic"], "does not take option 'resample'"),
        (["localize", "--fusion", "max"], "grid fusion 'max'"),
        (["localize", "--method", "magic"], "magic"),
        (["localize", "--sensors", "ir,sonar"], "sonar"),
        (["localize", "--option", "weights"], "--option 'weights'"),
        (["localize", "--option", 'weights={"ir": -1}'], "weight of sensor 'ir' must be >= 0"),
        (["localize", "--kidnap", "999"], "--kidnap 999"),
        (["localize", "--heading-bins", "2"], "heading_bins"),
    ],
)
def test_localize_bad_input_is_one_line_exit_2(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1
