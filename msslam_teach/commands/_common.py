"""Options, checks and output shared by the subcommands.

Every command takes its sensors, seeds, failures and kidnappings through
the helpers here, so they are checked one way everywhere:

* on parsing, each value on its own (``seed_value``, ``seeds_value``,
  ``sensors_value``, ``fail_value``, ``step_value``): a bad one is a
  one-line error naming the option, the value and what was expected;
* then :func:`setup_run` checks them against each other and the map (a
  failing sensor must be in use, a step must fall inside the route) and
  says on standard error what it adds for a kidnapping.

This module imports only light modules (NumPy, the standard library), so
building the parser stays fast. Parsing names the built-in sensors from
:data:`BUILTIN_SENSORS` without importing the sensor models or scanning the
plugin entry points; the registry is asked (and the plugins loaded) only
for a name that is not built in, for ``all``, and when a command runs
(:func:`setup_run`).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import dataclass, field

from msslam_teach.errors import UserError, user_input

SEED_MAX = 2**63 - 1
"""The largest seed (NumPy's seeds are non-negative integers)."""


BUILTIN_SENSORS = ("ir", "joist", "light", "compass")
"""The simulator's own scan sensors, in the registry's order (``tests/test_cli_startup.py`` checks
that they are :data:`msslam_teach.sim.sensors.BUILTIN_SCAN`): what ``--sensors`` accepts without
asking the registry."""

PLUGIN_ENV = "MSSLAM_SENSOR_PLUGINS"
ENTRY_POINT_GROUP = "msslam_teach.sensors"
"""The registry's names for where plugins come from (:mod:`msslam_teach.sensing.registry`), repeated
here so that a ``--help`` text does not import the sensor package."""


def cli_sensors() -> tuple:
    """What ``--sensors`` may list: every scan sensor the simulator can produce, from the sensor
    registry (:mod:`msslam_teach.sensing.registry`): the built-in ``ir, joist, light, compass``
    and any sensor a plugin registers (entry points ``msslam_teach.sensors``, or the modules
    named in ``$MSSLAM_SENSOR_PLUGINS``). Gyro and encoder are not listed: they feed the
    prediction on every run. A plugin that cannot be loaded is a :class:`UserError`."""
    import msslam_teach.sim.sensors  # noqa: F401 - registers the built-in sensors' simulators
    from msslam_teach.sensing.registry import sensor_names

    return sensor_names("scan", "simulate")


def _listed_sensors() -> str:
    """The sensors for a ``--help`` text: the built-in ones, and a pointer to the plugins' (not loaded for help)."""
    return ", ".join(BUILTIN_SENSORS) + ", or a sensor a plugin registers"


DEFAULT_SENSORS = "ir,joist,light"


# -- values, each checked on its own (argparse ``type=`` functions) --------------------
def _as_type(check, option):
    """An argparse ``type=`` from ``check(text, option)``; its UserError becomes the parser's one-line error."""

    def convert(text):
        try:
            return check(text, option)
        except UserError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    convert.__name__ = check.__name__
    return convert


def _whole(text, option, what):
    try:
        return int(str(text).strip())
    except ValueError:
        raise UserError(f"expected {what}", option, repr(text)) from None


def seed_value(text, option="--seed") -> int:
    """A seed: a whole number from 0 to 2**63 - 1."""
    n = _whole(text, option, "a whole number >= 0 (a random seed)")
    if not 0 <= n <= SEED_MAX:
        raise UserError("expected a whole number from 0 to 2**63 - 1 (a random seed)", option, n)
    return n


def seeds_value(text, option="--seeds") -> int:
    """A number of seeds, 1 to :data:`~msslam_teach.experiments.sweep.MAX_SEEDS` (checked there)."""
    from msslam_teach.experiments.sweep import check_seed_count

    return check_seed_count(_whole(text, option, "a whole number of seeds"), option)


def count_value(text, option, low=1, what="a whole number") -> int:
    n = _whole(text, option, f"{what} >= {low}")
    if n < low:
        raise UserError(f"expected {what} >= {low}", option, n)
    return n


def step_value(text, option) -> int:
    """A step of the route, >= 1 (checked against the route by :func:`setup_run`)."""
    return count_value(text, option, 1, "a step number")


def sensors_value(text, option="--sensors") -> tuple:
    """``ir,joist,light`` → ``("ir", "joist", "light")``; ``none`` → ``()``; ``all`` → every sensor of :func:`cli_sensors`."""
    spec = str(text).strip()
    if spec == "none":
        return ()
    names = [s.strip() for s in spec.split(",")]
    if spec != "all" and len(set(names)) == len(names) and all(s in BUILTIN_SENSORS for s in names):
        return tuple(names)  # built-in sensors only: no need to import the models or load plugins
    known = cli_sensors()  # loads the sensor plugins (a UserError naming one that fails)
    expected = f"expected a comma list of {', '.join(known)}, or none / all"
    if spec == "none":
        return ()
    if spec == "all":
        return tuple(known)
    if not spec:
        raise UserError(f"{expected} (write none for no sensors)", option, "''")
    names = [s.strip() for s in spec.split(",")]
    for s in names:
        if s in ("gyro", "encoder"):
            raise UserError(f"{s} feeds the prediction on every run and is not listed; {expected}", option, spec)
        if s not in known:
            raise UserError(f"unknown sensor {s!r}; {expected}", option, spec)
    if len(set(names)) != len(names):
        raise UserError(f"a sensor is listed twice; {expected}", option, spec)
    return tuple(names)


@dataclass(frozen=True)
class Failure:
    """One ``--fail SENSOR@FIRST[-LAST]``: the sensor gives no reading from step ``first`` (to ``last``)."""

    sensor: str
    first: int
    last: int | None
    spec: str

    def window(self) -> tuple:
        return (self.first, self.last)


def fail_value(text, option="--fail") -> Failure:
    spec = str(text).strip()
    form = "expected SENSOR@STEP or SENSOR@FIRST-LAST, e.g. ir@40 or ir@40-60"
    name, sep, when = spec.partition("@")
    if not sep or not when or not name:
        raise UserError(form, option, spec)
    if name not in BUILTIN_SENSORS and name not in cli_sensors():
        raise UserError(f"unknown sensor {name!r}; expected one of {', '.join(cli_sensors())}", option, spec)
    first, dash, last = when.partition("-")
    try:
        a, b = int(first), (int(last) if dash else None)
    except ValueError:
        raise UserError(f"steps must be whole numbers; {form}", option, spec) from None
    if a < 1:
        raise UserError(f"the first step must be >= 1; {form}", option, spec)
    if b is not None and b < a:
        raise UserError(f"the window ends (step {b}) before it starts (step {a}); expected FIRST <= LAST", option, spec)
    return Failure(name, a, b, spec)


def map_value(text, option="--map") -> str:
    """A built-in map name or a ``.json`` file that exists (read by :func:`setup_run`)."""
    from msslam_teach.world.builtin import BUILTIN_MAPS

    spec = str(text)
    if spec in BUILTIN_MAPS:
        return spec
    if not spec.endswith(".json"):
        raise UserError(f"expected a built-in map ({', '.join(BUILTIN_MAPS)}) or a .json map file", option, spec)
    if os.path.isdir(spec):
        raise UserError("is a directory; expected a .json map file", option, spec)
    if not os.path.isfile(spec):
        raise UserError(f"no such file; expected a built-in map ({', '.join(BUILTIN_MAPS)}) or a .json map file", option, spec)
    return spec


def file_to_write(option):
    """An argparse ``type=`` for a file the command writes (:func:`output_file`)."""
    return _as_type(output_file, option)


def output_file(text, option) -> str:
    """A file to write: its folder must exist and it must not be a folder."""
    path = str(text)
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise UserError("is a directory; expected a file name to write", option, path)
    if not os.path.isdir(folder):
        raise UserError(f"the folder {folder} does not exist", option, path)
    return path


# -- the options ------------------------------------------------------------------------
def add_map(parser):
    parser.add_argument("--map", default="default", type=_as_type(map_value, "--map"), help="default, tight, rotated, or a JSON map file (default default)")


def add_sensors(parser, default: str | None = DEFAULT_SENSORS, note: str = ""):
    shown = default if default is not None else DEFAULT_SENSORS
    parser.add_argument(
        "--sensors",
        default=default,
        type=_as_type(sensors_value, "--sensors"),
        help=f"comma list of {_listed_sensors()}; or none / all (default {shown}){note}; gyro and encoder always feed the prediction; "
        f"sensors from outside come from the modules in ${PLUGIN_ENV} or the entry points {ENTRY_POINT_GROUP}",
    )


def add_seed(parser, default: int | None = 0, help="random seed (same seed, same run; default 0)"):
    parser.add_argument("--seed", type=_as_type(seed_value, "--seed"), default=default, help=help)


def add_seeds(parser, default=None, first: str = "--seed"):
    from_ = f"seeds {first}, {first}+1, ..." if first else "seeds 0 .. K-1"
    parser.add_argument(
        "--seeds",
        type=_as_type(seeds_value, "--seeds"),
        default=default,
        metavar="K",
        help=f"run K {from_} and report mean and 95%% interval (K from 1 to 10,000{'' if default is None else f'; default {default}'})",
    )


def add_fail(parser):
    parser.add_argument(
        "--fail",
        action="append",
        type=_as_type(fail_value, "--fail"),
        metavar="SENSOR@STEP",
        help="make a sensor (one in use) give no readings from a step (ir@40) or for a window (ir@40-60); repeat for several sensors",
    )


def add_kidnap(parser):
    parser.add_argument(
        "--kidnap",
        type=_as_type(step_value, "--kidnap"),
        metavar="STEP",
        help="before this step carry the robot half the route ahead; it drives on from there to the end of the route "
        "(--kidnap 60 on the default map's 64-step route: carried to route step 28, 96 steps in all; the length is said on stderr). "
        "pf and slam detect it and recover, adding the compass they need (said on stderr)",
    )


def add_json(parser):
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table (its keys are listed below)")


def add_progress(parser):
    parser.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="show progress bars on standard error (default: when standard error is a terminal)",
    )


def show_progress(args) -> bool:
    value = getattr(args, "progress", None)
    if value is None:
        return bool(getattr(sys.stderr, "isatty", lambda: False)())
    return bool(value)


def note(text: str) -> None:
    """Say something the user should know on standard error (never on stdout, which may be JSON)."""
    sys.stderr.write(f"msslam-teach: note: {text}\n")


# -- options checked against each other and the map -------------------------------------
KIDNAP_RECOVERY = {
    "slam": "the kidnap monitor (App. C.2) detects it and redraws the particles from the joist and light maps at the compass heading",
    "pf": "the particle filter's kidnap detector (App. C.2) detects it and redraws 90% of the particles from the fused map at the compass heading",
}
"""How each method copes with ``--kidnap``. The grid copes only when it tracks the heading
(``--heading-bins``), by mixing a little uniform belief into each prediction."""

FINDS_HEADING_BY_COMPASS = ("pf", "slam")
"""Methods that must find an unknown heading (after a kidnapping, or from an
unknown start) from the compass: without it the particle filter converges
within 20 steps on 8 of 20 seeds from an unknown start (18 of 20 with it),
and neither pf (--kidnap 40) nor slam (--kidnap 60) recovers from a
kidnapping on seeds 0-4. ``setup_run`` adds the compass for them and says
so, unless ``--exact-sensors`` is given."""


@dataclass
class RunSetup:
    """The sensors, failures and kidnapping of one run, checked against each other and the map."""

    world: object
    map: str
    sensors: tuple
    failures: dict
    kidnap: tuple | None
    route_steps: int
    steps: int
    method_options: dict = field(default_factory=dict)
    added: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    def config(self) -> dict:
        """What the JSON ``config`` records of these settings."""
        return {
            "sensors": list(self.sensors),
            "failures": {k: list(v) for k, v in self.failures.items()},
            "kidnap": None if self.kidnap is None else list(self.kidnap),
            "added_sensors": list(self.added),
            "steps": self.steps,
        }


def route_length(world) -> int:
    from msslam_teach.world.route import plan_route

    return int(plan_route(world.route, world.start).steps)


def kidnap_target(step: int, route_steps: int) -> tuple:
    """``(step, route step)``: before ``step`` the robot is carried half the route ahead."""
    return (int(step), (int(step) + route_steps // 2) % route_steps)


def setup_run(
    map_spec, sensors, failures=None, kidnap_step=None, method: str | None = None, method_options=None, unknown_start: bool = False, exact_sensors: bool = False
) -> RunSetup:
    """Check a run's sensors, failures and kidnapping the same way for every command.

    Parameters
    ----------
    map_spec : str
        What ``--map`` gave.
    sensors : tuple
        What ``--sensors`` gave (:func:`sensors_value`).
    failures : list of Failure
    kidnap_step : int or None
    method : str, optional
        The method that will run. For a kidnapping or an unknown start it
        decides what is added: the compass for :data:`FINDS_HEADING_BY_COMPASS`
        (unless ``exact_sensors``), a little uniform belief for a grid that
        tracks the heading. Every addition is said on standard error and
        recorded in ``config()``.
    method_options : dict, optional
        The method options the user gave (they win over additions).
    """
    from msslam_teach.world.builtin import load_map

    cli_sensors()  # the command runs: load the sensor plugins now (a UserError naming one that fails)
    with user_input("--map", map_spec):
        world = load_map(map_spec)
    name = map_spec if isinstance(map_spec, str) else getattr(map_spec, "name", "custom")
    n = route_length(world)
    given = dict(method_options or {})
    sensors = tuple(sensors)
    added, notes, options = [], [], {}
    kidnap = None
    steps = n
    if kidnap_step is not None:
        if not 1 <= kidnap_step < n:
            raise UserError(f"expected a step from 1 to {n - 1} (the route of map {name} has {n} steps)", "--kidnap", kidnap_step)
        kidnap = kidnap_target(kidnap_step, n)
        steps = kidnap[0] + (n - kidnap[1])
        notes.append(
            f"--kidnap {kidnap_step}: before step {kidnap[0]} the robot is carried to route step {kidnap[1]}, so the run has {steps} steps instead of {n}"
        )
        if steps - kidnap[0] < 10:
            notes.append(
                f"--kidnap {kidnap_step}: only {steps - kidnap[0]} steps follow the kidnapping, too few to see a recovery; "
                f"a step from {n // 2} to {n - 10} leaves more"
            )
    why = "--kidnap" if kidnap is not None else ("--unknown-start" if unknown_start else None)
    if why and method in FINDS_HEADING_BY_COMPASS and "compass" not in sensors:
        if exact_sensors:
            notes.append(
                f"{why} with {method} and no compass: the heading is unknown too, so the filter rarely finds the robot "
                "(pf from an unknown start: within 20 steps on 8 of seeds 0-19, 18 with the compass; add compass to --sensors)"
            )
        else:
            sensors = sensors + ("compass",)
            added.append("compass")
            notes.append(
                f"{why} with {method}: the compass is added to the sensors ({','.join(sensors)}) because the filter must find "
                "the heading as well as the position; JSON config.added_sensors records it (--exact-sensors to run without)"
            )
    if kidnap is not None and method is not None:
        if method in KIDNAP_RECOVERY:
            pass
        elif method == "grid":
            if int(given.get("heading_bins", 0) or 0) >= 3:
                if "uniform_mix" not in given:
                    options["uniform_mix"] = 1e-3
                    notes.append(
                        "--kidnap with grid: uniform_mix 0.001 is mixed into each prediction so the grid can find the robot again (JSON config.method_options)"
                    )
            else:
                notes.append(
                    "--kidnap with grid: a grid with the heading known (--heading-bins 0) follows the odometry's heading and cannot find "
                    "the robot again; use --heading-bins 36 with the compass, or --method pf"
                )
        else:
            notes.append(
                f"--kidnap with {method}: this method has no way to notice a kidnapping, so its error stays large after step {kidnap[0]}; "
                "pf and slam detect and recover"
            )
    if "light" in sensors and getattr(world, "beacon", None) is None:
        raise UserError(f"map {name} has no light beacon; drop light from the sensors", "--sensors", ",".join(sensors))
    fails = {}
    for f in failures or []:
        if f.sensor not in sensors:
            raise UserError(
                f"{f.sensor} is not among the sensors in use ({','.join(sensors) or 'none'}); add it to --sensors or drop this --fail", "--fail", f.spec
            )
        if f.sensor in fails:
            raise UserError(f"{f.sensor} already fails (--fail {fails[f.sensor][2]}); give one window per sensor", "--fail", f.spec)
        if f.first >= steps:
            raise UserError(f"step {f.first} is past the end of the run ({steps} steps); expected a first step from 1 to {steps - 1}", "--fail", f.spec)
        fails[f.sensor] = (f.first, f.last, f.spec)
    return RunSetup(world, name, sensors, {k: (a, b) for k, (a, b, _) in fails.items()}, kidnap, n, steps, options, added, notes)


def add_exact_sensors(parser):
    parser.add_argument(
        "--exact-sensors",
        action="store_true",
        help="use exactly --sensors: do not add the compass that pf and slam need to find the heading after --kidnap or from --unknown-start",
    )


KIDNAP_KEYS = ("detected", "false_alarms", "steps_to_detect", "steps_to_converge", "recovered")


def kidnap_report(result, kidnap, detections, has_detector: bool = True) -> dict:
    """How a kidnapped run went, the same for every command and method.

    With a detector this is :func:`msslam_teach.slam.robustness.kidnap_outcome`:
    recovered means detected and then back on the robot by the library's
    rule (:func:`~msslam_teach.metrics.converged_index`, searched
    from the first detection). A method with no detector is searched from
    the kidnapping itself and reports ``detected`` as null.
    """
    from msslam_teach.metrics import CONVERGENCE_HOLD, CONVERGENCE_TOLERANCE, converged_index, position_errors
    from msslam_teach.slam.robustness import kidnap_outcome

    step = int(kidnap[0])
    if has_detector:
        o = kidnap_outcome(result.estimates, result.truth, step, detections)
        out = {
            "detected": bool(o["detected"]),
            "false_alarms": int(o["false_alarms"]),
            "steps_to_detect": int(o["steps_to_detect"]) if math.isfinite(o["steps_to_detect"]) else None,
            "steps_to_converge": int(o["steps_to_converge"]) if math.isfinite(o["steps_to_converge"]) else None,
            "recovered": bool(o["recovered"]),
            "detections": [int(d) for d in detections],
        }
    else:
        back = converged_index(position_errors(result.estimates, result.truth), start=step)
        out = {
            "detected": None,
            "false_alarms": None,
            "steps_to_detect": None,
            "steps_to_converge": None if back is None else back - step,
            "recovered": back is not None,
            "detections": [],
        }
    out["recovered_means"] = (
        f"{'detected, then ' if has_detector else ''}position error under {CONVERGENCE_TOLERANCE:g} in for {CONVERGENCE_HOLD} steps in a row"
    )
    return out


def detections_of(algorithm, hooks=()):
    """``(has_detector, steps)``: whether the method watches for a kidnapping, and the steps at which it raised the alarm."""
    for h in hooks:
        if hasattr(h, "detections"):
            return True, list(h.detections)
    if getattr(algorithm, "detector", None) is not None and hasattr(algorithm, "kidnap_alarms"):
        return True, list(algorithm.kidnap_alarms)
    return False, []


# -- output -------------------------------------------------------------------------------
UNITS = {
    "mse": "in²",
    "mse_before": "in²",
    "mse_after": "in²",
    "rmse": "in",
    "rmse_after_20": "in",
    "max_error": "in",
    "max_before": "in",
    "max_after": "in",
    "final_error": "in",
    "length": "in",
    "path_length": "in",
    "heading_error": "rad",
    "final_heading_error": "rad",
    "steps": "steps",
    "steps_to_detect": "steps",
    "steps_to_converge": "steps",
    "x": "in",
    "y": "in",
    "t": "rad",
    "theta": "rad",
    "pos_noise": "in",
    "cover_radius": "in",
    "crossing_radius": "in",
    "train_seconds": "s",
    "angle": "rad",
}
"""Units of the figures the commands print (the JSON holds the bare numbers)."""


def unit_of(key: str) -> str:
    key = str(key)
    if key in UNITS:
        return UNITS[key]
    for suffix, unit in (("_seconds", "s"), ("_ms", "ms"), ("_deg", "°"), ("_in", "in"), ("_per_second", "/s")):
        if key.endswith(suffix):
            return unit
    return ""


def _clean(obj):
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def decimals(value: float, digits: int = 4) -> int:
    """Decimals that show ``value`` to ``digits`` significant digits (0 for large values)."""
    v = abs(float(value))
    if v == 0 or not math.isfinite(v):
        return 2
    return max(0, digits - 1 - int(math.floor(math.log10(v))))


def fmt_value(v, unit: str = "") -> str:
    """One figure for people: 4 significant digits, its unit, radians also in degrees."""
    import numpy as np

    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, dict):
        return ", ".join(f"{k} {fmt_value(x)}" for k, x in v.items()) if v else "none"
    if v is None:
        return "none"
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(float(v)):
            return "none"
        if v == 0:
            text = "0"
        elif abs(float(v)) >= 1e-3:
            text = f"{float(v):.{decimals(v)}f}"
            if "." in text:  # four significant digits, as %g would give them, without an exponent
                text = text.rstrip("0").rstrip(".")
        else:
            text = f"{float(v):.3g}"
    elif isinstance(v, (int, np.integer)):
        text = f"{int(v):,}" if abs(int(v)) >= 10_000 else str(int(v))
    elif isinstance(v, (list, tuple)):
        return ", ".join(fmt_value(x) for x in v) if v else "none"
    else:
        return str(v)
    if unit == "steps" and isinstance(v, (int, np.integer)) and int(v) == 1:
        unit = "step"
    if unit == "rad":
        return f"{text} rad ({math.degrees(float(v)):.{max(0, decimals(math.degrees(float(v)), 3))}f}°)"
    if unit == "°":
        return f"{text}°"
    return f"{text} {unit}" if unit else text


def fmt_interval(mean, low, high, unit: str = "") -> str:
    """``1.273 in² (95% CI 0.275 to 2.271)``: the bounds rounded to the mean's decimals."""
    d = decimals(mean)
    return f"{float(mean):.{d}f}{' ' + unit if unit else ''} (95% CI {float(low):.{d}f} to {float(high):.{d}f})"


def _human(key, value, parent: str = ""):
    """Config entries that read better in words than as raw lists; a figure inside ``round_trip_ms`` takes its unit."""
    if key == "failures" and isinstance(value, dict):
        return "; ".join(f"{s} from step {w[0]}" + (f" to {w[1]}" if w[1] is not None else " on") for s, w in value.items()) or "none"
    if key == "kidnap" and isinstance(value, (list, tuple)) and len(value) == 2:
        return f"before step {value[0]} carried to route step {value[1]}"
    return fmt_value(value, unit_of(key) or (unit_of(parent) if parent else ""))


def emit(result: dict, as_json: bool, title: str = "") -> None:
    """Print ``result`` as one JSON object, or for people as an aligned table with units."""
    if as_json:
        sys.stdout.write(json.dumps(_clean(result), sort_keys=False) + "\n")
        return
    if title:
        print(title)
    width = max([20] + [len(str(k)) + 1 for k, v in result.items() if not isinstance(v, dict)])
    for key, value in result.items():
        if isinstance(value, dict):
            print(f"{key}:")
            inner = max([18] + [len(str(k)) + 1 for k in value])
            for k, v in value.items():
                print(f"  {k:<{inner}} {_human(k, v, key)}")
        else:
            print(f"{key:<{width}} {_human(key, value)}")


def json_keys(*lines: str) -> str:
    """The ``--help`` epilog that documents a command's JSON keys, one per line."""
    return "JSON output (--json), one object:\n" + "\n".join(f"  {line}" for line in lines)


__all__ = [
    "BUILTIN_SENSORS",
    "cli_sensors",
    "DEFAULT_SENSORS",
    "FINDS_HEADING_BY_COMPASS",
    "add_exact_sensors",
    "Failure",
    "KIDNAP_RECOVERY",
    "RunSetup",
    "SEED_MAX",
    "UNITS",
    "add_fail",
    "add_json",
    "add_kidnap",
    "add_map",
    "add_progress",
    "add_seed",
    "add_seeds",
    "add_sensors",
    "count_value",
    "detections_of",
    "emit",
    "fail_value",
    "file_to_write",
    "fmt_interval",
    "fmt_value",
    "json_keys",
    "kidnap_report",
    "kidnap_target",
    "map_value",
    "note",
    "output_file",
    "seed_value",
    "seeds_value",
    "sensors_value",
    "setup_run",
    "show_progress",
    "step_value",
    "unit_of",
]


def method_value(text, option="--method") -> str:
    from msslam_teach.experiments.methods import method_names

    if text not in method_names():
        raise UserError(f"unknown method; expected one of {', '.join(method_names())}", option, text)
    return str(text)


def add_method(parser, default: str, help: str):
    from msslam_teach.experiments.methods import method_names

    parser.add_argument("--method", default=default, type=_as_type(method_value, "--method"), help=f"{help} ({', '.join(method_names())}; default {default})")


def prepare_checked(setup: RunSetup, seed: int, method: str, method_options: dict, option_names: dict | None = None):
    """:func:`~msslam_teach.experiments.simulate.prepare_run` for a checked setup; a setting the method refuses is the user's error.

    ``option_names`` maps method keywords to ``(option, value)`` so the message names the option.
    """
    from msslam_teach.experiments.simulate import prepare_run

    opts = dict(method_options)
    given = ", ".join(f"{k}={v!r}" for k, v in opts.items() if k != "hooks") or "no options"
    with user_input("--method", f"{method} ({given})", keys=option_names):
        try:
            return prepare_run(setup.world, setup.sensors, seed, method, failures=setup.failures, kidnap=setup.kidnap, method_options=opts)
        except TypeError as exc:  # a factory with explicit keywords
            if "unexpected keyword" in str(exc):
                bad = str(exc).split("'")[1] if "'" in str(exc) else str(exc)
                raise UserError(f"method {method} does not take option '{bad}'", *((option_names or {}).get(bad, ("--method", method)))) from None
            raise


def kidnap_hooks(setup: RunSetup, method: str, options: dict) -> list:
    """The kidnap monitor FastSLAM needs to recover (App. C.2), added to ``options['hooks']``; [] otherwise."""
    if setup.kidnap is None or method != "slam":
        return []
    from msslam_teach.slam.robustness import KidnapMonitor

    monitor = KidnapMonitor()
    options["hooks"] = list(options.get("hooks", [])) + [monitor]
    return [monitor]


def parse_failures(specs) -> dict:
    """``["ir@40", "light@10-20"]`` (or :class:`Failure` objects) → ``{"ir": (40, None), "light": (10, 20)}``."""
    out = {}
    for spec in specs or []:
        f = spec if isinstance(spec, Failure) else fail_value(spec)
        out[f.sensor] = f.window()
    return out
