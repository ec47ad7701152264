"""Figures of the FastSLAM chapters (book chapters 7 and 8; thesis Figs. 6.1–6.13, C.1–C.3).

Nothing here runs a filter: the runs are :mod:`msslam_teach.experiments.book_runs`
(:class:`~msslam_teach.slam.book_runs.BookRun` each). Here are

* plain plotting functions (paths and errors as in thesis Figs. 6.4–6.9,
  C.2, C.3; the result tables with confidence intervals; landmark maps
  with their covariance ellipses; data association; fusion with NaN;
  the architecture of Figs. 6.1 and 6.3);
* fast views (:class:`FastFigure` and the views over it): a figure drawn
  once and updated, for the live panels (:mod:`msslam_teach.viz.slam_panels`),
  their twins and the animations.

Units are inches and radians; poses ``[x, y, theta]``.
"""

from __future__ import annotations

import numpy as np

from msslam_teach.slam.book_runs import BookRun, book_run, flow, joist_leg, track_errors
from msslam_teach.viz.plots import plot_map
from msslam_teach.world.builtin import load_map

SENSOR_COLORS = {"ir": "tab:red", "joist": "tab:brown", "light": "goldenrod", "compass": "tab:green"}
SENSOR_HATCHES = {"ir": "//", "joist": "..", "light": "xx", "compass": "\\\\"}
"""Bar hatching per sensor, so the bars do not tell the sensors apart by colour alone."""
_LINESTYLES = ("-", "--", ":", "-.")
HEADING_COLOR = "#a34700"
"""The heading-error axis: a dark orange, 6:1 against white (matplotlib's tab:orange is under 3:1 for its tick labels)."""


# -- the architecture (Figs. 6.1, 6.3) ---------------------------------------------------------
_FLOW_COLORS = {"robot": "#333333", "core": "tab:blue", "sensor": "tab:red"}


def plot_architecture(config=None):
    """Thesis Figs. 6.1 and 6.3 with the library's names: the class structure (left) and one step's flow (right).

    The flow is :func:`flow` of ``config`` (the filter's defaults if None).

    Black boxes are the robot, blue the core filter and red the sensor
    algorithms, the colours of thesis Fig. 6.3.

    Returns
    -------
    Figure
    """
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 6.2), gridspec_kw={"width_ratios": [1, 1.45]})
    for ax in (a, b):
        ax.set_axis_off()
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)

    def box(ax, x, y, text, color, width=0.9, size=8):
        ax.text(x, y, text, ha="center", va="center", fontsize=size, color="white", wrap=True, bbox=dict(boxstyle="round,pad=0.45", fc=color, ec="none"))

    box(a, 0.5, 0.9, "FastSLAM\nparticles: x, y, θ, log w  (P,) arrays\nsensors: {type: algorithm}", "tab:blue")
    box(a, 0.5, 0.6, "SlamSensor (abstract)\nlog_weight · update · resample\n[likelihood_grid · candidates]", "tab:red")
    subs = (
        ("IRLandmarkSensor\nper particle: means (P, L, 2)\ncovariances (P, L, 2, 2)", 0.17),
        ("ModelSensor(JoistModel)\nknown or learned\njoist map", 0.5),
        ("ModelSensor(LightModel)\nknown beacon", 0.83),
    )
    for text, x in subs:
        box(a, x, 0.25, text, "#b22222", size=7)
        a.annotate("", xy=(0.5, 0.53), xytext=(x, 0.33), arrowprops=dict(arrowstyle="-|>", fc="white", ec="black"))
    a.annotate("", xy=(0.5, 0.67), xytext=(0.5, 0.82), arrowprops=dict(arrowstyle="-", ec="black"))
    a.plot([0.5], [0.82], "D", color="black", ms=8, mfc="white")
    a.text(0.53, 0.745, "has many (one per sensor type)", fontsize=7)
    a.text(0.5, 0.06, "◆ has-a     ▷ is-a   (Fig. 6.1)", ha="center", fontsize=8)
    steps = flow(config)
    n = len(steps)
    ys = np.linspace(0.95, 0.05, n)
    for (who, what, code), y in zip(steps, ys):
        box(b, 0.42, y, what, _FLOW_COLORS[who], size=7.5)
        b.text(0.86, y, code, ha="left", va="center", fontsize=7, family="monospace", color=_FLOW_COLORS[who])
    for y0, y1 in zip(ys[:-1], ys[1:]):
        b.annotate("", xy=(0.42, y1 + 0.035), xytext=(0.42, y0 - 0.035), arrowprops=dict(arrowstyle="-|>", ec="black"))
    b.annotate("", xy=(0.02, ys[0]), xytext=(0.02, ys[-1]), arrowprops=dict(arrowstyle="-|>", ec="gray", connectionstyle="arc3,rad=0"))
    b.text(0.0, 0.5, "next step", rotation=90, va="center", fontsize=7, color="gray")
    b.set_title("one step (Fig. 6.3)", fontsize=9)
    a.set_title("the classes (Fig. 6.1)", fontsize=9)
    fig.tight_layout()
    return fig


# -- paths and errors (Figs. 6.4–6.9) ---------------------------------------------------
def _axes(ax=None, figsize=(5, 4)):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=figsize)
    return ax


def plot_error(run: BookRun, ax=None, heading: bool = True, shade=None, title: str | None = None):
    """Position error (and heading error on a second axis) over the steps: panel (A) of Figs. 6.4–6.9.

    Parameters
    ----------
    run : BookRun
    heading : bool
        Also draw the heading error in degrees, on a twin axis.
    shade : (first, last) or list of them, optional
        Step windows to shade (a failure, a leg of the route), 0-based.
    """
    ax = _axes(ax, (6, 3))
    err = run.errors
    steps = np.arange(err.size)
    ax.plot(steps, err, color="tab:blue", lw=1.5, label="position error (in)")
    for window in _windows(shade):
        ax.axvspan(window[0] - 0.5, window[1] + 0.5, color="tab:red", alpha=0.12)
    ax.set_xlabel("step")
    ax.set_ylabel("position error (in)")
    ax.set_xlim(-0.5, err.size - 0.5)
    ax.set_ylim(0, max(1.0, float(err.max()) * 1.1))
    ax.grid(alpha=0.3)
    if heading:
        tw = ax.twinx()
        tw.plot(steps, np.degrees(run.heading_errors), "--", color=HEADING_COLOR, lw=0.8, alpha=0.8)
        tw.set_ylabel("heading error (deg, dashed)", color=HEADING_COLOR, fontsize=8)
        tw.tick_params(axis="y", labelsize=7, colors=HEADING_COLOR)
    m = run.metrics
    ax.set_title(title if title is not None else f"{run.name}: MSE {m['mse']:.2f} in², max {m['max_error']:.2f} in", fontsize=9)
    return ax


def _windows(shade):
    if shade is None:
        return []
    if len(shade) == 2 and not isinstance(shade[0], (tuple, list)):
        return [tuple(shade)]
    return [tuple(s) for s in shade]


def plot_path(run: BookRun, ax=None, particles: bool = True, landmarks: bool = True, step: int | None = None, title: str | None = None):
    """The true and estimated paths over the map: panel (B) of Figs. 6.4–6.9.

    Parameters
    ----------
    run : BookRun
    particles : bool
        Draw the particle cloud at ``step`` (default: the last).
    landmarks : bool
        Draw the heaviest particle's IR landmarks at ``step`` (crosses).
    step : int, optional
        0-based step whose cloud and map to show; the paths are drawn up to it.
    """
    ax = _axes(ax, (4.5, 4.5))
    world = run.world or load_map("default")
    last = run.estimates.shape[0] - 1 if step is None else int(step)
    if not 0 <= last < run.estimates.shape[0]:
        raise ValueError(f"step {step!r} is outside the run's {run.estimates.shape[0]} steps")
    plot_map(world, ax=ax, route=False)
    t, e = run.truth[: last + 1], run.estimates[: last + 1]
    if particles and len(run.particles) > last:
        p = run.particles[last]
        ax.plot(p[:, 0], p[:, 1], ".", color="tab:purple", ms=2, alpha=0.5, label="particles")
    ax.plot(t[:, 0], t[:, 1], "-", color="tab:green", lw=2, label="truth")
    ax.plot(e[:, 0], e[:, 1], "--", color="tab:blue", lw=1.5, label="estimate")
    if landmarks and len(run.landmarks) > last and len(run.landmarks[last]):
        lm = run.landmarks[last]
        ax.plot(lm[:, 0], lm[:, 1], "x", color="black", ms=6, mew=1.5, label="landmarks")
    ax.set_title(title if title is not None else run.name, fontsize=9)
    return ax


def plot_run(run: BookRun, title: str | None = None, shade=None):
    """Error plot and path side by side (one thesis figure, panels A and B). Returns the figure."""
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8), gridspec_kw={"width_ratios": [1.5, 1]})
    plot_error(run, ax=a, shade=shade)
    plot_path(run, ax=b, title=title)
    b.legend(loc="upper left", fontsize=6)
    fig.tight_layout()
    return fig


def plot_configurations(runs: dict, thesis: dict | None = None):
    """Every configuration's path and error, two panels each, three configurations a row (Figs. 6.4–6.9).

    Parameters
    ----------
    runs : dict of name -> BookRun
    thesis : dict, optional
        ``{name: {"mse": .., "max_error": ..}}`` to quote in the titles.

    Returns
    -------
    Figure
    """
    import matplotlib.pyplot as plt

    names = list(runs)
    if not names:
        raise ValueError("plot_configurations needs at least one run")
    rows = int(np.ceil(len(names) / 3))
    fig, axes = plt.subplots(rows * 2, 3, figsize=(13, 7.2 * rows), gridspec_kw={"height_ratios": [1, 1.6] * rows}, squeeze=False)
    for i, name in enumerate(names):
        r, c = divmod(i, 3)
        run = runs[name]
        m = run.metrics
        ref = (thesis or {}).get(name)
        extra = f"\nthesis {ref['mse']:.2f} in², max {ref['max_error']:.2f}" if ref else ""
        plot_error(run, ax=axes[2 * r, c], heading=False, title=f"{name}: MSE {m['mse']:.2f} in², max {m['max_error']:.2f} in{extra}")
        plot_path(run, ax=axes[2 * r + 1, c], title="")
    for j in range(len(names), rows * 3):
        r, c = divmod(j, 3)
        axes[2 * r, c].axis("off")
        axes[2 * r + 1, c].axis("off")
    axes[1, 0].legend(loc="upper left", fontsize=6)
    fig.tight_layout()
    return fig


# -- result tables ------------------------------------------------------------------------
def table_frame(result: dict, metrics=("mse", "max_error")):
    """A pandas DataFrame of a :func:`~msslam_teach.experiments.slam_runs.table` result.

    One row per configuration: for each metric the mean, its 95%
    confidence interval, the median over the seeds, and the thesis'
    single-run figure.
    """
    import pandas as pd

    records = []
    for row in result["rows"].values():
        rec = {"configuration": row["label"], "sensors": "+".join(row["sensors"]) or "none"}
        for m in metrics:
            s = row["summary"][m]
            rec[f"{m} mean"] = s["mean"]
            rec[f"{m} 95% CI"] = f"[{s['ci_low']:.2f}, {s['ci_high']:.2f}]"
            rec[f"{m} median"] = s["median"]
            rec[f"{m} thesis"] = row["thesis"].get(m, np.nan)
        records.append(rec)
    frame = pd.DataFrame.from_records(records).set_index("configuration")
    return frame.round(2)


def comparison_frame(result: dict):
    """The paired differences of a table result as a DataFrame (``a - b``, negative: ``a`` better)."""
    import pandas as pd

    records = []
    for d in result["comparisons"]:
        records.append(
            {
                "a": d["a"],
                "b": d["b"],
                "metric": d["metric"],
                "mean a - b": d["mean"],
                "95% CI": f"[{d['ci_low']:.2f}, {d['ci_high']:.2f}]",
                "p": d["p_value"],
                "b / a": d["ratio"],
            }
        )
    return pd.DataFrame.from_records(records).round(3)


def plot_table(result: dict, metric: str = "mse", ax=None, log: bool = False):
    """Each configuration's ``metric`` over the seeds: the seeds (dots), mean and 95% CI (bar), thesis (diamond).

    Parameters
    ----------
    result : dict
        From :func:`~msslam_teach.experiments.slam_runs.table`.
    metric : str
        A metric every row summarizes (``mse``, ``max_error``,
        ``mse_after`` ...).
    log : bool
        Logarithmic x axis.
    """
    ax = _axes(ax, (7, 3.5))
    names = list(result["rows"])
    for i, name in enumerate(names):
        row = result["rows"][name]
        if metric not in row["summary"]:
            raise ValueError(f"metric {metric!r} is not in row {name!r}; it has {', '.join(row['summary'])}")
        s = row["summary"][metric]
        vals = np.asarray(row["values"][metric], dtype=float)
        y = len(names) - 1 - i
        jitter = np.linspace(-0.12, 0.12, vals.size) if vals.size > 1 else np.zeros(1)
        ax.plot(vals, y + jitter, "o", color="tab:gray", ms=3, alpha=0.6)
        ax.errorbar(
            [s["mean"]],
            [y],
            xerr=[[s["mean"] - s["ci_low"]], [s["ci_high"] - s["mean"]]],
            fmt="s",
            color="tab:blue",
            capsize=4,
            ms=6,
            label="mean, 95% CI" if i == 0 else None,
        )
        if metric in row["thesis"]:
            ax.plot([row["thesis"][metric]], [y], "D", color="tab:red", ms=7, mfc="none", mew=1.5, label="thesis (one run)" if i == 0 else None)
    ax.set_yticks(range(len(names)), [result["rows"][n]["label"] for n in names][::-1], fontsize=8)
    if log:
        ax.set_xscale("log")
    n = result["rows"][names[0]]["summary"][metric]["n"]
    ax.set_xlabel(f"{metric} ({'in²' if metric.startswith('mse') else 'in'}) over {n} seeds")
    ax.grid(alpha=0.3, axis="x")
    ax.legend(loc="best", fontsize=7)
    return ax


# -- the IR landmark filter ------------------------------------------------------------
def plot_landmarks(slam, ax=None, particle: int | None = None, sigma: float = 2.0, world=None, all_particles: bool = False):
    """One particle's landmark map with ``sigma``-σ covariance ellipses, over the true corners.

    Parameters
    ----------
    slam : FastSLAM
        A filter that used the IR sensor.
    particle : int, optional
        Whose map (default: the heaviest particle).
    sigma : float
        Ellipse size in standard deviations.
    all_particles : bool
        Also draw every particle's landmark means (small dots): how much the
        particles' maps differ.
    """
    from matplotlib.collections import EllipseCollection

    ax = _axes(ax, (4.5, 4.5))
    ir = slam.sensors.get("ir")
    if ir is None or not hasattr(ir, "maps"):
        raise ValueError("plot_landmarks needs a filter that used the IR landmark sensor")
    maps = ir.maps
    p = int(np.argmax(slam.particles.log_w)) if particle is None else int(particle)
    if not 0 <= p < maps.particles:
        raise ValueError(f"particle {particle!r} is outside 0..{maps.particles - 1}")
    world = world or slam.world
    plot_map(world, ax=ax, route=False, beacon=False)
    if all_particles:
        pts = maps.mean[maps.valid]
        ax.plot(pts[:, 0], pts[:, 1], ".", color="tab:purple", ms=1.5, alpha=0.3, label="all particles' landmarks")
    valid = maps.valid[p]
    mean, cov = maps.mean[p][valid], maps.cov[p][valid]
    if len(mean):
        vals, vecs = np.linalg.eigh(cov)  # ascending
        width = 2 * sigma * np.sqrt(np.maximum(vals[:, 1], 0))
        height = 2 * sigma * np.sqrt(np.maximum(vals[:, 0], 0))
        angle = np.degrees(np.arctan2(vecs[:, 1, 1], vecs[:, 0, 1]))
        ax.add_collection(
            EllipseCollection(
                width, height, angle, units="xy", offsets=mean, offset_transform=ax.transData, facecolors="none", edgecolors="tab:blue", linewidths=1.2
            )
        )
        ax.plot(mean[:, 0], mean[:, 1], "+", color="tab:blue", ms=8, label=f"particle {p}'s landmarks ({sigma:g}σ)")
    ax.set_title(f"landmark map of particle {p}: {len(mean)} landmarks", fontsize=9)
    ax.legend(loc="upper left", fontsize=6)
    return ax


def plot_association(maps, pose, z, ax=None, particle: int = 0):
    """The thesis' two-threshold data association (§6.2.1) for one particle, drawn.

    Each landmark of particle ``particle`` gets two circles, ``match_distance``
    (solid) and ``new_distance`` (dashed); each observation (range-bearing
    ``z (K, 2)`` seen from ``pose``) is drawn where it lands in the world,
    coloured by what :meth:`LandmarkMaps.associate` decided: a match (green,
    with a line to its landmark), a new landmark (red) or ignored (grey,
    between the thresholds).

    Returns
    -------
    ax, dict
        The axes and ``{"match": (K,) slots or -1, "new": (K,) bool}``.
    """
    from msslam_teach.slam.landmarks import observation_to_world

    ax = _axes(ax, (4.5, 4.5))
    pose = np.asarray(pose, dtype=float)
    z = np.asarray(z, dtype=float).reshape(-1, 2)
    poses = np.repeat(pose[None, :], maps.particles, axis=0)
    match, new = maps.associate(poses, z)
    match, new = match[particle], new[particle]
    cfg = maps.config
    lm = maps.mean[particle][maps.valid[particle]]
    t = np.linspace(0, 2 * np.pi, 100)
    for m in lm:
        ax.plot(m[0] + cfg.match_distance * np.cos(t), m[1] + cfg.match_distance * np.sin(t), "-", color="tab:green", lw=0.8)
        ax.plot(m[0] + cfg.new_distance * np.cos(t), m[1] + cfg.new_distance * np.sin(t), "--", color="tab:red", lw=0.8)
    if len(lm):
        ax.plot(lm[:, 0], lm[:, 1], "k+", ms=10, mew=2, label="landmarks")
    obs = observation_to_world(pose, z)
    for k, o in enumerate(obs):
        if match[k] >= 0:
            target = maps.mean[particle, match[k]]
            ax.plot([o[0], target[0]], [o[1], target[1]], "-", color="tab:green", lw=1)
            ax.plot(*o, "o", color="tab:green", ms=6, label="match" if "match" not in ax.get_legend_handles_labels()[1] else None)
        elif new[k]:
            ax.plot(*o, "o", color="tab:red", ms=6, label="new landmark" if "new landmark" not in ax.get_legend_handles_labels()[1] else None)
        else:
            ax.plot(*o, "o", color="tab:gray", ms=6, label="ignored" if "ignored" not in ax.get_legend_handles_labels()[1] else None)
        ax.plot([pose[0], o[0]], [pose[1], o[1]], ":", color="tab:gray", lw=0.6)
    ax.plot(*pose[:2], "^", color="tab:blue", ms=9, label="robot")
    ax.set_aspect("equal")
    ax.set_title(f"match < {cfg.match_distance:g} in, new > {cfg.new_distance:g} in", fontsize=9)
    ax.legend(loc="best", fontsize=6)
    return ax, {"match": match.copy(), "new": new.copy()}


def plot_landmark_counts(run: BookRun, ax=None):
    """How many landmarks the heaviest particle holds after each step (landmark management, §6.2.1)."""
    ax = _axes(ax, (6, 2.6))
    counts = np.array([len(m) for m in run.landmarks])
    ax.step(np.arange(counts.size), counts, where="mid", color="tab:blue")
    world = run.world or load_map("default")
    ax.axhline(len(world.corners), color="tab:red", ls="--", lw=1, label=f"corners in the room ({len(world.corners)})")
    ax.set_xlabel("step")
    ax.set_ylabel("landmarks")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=7)
    return ax


# -- fusion with NaN (§6.1.2) -----------------------------------------------------------
def plot_fusion(weights: dict, rule: str = "sum", sensor_weights: dict | None = None, normalize: str = "max", ax=None):
    """Each sensor's weight per particle and the fused weight (:func:`~msslam_teach.localization.fusion.fuse`), NaN shown as a gap.

    Parameters
    ----------
    weights : dict of str -> (P,) array
        Linear likelihoods per sensor, NaN for no opinion.
    rule, sensor_weights, normalize
        As for :func:`msslam_teach.localization.fusion.fuse`.

    Returns
    -------
    ax, (P,) array
        The axes and the fused weights, scaled to sum to 1 over the
        particles that have any opinion.
    """
    from msslam_teach.localization.fusion import fuse

    ax = _axes(ax, (7, 3))
    fused = fuse(weights, rule, sensor_weights, normalize)
    names = list(weights)
    P = len(fused)
    x = np.arange(P)
    width = 0.8 / (len(names) + 1)
    for i, name in enumerate(names):
        w = np.asarray(weights[name], dtype=float)
        top = np.nanmax(w) if np.any(np.isfinite(w)) and np.nanmax(w) > 0 else 1.0
        shown = w / top if normalize == "max" else w
        ax.bar(
            x + i * width,
            np.nan_to_num(shown, nan=0.0),
            width,
            color=SENSOR_COLORS.get(name, f"C{i}"),
            hatch=SENSOR_HATCHES.get(name),
            edgecolor="white",
            lw=0,
            label=name,
        )
        for j in np.flatnonzero(np.isnan(w)):
            ax.text(x[j] + i * width, 0.02, "NaN", rotation=90, fontsize=6, ha="center", va="bottom")
    total = np.nansum(fused)
    share = fused / total if total > 0 else fused
    ax.bar(
        x + len(names) * width,
        np.nan_to_num(share, nan=0.0) * max(1.0, len(names)),
        width,
        color="black",
        label=f"fused ({rule}), share × {max(1, len(names))}",
    )
    ax.set_xticks(x + 0.4 - width / 2, [f"p{j}" for j in range(P)], fontsize=7)
    ax.set_ylabel("weight" + (" (each sensor / its max)" if normalize == "max" else ""))
    ax.legend(loc="upper right", fontsize=6)
    ax.set_title(f"fusion rule {rule!r}, weights {sensor_weights or 'all 1'}", fontsize=8)
    return ax, share


# -- robustness (App. C) ----------------------------------------------------------------------
def plot_failure(runs: dict):
    """Thesis Fig. C.2: paths (top) and errors (bottom) of runs in which a sensor fails.

    Each run's own failure window (``run.failures``, from :func:`run_slam`)
    is shaded in its error plot, and the pose where the sensor failed is
    marked on its path; a run without a failure is drawn plain, for
    comparison.

    Parameters
    ----------
    runs : dict of label -> BookRun
        E.g. ``{"all sensors": .., "distance only": ..}``.

    Returns
    -------
    Figure
    """
    import matplotlib.pyplot as plt

    if not runs:
        raise ValueError("plot_failure needs at least one run")
    n = len(runs)
    fig, axes = plt.subplots(2, n, figsize=(5.2 * n, 8), gridspec_kw={"height_ratios": [1.5, 1]}, squeeze=False)
    for i, (label, run) in enumerate(runs.items()):
        ax = axes[0, i]
        plot_path(run, ax=ax, title=label)
        windows = []
        for first, last in run.failures.values():
            end = run.errors.size - 1 if last is None else min(int(last), run.errors.size - 1)
            windows.append((int(first), end))
            f = min(int(first), run.truth.shape[0] - 1)
            ax.plot(*run.truth[f, :2], "X", color="tab:red", ms=11, mec="black", label="sensor fails" if len(windows) == 1 else None)
        ax.legend(loc="upper left", fontsize=6)
        m = run.metrics
        plot_error(
            run,
            ax=axes[1, i],
            heading=False,
            shade=windows or None,
            title=f"MSE before {m['mse_before']:.2f}, after {m['mse_after']:.2f} in²" if "mse_after" in m else None,
        )
    fig.tight_layout()
    return fig


def plot_feature_ratio(ratios, threshold: float, detections=(), kidnap_step: int | None = None, ax=None):
    """The missed / expected feature ratio per step with the detector's threshold (App. C.2).

    Parameters
    ----------
    ratios : (T,) sequence of float
        From ``KidnapMonitor.ratios`` (NaN where nothing was expected).
    threshold : float
    detections : sequence of int
        Steps at which a kidnapping was declared.
    kidnap_step : int, optional
        When the robot really was carried off.
    """
    ax = _axes(ax, (6, 2.6))
    r = np.asarray(ratios, dtype=float)
    ax.plot(np.arange(r.size), r, ".-", color="tab:blue", lw=1, ms=3, label="missed / expected")
    ax.axhline(threshold, color="tab:red", ls="--", lw=1, label=f"threshold {threshold:g}")
    if kidnap_step is not None:
        ax.axvline(kidnap_step, color="black", lw=1.5, label="kidnapped")
    for j, d in enumerate(detections):
        ax.axvline(d, color="tab:red", lw=2, alpha=0.6, label="detected" if j == 0 else None)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("step")
    ax.set_ylabel("feature ratio")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=6)
    return ax


def plot_kidnap(run: BookRun):
    """Thesis Fig. C.3: (A) the particles just after the kidnapping is detected; (B) the whole run; (C) the feature ratio.

    Returns
    -------
    Figure
    """
    import matplotlib.pyplot as plt

    if run.monitor is None or run.kidnap is None:
        raise ValueError("plot_kidnap needs a run with a kidnapping (run_slam(..., kidnap=(step, route_step)))")
    fig = plt.figure(figsize=(11, 7.5))
    grid = fig.add_gridspec(2, 2, height_ratios=[1.6, 1])
    a, b, c = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, :])
    dets = list(run.monitor.detections)
    k = run.kidnap[0]
    after = [d for d in dets if d >= k]
    show = after[0] if after else min(k, run.truth.shape[0] - 1)
    plot_path(run, ax=a, step=show, title=f"(A) step {show}: " + ("particles re-drawn from the joist + light map" if after else "no detection"))
    a.plot(*run.truth[k - 1, :2], "o", color="black", ms=7, mfc="none", mew=2, label="carried from")
    a.plot(*run.truth[k, :2], "o", color="tab:red", ms=7, mfc="none", mew=2, label="carried to")
    a.legend(loc="upper left", fontsize=6)
    plot_path(run, ax=b, title=f"(B) end of route: MSE {run.metrics['mse']:.1f} in²")
    plot_feature_ratio(run.monitor.ratios, run.monitor.config.threshold, dets, k, ax=c)
    m = run.metrics
    c.set_title(
        f"detected {m.get('steps_to_detect', float('nan')):g} steps after the kidnapping; "
        f"re-converged (< 5 in) after {m.get('steps_to_converge', float('nan')):g}",
        fontsize=9,
    )
    fig.tight_layout()
    return fig


def plot_recovery_map(run: BookRun, ax=None, step: int | None = None):
    """The combined joist + light probability map the kidnap recovery draws from (App. C.2), at a detection.

    Parameters
    ----------
    run : BookRun
        A kidnapped run (its monitor and its scans are used).
    step : int, optional
        0-based step whose scan builds the map (default: the first
        detection at or after the kidnapping).

    Returns
    -------
    ax, (ny, nx) array
        The axes and the map (normalised to sum 1).
    """
    from msslam_teach.sensing.base import GridSpec
    from msslam_teach.slam.robustness import recovery_map

    if run.monitor is None or run.kidnap is None:
        raise ValueError("plot_recovery_map needs a kidnapped run (run_slam(..., kidnap=(step, route_step)))")
    if step is None:
        after = [d for d in run.monitor.detections if d >= run.kidnap[0]]
        if not after:
            raise ValueError("the kidnapping was never detected in this run; pass step=")
        step = after[0]
    step = int(step)
    if not 0 <= step < len(run.scans):
        raise ValueError(f"step {step} is outside the run's {len(run.scans)} steps")
    ax = _axes(ax, (4.5, 4.5))
    world = run.world or load_map("default")
    grid = GridSpec.for_world(world)
    cfg = run.monitor.config
    prob = recovery_map(run.slam, run.scans[step], grid, cfg.rule, sensors=cfg.map_sensors)
    if prob is None:
        raise ValueError(f"no sensor with a room map had a reading at step {step}")
    prob = prob / prob.sum()
    ax.imshow(prob, origin="lower", extent=(grid.x0, grid.x0 + grid.nx * grid.cell, grid.y0, grid.y0 + grid.ny * grid.cell), cmap="viridis")
    segs = world.walls
    ax.plot(segs[:, [0, 2]].T, segs[:, [1, 3]].T, color="white", lw=1.5)
    if step + 1 < len(run.particles):
        p = run.particles[step + 1]
        ax.plot(p[:, 0], p[:, 1], ".", color="tab:red", ms=2.5, label=f"particles after step {step + 1}")
    ax.plot(*run.truth[step, :2], "*", color="white", mec="black", ms=14, label="true position")
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in)")
    ax.set_title(f"recovery map at step {step} ({cfg.rule} of {' + '.join(cfg.map_sensors)})", fontsize=9)
    ax.legend(loc="lower left", fontsize=6)
    return ax, prob


# -- following a joist (App. C.3.1) --------------------------------------------------------
def plot_joist_following(runs: dict, world="default", ax=None):
    """|cross-track error| over the steps for several runs, with the steps along a joist shaded.

    Parameters
    ----------
    runs : dict of label -> BookRun
    world : the map whose joists define the shading (the first run's by default)
    """
    ax = _axes(ax, (7, 3))
    first = next(iter(runs.values()))
    on = joist_leg(first.world if first.world is not None else world, first.truth)
    steps = np.arange(on.size)
    for s in steps[on]:
        ax.axvspan(s - 0.5, s + 0.5, color="#d9b38c", alpha=0.5, lw=0)
    for i, (label, run) in enumerate(runs.items()):
        ax.plot(np.arange(run.errors.size), np.abs(track_errors(run)[:, 1]), _LINESTYLES[i % len(_LINESTYLES)], lw=1.5, color=f"C{i}", label=label)
    ax.set_xlabel("step (shaded: driving along a joist)")
    ax.set_ylabel("|cross-track error| (in)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=7)
    return ax


# -- learning the joist map during SLAM (§6.3) -------------------------------------------------
def plot_training(result, world="default"):
    """Thesis Figs. 6.10–6.13 for one :class:`~msslam_teach.slam.training.TrainingResult`.

    (A) the IR-only run that collected the data, with the 2,000 positions
    drawn in proportion to particle weight (Figs. 6.10, 6.11; filled: the
    joist sensor read 1); (B) the learned joist map (Fig. 6.12a) over the
    true joists; (C) the training curve (Fig. 6.12b); (D) the error of the
    IR-only run and of the rerun with the learned map (Fig. 6.13).

    Returns
    -------
    Figure
    """
    import matplotlib.pyplot as plt

    world = load_map(world)
    ir = book_run(result.ir_only, "IR only", world, ("ir",))
    learned = book_run(result.with_map, "IR + learned joist map", world, ("ir", "joist"))
    fig, axes = plt.subplots(2, 2, figsize=(11, 9.5))
    a, b, c, d = axes.ravel()
    plot_path(ir, ax=a, particles=False, landmarks=False, title="")
    xy, z = result.samples.xy, np.asarray(result.samples.readings) > 0.5
    a.plot(xy[~z, 0], xy[~z, 1], ".", color="tab:gray", ms=2, alpha=0.4, label="drawn, no joist")
    a.plot(xy[z, 0], xy[z, 1], ".", color="tab:red", ms=3, label="drawn, joist read")
    a.set_title(f"(A) IR-only run, MSE {ir.metrics['mse']:.2f} in², and {len(xy)} drawn samples", fontsize=9)
    a.legend(loc="upper left", fontsize=6)
    grid = result.joist_map.grid()
    im = b.imshow(grid, origin="lower", extent=(0, world.width, 0, world.height), cmap="RdBu_r", vmin=-1, vmax=1)
    xs, ys = np.meshgrid(np.linspace(0, world.width, 201), np.linspace(0, world.height, 201))
    b.contour(xs, ys, world.joists.is_joist(xs, ys).astype(float), levels=[0.5], colors="black", linewidths=0.6)
    fig.colorbar(im, ax=b, fraction=0.046, label="network output (+1 joist)")
    b.set_title(f"(B) learned joist map; sign agrees with the truth on {result.metrics['map_accuracy']:.0%}", fontsize=9)
    b.set_xlabel("x (in)")
    b.set_ylabel("y (in)")
    curve = np.asarray(result.train.curve)
    for k, label in enumerate(("training", "validation", "test")):
        c.plot(np.arange(curve.shape[0]), curve[:, k], _LINESTYLES[k], label=label)
    c.axvline(result.train.best_epoch, color="black", ls=":", lw=1, label=f"best epoch {result.train.best_epoch}")
    c.set_yscale("log")
    c.set_xlabel("epoch")
    c.set_ylabel("mean squared error")
    c.set_title(f"(C) training the 1-D bin network ({result.train.epochs} epochs, {result.train.seconds:.1f} s)", fontsize=9)
    c.grid(alpha=0.3)
    c.legend(fontsize=7)
    d.plot(ir.errors, "-", label=f"IR only: MSE {ir.metrics['mse']:.2f} in²")
    d.plot(learned.errors, "--", label=f"IR + learned joist map: MSE {learned.metrics['mse']:.2f} in²")
    d.set_xlabel("step")
    d.set_ylabel("position error (in)")
    d.set_title("(D) rerun with the learned map (Fig. 6.13)", fontsize=9)
    d.grid(alpha=0.3)
    d.legend(fontsize=7)
    fig.tight_layout()
    return fig


# -- EKF-SLAM against FastSLAM (§2.1.3.1, Ch. 6) -----------------------------------------------
def plot_ekf_comparison(ekf: BookRun, fast: BookRun, sigma: float = 2.0):
    """EKF-SLAM beside IR-only FastSLAM on the same seed: paths with each one's landmark map, and the errors.

    EKF-SLAM's landmarks get ``sigma``-σ ellipses from their 2 × 2 blocks of
    the joint covariance; FastSLAM's are the heaviest particle's.

    Returns
    -------
    Figure
    """
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection

    algo = ekf.slam
    if algo is None or not hasattr(algo, "sigma"):
        raise ValueError("plot_ekf_comparison needs an EKF-SLAM run (run_ekf_slam)")
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.4), gridspec_kw={"width_ratios": [1, 1, 1.3]})
    plot_path(ekf, ax=axes[0], particles=False, landmarks=False, title=f"EKF-SLAM: MSE {ekf.metrics['mse']:.2f} in²")
    marks = algo.landmarks
    if len(marks):
        n = len(marks)
        idx = 3 + 2 * np.arange(n)
        blocks = np.empty((n, 2, 2))
        blocks[:, 0, 0] = algo.sigma[idx, idx]
        blocks[:, 1, 1] = algo.sigma[idx + 1, idx + 1]
        blocks[:, 0, 1] = blocks[:, 1, 0] = algo.sigma[idx, idx + 1]
        vals, vecs = np.linalg.eigh(blocks)
        width = 2 * sigma * np.sqrt(np.maximum(vals[:, 1], 0))
        height = 2 * sigma * np.sqrt(np.maximum(vals[:, 0], 0))
        angle = np.degrees(np.arctan2(vecs[:, 1, 1], vecs[:, 0, 1]))
        axes[0].add_collection(
            EllipseCollection(
                width, height, angle, units="xy", offsets=marks, offset_transform=axes[0].transData, facecolors="none", edgecolors="black", linewidths=1.0
            )
        )
        axes[0].plot(marks[:, 0], marks[:, 1], "x", color="black", ms=6, label=f"landmarks ({sigma:g}σ)")
    axes[0].legend(loc="upper left", fontsize=6)
    plot_path(fast, ax=axes[1], title=f"FastSLAM, IR only: MSE {fast.metrics['mse']:.2f} in²")
    axes[2].plot(ekf.errors, "-", label="EKF-SLAM")
    axes[2].plot(fast.errors, "--", label="FastSLAM (100 particles)")
    axes[2].set_xlabel("step")
    axes[2].set_ylabel("position error (in)")
    axes[2].grid(alpha=0.3)
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_two_hypotheses(case: dict, ax=None):
    """The §2.1.3.1 case from :func:`~msslam_teach.slam.ekf_slam.two_hypothesis_case`, drawn along y.

    The weighted particle posterior (histogram) has one mode on each
    joist; the best single Gaussian (moment-matched, dashed) and the EKF
    after its linearized update (dotted, unchanged from the prior) put
    their mass between the joists, where the robot cannot be.
    """
    ax = _axes(ax, (7, 3))
    ys = case["particles"][:, 1]
    w = case["weights"]
    lo, hi = case["prior_mean"][1] - 4 * case["prior_sigma"], case["prior_mean"][1] + 4 * case["prior_sigma"]
    grid = np.linspace(lo, hi, 400)
    for c in case["modes"]:
        ax.axvspan(c - 1, c + 1, color="#d9b38c", alpha=0.5, lw=0, zorder=0)
    ax.hist(ys, bins=np.arange(lo, hi + 0.5, 0.5), weights=w / 0.5, color="tab:purple", alpha=0.8, zorder=2, label="particles, weighted by the joist reading")

    def gauss(mu, sd):
        return np.exp(-0.5 * ((grid - mu) / sd) ** 2) / (sd * np.sqrt(2 * np.pi))

    ax.plot(grid, gauss(case["gaussian_mean"], case["gaussian_sigma"]), "--", color="black", label="best single Gaussian")
    ax.plot(grid, gauss(case["ekf_mean"], case["ekf_sigma"]), ":", color="tab:blue", lw=2, label="EKF after the update")
    ax.axvline(case["truth"][1], color="tab:green", lw=2, label="true y")
    ax.set_xlabel("y (in); shaded: joists")
    ax.set_ylabel("density (1/in)")
    ax.legend(fontsize=7, loc="upper right")
    return ax


# -- fast figures: drawn once, then updated (the live panels, their twins, the animations) -------
def nice_top(value: float, floor: float = 1.0) -> float:
    """The smallest of 1, 2, 5 × 10^k at or above ``value`` (and ``floor``): an axis top that stays put.

    The live panels and their twins round their error axes up to this
    ladder, so the axes change only when a run's error crosses a step of
    it, and frames of a twin compare at a glance.
    """
    v = max(float(value), float(floor))
    if not np.isfinite(v):
        return float(floor)
    k = np.floor(np.log10(v))
    for m in (1.0, 2.0, 5.0, 10.0):
        top = m * 10.0**k
        if top >= v * (1 - 1e-12):
            return float(top)
    return float(10.0 ** (k + 1))


class FastFigure:
    """A figure whose changing artists are drawn over a cached background (blitting).

    The static part (axes, ticks, labels, the room, the legends) is
    rendered once; :meth:`render` restores it and draws only the artists
    registered with :meth:`dynamic`. A view calls :meth:`invalidate` when
    something static changed (an axis limit), and the next render draws
    everything again. The figure is not registered with pyplot, so nobody
    has to close it.
    """

    def __init__(self, figsize, dpi: int = 80):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.figure = Figure(figsize=figsize, dpi=dpi)
        FigureCanvasAgg(self.figure)
        self._dynamic: list = []
        self._background = None
        self.full_draws = 0

    def dynamic(self, artist):
        """Register ``artist`` as changing from frame to frame; returns it."""
        artist.set_animated(True)
        self._dynamic.append(artist)
        return artist

    def invalidate(self) -> None:
        self._background = None

    def render(self) -> None:
        canvas = self.figure.canvas
        if self._background is None:
            canvas.draw()  # animated artists are left out
            self._background = canvas.copy_from_bbox(self.figure.bbox)
            self.full_draws += 1
        else:
            canvas.restore_region(self._background)
        renderer = canvas.get_renderer()
        for artist in self._dynamic:
            if artist.get_visible():
                artist.draw(renderer)

    def rgb(self) -> np.ndarray:
        """The rendered figure, ``(h, w, 3)`` uint8."""
        self.render()
        return np.ascontiguousarray(np.asarray(self.figure.canvas.buffer_rgba())[..., :3])

    def png(self, colors: int = 0) -> bytes:
        """The figure as PNG bytes; ``colors`` > 0 quantises to a palette (smaller, slower)."""
        return _png_of(self.rgb(), colors)[0]

    def show(self, output) -> None:
        """Put the rendered figure into ``output`` (an ``ipywidgets.Output``) as its only output (what a panel's redraw does)."""
        _show_png(output, self.png())

    def frame(self, alt: str, colors: int = 256):
        """The figure as a twin's :class:`~msslam_teach.viz.twin.Frame` with alt text (palette PNG, as the twins use)."""
        from msslam_teach.viz.twin import Frame

        png, w, h = _png_of(self.rgb(), colors)
        return Frame(png, w, h, alt)


def _png_of(rgb: np.ndarray, colors: int = 0):
    import io

    from PIL import Image

    img = Image.fromarray(rgb)
    out = io.BytesIO()
    if colors:
        # octree: about ten times faster than median cut here, and no larger
        img = img.quantize(colors=colors, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
        img.save(out, format="PNG", compress_level=6)  # level 9 is 10% smaller and 7 times slower
    else:
        img.save(out, format="PNG", compress_level=1)
    return out.getvalue(), img.width, img.height


class _PathArtists:
    """Panel (B) of Figs. 6.4–6.9 on an axis: the room once, then the paths, the cloud and the landmarks of any run."""

    def __init__(self, fast: FastFigure, ax, world, legend: str | None = "upper left"):
        self.ax = ax
        plot_map(world, ax=ax, route=False)
        self.cloud = fast.dynamic(ax.plot([], [], ".", color="tab:purple", ms=2, alpha=0.5, label="particles")[0])
        self.truth = fast.dynamic(ax.plot([], [], "-", color="tab:green", lw=2, label="truth")[0])
        self.estimate = fast.dynamic(ax.plot([], [], "--", color="tab:blue", lw=1.5, label="estimate")[0])
        self.landmarks = fast.dynamic(ax.plot([], [], "x", color="black", ms=6, mew=1.5, label="landmarks")[0])
        self.title = fast.dynamic(ax.title)
        ax.title.set_fontsize(9)
        if legend:
            ax.legend(loc=legend, fontsize=6)

    def set(self, run: BookRun, step: int | None = None, title: str = "") -> None:
        T = run.estimates.shape[0]
        last = T - 1 if step is None else int(step)
        if not 0 <= last < T:
            raise ValueError(f"step {step!r} is outside the run's {T} steps")
        cloud = run.particles[last] if len(run.particles) > last else np.zeros((0, 3))
        marks = run.landmarks[last] if len(run.landmarks) > last else np.zeros((0, 2))
        self.cloud.set_data(cloud[:, 0], cloud[:, 1])
        self.truth.set_data(run.truth[: last + 1, 0], run.truth[: last + 1, 1])
        self.estimate.set_data(run.estimates[: last + 1, 0], run.estimates[: last + 1, 1])
        self.landmarks.set_data(marks[:, 0], marks[:, 1])
        self.title.set_text(title)


class _ErrorArtists:
    """Panel (A) of Figs. 6.4–6.9 on an axis: position error (and heading error) of any run, failure windows shaded."""

    def __init__(self, fast: FastFigure, ax, heading: bool = True, windows: int = 2, top: float | None = None, head_top: float | None = None):
        self.fast, self.ax = fast, ax
        self.top, self.head_top = top, head_top  # fixed axis tops (a run above them gets its own)
        self.line = fast.dynamic(ax.plot([], [], "-", color="tab:blue", lw=1.5, label="position error (in)")[0])
        self.spans = [fast.dynamic(ax.axvspan(0, 1, color="tab:red", alpha=0.12, visible=False)) for _ in range(windows)]
        ax.set_xlabel("step")
        ax.set_ylabel("position error (in)")
        ax.grid(alpha=0.3)
        ax.title.set_fontsize(9)
        self.title = fast.dynamic(ax.title)
        self.heading = None
        if heading:
            tw = ax.twinx()
            self.heading = fast.dynamic(tw.plot([], [], "--", color=HEADING_COLOR, lw=0.8, alpha=0.9)[0])
            tw.set_ylabel("heading error (deg, dashed)", color=HEADING_COLOR, fontsize=8)
            tw.tick_params(axis="y", labelsize=7, colors=HEADING_COLOR)
            self.twin = tw

    def set(self, run: BookRun, step: int | None = None, shade=None, title: str = "") -> None:
        err = run.errors
        T = err.size
        last = T - 1 if step is None else int(step)
        steps = np.arange(last + 1)
        self.line.set_data(steps, err[: last + 1])
        # the limits come from the whole run, so an animation's axes stay put
        top = self.top if self.top is not None and err.max() <= self.top else nice_top(float(err.max()) * 1.1)
        xlim = (-0.5, T - 0.5)
        if tuple(self.ax.get_xlim()) != xlim or self.ax.get_ylim()[1] != top:
            self.ax.set_xlim(*xlim)
            self.ax.set_ylim(0, top)
            self.fast.invalidate()
        if self.heading is not None:
            deg = np.degrees(run.heading_errors)
            self.heading.set_data(steps, deg[: last + 1])
            htop = self.head_top if self.head_top is not None and deg.max() <= self.head_top else nice_top(float(deg.max()) * 1.1)
            if self.twin.get_ylim() != (0.0, htop):
                self.twin.set_ylim(0, htop)
                self.fast.invalidate()
        windows = _windows(shade)
        if len(windows) > len(self.spans):
            raise ValueError(f"this view shades at most {len(self.spans)} windows, got {len(windows)}")
        for k, span in enumerate(self.spans):
            if k < len(windows):
                a, b = windows[k]
                span.set_x(a - 0.5)
                span.set_width(b - a + 1)
            span.set_visible(k < len(windows))
        self.title.set_text(title)


def _run_title(run: BookRun, name: str | None = None) -> str:
    m = run.metrics
    return f"{run.name if name is None else name}: MSE {m['mse']:.2f} in², max {m['max_error']:.2f} in"


class _FastView:
    """A view drawn on a :class:`FastFigure` ``fast``: ``canvas`` is what a panel shows (:class:`msslam_teach.viz.pf_panels._Panel`)."""

    @property
    def canvas(self) -> FastFigure:
        return self.fast


class RunView(_FastView):
    """:func:`plot_run` as a figure drawn once and updated: error (A) and path (B) of any run, or of a run up to a step.

    One view serves the live FastSLAM panel (every redraw updates it), the
    panel's twin (every frame of a worker process) and the animation of a
    run (one frame per step; the background is drawn once for the whole
    run).
    """

    def __init__(self, world="default", figsize=(10, 3.8), heading: bool = True, top: float | None = None, head_top: float | None = None):
        self.world = load_map(world)
        self.fast = FastFigure(figsize)
        fig = self.fast.figure
        grid = fig.add_gridspec(1, 2, width_ratios=[1.5, 1], left=0.06, right=0.985, bottom=0.13, top=0.9, wspace=0.3 if heading else 0.15)
        self.error = _ErrorArtists(self.fast, fig.add_subplot(grid[0, 0]), heading=heading, top=top, head_top=head_top)
        self.path = _PathArtists(self.fast, fig.add_subplot(grid[0, 1]), self.world)

    @property
    def figure(self):
        return self.fast.figure

    def update(self, run: BookRun, title: str | None = None, step: int | None = None, shade=None, name: str | None = None) -> RunView:
        """Show ``run`` (up to ``step``): the error panel titled by ``name`` (the run's) and its MSE, the path panel by ``title``."""
        self.error.set(run, step=step, shade=shade, title=_run_title(run, name))
        self.path.set(run, step=step, title=run.name if title is None else title)
        return self


class FailureView(_FastView):
    """:func:`plot_failure` as a figure drawn once and updated: ``columns`` runs, path above error, failure windows shaded."""

    def __init__(self, world="default", columns: int = 2, size=(4.4, 6.4), top: float | None = None):
        self.world = load_map(world)
        self.columns = int(columns)
        self.fast = FastFigure((size[0] * self.columns, size[1]))
        fig = self.fast.figure
        grid = fig.add_gridspec(2, self.columns, height_ratios=[1.5, 1], left=0.06, right=0.99, bottom=0.08, top=0.95, hspace=0.32, wspace=0.28)
        self.paths, self.errors, self.fails = [], [], []
        for i in range(self.columns):
            path = _PathArtists(self.fast, fig.add_subplot(grid[0, i]), self.world, legend=None)
            self.fails.append(self.fast.dynamic(path.ax.plot([], [], "X", color="tab:red", ms=11, mec="black", label="sensor fails")[0]))
            path.ax.legend(loc="upper left", fontsize=6)
            self.paths.append(path)
            self.errors.append(_ErrorArtists(self.fast, fig.add_subplot(grid[1, i]), heading=False, top=top))

    @property
    def figure(self):
        return self.fast.figure

    def update(self, runs: dict) -> FailureView:
        if len(runs) != self.columns:
            raise ValueError(f"this view has {self.columns} columns, got {len(runs)} runs")
        for (label, run), path, error, fail in zip(runs.items(), self.paths, self.errors, self.fails):
            path.set(run, title=label)
            windows = []
            for first, last in run.failures.values():
                windows.append((int(first), run.errors.size - 1 if last is None else min(int(last), run.errors.size - 1)))
            f = [min(int(first), run.truth.shape[0] - 1) for first, _ in run.failures.values()]
            fail.set_data(run.truth[f, 0], run.truth[f, 1])
            m = run.metrics
            error.set(
                run, shade=windows or None, title=f"MSE before {m['mse_before']:.2f}, after {m['mse_after']:.2f} in²" if "mse_after" in m else _run_title(run)
            )
        return self


class KidnapView(_FastView):
    """:func:`plot_kidnap` as a figure drawn once and updated (Fig. C.3: the cloud after the detection, the whole run, the feature ratio)."""

    def __init__(self, world="default", figsize=(10, 6.8)):
        self.world = load_map(world)
        self.fast = FastFigure(figsize)
        fig = self.fast.figure
        grid = fig.add_gridspec(2, 2, height_ratios=[1.6, 1], left=0.07, right=0.98, bottom=0.08, top=0.95, hspace=0.3, wspace=0.15)
        self.after = _PathArtists(self.fast, fig.add_subplot(grid[0, 0]), self.world, legend=None)
        a = self.after.ax
        self.carried_from = self.fast.dynamic(a.plot([], [], "o", color="black", ms=7, mfc="none", mew=2, label="carried from")[0])
        self.carried_to = self.fast.dynamic(a.plot([], [], "s", color="tab:red", ms=7, mfc="none", mew=2, label="carried to")[0])
        a.legend(loc="upper left", fontsize=6)
        self.end = _PathArtists(self.fast, fig.add_subplot(grid[0, 1]), self.world, legend=None)
        c = self.ratio_ax = fig.add_subplot(grid[1, :])
        self.ratio = self.fast.dynamic(c.plot([], [], ".-", color="tab:blue", lw=1, ms=3, label="missed / expected")[0])
        self.threshold = self.fast.dynamic(c.plot([], [], "--", color="tab:red", lw=1, label="threshold")[0])
        self.kidnap = self.fast.dynamic(c.plot([], [], "-", color="black", lw=1.5, transform=c.get_xaxis_transform(), label="kidnapped")[0])
        self.detections = self.fast.dynamic(c.plot([], [], ":", color="tab:red", lw=2.5, transform=c.get_xaxis_transform(), label="detected")[0])
        c.set_ylim(-0.02, 1.02)
        c.set_xlabel("step")
        c.set_ylabel("feature ratio")
        c.grid(alpha=0.3)
        c.legend(loc="upper left", fontsize=6)
        c.title.set_fontsize(9)
        self.title = self.fast.dynamic(c.title)

    @property
    def figure(self):
        return self.fast.figure

    def update(self, run: BookRun) -> KidnapView:
        if run.monitor is None or run.kidnap is None:
            raise ValueError("KidnapView needs a run with a kidnapping (run_slam(..., kidnap=(step, route_step)))")
        dets = list(run.monitor.detections)
        k = run.kidnap[0]
        after = [d for d in dets if d >= k]
        show = after[0] if after else min(k, run.truth.shape[0] - 1)
        self.after.set(run, step=show, title=f"(A) step {show}: " + ("particles re-drawn from the joist + light map" if after else "no detection"))
        self.carried_from.set_data(run.truth[k - 1, :1], run.truth[k - 1, 1:2])
        self.carried_to.set_data(run.truth[k, :1], run.truth[k, 1:2])
        self.end.set(run, title=f"(B) end of route: MSE {run.metrics['mse']:.1f} in²")
        r = np.asarray(run.monitor.ratios, dtype=float)
        xlim = (-0.5, r.size - 0.5)
        if tuple(self.ratio_ax.get_xlim()) != xlim:
            self.ratio_ax.set_xlim(*xlim)
            self.fast.invalidate()
        self.ratio.set_data(np.arange(r.size), r)
        t = run.monitor.config.threshold
        self.threshold.set_data(list(xlim), [t, t])
        self.threshold.set_label(f"threshold {t:g}")
        self.kidnap.set_data([k, k], [0, 1])
        xs = np.array([[d, d, np.nan] for d in dets], dtype=float).ravel()
        ys = np.tile([0.0, 1.0, np.nan], len(dets))
        self.detections.set_data(xs, ys)
        m = run.metrics
        self.title.set_text(
            f"threshold {t:g}, {run.monitor.config.patience} consecutive steps, recovery map: {run.monitor.config.rule}. "
            f"Detected {m.get('steps_to_detect', float('nan')):g} steps after the kidnapping; "
            f"re-converged (< 5 in) after {m.get('steps_to_converge', float('nan')):g}; false alarms {m.get('false_alarms', 0)}"
        )
        return self


def example_weights(particles: int = 8, seed: int = 0) -> dict:
    """Made-up per-sensor weights for the fusion panel: IR abstains on two particles, light on one."""
    rng = np.random.default_rng(seed)
    x = np.linspace(-1.5, 1.5, particles)
    ir = np.exp(-0.5 * ((x - 0.4) / 0.5) ** 2)
    joist = np.where(np.abs(x + 0.2) < 0.8, 0.9, 0.1) + 0.05 * rng.random(particles)
    light = np.exp(-0.5 * ((x - 0.1) / 1.0) ** 2)
    ir[[0, 1]] = np.nan
    light[-1] = np.nan
    return {"ir": ir, "joist": joist, "light": light}


class _FusionArtists:
    """:func:`plot_fusion`'s bars on an axis, for fixed per-sensor weights: the rule, the table and the scaling change."""

    def __init__(self, fast: FastFigure, ax, weights: dict):
        self.fast, self.ax, self.weights = fast, ax, {k: np.asarray(v, dtype=float) for k, v in weights.items()}
        names = list(self.weights)
        P = len(next(iter(self.weights.values())))
        x = np.arange(P)
        width = 0.8 / (len(names) + 1)
        self.bars = {}
        for i, name in enumerate(names):
            self.bars[name] = ax.bar(
                x + i * width, np.zeros(P), width, color=SENSOR_COLORS.get(name, f"C{i}"), hatch=SENSOR_HATCHES.get(name), edgecolor="white", lw=0, label=name
            )
            for j in np.flatnonzero(np.isnan(self.weights[name])):
                ax.text(x[j] + i * width, 0.02, "NaN", rotation=90, fontsize=6, ha="center", va="bottom")
        self.scale = max(1, len(names))
        self.fused = ax.bar(x + len(names) * width, np.zeros(P), width, color="black", label=f"fused, share × {self.scale}")
        for container in (*self.bars.values(), self.fused):
            for rect in container:
                fast.dynamic(rect)
        ax.set_xticks(x + 0.4 - width / 2, [f"p{j}" for j in range(P)], fontsize=7)
        ax.legend(loc="upper right", fontsize=6)
        ax.title.set_fontsize(8)
        self.title = fast.dynamic(ax.title)
        self.normalize = None

    def set(self, rule: str, sensor_weights: dict | None, normalize: str):
        from msslam_teach.localization.fusion import fuse

        fused = fuse(self.weights, rule, sensor_weights, normalize)
        top_bar = 0.0
        for name, w in self.weights.items():
            top = np.nanmax(w) if np.any(np.isfinite(w)) and np.nanmax(w) > 0 else 1.0
            shown = np.nan_to_num(w / top if normalize == "max" else w, nan=0.0)
            for rect, h in zip(self.bars[name], shown):
                rect.set_height(h)
            top_bar = max(top_bar, float(shown.max()))
        total = np.nansum(fused)
        share = fused / total if total > 0 else fused
        heights = np.nan_to_num(share, nan=0.0) * self.scale
        for rect, h in zip(self.fused, heights):
            rect.set_height(h)
        top = nice_top(max(top_bar, float(heights.max())) * 1.25, floor=1.0)
        if self.ax.get_ylim() != (0.0, top) or self.normalize != normalize:
            self.ax.set_ylim(0, top)
            self.ax.set_ylabel("weight" + (" (each sensor / its max)" if normalize == "max" else ""))
            self.normalize = normalize
            self.fast.invalidate()
        self.title.set_text(f"fusion rule {rule!r}, weights {sensor_weights or 'all 1'}")
        return share


class FusionView(_FastView):
    """:func:`plot_fusion_panel` as a figure drawn once and updated."""

    def __init__(self, weights: dict | None = None, figsize=(8, 3)):
        self.fast = FastFigure(figsize)
        fig = self.fast.figure
        ax = fig.add_axes((0.08, 0.1, 0.9, 0.8))
        self.artists = _FusionArtists(self.fast, ax, example_weights() if weights is None else weights)
        self.share = None

    @property
    def figure(self):
        return self.fast.figure

    def update(self, fusion: str = "sum", ir_weight: float = 1.0, joist_weight: float = 1.0, light_weight: float = 1.0, normalize: str = "max") -> FusionView:
        self.share = self.artists.set(fusion, {"ir": ir_weight, "joist": joist_weight, "light": light_weight}, normalize)
        return self


def _show_png(output, png: bytes) -> None:
    """Put PNG bytes into an ``ipywidgets.Output`` as one display_data (as :func:`~msslam_teach.viz.widgets.show_figure` does)."""
    import base64

    data = base64.b64encode(png).decode("ascii")
    output.outputs = ({"output_type": "display_data", "data": {"image/png": data, "text/plain": "<Figure>"}, "metadata": {}},)
