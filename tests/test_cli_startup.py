"""Start-up of the command line: what building the parser and the light commands import.

Speed itself is measured by ``msslam-teach bench --only cli`` (never asserted
here); these tests check the cause of a slow start, a heavy import, in a
fresh process as the user's shell starts one.
"""

import json
import subprocess
import sys

import pytest

HEAVY = ("torch", "scipy.stats", "matplotlib", "sklearn", "tqdm", "ipywidgets", "pandas")


def _heavy_after(code: str) -> list:
    probe = f"import sys\n{code}\nprint('HEAVY=' + ','.join(m for m in {HEAVY!r} if m in sys.modules))"
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    line = [x for x in proc.stdout.splitlines() if x.startswith("HEAVY=")][-1]
    return [m for m in line[len("HEAVY=") :].split(",") if m]


def test_help_imports_nothing_heavy_and_not_numpy():
    code = "from msslam_teach import cli\nimport contextlib, io\nwith contextlib.redirect_stdout(io.StringIO()):\n    cli.main(['--help'])"
    assert _heavy_after(code) == []
    assert _heavy_after(code + "\nassert 'numpy' not in sys.modules, 'numpy imported for --help'") == []


def test_every_command_builds_its_options_without_heavy_imports():
    """The contract for command modules: light imports at the top and in add_arguments (heavy ones inside run)."""
    assert _heavy_after("from msslam_teach import cli\ncli.build_parser('*')") == []


_PARSE = (
    "from msslam_teach import cli\n"
    "p = cli.build_parser('{cmd}')\n"
    "p.format_help()\n"
    "a = p.parse_args({argv!r})\n"
    "print('SENSORS=' + ','.join(a.sensors))\n"
    "print('LOADED=' + ','.join(m for m in ('msslam_teach.sensing', 'msslam_teach.sim', 'importlib.metadata') if m in sys.modules))"
)


def _parse_in_fresh_process(cmd, argv, env=None):
    code = "import sys\n" + _PARSE.format(cmd=cmd, argv=argv)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    out = dict(line.split("=", 1) for line in proc.stdout.splitlines() if "=" in line)
    return out["SENSORS"], out["LOADED"]


@pytest.mark.parametrize(
    "cmd, argv",
    [
        ("simulate", ["simulate", "--sensors", "ir,joist,compass", "--fail", "joist@5-9", "--method", "pf"]),
        ("slam", ["slam", "--sensors", "light"]),
        ("localize", ["localize", "--method", "grid", "--sensors", "none"]),
        ("simulate", ["simulate"]),  # the default sensors
    ],
)
def test_parsing_built_in_sensors_imports_no_sensor_model_and_scans_no_entry_points(cmd, argv):
    """--help and parsing name the built-in sensors statically; the registry (and its plugin scan) waits for the run."""
    sensors, loaded = _parse_in_fresh_process(cmd, argv)
    assert loaded == ""
    given = argv[argv.index("--sensors") + 1] if "--sensors" in argv else "ir,joist,light"
    assert sensors == ("" if given == "none" else given)


def test_a_sensor_not_built_in_asks_the_registry_and_loads_the_plugins():
    import os
    from pathlib import Path

    plugin = Path(__file__).parent / "plugins" / "ext_sensor.py"
    env = {k: v for k, v in os.environ.items() if k != "MSSLAM_SENSOR_PLUGINS"} | {"MSSLAM_SENSOR_PLUGINS": str(plugin)}
    sensors, loaded = _parse_in_fresh_process("simulate", ["simulate", "--sensors", "ir,ext_fix"], env)
    assert sensors == "ir,ext_fix" and "msslam_teach.sensing" in loaded.split(",")
    sensors, loaded = _parse_in_fresh_process("simulate", ["simulate", "--sensors", "all"], env)
    assert sensors.split(",")[:4] == ["ir", "joist", "light", "compass"] and "ext_fix" in sensors.split(",")


def test_the_parser_s_static_sensor_names_are_the_registry_s():
    from msslam_teach.commands import _common
    from msslam_teach.sensing import registry
    from msslam_teach.sim.sensors import BUILTIN_SCAN

    assert _common.BUILTIN_SENSORS == BUILTIN_SCAN
    assert all(registry.is_builtin(name) for name in _common.BUILTIN_SENSORS)
    assert _common.cli_sensors()[: len(BUILTIN_SCAN)] == BUILTIN_SCAN
    assert (_common.PLUGIN_ENV, _common.ENTRY_POINT_GROUP) == (registry.PLUGIN_ENV, registry.ENTRY_POINT_GROUP)


def test_simulate_runs_without_torch_scipy_stats_or_matplotlib(tmp_path):
    code = (
        "from msslam_teach import cli\nimport contextlib, io\nbuf = io.StringIO()\n"
        "with contextlib.redirect_stdout(buf):\n    assert cli.main(['simulate', '--json']) == 0\n"
        "import json\nassert json.loads(buf.getvalue())['steps'] == 64"
    )
    assert _heavy_after(code) == []


def test_joist_nn_help_names_match_the_library():
    from msslam_teach.commands import joist_nn
    from msslam_teach.learning.encodings import ENCODINGS
    from msslam_teach.learning.experiments import EXPERIMENTS
    from msslam_teach.learning.network import OPTIMIZERS

    assert joist_nn.ENCODING_NAMES == tuple(ENCODINGS)
    assert joist_nn.OPTIMIZER_NAMES == tuple(OPTIMIZERS)
    assert joist_nn.FIGURE_NAMES == tuple(EXPERIMENTS)


@pytest.mark.parametrize("command", ["simulate", "localize", "slam", "replay", "table", "joist-nn", "bench", "demo", "robot"])
def test_every_command_documents_its_json_keys(command, capsys):
    from msslam_teach.cli import main

    assert main([command, "--help"]) == 0
    text = capsys.readouterr().out
    assert "--json" in text and "JSON output (--json), one object:" in text
    assert "config" in text or command in ("bench", "robot")


def test_bench_cli_figures_are_fresh_processes_beside_the_numpy_import(monkeypatch):
    """bench_cli times each command in a subprocess; with a fake clock the medians and ratios follow from it."""
    from msslam_teach.bench import bench_cli

    calls = []
    cost = {"import_numpy": 0.2, "help": 0.3, "simulate_help": 0.35, "simulate": 0.5}

    def fake_wall(cmd):
        name = next(k for k, v in bench_cli.COMMANDS.items() if v == cmd)
        calls.append(name)
        return cost[name] * (1 + 0.1 * (len(calls) % 3))

    monkeypatch.setattr(bench_cli, "_wall", fake_wall)
    out = bench_cli.run(quick=True)
    assert calls[:4] == ["import_numpy", "help", "simulate_help", "simulate"] and len(calls) == 4 * (1 + out["rounds"])
    assert out["help_over_numpy_import"] == pytest.approx(out["help_seconds"] / out["import_numpy_seconds"])
    assert out["help_within_goal"] is (out["help_seconds"] <= 0.5)
    assert out["simulate_within_goal"] is True
    assert out["heavy_modules_for_help_and_simulate_parser"] == "none"
    json.dumps(out)
