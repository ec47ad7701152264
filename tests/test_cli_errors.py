"""Bugs keep their traceback and exit 1; user errors are one line and exit 2 (UserError, not any ValueError)."""

import subprocess
import sys

import pytest

import msslam_teach.commands.simulate as simulate_cmd
from msslam_teach.cli import CLIError, main
from msslam_teach.errors import UserError, user_input


def test_a_bug_shows_its_traceback_says_it_is_a_bug_and_exits_1(monkeypatch, capsys):
    def broken(args):
        import numpy as np

        return np.ones(3) @ np.ones(4)  # a NumPy shape error: a ValueError that is no user's fault

    monkeypatch.setattr(simulate_cmd, "run", broken)
    assert main(["simulate"]) == 1
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "ValueError: matmul" in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("msslam-teach: this is a bug in msslam-teach") and "report it" in last


def test_a_user_error_is_one_line_and_exits_2(monkeypatch, capsys):
    def refuses(args):
        raise UserError("expected a whole number", "--widgets", "x")

    monkeypatch.setattr(simulate_cmd, "run", refuses)
    assert main(["simulate"]) == 2
    assert capsys.readouterr().err == "msslam-teach: error: --widgets x: expected a whole number\n"


def test_user_error_is_a_value_error_and_the_old_name_still_works():
    assert issubclass(UserError, ValueError) and CLIError is UserError
    with pytest.raises(ValueError, match="--seeds 0: expected"):
        raise UserError("expected a count", "--seeds", 0)
    assert str(UserError("--seeds 3: too many", "--seeds", 3)) == "--seeds 3: too many"  # not named twice


def test_user_input_names_the_option_a_library_message_is_about():
    keys = {"particles": ("--particles", 0), "fusion": ("--fusion", "vote")}
    with pytest.raises(UserError) as exc:
        with user_input("--method pf", None, keys=keys):
            raise ValueError("fusion must be one of sum, product, got 'vote'")
    assert str(exc.value) == "--fusion vote: fusion must be one of sum, product, got 'vote'"
    with pytest.raises(UserError, match=r"^--method pf: something else$"):
        with user_input("--method pf", None, keys=keys):
            raise ValueError("something else")
    with pytest.raises(ZeroDivisionError):  # only ValueError is the user's
        with user_input("--method pf"):
            _ = 1 / 0


def test_installed_command_prints_a_bug_report_line(tmp_path):
    """A fresh process: the traceback of a real bug (here forced through the library) reaches the user with exit 1."""
    code = (
        "import sys\nfrom msslam_teach import cli\nimport msslam_teach.commands.simulate as s\n"
        "def bad(args):\n    raise KeyError('internal table')\n"
        "s.run = bad\nsys.exit(cli.main(['simulate']))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert proc.returncode == 1
    assert "Traceback" in proc.stderr and "KeyError: 'internal table'" in proc.stderr and "this is a bug" in proc.stderr
