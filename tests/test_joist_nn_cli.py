"""``msslam-teach joist-nn``: JSON output, sweeps over seeds, one-line errors."""

from __future__ import annotations

import json
import re

from msslam_teach.cli import main


def _run(capsys, *argv):
    rc = main(["joist-nn", *argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_json_reports_accuracies_epochs_and_time(capsys):
    rc, out, _ = _run(
        capsys,
        "--encoding",
        "bin",
        "--map",
        "default",
        "--data",
        "random",
        "--samples",
        "1000",
        "--max-epochs",
        "25",
        "--patience",
        "10",
        "--seed",
        "2",
        "--json",
    )
    assert rc == 0
    d = json.loads(out)
    assert d["config"]["encoding"] == "bin" and d["config"]["samples"] == 1000 and d["config"]["seed"] == 2
    assert set(d["accuracy"]) == {"grid", "balanced", "covered", "crossings"}
    assert d["accuracy"]["grid"] >= 0.95  # bins learn the default map within a few epochs
    assert d["accuracy"]["crossings"] is None  # random data has no path
    # the balanced accuracy decides; the constant no-joist map is reported beside it (11 of 100 rows are joist)
    assert d["decision_metric"] == "balanced"
    assert d["baseline"] == {"grid": 0.89, "balanced": 0.5}
    assert 1 <= d["epochs"] <= 25 and 0 <= d["best_epoch"] <= d["epochs"]
    assert d["train_seconds"] > 0


def test_figure_settings_and_the_1d_angle_estimate(capsys):
    rc, out, _ = _run(capsys, "--figure", "4.23", "--max-epochs", "15", "--json")
    assert rc == 0
    d = json.loads(out)
    c = d["config"]
    assert (c["encoding"], c["data"], c["pos_noise"], c["sensor_noise"], c["angle"]) == ("bin1d", "path", 0.5, 0.2, "estimate")
    assert d["angle_info"]["source"] == "line tracking" and d["angle_info"]["error_deg"] < 1.0
    assert d["accuracy"]["crossings"] is not None
    # path data train the whole budget: the reported patience is --max-epochs, and no early stop
    assert c["patience"] == 15 and d["epochs"] == 15 and d["stopped_early"] is False


def test_patience_defaults_by_data_and_an_explicit_one_wins(capsys):
    rc, out, _ = _run(capsys, "--figure", "4.7", "--max-epochs", "3", "--json")
    assert rc == 0 and json.loads(out)["config"]["patience"] == 200
    rc, out, _ = _run(capsys, "--figure", "4.23", "--samples", "400", "--max-epochs", "40", "--patience", "2", "--json")
    d = json.loads(out)
    assert rc == 0 and d["config"]["patience"] == 2
    assert d["stopped_early"] is True and d["epochs"] - d["best_epoch"] == 2 and d["epochs"] < 40


def test_seeds_sweep_reports_mean_and_range(capsys):
    rc, out, _ = _run(capsys, "--encoding", "binary", "--samples", "600", "--max-epochs", "3", "--seeds", "2", "--seed", "5", "--json")
    assert rc == 0
    d = json.loads(out)
    assert d["seeds"] == [5, 6] and len(d["rows"]) == 2
    g = d["stats"]["grid"]
    assert g["min"] <= g["mean"] <= g["max"]
    assert g["mean"] == sum(r["accuracy"]["grid"] for r in d["rows"]) / 2
    b = d["stats"]["balanced"]
    assert b["mean"] == sum(r["accuracy"]["balanced"] for r in d["rows"]) / 2
    assert d["decision_metric"] == "balanced" and d["baseline"]["grid"] == 0.89


def test_table_names_the_decision_metric_and_the_constant_map(capsys):
    rc, out, _ = _run(capsys, "--figure", "4.5", "--samples", "300", "--max-epochs", "2")
    assert rc == 0
    assert "balanced (decision metric)" in out and "grid (plain agreement)" in out
    assert re.search(r"^constant no-joist map: grid +0\.8900$", out, re.M)


def test_bad_inputs_are_one_line_errors(capsys):
    for argv, text in (
        (["--samples", "0"], "--samples 0: expected a whole number >= 3"),
        (["--map", "nowhere.json"], "--map nowhere.json: no such file"),
        (["--pos-noise", "-1"], "--pos-noise -1: expected a finite number >= 0"),
        (["--learning-rate", "0"], "--learning-rate 0: expected a finite number > 0"),
        (["--seed", "-3"], "--seed -3"),
        (["--figure", "4.99"], "unknown joist experiment"),
        (
            ["--encoding", "bin1d", "--data", "random", "--angle", "estimate", "--max-epochs", "1"],
            "--angle estimate: estimating the joist angle by line tracking needs path data",
        ),
        # the rotated room's lawn-mower path never runs along a joist: no angle to estimate from it
        (["--figure", "4.23-rotated", "--encoding", "bin1d", "--max-epochs", "1"], "--angle estimate: the path never follows a joist for 10 in"),
    ):
        rc, out, err = _run(capsys, *argv)
        assert rc == 2, argv
        assert err.startswith("msslam-teach: error:") and text in err and err.count("\n") == 1, err
