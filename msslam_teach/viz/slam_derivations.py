"""Figures and numbers for the derivations of the FastSLAM chapter (book chapter 7).

Three things the chapter derives and then shows on a run of the library's
filter:

* :func:`joist_hits`: how many of a lap's joist readings land on a joist,
  and where (the bottom leg that runs along one, or a crossing of the
  vertical legs);
* :func:`corner_sightings` and :func:`find_loop_closure`: which of the
  room's corners each scan saw, and the step at which the robot, starting
  its second lap, sees again a corner it mapped in the first steps of the
  first (the loop closure);
* :func:`loop_closure_runs`, :func:`closure_window` and
  :func:`plot_loop_closure`: the same two-lap IR-only run twice, once as it
  is and once with the first corners wiped from every particle's map at the
  end of lap 1 (:class:`ForgetLandmarks`), so the figure separates what the
  re-observed old landmarks do from whatever else happens on those steps.

The true poses are used only to *label* what the scanner saw (which room
corner a detected corner lies on) and to measure errors; the filter never
sees them. Units are inches and radians.
"""

from __future__ import annotations

import numpy as np

from msslam_teach.viz.plots import plot_map

CORNER_TOLERANCE = 6.0
"""A detected corner, placed in the room with the true pose, lies on a room corner closer than this (in)."""


def _cloud_spread(particles) -> np.ndarray:
    """RMS distance of the particle positions from their mean, per step ``(T,)``."""
    return np.array([np.sqrt(np.var(np.asarray(p)[:, :2], axis=0).sum()) for p in particles])


def joist_hits(run, threshold: float = 0.5) -> dict:
    """Count the joist readings of a run that read a joist, by where the robot was.

    Parameters
    ----------
    run : BookRun
        A run with the joist sensor (its ``scans`` hold the readings).
    threshold : float
        A reading above it counts as a hit (the simulated sensor reads 1 or 0 plus noise).

    Returns
    -------
    dict
        ``readings`` (steps with a joist reading), ``hits`` (all hits),
        ``along`` (hits on the joist that the bottom leg runs along,
        the turn onto it included), ``crossing`` (the other hits: crossings), ``crossing_at`` ``(k, 2)`` true positions of the
        crossing hits, ``along_steps`` (steps of the leg along a joist).
    """
    from msslam_teach.slam.book_runs import joist_leg

    values = np.array([np.nan if s.get("joist") is None else float(s.get("joist").data) for s in run.scans])
    if not np.isfinite(values).any():
        raise ValueError(f"run {run.name!r} has no joist readings")
    hit = np.nan_to_num(values, nan=0.0) > threshold
    along_leg = joist_leg(run.world, run.truth)
    # a hit counts as "along" if it lies on the joist the leg follows (its turn onto the leg included)
    leg_y = float(np.median(run.truth[along_leg, 1])) if along_leg.any() else np.inf
    leg = np.abs(run.truth[:, 1] - leg_y) <= float(run.world.joists.width)
    return {
        "readings": int(np.isfinite(values).sum()),
        "hits": int(hit.sum()),
        "along": int((hit & leg).sum()),
        "crossing": int((hit & ~leg).sum()),
        "crossing_at": run.truth[hit & ~leg, :2].copy(),
        "along_steps": int(along_leg.sum()),
    }


def corner_sightings(run, tolerance: float = CORNER_TOLERANCE) -> list:
    """The room corners each step's scan saw: a list (one item a step) of corner indices into ``run.world.corners``.

    The corners the IR sensor extracted (``extract_corners``, as the filter
    does) are put into the room with the *true* pose and labelled with the
    nearest room corner within ``tolerance``; others (false corners) are left out.
    """
    from msslam_teach.sensing.corners import extract_corners

    room = np.asarray(run.world.corners, dtype=float)
    out = []
    for t, scan in enumerate(run.scans):
        reading = scan.get("ir")
        if reading is None:
            out.append([])
            continue
        pts = np.asarray(extract_corners(reading.data), dtype=float).reshape(-1, 2)
        x, y, th = run.truth[t]
        c, s = np.cos(th), np.sin(th)
        world_pts = np.column_stack([x + c * pts[:, 0] - s * pts[:, 1], y + s * pts[:, 0] + c * pts[:, 1]])
        d = np.hypot(world_pts[:, None, 0] - room[None, :, 0], world_pts[:, None, 1] - room[None, :, 1])
        near = d.min(axis=1) < tolerance if len(pts) else np.zeros(0, bool)
        out.append(sorted(set(int(k) for k in d.argmin(axis=1)[near])) if len(pts) else [])
    return out


def find_loop_closure(run, lap_steps: int, early: int = 16, tolerance: float = CORNER_TOLERANCE) -> dict | None:
    """The step at which the robot, on its second lap, sees again a corner it mapped at the start of the first.

    Parameters
    ----------
    run : BookRun
        A run over the closed route driven twice or more.
    lap_steps : int
        Steps in one lap.
    early : int
        A corner counts as mapped "at the start" if it was first seen
        before this step.

    Returns
    -------
    dict or None
        ``step`` (0-based), ``corner`` (its index), ``position`` (the room
        corner, ``(2,)``), ``first_seen`` (step), ``early_corners`` (indices of
        every corner first seen before ``early``) and ``early_positions``
        ``(k, 2)``; None if no early corner is seen again.
    """
    if int(lap_steps) < 1 or int(early) < 1 or int(early) > int(lap_steps):
        raise ValueError(f"need 1 <= early <= lap_steps, got early={early!r}, lap_steps={lap_steps!r}")
    sightings = corner_sightings(run, tolerance)
    first = {}
    for t, seen in enumerate(sightings[: int(lap_steps)]):
        for k in seen:
            first.setdefault(k, t)
    early_corners = sorted(k for k, t in first.items() if t < int(early))
    corners = np.asarray(run.world.corners, dtype=float)
    for t in range(int(lap_steps), len(sightings)):
        again = [k for k in sightings[t] if k in early_corners]
        if again:
            k = min(again, key=first.get)
            return {
                "step": t,
                "corner": k,
                "position": corners[k].copy(),
                "first_seen": first[k],
                "early_corners": early_corners,
                "early_positions": corners[early_corners].copy(),
            }
    return None


class ForgetLandmarks:
    """A FastSLAM hook that wipes, at one step, every particle's IR landmarks near some points.

    Used to make the counterfactual of a loop closure: the same run, but the
    particles have forgotten the corners they mapped first, just before they
    come back to them, so a re-observation starts a new landmark instead of
    matching an old one. The filter calls its hooks after a step's weighing
    and map update, before resampling; ``after_step`` counts steps from 1.

    Parameters
    ----------
    points : (k, 2) array
        Where the corners are (in).
    after_step : int
        Wipe at the end of this step (``FastSLAM.steps`` equal to it).
    radius : float
        Landmarks whose mean lies closer than this to a point are removed (in).
    """

    def __init__(self, points, after_step: int, radius: float = 8.0):
        self.points = np.asarray(points, dtype=float).reshape(-1, 2)
        self.after_step = int(after_step)
        self.radius = float(radius)
        self.removed = 0

    def __call__(self, slam, control, scan) -> None:
        if slam.steps != self.after_step:
            return
        maps = getattr(slam.sensors.get("ir"), "maps", None)
        if maps is None:
            return
        d = np.hypot(maps.mean[:, :, None, 0] - self.points[None, None, :, 0], maps.mean[:, :, None, 1] - self.points[None, None, :, 1])
        near = maps.valid & (d.min(axis=2) < self.radius)
        self.removed = int(near.sum())
        maps.valid[near] = False


def loop_closure_runs(seed: int = 0, laps: int = 2, early: int = 16, radius: float = 8.0, **options) -> dict:
    """An IR-only run over the route driven ``laps`` times, and the same run with the first corners forgotten.

    The counterfactual run wipes, at the end of the first lap, every
    particle's landmarks of the corners first seen in the first ``early``
    steps: the robot comes back to its start with its pose belief intact but
    without the map it made there.

    Returns
    -------
    dict
        ``run`` and ``forgot`` (BookRuns), ``lap_steps``, ``closure``
        (:func:`find_loop_closure`), ``removed`` (landmarks wiped over all
        particles), ``error``/``forgot_error`` and ``spread``/``forgot_spread``
        ``(T,)`` (position error and the cloud's RMS spread per step).
    """
    from msslam_teach.experiments.book_runs import run_slam
    from msslam_teach.slam.training import repeat_route
    from msslam_teach.world.builtin import load_map

    if isinstance(laps, bool) or not isinstance(laps, (int, np.integer)) or laps < 2:
        raise ValueError(f"laps must be a whole number >= 2 (a loop closes on a later lap), got {laps!r}")
    base = load_map(options.pop("map", "default"))
    world = repeat_route(base, int(laps))
    run = run_slam(("ir",), seed=seed, map=world, **options)
    lap_steps = run.truth.shape[0] // int(laps)
    closure = find_loop_closure(run, lap_steps, early=early)
    if closure is None:
        raise ValueError(f"seed {seed}: no corner of the first {early} steps is seen again on a later lap")
    hook = ForgetLandmarks(closure["early_positions"], after_step=lap_steps, radius=radius)
    hooks = list(options.pop("hooks", None) or []) + [hook]
    forgot = run_slam(("ir",), seed=seed, map=world, hooks=hooks, name="IR only, first corners forgotten", **options)
    return {
        "run": run,
        "forgot": forgot,
        "lap_steps": lap_steps,
        "closure": closure,
        "removed": hook.removed,
        "error": run.errors,
        "forgot_error": forgot.errors,
        "spread": _cloud_spread(run.particles),
        "forgot_spread": _cloud_spread(forgot.particles),
    }


def closure_window(res: dict, steps: int = 12) -> dict:
    """Mean position error and cloud spread over the ``steps`` steps from the closure on, kept map against forgotten."""
    t = int(res["closure"]["step"])
    w = slice(t, t + int(steps))
    return {
        "kept_error": float(np.mean(res["error"][w])),
        "forgot_error": float(np.mean(res["forgot_error"][w])),
        "kept_spread": float(np.mean(res["spread"][w])),
        "forgot_spread": float(np.mean(res["forgot_spread"][w])),
        "error_at_closure": float(res["error"][t]),
        "min_error_after": float(np.min(res["error"][w])),
        "min_error_step": int(t + np.argmin(res["error"][w])),
    }


def plot_loop_closure(res: dict, fig=None):
    """Left: the two-lap route with the corners mapped first; right: error and cloud spread per step, kept map against forgotten.

    Parameters
    ----------
    res : dict
        From :func:`loop_closure_runs`.
    """
    import matplotlib.pyplot as plt

    run, forgot, c, L = res["run"], res["forgot"], res["closure"], res["lap_steps"]
    if fig is None:
        fig = plt.figure(figsize=(12, 5.0))
    grid = fig.add_gridspec(1, 3, width_ratios=[1.0, 0.62, 1.35], wspace=0.12)
    ax_map = fig.add_subplot(grid[0, 0])
    ax_key = fig.add_subplot(grid[0, 1])
    ax_key.axis("off")
    plot_map(run.world, ax=ax_map, route=False)
    t = run.truth
    ax_map.plot(t[:, 0], t[:, 1], "-", color="tab:green", lw=2, label="true path")
    ax_map.plot(run.estimates[L:, 0], run.estimates[L:, 1], "--", color="tab:blue", lw=1.5, label="lap 2 estimate, map kept")
    ax_map.plot(forgot.estimates[L:, 0], forgot.estimates[L:, 1], ":", color="tab:red", lw=1.8, label="lap 2 estimate, first corners forgotten")
    ep = c["early_positions"]
    ax_map.plot(ep[:, 0], ep[:, 1], marker="X", ms=11, color="black", mec="white", ls="none", label="corners mapped in the first steps")
    for step, marker, label in ((c["first_seen"], "o", f"first seen (step {c['first_seen'] + 1})"), (c["step"], "s", f"seen again (step {c['step'] + 1})")):
        ax_map.plot(*t[step, :2], marker=marker, ms=9, mfc="none", mec="black", mew=1.6, ls="none", label=label)
        ax_map.plot([t[step, 0], c["position"][0]], [t[step, 1], c["position"][1]], "-", color="black", lw=0.8, alpha=0.6)
    handles, labels = ax_map.get_legend_handles_labels()
    ax_key.legend(handles, labels, loc="center", fontsize=7, frameon=False)
    ax_map.set_title(f"IR-only FastSLAM, two laps, seed {run.seed}", fontsize=9)

    ax = fig.add_subplot(grid[0, 2])
    steps = np.arange(1, len(res["error"]) + 1)
    ax.plot(steps, res["error"], "-", color="tab:blue", lw=1.8, label="error, map kept")
    ax.plot(steps, res["forgot_error"], ":", color="tab:red", lw=1.8, label="error, first corners forgotten")
    ax.plot(steps, res["spread"], "--", color="tab:purple", lw=1.2, label="cloud spread, map kept")
    ax.plot(steps, res["forgot_spread"], "-.", color="tab:gray", lw=1.2, label="cloud spread, forgotten")
    ax.axvline(L + 0.5, color="gray", ls="-", lw=0.8)
    ax.axvline(c["step"] + 1, color="black", ls=(0, (1, 2)), lw=1.2)
    top = ax.get_ylim()[1]
    ax.text(L + 0.5, top * 0.98, "lap 2 ", va="top", ha="right", fontsize=8)
    ax.text(c["step"] + 1, top * 0.98, " loop closure", va="top", ha="left", fontsize=8)
    ax.set_xlabel("step")
    ax.set_ylabel("inches")
    ax.set_xlim(1, steps[-1])
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=7, frameon=False)
    ax.set_title("position error and RMS spread of the particles", fontsize=9)
    fig.subplots_adjust(left=0.05, right=0.99, top=0.93, bottom=0.22)
    return fig
