import json
import subprocess
import sys

import pytest

from msslam_teach.cli import main


def _json(capsys):
    out = capsys.readouterr().out.strip().splitlines()
    return json.loads(out[-1])


def test_simulate_then_replay_prints_the_same_metrics(tmp_path, capsys):
    log = tmp_path / "run.jsonl"
    assert main(["simulate", "--map", "default", "--sensors", "ir,joist,light", "--seed", "0", "--log", str(log), "--json"]) == 0
    live = _json(capsys)
    assert main(["replay", str(log), "--method", "deadreckoning", "--json"]) == 0
    again = _json(capsys)
    for key in ("mse", "rmse", "max_error", "steps", "heading_error"):
        assert again[key] == live[key]
    assert live["steps"] == 64 and live["mse"] > 0
    first = log.read_bytes()
    assert main(["simulate", "--seed", "0", "--log", str(log), "--json"]) == 0
    capsys.readouterr()
    assert log.read_bytes() == first


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["simulate", "--map", "nope.json"], "nope.json"),
        (["simulate", "--map", "nope"], "nope"),
        (["simulate", "--sensors", "ir,sonar"], "sonar"),
        (["simulate", "--seed", "x"], "--seed"),
        (["simulate", "--fail", "ir"], "--fail"),
        (["simulate", "--fail", "ir@x"], "--fail"),
        (["simulate", "--kidnap", "500"], "--kidnap"),
        (["simulate", "--method", "magic"], "magic"),
        (["replay", "missing.jsonl"], "missing.jsonl"),
        (["bench", "--only", "nothing"], "nothing"),
        (["frobnicate"], "frobnicate"),
        ([], "COMMAND"),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("msslam-teach: error:") and needle in err
    assert "Traceback" not in err


def test_corrupted_log_replay_names_the_line(tmp_path, capsys):
    log = tmp_path / "run.jsonl"
    assert main(["simulate", "--log", str(log), "--json"]) == 0
    lines = log.read_text().splitlines(keepends=True)
    log.write_text("".join(lines[:4]) + "{broken\n")
    capsys.readouterr()
    assert main(["replay", str(log)]) == 2
    assert "line 5" in capsys.readouterr().err


def test_installed_command_exits_2_without_traceback(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "msslam_teach", "simulate", "--map", "nope.json"], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr


def test_demo_writes_a_figure_and_prints_a_table(tmp_path, capsys):
    out = tmp_path / "demo.png"
    assert main(["demo", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert out.stat().st_size > 10_000 and out.read_bytes()[:4] == b"\x89PNG"
    assert "mse" in text and "deadreckoning" in text


def test_bench_reports_ray_casts(capsys):
    assert main(["bench", "--only", "world", "--quick", "--json"]) == 0
    data = _json(capsys)
    w = data["world"]
    assert w["beams_per_scan"] == 180
    assert w["ray_casts_per_second"] == pytest.approx(180 * w["scans_per_second"])
    assert w["route_simulation_seconds"] > 0 and w["route_steps"] == 64


def test_simulate_with_failure_and_kidnap(capsys):
    assert main(["simulate", "--fail", "ir@10-20", "--kidnap", "30", "--json"]) == 0
    data = _json(capsys)
    # kidnapped at 30 to the far side of the 64-step route: 30 + (64 - 62) steps
    assert data["steps"] == 32
    # dead reckoning cannot know about the kidnap: a large error
    assert data["max_error"] > 20
