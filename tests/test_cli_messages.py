"""Every message a newcomer met (issue: the command line as a newcomer meets it), checked as the user sees it.

Each bad input is one line naming the option, the value and what was
expected, with exit code 2, and the same input gets the same answer from
every command that takes it.
"""

import json

import pytest

from msslam_teach.cli import main


def _err(capsys, argv):
    code = main(argv)
    out = capsys.readouterr()
    assert code == 2, (argv, out.out, out.err)
    assert out.err.count("\n") == 1 and "Traceback" not in out.err, out.err
    assert out.err.startswith("msslam-teach: error: ")
    return out.err[len("msslam-teach: error: ") :].strip()


@pytest.mark.parametrize("command", [["simulate"], ["localize"], ["slam"], ["joist-nn"], ["virtual-robot"]])
def test_a_negative_seed_names_the_option_and_the_value(capsys, command):
    assert _err(capsys, command + ["--seed", "-1"]) == "--seed -1: expected a whole number from 0 to 2**63 - 1 (a random seed)"


@pytest.mark.parametrize("command", [["simulate"], ["slam"], ["localize", "--method", "pf"]])
def test_sensors_failures_and_kidnaps_are_checked_the_same_way_everywhere(capsys, command):
    from msslam_teach.commands._common import cli_sensors

    known = ", ".join(cli_sensors())  # the sensor registry's scan sensors: the built-in four first
    assert known.startswith("ir, joist, light, compass")
    assert _err(capsys, command + ["--sensors", ""]) == (f"--sensors '': expected a comma list of {known}, or none / all (write none for no sensors)")
    assert _err(capsys, command + ["--sensors", "ir,sonar"]) == (f"--sensors ir,sonar: unknown sensor 'sonar'; expected a comma list of {known}, or none / all")
    assert _err(capsys, command + ["--kidnap", "500"]) == "--kidnap 500: expected a step from 1 to 63 (the route of map default has 64 steps)"
    assert _err(capsys, command + ["--kidnap", "0"]) == "--kidnap 0: expected a step number >= 1"
    if command[0] == "localize":
        return  # localize takes no --fail
    assert _err(capsys, command + ["--sensors", "ir", "--fail", "light@10"]) == (
        "--fail light@10: light is not among the sensors in use (ir); add it to --sensors or drop this --fail"
    )
    assert _err(capsys, command + ["--fail", "ir@40-20"]) == ("--fail ir@40-20: the window ends (step 20) before it starts (step 40); expected FIRST <= LAST")
    assert _err(capsys, command + ["--fail", "ir@70"]) == ("--fail ir@70: step 70 is past the end of the run (64 steps); expected a first step from 1 to 63")
    assert _err(capsys, command + ["--fail", "ir@10", "--fail", "ir@30"]) == ("--fail ir@30: ir already fails (--fail ir@10); give one window per sensor")
    assert _err(capsys, command + ["--fail", "sonar@3"]) == f"--fail sonar@3: unknown sensor 'sonar'; expected one of {known}"


@pytest.mark.parametrize("command", [["table", "6.1"], ["localize"], ["joist-nn"]])
def test_an_absurd_seed_count_is_refused_at_once(capsys, command):
    assert _err(capsys, command + ["--seeds", "1000000000"]) == (
        "--seeds 1000000000: expected a number of seeds from 1 to 10,000 (run more as several sweeps of at most 10,000 seeds)"
    )


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("logs")
    assert main(["simulate", "--sensors", "ir", "--log", str(d / "ir.jsonl"), "--json"]) == 0
    lines = (d / "ir.jsonl").read_text().splitlines()
    step = json.loads(lines[2])
    del step["control"]
    (d / "missing.jsonl").write_text("\n".join(lines[:2] + [json.dumps(step)]) + "\n")
    (d / "garbled.jsonl").write_bytes(b"\xff\xfe garbage \x80\n")
    header = json.loads(lines[0])
    (d / "map.json").write_text(json.dumps(header["map"]))  # a map file, no trailing newline
    cut = "\n".join(lines[:5]) + "\n" + lines[5][:100]
    (d / "cut.jsonl").write_text(cut)
    (d / "folder").mkdir()
    return d


def test_log_messages_name_the_file_the_line_and_the_problem(capsys, logs):
    d = logs
    assert _err(capsys, ["replay", str(d / "folder")]) == (
        f"log '{d / 'folder'}' is a directory; expected a JSON Lines log file (written by simulate --log or robot --log)"
    )
    assert _err(capsys, ["replay", str(d / "garbled.jsonl")]) == (
        f"log '{d / 'garbled.jsonl'}' line 1: is not a valid log line (not UTF-8 text (byte 0xff at column 1); is this a log file?)"
    )
    assert _err(capsys, ["replay", str(d / "map.json")]) == (
        f"log '{d / 'map.json'}' line 1: is not a valid log line (this is a map file, not a log (give a map to --map))"
    )
    assert _err(capsys, ["replay", str(d / "missing.jsonl")]) == (
        f"log '{d / 'missing.jsonl'}' line 3: is not a valid log line (the step has no control field; a step needs control and readings)"
    )
    assert _err(capsys, ["replay", str(d / "cut.jsonl")]) == (
        f"log '{d / 'cut.jsonl'}' line 6: is not a valid log line (the line is cut short (no end of line): the run stopped while writing it)"
    )
    assert _err(capsys, ["replay", str(d / "ir.jsonl"), "--sensors", "compass"]) == (
        "--sensors compass: the log has no compass readings; it has readings of ir"
    )


def test_a_map_and_an_output_path_are_checked_before_anything_runs(capsys, logs, tmp_path):
    assert _err(capsys, ["simulate", "--map", str(logs / "folder")]) == (
        f"--map {logs / 'folder'}: expected a built-in map (default, tight, rotated) or a .json map file"
    )
    assert _err(capsys, ["simulate", "--log", str(tmp_path / "no" / "run.jsonl")]) == (
        f"--log {tmp_path / 'no' / 'run.jsonl'}: the folder {tmp_path / 'no'} does not exist"
    )
    assert _err(capsys, ["demo", "--out", str(tmp_path)]) == f"--out {tmp_path}: is a directory; expected a file name to write"
    assert not (tmp_path / "no").exists()


def test_method_options_are_named_in_their_messages(capsys):
    assert _err(capsys, ["localize", "--fusion", "max"]) == "--fusion max: grid fusion 'max' is not known; expected one of sum, weighted, mean, median, product"
    assert _err(capsys, ["slam", "--fusion", "vote"]) == "--fusion vote: fusion must be one of sum, weighted, mean, median, product, got 'vote'"
    assert _err(capsys, ["slam", "--particles", "0"]) == "--particles 0: expected a number of particles >= 1"
    assert _err(capsys, ["simulate", "--method", "magic"]) == "--method magic: unknown method; expected one of deadreckoning, ekf_slam, grid, pf, slam"


def test_human_output_has_units_and_rounded_intervals(capsys):
    assert main(["localize", "--seeds", "3"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("mse "))
    # the interval carries the mean's three decimals, and the unit
    import re

    m = re.fullmatch(r"mse +(\d+\.\d{3}) in² \(95% CI (-?\d+\.\d{3}) to (-?\d+\.\d{3})\)", line)
    assert m, line
    assert float(m[2]) < float(m[1]) < float(m[3])
    assert re.search(r"^rmse +\d+\.\d+ in \(95% CI", out, re.M) and re.search(r"^max_error +\d+\.\d+ in \(95% CI", out, re.M)
    assert re.search(r"^converged within 20 steps +3 of 3 seeds \(position error under 5 in for 3 steps in a row\)$", out, re.M)
    assert main(["simulate"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^mse +\d+\.\d+ in²$", out, re.M) and re.search(r"^heading_error +0\.\d+ rad \(\d\.\d+°\)$", out, re.M)


def test_joist_nn_shows_the_learning_rate_in_use(capsys):
    assert main(["joist-nn", "--samples", "300", "--max-epochs", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["config"]["learning_rate"] == 0.1
    assert main(["joist-nn", "--samples", "300", "--max-epochs", "1", "--optimizer", "adam", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["config"]["learning_rate"] == 0.01


def test_replay_of_a_robot_log_summarises_the_path(capsys, tmp_path, logs):
    """A log with no truth (as the serial robot writes): the path's length, steps and final pose, and no error figures."""
    lines = (logs / "ir.jsonl").read_text().splitlines()
    header = json.loads(lines[0])
    header["source"] = "serial"
    steps = [json.loads(x) for x in lines[1:]]
    for s in steps:
        s["truth"] = None
    robot = tmp_path / "robot.jsonl"
    robot.write_text("\n".join(json.dumps(x) for x in [header] + steps) + "\n")
    assert main(["replay", str(robot), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    drives = sum(s["control"]["drive"] for s in steps)
    assert out["ground_truth"] is False and out["steps"] == 64 and "mse" not in out
    assert out["path_length"] == pytest.approx(drives, rel=1e-9)  # dead reckoning moves exactly the measured drives
    assert set(out["final_estimate"]) == {"x", "y", "t"}
    assert main(["replay", str(robot)]) == 0
    text = capsys.readouterr().out
    assert "no ground truth" in text and "no error to report" in text and "path_length" in text and " in" in text


@pytest.mark.parametrize("command", [["simulate"], ["localize"], ["slam"], ["table", "6.1"], ["joist-nn"], ["virtual-robot"]])
def test_a_broken_map_file_is_refused_by_every_command_before_it_runs(capsys, tmp_path, command):
    bad = tmp_path / "bad.json"
    bad.write_text('{"walls": 3\n')
    assert _err(capsys, command + ["--map", str(bad)]) == f"--map {bad}: map file '{bad}' is not valid JSON: Expecting ',' delimiter at line 2"
