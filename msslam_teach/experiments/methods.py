"""The registry of localization / SLAM methods the runner and CLI can use.

A method is a factory ``make(world, start, sensors, rng, recorder, **options)``
returning an object with ``step(control, scan)`` and ``estimate()``. Each
chapter's module registers its own methods here by dotted path, so importing
the registry stays cheap.
"""

from __future__ import annotations

import importlib

METHODS: dict[str, str] = {
    "deadreckoning": "msslam_teach.experiments.baselines:make_deadreckoning",
    "grid": "msslam_teach.localization.grid:make_grid_localizer",
    "pf": "msslam_teach.localization.pf:make_pf",
    "slam": "msslam_teach.slam.fastslam:make_fastslam",
    "ekf_slam": "msslam_teach.slam.ekf_slam:make_ekf_slam",
}


def method_names() -> list[str]:
    return sorted(METHODS)


def get_method(name: str):
    """The factory registered under ``name``.

    Raises
    ------
    ValueError
        If no method has that name; the message lists the known ones.
    """
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; expected one of {', '.join(method_names())}")
    module, _, attr = METHODS[name].partition(":")
    return getattr(importlib.import_module(module), attr)
