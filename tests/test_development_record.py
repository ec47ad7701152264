"""Chapter 7's development table comes from recorded runs: the record is what the code gives."""

from __future__ import annotations

import json
import math

import pytest

from msslam_teach.experiments.slam_training import (
    DEVELOPMENT_DESIGNS,
    DEVELOPMENT_RECORD,
    DEVELOPMENT_SEEDS,
    _comparison_tables,
    development_table,
    development_task,
)


@pytest.fixture(scope="module")
def record():
    return json.loads(DEVELOPMENT_RECORD.read_text())


def test_record_covers_every_development_seed_and_design(record):
    assert record["seeds"] == list(DEVELOPMENT_SEEDS)
    assert record["designs"] == [d.key for d in DEVELOPMENT_DESIGNS]
    assert [row["seed"] for row in record["rows"]] == list(DEVELOPMENT_SEEDS)
    for row in record["rows"]:
        for key in ["new/ir_only", "new/true_map"] + [f"new/{d.key}" for d in DEVELOPMENT_DESIGNS]:
            assert math.isfinite(row[key]) and row[key] > 0


def test_a_rerun_seed_gives_its_recorded_row_exactly(record):
    seed = DEVELOPMENT_SEEDS[3]
    fresh = development_task()(seed)
    recorded = next(r for r in record["rows"] if r["seed"] == seed)
    assert set(fresh) == set(recorded) - {"seed"}
    for key, value in fresh.items():
        assert value == recorded[key], key


def test_table_from_the_record(record):
    table = development_table()
    t = table["tables"]["new"]
    base = [r["new/ir_only"] for r in record["rows"]]
    assert t["ir_only"]["mean"] == pytest.approx(sum(base) / len(base))
    for row in t["rows"]:
        key = "new/" + row["key"]
        diffs = [r[key] - r["new/ir_only"] for r in record["rows"]]
        assert row["differences"] == pytest.approx(diffs)
        assert row["better"] == sum(d < 0 for d in diffs)
    # the default design is the row the chapter marks, and the best mean among the learned maps
    assert t["best"] == min((r for r in t["rows"] if r["design"] is not None), key=lambda r: r["difference"]["mean"])["key"]


def test_a_record_for_other_designs_is_refused(tmp_path, record):
    bad = dict(record, designs=record["designs"][:-1])
    path = tmp_path / "old.json"
    path.write_text(json.dumps(bad))
    with pytest.raises(ValueError, match="rerun record_development_runs"):
        development_table(path)
    assert _comparison_tables(development_task(), record["seeds"][:2], record["rows"][:2])["tables"]["new"]["rows"][0]["n"] == 2


# --- Fig. 6.13 on the reported seeds 0-9 (chapter 7's last table), recorded the same way ---------------


@pytest.fixture(scope="module")
def fig613_record():
    from msslam_teach.experiments.slam_training import FIG613_RECORD

    return json.loads(FIG613_RECORD.read_text())


def test_fig613_record_covers_every_reported_seed_row_and_commit(fig613_record):
    from msslam_teach.experiments.slam_training import FIG613_SEEDS, fig613_task

    task = fig613_task()
    assert fig613_record["seeds"] == list(FIG613_SEEDS) == list(range(10))
    assert fig613_record["designs"] == ["mixture:0.25", "gaussian:0.05:0.5"] == [d.key for d in task.designs]
    assert fig613_record["drives"] == ["new", "same"]
    assert len(fig613_record["commit"]) == 40 and int(fig613_record["commit"], 16) >= 0
    keys = {f"{drive}/{k}" for drive in ("new", "same") for k in ("ir_only", "true_map", "mixture:0.25", "gaussian:0.05:0.5")}
    for row in fig613_record["rows"]:
        assert keys <= set(row)
        for key in keys | {"sample_error_across", "map_balanced_accuracy"}:
            assert math.isfinite(row[key]) and row[key] > 0, key
        assert 0 < row["map_balanced_accuracy"] < 1


def test_fig613_seed_rerun_by_the_chapters_own_command_gives_its_recorded_row(fig613_record):
    # the chapter's rerun example, TrainingTask(drive="new"), is a different code path from the recorder's
    # RerunComparison: the same seed must give the recorded numbers exactly
    from msslam_teach.experiments.slam_training import TrainingTask

    seed = 2
    fresh = TrainingTask(drive="new")(seed)
    recorded = next(r for r in fig613_record["rows"] if r["seed"] == seed)
    assert fresh["mse_learned"] == recorded["new/mixture:0.25"]
    assert fresh["mse_ir_only"] == recorded["new/ir_only"]
    assert fresh["map_balanced_accuracy"] == recorded["map_balanced_accuracy"]
    assert fresh["sample_error_across"] == recorded["sample_error_across"]


def test_fig613_table_follows_from_the_record(fig613_record):
    import numpy as np
    from scipy import stats

    from msslam_teach.experiments.slam_training import fig613_table

    table = fig613_table()
    rows = fig613_record["rows"]
    assert table["commit"] == fig613_record["commit"] and table["seeds"] == list(range(10))
    new = table["tables"]["new"]
    base = np.array([r["new/ir_only"] for r in rows])
    assert new["ir_only"]["mean"] == pytest.approx(base.sum() / 10)
    learned = next(r for r in new["rows"] if r["key"] == "mixture:0.25")
    v = np.array([r["new/mixture:0.25"] for r in rows])
    d = v - base
    half = stats.t.ppf(0.975, 9) * d.std(ddof=1) / math.sqrt(10)
    assert learned["mse"]["mean"] == pytest.approx(v.mean())
    assert learned["difference"]["mean"] == pytest.approx(d.mean())
    assert (learned["difference"]["ci_low"], learned["difference"]["ci_high"]) == pytest.approx((d.mean() - half, d.mean() + half))
    assert learned["difference"]["p_value"] == pytest.approx(stats.ttest_rel(v, base).pvalue)
    assert learned["better"] == int((v < base).sum())
    assert learned["ratio"]["mean"] == pytest.approx(stats.gmean(v / base))
    lr = np.log(v / base)
    lhalf = stats.t.ppf(0.975, 9) * lr.std(ddof=1) / math.sqrt(10)
    assert (learned["ratio"]["ci_low"], learned["ratio"]["ci_high"]) == pytest.approx((math.exp(lr.mean() - lhalf), math.exp(lr.mean() + lhalf)))
    same = next(r for r in table["tables"]["same"]["rows"] if r["key"] == "gaussian:0.05:0.5")
    s = np.array([r["same/gaussian:0.05:0.5"] - r["same/ir_only"] for r in rows])
    assert same["differences"] == pytest.approx(s.tolist())
    assert table["map"]["map_balanced_accuracy"]["mean"] == pytest.approx(np.mean([r["map_balanced_accuracy"] for r in rows]))


def test_a_fig613_record_for_other_drives_is_refused(tmp_path, fig613_record):
    from msslam_teach.experiments.slam_training import fig613_table

    path = tmp_path / "old.json"
    path.write_text(json.dumps(dict(fig613_record, drives=["new"])))
    with pytest.raises(ValueError, match="rerun record_fig613_runs"):
        fig613_table(path)


# --- the box "what holds the learned map back": true training positions on seeds 100-109, recorded -------


@pytest.fixture(scope="module")
def map_limits_record():
    from msslam_teach.experiments.map_limits import MAP_LIMITS_RECORD

    return json.loads(MAP_LIMITS_RECORD.read_text())


def test_map_limits_record_covers_the_boxs_seeds_and_commit(map_limits_record):
    from msslam_teach.experiments.map_limits import MAP_LIMITS_SEEDS

    assert map_limits_record["seeds"] == list(MAP_LIMITS_SEEDS) == list(range(100, 110))
    assert [r["seed"] for r in map_limits_record["rows"]] == list(range(100, 110))
    assert map_limits_record["design"] == "mixture:0.05" and map_limits_record["positions"] == "true"
    assert len(map_limits_record["commit"]) == 40 and int(map_limits_record["commit"], 16) >= 0
    for row in map_limits_record["rows"]:
        assert row["sample_error_across"] == 0.0  # the true positions
        assert 0 < row["map_balanced_accuracy"] < 1 and row["ir_error_across"] > 0
        assert math.isfinite(row["new/mixture:0.05"]) and row["new/mixture:0.05"] > 0


def test_a_map_limits_seed_rerun_gives_its_recorded_row_exactly(map_limits_record):
    from msslam_teach.experiments.map_limits import MapLimitsTask

    seed = 104
    fresh = MapLimitsTask()(seed)
    recorded = next(r for r in map_limits_record["rows"] if r["seed"] == seed)
    assert set(fresh) == set(recorded) - {"seed"}
    for key, value in fresh.items():
        assert value == recorded[key], key


def test_map_limits_figures_follow_from_the_records(map_limits_record, record):
    import numpy as np
    from scipy import stats

    from msslam_teach.experiments.map_limits import map_limits_figures

    fig = map_limits_figures()
    rows = map_limits_record["rows"]
    drawn = [next(d for d in record["rows"] if d["seed"] == r["seed"]) for r in rows]
    assert fig["seeds"] == list(range(100, 110)) and fig["dev_seeds"] == list(range(100, 120))
    assert fig["accuracy_true"] == pytest.approx(np.mean([r["map_balanced_accuracy"] for r in rows]))
    assert fig["accuracy_drawn"] == pytest.approx(np.mean([d["map_balanced_accuracy"] for d in drawn]))
    gain_true = [r["new/ir_only"] - r["new/mixture:0.05"] for r in rows]
    gain_drawn = [d["new/ir_only"] - d["new/mixture:0.05"] for d in drawn]
    assert fig["gain_true"] == pytest.approx(sum(gain_true) / 10) and fig["gain_drawn"] == pytest.approx(sum(gain_drawn) / 10)
    assert fig["better_true"] == sum(g > 0 for g in gain_true) and fig["better_drawn"] == sum(g > 0 for g in gain_drawn)
    assert fig["ir_error_across"] == pytest.approx(np.mean([r["ir_error_across"] for r in rows]))
    assert fig["angle_error"] == pytest.approx(np.mean([d["angle_error"] for d in drawn]))
    assert fig["sample_error_across"] == pytest.approx(np.mean([d["sample_error_across"] for d in drawn]))
    diff = np.array(gain_true) - np.array(gain_drawn)
    half = stats.t.ppf(0.975, 9) * diff.std(ddof=1) / math.sqrt(10)
    assert fig["true_minus_drawn"]["mean"] == pytest.approx(diff.mean())
    assert (fig["true_minus_drawn"]["ci_low"], fig["true_minus_drawn"]["ci_high"]) == pytest.approx((diff.mean() - half, diff.mean() + half))


def test_map_limits_records_that_disagree_are_refused(tmp_path, map_limits_record):
    from msslam_teach.experiments.map_limits import map_limits_figures

    rows = [dict(r) for r in map_limits_record["rows"]]
    rows[0]["new/ir_only"] += 1.0  # not the IR-only drive the development record holds
    path = tmp_path / "limits.json"
    path.write_text(json.dumps(dict(map_limits_record, rows=rows)))
    with pytest.raises(ValueError, match="new/ir_only"):
        map_limits_figures(path)
    path.write_text(json.dumps(dict(map_limits_record, design="mixture:0.25")))
    with pytest.raises(ValueError, match="rerun record_map_limits_runs"):
        map_limits_figures(path)


def test_the_drawn_half_of_the_box_is_what_the_task_gives_with_drawn_positions(record):
    # map_limits_figures takes the drawn-position figures from the development record: the box's own task with
    # positions="drawn" must give that record's numbers exactly, so the two halves differ only in the positions
    from msslam_teach.experiments.map_limits import MapLimitsTask

    seed = 106
    fresh = MapLimitsTask(positions="drawn")(seed)
    recorded = next(r for r in record["rows"] if r["seed"] == seed)
    shared = set(fresh) - {"ir_error_across"}
    assert shared == {"map_balanced_accuracy", "sample_error_across", "angle_error", "mse_training_drive", "new/ir_only", "new/mixture:0.05"}
    for key in shared:
        assert fresh[key] == recorded[key], key
