import json

import numpy as np
import pytest

from msslam_teach.experiments import DeadReckoning, run, simulate_run
from msslam_teach.io import LogError, LogReplay, LogWriter, read_log
from msslam_teach.io.types import Control, RangeScan, Reading, Scan


def test_record_then_replay_gives_the_same_result(tmp_path):
    path = tmp_path / "run.jsonl"
    live = simulate_run("default", ("ir", "joist", "light", "compass"), seed=7, log_path=path)
    replay = LogReplay(path)
    assert len(replay) == live.metrics["steps"]
    world = replay.world()
    again = run(DeadReckoning(world.start), replay)
    np.testing.assert_array_equal(again.estimates, live.estimates)
    np.testing.assert_array_equal(again.truth, live.truth)
    assert again.metrics == live.metrics


def test_replayed_scans_are_bit_identical(tmp_path):
    from msslam_teach.sim import Simulator
    from msslam_teach.simconfig import SimConfig
    from msslam_teach.world import builtin_map

    world = builtin_map("default")
    sim = Simulator(world, SimConfig(), seed=2)
    path = tmp_path / "a.jsonl"
    scans = []
    with LogWriter(path, header={"map": world.to_dict()}) as log:
        for turn, drive in sim.planned_controls()[:10]:
            c = Control(sim.turn(turn), sim.drive(drive), turn, drive)
            s = sim.scan()
            scans.append(s)
            log.write_step(c, s, sim.true_pose())
    _, steps, err = read_log(path)
    assert err is None and len(steps) == 10
    for original, (_, back, _) in zip(scans, steps):
        assert back == original  # RangeScan equality compares arrays exactly, inf included


def test_same_seed_writes_a_byte_identical_log(tmp_path):
    a, b, c = tmp_path / "a.jsonl", tmp_path / "b.jsonl", tmp_path / "c.jsonl"
    simulate_run(seed=11, log_path=a)
    simulate_run(seed=11, log_path=b)
    simulate_run(seed=12, log_path=c)
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()


def test_log_is_flushed_line_by_line(tmp_path):
    path = tmp_path / "live.jsonl"
    log = LogWriter(path, header={"seed": 0})
    log.write_step(Control(0.0, 5.0, 0.0, 5.0), Scan([Reading("joist", 0.0, 1.0)]))
    # readable before close: a crash now would lose nothing written
    lines = path.read_text().splitlines()
    assert len(lines) == 2 and json.loads(lines[1])["readings"][0]["data"] == 1.0
    log.close()


def _write_log(path, n=5):
    simulate_run(seed=1, log_path=path)
    lines = path.read_text().splitlines(keepends=True)
    return lines


def test_truncated_last_line_is_rejected_with_its_number_and_earlier_lines_survive(tmp_path):
    path = tmp_path / "t.jsonl"
    lines = _write_log(path)
    path.write_text("".join(lines[:6]) + lines[6][: len(lines[6]) // 2])
    with pytest.raises(LogError) as info:
        LogReplay(path)
    assert info.value.line == 7 and "line 7" in str(info.value)
    replay = LogReplay(path, strict=False)
    assert len(replay) == 5 and replay.error.line == 7
    res = run(DeadReckoning(replay.world().start), replay)
    assert res.metrics["steps"] == 5


@pytest.mark.parametrize(
    "corrupt,line",
    [
        (lambda ls: ls[:3] + ['{"step": 2, "control": 7}\n'] + ls[4:], 4),
        (lambda ls: ls[:3] + ["garbage\n"] + ls[4:], 4),
        (lambda ls: ls[:3] + ls[4:], 4),  # a missing step: step numbers jump
        (lambda ls: ['{"format": "other"}\n'] + ls[1:], 1),
        (lambda ls: [ls[0].replace('"version":1', '"version":9')] + ls[1:], 1),
    ],
)
def test_corrupted_lines_are_rejected_with_their_number(tmp_path, corrupt, line):
    path = tmp_path / "c.jsonl"
    lines = _write_log(path)
    path.write_text("".join(corrupt(lines)))
    with pytest.raises(LogError) as info:
        read_log(path)
    assert info.value.line == line


def test_missing_and_empty_logs(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        LogReplay(tmp_path / "none.jsonl")
    empty = tmp_path / "empty.jsonl"
    empty.write_text("")
    with pytest.raises(LogError, match="empty"):
        LogReplay(empty)


def test_infinite_ranges_survive_json():
    from msslam_teach.io.log import reading_from_json, reading_to_json

    r = Reading("ir", 1.0, RangeScan(np.array([0.0, 0.5]), np.array([3.25, np.inf]), 100.0))
    obj = json.loads(json.dumps(reading_to_json(r)))
    assert obj["data"]["ranges"] == [3.25, None]
    assert reading_from_json(obj) == r
