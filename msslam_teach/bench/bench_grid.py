"""Grid localization speed: one full update (predict + every sensor map +
fusion + normalize) at 60 x 60, 100 x 100 and 100 x 100 x 36 cells, and the
redraw time of the chapter-4 fusion widget (issue: Bayes and grid localization)."""

from __future__ import annotations

import time

import numpy as np

from msslam_teach.bench import timeit
from msslam_teach.io.types import Control
from msslam_teach.localization.bayes1d import predict_1d, update_1d
from msslam_teach.localization.grid import GridConfig, GridLocalizer
from msslam_teach.sim.robot import Simulator
from msslam_teach.simconfig import SimConfig
from msslam_teach.world.builtin import builtin_map
from msslam_teach.world.maps import WorldMap


def _room(size: float) -> WorldMap:
    """The default room scaled to ``size`` inches (60 in: a 60 x 60 grid at 1 in)."""
    w = builtin_map("default")
    k = size / w.width
    return WorldMap(
        size=(size, size),
        walls=w.walls * k,
        joists=w.joists,
        beacon=w.beacon * k,
        route=w.route * k,
        start=np.r_[w.start[:2] * k, w.start[2]],
        name=f"default x{k:g}",
    )


def _update_seconds(world, heading_bins, sensors, repeat, number):
    sim = Simulator(world, SimConfig(), seed=0)
    controls = sim.planned_controls()
    loc = GridLocalizer(world, world.start, sensors, GridConfig(heading_bins=heading_bins))
    # a few steps in, so the scan shows corners and the belief is not a point
    for turn, drive in controls[:12]:
        t, d = sim.turn(turn), sim.drive(drive)
        scan = sim.scan()
        loc.step(Control(t, d), scan)
    control = Control(0.0, 5.0)
    state = loc.belief.copy(), loc.heading

    def one():
        loc.belief, loc.heading = state[0].copy(), state[1]
        loc.step(control, scan)

    total = timeit(one, repeat=repeat, number=number)
    c0 = time.process_time()
    for _ in range(number * repeat):
        one()
    cpu = (time.process_time() - c0) / (number * repeat)
    t_pred = timeit(lambda: loc.predict(control), repeat=repeat, number=number)
    maps_t = timeit(lambda: loc.sensor_maps(scan), repeat=repeat, number=number)
    return {
        "cells": int(loc.grid.size),
        "update_seconds": total,
        "update_cpu_seconds": cpu,
        "predict_seconds": t_pred,
        "sensor_maps_seconds": maps_t,
        "sensors": list(loc.models),
        "updates_per_second": 1.0 / total,
    }


def _widget_redraw(repeat):
    from msslam_teach.viz.grid_panels import FusionFigure

    f = FusionFigure("default")
    xs = iter(np.tile(np.linspace(20, 80, 7), 50))

    def redraw():  # what the panel does on a change: recompute, render, PNG
        f.update(x=next(xs), y=55.0, theta_deg=30.0)
        f.png()

    t = timeit(redraw, repeat=repeat, number=1)
    t_compute = timeit(lambda: f.update(x=next(xs), y=55.0, theta_deg=30.0), repeat=repeat, number=1)
    # CPU time of this process per redraw: what the redraw costs when the
    # machine's other jobs do not queue in front of it
    cpu = []
    for _ in range(repeat):
        c0 = time.process_time()
        redraw()
        cpu.append(time.process_time() - c0)
    return {"redraw_seconds": t, "redraw_cpu_seconds": float(np.median(cpu)), "compute_seconds": t_compute, "cells_per_map": int(f.grid.size)}


def run(quick: bool = False) -> dict:
    repeat = 3 if quick else 7
    number = 1 if quick else 3
    sensors = ("ir", "joist", "light", "compass")
    out = {
        "grid_60x60": _update_seconds(_room(60.0), 0, sensors, repeat, number),
        "grid_100x100": _update_seconds(builtin_map("default"), 0, sensors, repeat, number),
        "grid_100x100x36": _update_seconds(builtin_map("default"), 36, sensors, max(2, repeat // 2), 1),
        "fusion_widget_100x100": _widget_redraw(repeat),
    }
    b = np.full(100, 0.01)
    lk = np.linspace(0.1, 1.0, 100)
    out["bayes1d_100_cells_step_seconds"] = timeit(lambda: update_1d(predict_1d(b, 2.0, 0.5), lk), repeat=repeat, number=100)
    return out
