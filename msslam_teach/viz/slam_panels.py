"""Plots for multi-sensor FastSLAM (thesis Figs. 6.4–6.13, C.1–C.3) and a widget panel.

Every function draws on an ``ax`` it is given (or a new one) and returns it;
:func:`slam_panel` runs one configuration and draws path and error side by
side, and :func:`slam_widget` wraps it in ipywidgets (sensor toggles, fusion
rule, sensor weights, odometry noise, particles) with
``continuous_update=False``.
"""

from __future__ import annotations

from msslam_teach.viz.widgets import static_interactive

import numpy as np

from msslam_teach.experiments.metrics import position_errors
from msslam_teach.viz.plots import plot_errors, plot_map, plot_particles, plot_paths


def _axes(ax=None, figsize=(5, 5)):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=figsize)
    return ax


def covariance_ellipse(mean, cov, nsigma: float = 2.0, points: int = 40) -> np.ndarray:
    """Outline ``(points, 2)`` of the ``nsigma`` ellipse of a 2-D Gaussian."""
    vals, vecs = np.linalg.eigh(np.asarray(cov, dtype=float))
    vals = np.maximum(vals, 0.0)
    t = np.linspace(0, 2 * np.pi, points)
    circle = np.stack([np.cos(t), np.sin(t)])
    return (np.asarray(mean)[:, None] + vecs @ (nsigma * np.sqrt(vals)[:, None] * circle)).T


def plot_landmarks(maps, particle: int = 0, ax=None, color="tab:purple", nsigma: float = 2.0):
    """One particle's landmark map: means and ``nsigma`` covariance ellipses (the IR map of §6.2.1)."""
    ax = _axes(ax)
    ok = maps.valid[particle]
    means, covs = maps.mean[particle][ok], maps.cov[particle][ok]
    if len(means):
        ax.plot(means[:, 0], means[:, 1], "x", color=color, ms=6, label="landmarks")
        for m, c in zip(means, covs):
            e = covariance_ellipse(m, c, nsigma)
            ax.plot(e[:, 0], e[:, 1], "-", color=color, lw=0.8)
    return ax


def plot_slam_run(run, world=None, ax=None, title=None, particles: bool = True, landmarks: bool = True):
    """The path panel of Figs. 6.4–6.9 (b): map, true and estimated path, the heaviest particle's landmarks.

    Parameters
    ----------
    run : SlamRun (or anything with ``estimates``, ``truth`` and ``slam``)
    world : WorldMap, optional
        Defaults to the filter's world.
    """
    ax = _axes(ax)
    slam = getattr(run, "slam", None)
    world = world or getattr(slam, "world", None)
    if world is not None:
        plot_map(world, ax=ax, corners=True)
    plot_paths(run.truth, run.estimates, ax=ax)
    if slam is not None and particles and hasattr(slam, "particles"):
        plot_particles(slam.particles.poses, ax=ax)
    if slam is not None and landmarks and hasattr(slam, "sensors") and "ir" in slam.sensors:
        best = int(np.argmax(slam.particles.log_w))
        plot_landmarks(slam.sensors["ir"].maps, best, ax=ax)
    if title:
        ax.set_title(title)
    ax.legend(loc="upper right", fontsize=7)
    return ax


def plot_error_curves(runs: dict, ax=None, marks: dict | None = None):
    """The error panel of Figs. 6.4–6.9 (a) for several runs: ``{label: run}``.

    ``marks`` ``{label: step}`` draws a vertical line (a failure, a kidnapping).
    """
    ax = _axes(ax, figsize=(6, 3))
    for i, (label, run) in enumerate(runs.items()):
        plot_errors(position_errors(run.estimates, run.truth), ax=ax, label=label)
        ax.get_lines()[-1].set_linestyle(("-", "--", ":", "-.")[i % 4])
    for label, step in (marks or {}).items():
        ax.axvline(step + 1, color="gray", ls="--", lw=1)
        ax.text(step + 1, ax.get_ylim()[1] * 0.95, f" {label}", fontsize=8, va="top")
    ax.legend(fontsize=8)
    return ax


def plot_table(out: dict, metric: str = "mse", ax=None):
    """A table of :func:`msslam_teach.slam.experiments.table` as bars: mean with 95% CI, seeds as dots, the thesis' run as a diamond."""
    ax = _axes(ax, figsize=(7, 3.5))
    rows = out["rows"]
    names = list(rows)
    x = np.arange(len(names))
    means = np.array([rows[n]["summary"][metric]["mean"] for n in names])
    lo = np.array([rows[n]["summary"][metric]["ci_low"] for n in names])
    hi = np.array([rows[n]["summary"][metric]["ci_high"] for n in names])
    ax.bar(x, means, color="tab:blue", alpha=0.5, label=f"mean over {len(out['config']['seeds'])} seeds")
    ax.errorbar(x, means, yerr=[means - lo, hi - means], fmt="none", color="black", capsize=4, label="95% CI")
    for i, n in enumerate(names):
        v = rows[n]["values"][metric]
        ax.plot(np.full(len(v), i) + np.linspace(-0.25, 0.25, len(v)), v, ".", color="tab:blue", ms=3)
        th = rows[n]["thesis"].get(metric)
        if th is not None:
            ax.plot([i], [th], "D", color="tab:red", label="thesis (one run)" if i == 0 else None)
    ax.set_xticks(x)
    ax.set_xticklabels([rows[n]["label"] for n in names], rotation=20, ha="right", fontsize=8)
    ax.set_ylabel(metric)
    ax.set_title(f"Table {out['config']['table']}, fusion {out['config']['fusion']}")
    ax.legend(fontsize=8)
    return ax


def plot_kidnap(run, ax=None):
    """Fig. C.3 as an error curve: the kidnapping, the detections and the feature ratio."""
    ax = _axes(ax, figsize=(6, 3))
    err = position_errors(run.estimates, run.truth)
    plot_errors(err, ax=ax, label="position error")
    kid = run.experiment.kidnap
    if kid is not None:
        ax.axvline(kid[0] + 1, color="tab:red", ls="--", label="kidnapped")
    if run.monitor is not None:
        for i, d in enumerate(run.monitor.detections):
            ax.axvline(d + 1, color="tab:green", ls=":", label="detected" if i == 0 else None)
        ax2 = ax.twinx()
        ax2.plot(np.arange(1, len(run.monitor.ratios) + 1), run.monitor.ratios, color="gray", lw=0.8, alpha=0.7)
        ax2.axhline(run.monitor.config.threshold, color="gray", ls=":", lw=0.8)
        ax2.set_ylim(0, 1.05)
        ax2.set_ylabel("missed / expected features")
    ax.legend(fontsize=8, loc="upper left")
    return ax


def plot_training(result, axes=None):
    """Figs. 6.11–6.12: the drawn training samples, the learned joist map, the learning curve."""
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(1, 3, figsize=(14, 4))
    a1, a2, a3 = axes
    s = result.samples
    a1.scatter(s.xy[:, 0], s.xy[:, 1], c=s.readings, cmap="coolwarm", s=4)
    a1.set_title(f"{len(s)} training samples (colour: joist reading)")
    a1.set_aspect("equal")
    grid = result.joist_map.grid()
    im = a2.imshow(grid, origin="lower", extent=(0, s.size[0], 0, s.size[1]), cmap="coolwarm", vmin=-1, vmax=1)
    a2.set_title("learned joist map (1-D bins)")
    a2.figure.colorbar(im, ax=a2, fraction=0.046)
    curve = np.asarray(result.train.curve)
    for i, label in enumerate(("training", "validation", "test")):
        if curve.shape[1] > i:
            a3.plot(curve[:, i], label=label)
    a3.set_xlabel("epoch")
    a3.set_ylabel("mean squared error")
    a3.legend(fontsize=8)
    return axes


def plot_two_hypotheses(case: dict, ax=None):
    """The posterior of :func:`~msslam_teach.slam.ekf_slam.two_hypothesis_case`: particles against one Gaussian."""
    ax = _axes(ax, figsize=(6, 3))
    ys = case["particles"][:, 1]
    w = case["weights"]
    bins = np.arange(ys.min() - 1, ys.max() + 2, 1.0)
    ax.hist(ys, bins=bins, weights=w, density=True, color="tab:purple", alpha=0.6, label="particles (FastSLAM)")
    g = np.linspace(bins[0], bins[-1], 400)
    for mean, sigma, style, label in ((case["gaussian_mean"], case["gaussian_sigma"], "-", "best single Gaussian"), (case["ekf_mean"], case["ekf_sigma"], "--", "EKF after the reading")):
        ax.plot(g, np.exp(-0.5 * ((g - mean) / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi)), style, color="black", label=label)
    for m in case["modes"]:
        ax.axvline(m, color="tab:brown", lw=3, alpha=0.4)
    ax.axvline(case["truth"][1], color="tab:green", ls=":", label="true position")
    ax.set_xlabel("y (in)")
    ax.set_ylabel("density")
    ax.legend(fontsize=7)
    return ax


def slam_panel(ir: bool = True, joist: bool = True, light: bool = True, fusion: str = "product", particles: int = 100, seed: int = 0,
               ir_weight: float = 1.0, joist_weight: float = 1.0, light_weight: float = 1.0, encoder_sigma: float = 1.0, axes=None):
    """Run FastSLAM with the chosen sensors and settings and draw path and error (the widget's plot).

    Parameters
    ----------
    ir, joist, light : bool
        Sensor toggles (the thesis' "one line" sensor list).
    fusion : str
    particles : int
    seed : int
    ir_weight, joist_weight, light_weight : float
        The central sensor weight table.
    encoder_sigma : float
        Odometry noise of the simulated robot (and of the filter's motion model), in per 5 in.

    Returns
    -------
    (axes, SlamRun)
    """
    from msslam_teach.localization.motion import MotionNoise
    from msslam_teach.sim.config import NoiseConfig
    from msslam_teach.experiments.slam_runs import run_slam as run_experiment
    from msslam_teach.slam.experiments import SlamExperiment

    sensors = tuple(s for s, on in (("ir", ir), ("joist", joist), ("light", light)) if on)
    exp = SlamExperiment("panel", "+".join(sensors) or "none", sensors)
    run = run_experiment(exp, int(seed), int(particles), fusion, noise=NoiseConfig(encoder_sigma=float(encoder_sigma)),
                         sensor_weights={"ir": float(ir_weight), "joist": float(joist_weight), "light": float(light_weight)},
                         motion=MotionNoise(encoder_sigma=max(float(encoder_sigma), 1e-3)))
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    m = run.metrics
    plot_slam_run(run, ax=axes[0], title=f"{exp.label}: MSE {m['mse']:.1f} in², max {m['max_error']:.1f} in")
    plot_error_curves({exp.label: run}, ax=axes[1])
    return axes, run


def slam_widget():
    """ipywidgets controls over :func:`slam_panel` (``continuous_update=False``)."""
    import ipywidgets as widgets
    import matplotlib.pyplot as plt

    def show(**kw):
        axes, _ = slam_panel(**kw)
        return axes[0].figure

    controls = dict(
        ir=widgets.Checkbox(value=True, description="IR (distance)"),
        joist=widgets.Checkbox(value=True, description="joist"),
        light=widgets.Checkbox(value=True, description="light"),
        fusion=widgets.Dropdown(options=["product", "sum", "mean", "median"], value="product", description="fusion"),
        particles=widgets.IntSlider(value=100, min=10, max=500, step=10, description="particles", continuous_update=False),
        seed=widgets.IntSlider(value=0, min=0, max=19, description="seed", continuous_update=False),
        ir_weight=widgets.FloatSlider(value=1.0, min=0.0, max=2.0, step=0.1, description="IR weight", continuous_update=False),
        joist_weight=widgets.FloatSlider(value=1.0, min=0.0, max=2.0, step=0.1, description="joist weight", continuous_update=False),
        light_weight=widgets.FloatSlider(value=1.0, min=0.0, max=2.0, step=0.1, description="light weight", continuous_update=False),
        encoder_sigma=widgets.FloatSlider(value=1.0, min=0.1, max=2.0, step=0.1, description="encoder σ", continuous_update=False),
    )
    return static_interactive(show, **controls)


def _change_widget(panel, k: int) -> None:
    seed = next(c for c in panel.children if getattr(c, "description", "") == "seed")
    seed.value = 1 + k


# live redraws timed by ``msslam-teach bench --only panels``
REDRAW_CASES = [("slam_widget", slam_widget, _change_widget)]
