"""Chapter 7's development table comes from recorded runs: the record is what the code gives."""

from __future__ import annotations

import json
import math

import pytest

from msslam_teach.slam.training import DEVELOPMENT_DESIGNS, DEVELOPMENT_RECORD, DEVELOPMENT_SEEDS, _comparison_tables, development_table, development_task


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
    from msslam_teach.slam.training import FIG613_RECORD

    return json.loads(FIG613_RECORD.read_text())


def test_fig613_record_covers_every_reported_seed_row_and_commit(fig613_record):
    from msslam_teach.slam.training import FIG613_SEEDS, fig613_task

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
    from msslam_teach.slam.training import TrainingTask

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

    from msslam_teach.slam.training import fig613_table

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
    from msslam_teach.slam.training import fig613_table

    path = tmp_path / "old.json"
    path.write_text(json.dumps(dict(fig613_record, drives=["new"])))
    with pytest.raises(ValueError, match="rerun record_fig613_runs"):
        fig613_table(path)
