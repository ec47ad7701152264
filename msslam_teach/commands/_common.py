"""Options and output shared by the subcommands."""

from __future__ import annotations

import json
import sys

import numpy as np

from msslam_teach.io.types import SENSORS


def add_map(parser):
    parser.add_argument("--map", default="default", help="default, tight, rotated, or a JSON map file")


def add_sensors(parser, default="ir,joist,light"):
    parser.add_argument("--sensors", default=default, help=f"comma list of {', '.join(SENSORS)}; or none / all (default {default})")


def add_seed(parser):
    parser.add_argument("--seed", type=int, default=0, help="random seed (same seed, same run)")


def add_json(parser):
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")


def parse_failures(specs) -> dict:
    """``["ir@40", "light@10-20"]`` → ``{"ir": (40, None), "light": (10, 20)}``."""
    out = {}
    for spec in specs or []:
        name, sep, when = spec.partition("@")
        if not sep or not when:
            raise ValueError(f"--fail {spec!r}: expected SENSOR@STEP or SENSOR@FIRST-LAST, e.g. ir@40")
        first, dash, last = when.partition("-")
        try:
            window = (int(first), int(last) if dash else None)
        except ValueError:
            raise ValueError(f"--fail {spec!r}: steps must be whole numbers, e.g. ir@40 or ir@40-60") from None
        if name not in SENSORS:
            raise ValueError(f"--fail {spec!r}: unknown sensor {name!r}; expected one of {', '.join(SENSORS)}")
        out[name] = window
    return out


def _clean(obj):
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def emit(result: dict, as_json: bool, title: str = "") -> None:
    """Print ``result`` as one JSON object or as a small aligned table."""
    if as_json:
        sys.stdout.write(json.dumps(_clean(result), sort_keys=False) + "\n")
        return
    if title:
        print(title)
    for key, value in result.items():
        if isinstance(value, dict):
            print(f"{key}:")
            for k, v in value.items():
                print(f"  {k:<18} {_fmt(v)}")
        else:
            print(f"{key:<20} {_fmt(value)}")


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)
