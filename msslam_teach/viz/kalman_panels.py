"""Figures and widget panels of the book chapter *Gaussian filters*.

Two figures, each built once and redrawn in place (the fixed part rendered
once by :class:`~msslam_teach.viz.plots.InPlaceCanvas`, the moving artists
updated with new data):

* :class:`KF1DFigure` — the 1-D Kalman filter on a straight drive: left, the
  error of the readings (grey crosses), of dead reckoning (dotted orange) and
  of the filter (solid blue) with its ±2σ band (shaded, dashed edges); right,
  the gain of each step (solid, circles) settling to its closed-form steady
  state (dashed). :func:`kf1d_panel` puts the encoder and reading noise on
  sliders; :func:`kf1d_twin` is its kernel-free twin.
* :class:`EKFFigure` — EKF localization in the default room with its corners
  as landmarks: left, the landmarks used (red squares), the true route (solid
  green), one run's estimate (dashed blue) and its 2σ position ellipses
  (dotted); right, the NEES averaged over the runs (solid, circles) against
  its 95% chi-square band (shaded, dashed edges) and its expected value 3
  (dotted). :func:`ekf_panel` puts the landmark count, the reading noise and
  the filter's assumed R on controls; :func:`ekf_twin` is its twin.

Every plain drawing function (:func:`plot_kf1d`, :func:`plot_ekf`) returns
the figure and what it drew, for the book's static figures and the tests.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from msslam_teach.localization import kalman
from msslam_teach.viz.plots import nice_bound


def _live_box(controls: dict, layout, figure):
    """The live panel: ``layout`` of ``controls`` over an output that ``figure.update`` redraws in place.

    The box has ``controls``, ``output``, ``redraws`` (a count), ``result``
    (the last update's figures) and ``figure``.
    """
    import ipywidgets as w

    output = w.Output()
    box = w.VBox([layout, output])
    box.controls, box.output, box.redraws, box.result, box.figure = controls, output, 0, None, figure

    def redraw(change=None):
        box.result = figure.update(**{k: c.value for k, c in controls.items()})
        box.redraws += 1
        figure.canvas.show(output)

    for c in controls.values():
        c.observe(redraw, names="value")
    redraw()
    return box


def _new_figure(figsize):
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, dpi=80)


# ---------------------------------------------------------------------------
# the chapter's static figures
# ---------------------------------------------------------------------------
def plot_gaussian_update(prior_mean: float = 0.0, prior_var: float = 9.0, z: float = 4.0, meas_var: float = 4.0, ax=None):
    """Prior (dashed), likelihood of the reading (dotted) and their normalized product (solid).

    Returns
    -------
    fig, dict
        ``mean``, ``var``, ``gain`` and ``scale`` (the product's normalizer)
        from :func:`~msslam_teach.localization.kalman.gaussian_product`.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 3.2))
        fig.subplots_adjust(left=0.09, right=0.98, bottom=0.17, top=0.9)
    fig = ax.figure
    mean, var, scale = kalman.gaussian_product(prior_mean, prior_var, z, meas_var)
    sd = np.sqrt(max(prior_var, meas_var))
    x = np.linspace(min(prior_mean, z) - 4 * sd, max(prior_mean, z) + 4 * sd, 801)
    ax.plot(x, kalman.gaussian_pdf(x, prior_mean, prior_var), "--", color="tab:orange", lw=2, label=f"prior N({prior_mean:g}, {prior_var:g})")
    ax.plot(x, kalman.gaussian_pdf(x, z, meas_var), ":", color="tab:purple", lw=2.2, label=f"likelihood of z = {z:g} (σ² = {meas_var:g})")
    ax.plot(x, kalman.gaussian_pdf(x, mean, var), "-", color="tab:blue", lw=2.2, label=f"posterior N({float(mean):.2f}, {float(var):.2f})")
    ax.plot(
        x,
        kalman.gaussian_pdf(x, prior_mean, prior_var) * kalman.gaussian_pdf(x, z, meas_var),
        "-.",
        color="0.4",
        lw=1.2,
        label=f"product before normalizing (× 1/{float(scale):.3f})",
    )
    for m, style in ((prior_mean, "--"), (z, ":"), (float(mean), "-")):
        ax.axvline(m, color="0.6", lw=0.8, ls=style)
    ax.set_xlabel("position x (in)")
    ax.set_ylabel("density (1/in)")
    ax.legend(fontsize=7.5, loc="upper left")
    ax.grid(alpha=0.3)
    return fig, {"mean": float(mean), "var": float(var), "gain": float(prior_var / (prior_var + meas_var)), "scale": float(scale)}


def plot_belief_ellipses(beliefs, ax=None, xlabel: str = "position (in)", ylabel: str = "velocity (in/step)"):
    """2σ ellipses of 2-D beliefs: ``beliefs`` is a list of ``(label, mean (2,), cov (2, 2), style)``.

    ``style`` is a matplotlib line style (``"-"``, ``"--"``, ``":"``), so a
    reader tells the beliefs apart without colour.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 3.6))
        fig.subplots_adjust(left=0.1, right=0.98, bottom=0.15, top=0.95)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (label, mean, cov, style) in enumerate(beliefs):
        seg = ellipse_segments([mean], [cov])[0]
        ax.plot(seg[:, 0], seg[:, 1], style, color=colors[k % len(colors)], lw=1.8, label=label)
        ax.plot([mean[0]], [mean[1]], "o+x^sv"[k % 6], color=colors[k % len(colors)], ms=6)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7.5, loc="best")
    return ax.figure


def plot_ekf_errors(sim, result, run: int = 0):
    """One run's error in x, y and θ against the step, with the filter's ±2σ (shaded, dashed edges).

    Returns
    -------
    fig, dict
        ``inside``: the fraction of steps each of x, y, θ lies within its 2σ.
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 5.2), sharex=True)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.09, top=0.97, hspace=0.12)
    steps = np.arange(sim.steps + 1)
    inside = []
    for i, (ax, name, unit) in enumerate(zip(axes, ("x", "y", "θ"), ("in", "in", "rad"))):
        e = result.error[run, :, i]
        two = 2 * np.sqrt(result.cov[run, :, i, i])
        ax.fill_between(steps, -two, two, color="tab:blue", alpha=0.18, lw=0)
        ax.plot(steps, two, "--", color="tab:blue", lw=0.9, label="±2σ the filter reports")
        ax.plot(steps, -two, "--", color="tab:blue", lw=0.9)
        ax.plot(steps, e, "-o", color="black", ms=2.5, lw=1.2, label="error of the estimate")
        ax.axhline(0, color="0.5", lw=0.6)
        ax.set_ylabel(f"{name} error ({unit})")
        ax.grid(alpha=0.3)
        inside.append(float(np.mean(np.abs(e) <= two)))
    axes[0].legend(fontsize=7.5, loc="upper right", ncol=2)
    axes[-1].set_xlabel("step (5 in each)")
    return fig, {"inside": inside}


def plot_consistency(checks: dict):
    """Average NEES (left) and NIS per reading (right) against their 95% bands, for several filters.

    Parameters
    ----------
    checks : dict
        ``{label: (nees ConsistencyCheck, nis ConsistencyCheck)}``, up to
        three filters, drawn solid, dashed and dotted with circle, square and
        triangle markers.
    """
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.9))
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.13, top=0.91, wspace=0.2)
    styles = (("-", "o", "tab:blue"), ("--", "s", "tab:red"), (":", "^", "tab:green"))
    for ax, which, dof, title in ((a1, 0, 3, "NEES, averaged over runs (3 degrees of freedom)"), (a2, 1, 2, "NIS per landmark reading (2 degrees of freedom)")):
        first = next(iter(checks.values()))[which]
        steps = np.arange(first.average.size) + (0 if which == 0 else 1)
        ax.fill_between(steps, first.lo, first.hi, color="0.5", alpha=0.25, lw=0, label="95% band (consistent filter)")
        ax.plot(steps, np.full(steps.size, dof), ":", color="black", lw=1.2, label=f"expected value {dof}")
        for (label, pair), (ls, marker, color) in zip(checks.items(), styles):
            c = pair[which]
            ax.plot(steps, c.average, ls, marker=marker, ms=3, color=color, lw=1.3, label=f"{label}: in band at {100 * c.inside:.0f}% of steps")
        ax.set_yscale("log")
        ax.set_xlabel("step (5 in each)")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="upper left")
    return fig


# ---------------------------------------------------------------------------
# the 1-D Kalman filter
# ---------------------------------------------------------------------------
class KF1DFigure:
    """The 1-D filter's errors and gains, redrawn in place.

    Parameters
    ----------
    steps : int
        Length of the drive (5-in steps).
    blit : bool
        Render the fixed part once (the live panel); False renders all of it
        every time, so the figure saves with ``savefig`` (the twin's frames).
    """

    def __init__(self, steps: int = 40, blit: bool = True):
        from msslam_teach.viz.plots import InPlaceCanvas

        self.steps = int(steps)
        self.fig = _new_figure((10, 3.8))
        self.ax_err, self.ax_gain = self.fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.6, 1]})
        self.fig.subplots_adjust(left=0.075, right=0.98, bottom=0.14, top=0.9, wspace=0.22)
        self.canvas = InPlaceCanvas(self.fig, blit=blit)
        t = np.arange(1, self.steps + 1)
        ax = self.ax_err
        self.band = ax.fill_between(t, -np.ones_like(t), np.ones_like(t), color="tab:blue", alpha=0.18, lw=0, label="filter ±2σ")
        (self.band_hi,) = ax.plot(t, np.ones_like(t), "--", color="tab:blue", lw=0.8)
        (self.band_lo,) = ax.plot(t, -np.ones_like(t), "--", color="tab:blue", lw=0.8)
        (self.readings,) = ax.plot(t, np.zeros_like(t), "x", color="0.45", ms=5, label="reading − truth")
        (self.dead,) = ax.plot(t, np.zeros_like(t), ":", color="tab:orange", lw=2, label="dead reckoning − truth")
        (self.est,) = ax.plot(t, np.zeros_like(t), "-", color="tab:blue", lw=2, label="filter − truth")
        ax.axhline(0.0, color="black", lw=0.6)
        ax.set_xlim(0, self.steps + 1)
        ax.set_xlabel("step (5 in each)")
        # the y axis moves (its limit follows the noise): its label is figure text, drawn once
        self.fig.text(0.012, 0.52, "error (in)", rotation=90, va="center", ha="left")
        ax.legend(loc="upper left", fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
        ax2 = self.ax_gain
        (self.gain,) = ax2.plot(t, np.zeros_like(t), "-o", color="tab:blue", ms=3, lw=1.2, label="gain K of each step")
        (self.gain_inf,) = ax2.plot([0, self.steps + 1], [0, 0], "--", color="black", lw=1.2, label="steady state K∞")
        ax2.set_xlim(0, self.steps + 1)
        ax2.set_ylim(0, 1)
        ax2.set_xlabel("step")
        ax2.set_ylabel("Kalman gain")
        ax2.legend(loc="upper right", fontsize=7)
        ax2.grid(alpha=0.3)
        self.canvas.moving(ax.yaxis, self.band, self.band_hi, self.band_lo, self.readings, self.dead, self.est, self.gain, self.gain_inf, ax.title, ax2.title)
        self.result = None

    def update(self, encoder_sigma: float = 1.0, reading_sigma: float = 1.0, seed: int = 0) -> dict:
        """Simulate one drive, filter it and redraw; returns what was drawn (see :func:`plot_kf1d`)."""
        line = kalman.simulate_line(self.steps, encoder_sigma, reading_sigma, runs=1, seed=seed)
        run = line.filter()
        _, k_inf, post_inf = kalman.steady_state_1d(encoder_sigma**2, reading_sigma**2)
        t = np.arange(1, self.steps + 1)
        err = run.mean[0] - line.truth[0]
        two = 2.0 * run.sigma[0]
        dead = line.start_estimate[0] + np.cumsum(line.moves[0]) - line.truth[0]
        self.band.set_data(t, -two, two)
        self.band_hi.set_ydata(two)
        self.band_lo.set_ydata(-two)
        self.readings.set_ydata(line.readings[0] - line.truth[0])
        self.dead.set_ydata(dead)
        self.est.set_ydata(err)
        self.gain.set_ydata(run.gain[0])
        self.gain_inf.set_ydata([float(k_inf)] * 2)
        lim = nice_bound(1.1 * max(np.abs(line.readings[0] - line.truth[0]).max(), np.abs(dead).max(), two.max()))
        self.ax_err.set_ylim(-lim, lim)
        inside = float(np.mean(np.abs(err) <= two))
        self.ax_err.set_title(
            f"encoder σ {encoder_sigma:g} in, reading σ {reading_sigma:g} in: filter within its 2σ band at {100 * inside:.0f}% of steps", fontsize=9
        )
        self.ax_gain.set_title(f"K∞ = {float(k_inf):.2f}, steady σ = {float(np.sqrt(post_inf)):.2f} in", fontsize=9)
        self.result = {
            "line": line,
            "run": run,
            "gain_inf": float(k_inf),
            "sigma_inf": float(np.sqrt(post_inf)),
            "inside": inside,
            "rms_filter": float(np.sqrt(np.mean(err**2))),
            "rms_reading": float(np.sqrt(np.mean((line.readings[0] - line.truth[0]) ** 2))),
            "final_dead": float(abs(dead[-1])),
        }
        return self.result

    def png(self) -> bytes:
        return self.canvas.png()


def plot_kf1d(encoder_sigma: float = 1.0, reading_sigma: float = 1.0, seed: int = 0, steps: int = 40):
    """The 1-D filter figure for one drive; returns ``(fig, result)``.

    ``result`` holds the simulated ``line`` (:class:`~msslam_teach.localization.kalman.LineRuns`),
    the filter ``run``, the closed-form ``gain_inf`` and ``sigma_inf``, the
    fraction of steps ``inside`` the 2σ band and the RMS errors of the filter
    and of the readings.
    """
    f = KF1DFigure(steps, blit=False)
    return f.fig, f.update(encoder_sigma, reading_sigma, seed)


_KF1D_FIGURES: dict = {}


def draw_kf1d_frame(encoder_sigma: float = 1.0, reading_sigma: float = 1.0, seed: int = 0, steps: int = 40):
    """One frame of :func:`kf1d_twin`, encoded, with its alt text.

    One :class:`KF1DFigure` per process is redrawn for every frame, as the
    live panel does (axes, labels and legends rendered once).

    Returns
    -------
    msslam_teach.viz.twin.Frame
    """
    from msslam_teach.viz.plots import encode_frame

    f = _KF1D_FIGURES.get(steps)
    if f is None:
        f = _KF1D_FIGURES[steps] = KF1DFigure(steps)
    result = f.update(encoder_sigma, reading_sigma, seed)
    return encode_frame(f.canvas, describe_kf1d({"encoder_sigma": encoder_sigma, "reading_sigma": reading_sigma}, (f.fig, result)))


def describe_kf1d(values: dict, result) -> str:
    """Alt text of one 1-D filter frame."""
    r = result[1]
    return (
        f"Left: errors over {len(r['run'].mean[0])} steps with encoder σ {values['encoder_sigma']:g} in and reading σ "
        f"{values['reading_sigma']:g} in: readings as grey crosses scattered about zero (RMS {r['rms_reading']:.2f} in), dead "
        f"reckoning as a dotted orange line drifting to {r['final_dead']:.1f} in, and the filter as a solid blue line (RMS "
        f"{r['rms_filter']:.2f} in) inside its shaded ±2σ band at {100 * r['inside']:.0f}% of steps. Right: the gain of each "
        f"step falling from the first step and settling on the dashed steady-state line K∞ = {r['gain_inf']:.2f}."
    )


def kf1d_panel(encoder_sigma: float = 1.0, reading_sigma: float = 1.0, seed: int = 0, steps: int = 40):
    """Sliders for the 1-D filter (encoder σ, reading σ, seed); returns an ``ipywidgets.VBox``.

    The box has ``controls``, ``output``, ``redraws`` (a count), ``result``
    (the last :meth:`KF1DFigure.update`) and ``figure``.
    """
    import ipywidgets as w

    style = dict(continuous_update=False, style={"description_width": "9em"}, layout=w.Layout(width="26em"))
    controls = {
        "encoder_sigma": w.FloatSlider(value=encoder_sigma, min=0.0, max=max(4.0, encoder_sigma), step=0.05, description="encoder σ (in)", **style),
        "reading_sigma": w.FloatSlider(value=reading_sigma, min=0.1, max=max(6.0, reading_sigma), step=0.05, description="reading σ (in)", **style),
        "seed": w.IntSlider(value=seed, min=0, max=50, description="seed", **style),
    }
    layout = w.HBox([w.VBox([controls["encoder_sigma"], controls["reading_sigma"]]), controls["seed"]])
    return _live_box(controls, layout, KF1DFigure(steps))


KF1D_ENCODER = (0.25, 0.5, 1.0, 2.0)
KF1D_READING = (0.5, 1.0, 2.0, 4.0)


def kf1d_twin(seed: int = 0, steps: int = 40):
    """The twin of :func:`kf1d_panel`: 4 encoder × 4 reading noise levels around the thesis' 1 in."""
    from msslam_teach.viz.twin import Twin, slider

    return Twin(
        draw_kf1d_frame,
        [
            slider("encoder_sigma", KF1D_ENCODER, "encoder σ (motion noise)", default=1.0, unit="in"),
            slider("reading_sigma", KF1D_READING, "reading σ (measurement noise)", default=1.0, unit="in"),
        ],
        fixed={"seed": seed, "steps": steps},
        describe=describe_kf1d,
        title="1-D Kalman filter",
        jobs=1,  # 16 cheap frames: drawing them here beats starting worker processes
    )


# ---------------------------------------------------------------------------
# EKF localization in the room
# ---------------------------------------------------------------------------
@lru_cache(maxsize=8)
def _odometry(world: str, runs: int, seed: int, encoder_sigma: float, gyro_sigma: float):
    """The simulator's runs of the route with no landmark readings (deterministic, so cached).

    The odometry does not depend on the landmarks or their noise, so a panel
    that changes those reuses it; the readings are drawn again each time.
    """
    from msslam_teach.experiments import kalman_runs
    from msslam_teach.simconfig import NoiseConfig

    noise = NoiseConfig(encoder_sigma=encoder_sigma, gyro_sigma=gyro_sigma)
    base = kalman_runs.simulate_landmark_runs(world, landmarks=kalman.corner_landmarks(world, 1), runs=runs, seed=seed, noise=noise)
    for a in (base.truth, base.turns, base.drives, base.start_estimate, base.initial_cov):
        a.setflags(write=False)
    return base


@lru_cache(maxsize=16)
def _geometry(world: str, runs: int, seed: int, encoder_sigma: float, gyro_sigma: float, landmarks: int):
    """The landmarks, their true range-bearing and visibility along the runs' true paths (deterministic, so cached)."""
    from msslam_teach.world.builtin import load_map

    base = _odometry(world, runs, seed, encoder_sigma, gyro_sigma)
    marks = kalman.corner_landmarks(world, landmarks)
    z_true, _ = kalman.range_bearing(base.truth[:, 1:], marks)
    seen = kalman.landmark_visibility(base.truth[:, 1:], marks, load_map(world).walls)
    for a in (marks, z_true, seen):
        a.setflags(write=False)
    return marks, z_true, seen


def ekf_runs(
    landmarks: int = 11,
    noise_scale: float = 1.0,
    r_factor: float = 1.0,
    runs: int = 20,
    seed: int = 0,
    world: str = "default",
    encoder_sigma: float = 1.0,
    gyro_sigma: float = 0.005,
):
    """Simulate and filter ``runs`` runs of the route with ``landmarks`` of the room's corners.

    Parameters
    ----------
    landmarks : int
        How many corners (:func:`~msslam_teach.localization.kalman.corner_landmarks`).
    noise_scale : float
        The readings' noise is ``noise_scale × (1.5 in, 0.04 rad)``.
    r_factor : float
        The filter assumes ``r_factor × R`` (1: the truth; 0.1: over-confident).
    runs, seed : int
    world : str
    encoder_sigma, gyro_sigma : float
        Odometry noise, simulated and assumed (§3.3.1).

    Returns
    -------
    sim : LandmarkRuns
    result : EKFLocalizationResult
    check : ConsistencyCheck
        The NEES test over the runs.
    """
    from dataclasses import replace

    from msslam_teach.localization.motion import MotionNoise

    if float(noise_scale) <= 0 or not np.isfinite(noise_scale):
        raise ValueError(f"noise_scale must be a finite number > 0, got {noise_scale!r}")
    from msslam_teach.world.geometry import wrap_angle

    key = (world, int(runs), int(seed), float(encoder_sigma), float(gyro_sigma))
    base = _odometry(*key)
    marks, z_true, seen = _geometry(*key, int(landmarks))
    rs, bs = 1.5 * float(noise_scale), 0.04 * float(noise_scale)
    rng = np.random.default_rng([int(seed), int(landmarks), 77])
    z = z_true + rng.standard_normal(z_true.shape) * np.array([rs, bs])
    z[..., 1] = wrap_angle(z[..., 1])
    sim = replace(base, landmarks=marks, z=z, seen=seen, range_sigma=rs, bearing_sigma=bs)
    config = kalman.EKFLocalizationConfig(
        motion=MotionNoise(encoder_sigma=encoder_sigma, gyro_sigma=gyro_sigma),
        range_sigma=rs,
        bearing_sigma=bs,
        initial_sigma=tuple(np.sqrt(np.diag(base.initial_cov))),
    ).scaled_R(r_factor)
    result = kalman.run_ekf_localization(sim, config)
    return sim, result, kalman.consistency(result.nees, 3)


def ellipse_segments(means, covs, k: float = 2.0, points: int = 33) -> np.ndarray:
    """Outlines of the ``k``-σ ellipses of 2-D Gaussians, ``(E, points, 2)`` (for a LineCollection)."""
    means = np.asarray(means, dtype=float).reshape(-1, 2)
    covs = np.asarray(covs, dtype=float).reshape(-1, 2, 2)
    vals, vecs = np.linalg.eigh(covs)
    a = np.linspace(0, 2 * np.pi, points)
    circle = np.stack([np.cos(a), np.sin(a)], axis=0)  # (2, points)
    scaled = vecs * (k * np.sqrt(np.maximum(vals, 0.0)))[:, None, :]  # columns scaled
    return means[:, None, :] + np.swapaxes(scaled @ circle, -1, -2)


R_FACTORS = (1.0, 0.1, 10.0)
R_TEXTS = ("the true R", "R ÷ 10 (over-confident)", "R × 10 (too cautious)")


class EKFFigure:
    """The EKF localization figure, built once and redrawn in place.

    Parameters
    ----------
    world : str
    every : int
        Draw a 2σ ellipse every ``every`` steps.
    blit : bool
    """

    def __init__(self, world: str = "default", every: int = 4, blit: bool = True):
        from matplotlib.collections import LineCollection

        from msslam_teach.viz.plots import InPlaceCanvas, plot_map
        from msslam_teach.world.builtin import load_map

        self.world_name = world
        self.world = load_map(world)
        self.every = int(every)
        self.fig = _new_figure((10, 4.3))
        self.ax_map, self.ax_nees = self.fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.25]})
        self.fig.subplots_adjust(left=0.06, right=0.98, bottom=0.12, top=0.91, wspace=0.2)
        self.canvas = InPlaceCanvas(self.fig, blit=blit)
        plot_map(self.world, ax=self.ax_map, joists=False, corners=False, beacon=False, route=False)
        ax = self.ax_map
        (self.all_corners,) = ax.plot(self.world.corners[:, 0], self.world.corners[:, 1], "s", mfc="none", mec="0.6", ms=6, label="unused corner")
        (self.marks,) = ax.plot([], [], "s", color="tab:red", mec="black", ms=7, label="landmark")
        (self.truth,) = ax.plot([], [], "-", color="tab:green", lw=2.2, label="true path")
        (self.est,) = ax.plot([], [], "--", color="tab:blue", lw=1.4, label="estimate (run 1)")
        self.ellipses = LineCollection([], colors="tab:blue", linestyles=":", linewidths=1.1, label="2σ ellipse")
        ax.add_collection(self.ellipses)
        ax.legend(
            handles=[self.marks, self.all_corners, self.truth, self.est, self.ellipses], loc="center", bbox_to_anchor=(0.68, 0.68), fontsize=6.5, framealpha=0.9
        )
        ax2 = self.ax_nees
        self.band = ax2.fill_between([0, 1], [1, 1], [2, 2], color="0.5", alpha=0.25, lw=0, label="95% band of the average")
        (self.band_hi,) = ax2.plot([], [], "--", color="0.3", lw=0.9)
        (self.band_lo,) = ax2.plot([], [], "--", color="0.3", lw=0.9)
        (self.expected,) = ax2.plot([], [], ":", color="black", lw=1.3, label="expected value 3")
        (self.nees,) = ax2.plot([], [], "-o", color="tab:blue", ms=3, lw=1.3, label="NEES averaged over runs")
        ax2.set_yscale("log")
        ax2.set_ylim(0.1, 1000)
        ax2.set_xlabel("step (5 in each)")
        ax2.set_ylabel("average NEES (3 degrees of freedom)")
        ax2.grid(alpha=0.3, which="both")
        ax2.legend(handles=[self.nees, self.band, self.expected], loc="upper left", fontsize=7)
        self.canvas.moving(
            self.marks, self.truth, self.est, self.ellipses, self.band, self.band_hi, self.band_lo, self.expected, self.nees, ax.title, ax2.title
        )
        self.result = None

    def update(self, landmarks: int = 11, noise_scale: float = 1.0, r_factor: float = 1.0, runs: int = 20, seed: int = 0) -> dict:
        """Rerun the filter with these settings and redraw; returns what was drawn."""
        sim, res, check = ekf_runs(landmarks, noise_scale, r_factor, runs, seed, self.world_name)
        T = sim.steps
        self.marks.set_data(sim.landmarks[:, 0], sim.landmarks[:, 1])
        self.truth.set_data(sim.truth[0, :, 0], sim.truth[0, :, 1])
        self.est.set_data(res.mean[0, :, 0], res.mean[0, :, 1])
        idx = np.arange(0, T + 1, self.every)
        self.ellipses.set_segments(ellipse_segments(res.mean[0, idx, :2], res.cov[0, idx, :2, :2]))
        steps = np.arange(T + 1)
        if self.ax_nees.get_xlim() != (0.0, float(T)):
            self.ax_nees.set_xlim(0.0, float(T))
            self.canvas.invalidate()
        self.band.set_data(steps, check.lo, check.hi)
        self.band_lo.set_data(steps, check.lo)
        self.band_hi.set_data(steps, check.hi)
        self.expected.set_data([0, T], [3, 3])
        self.nees.set_data(steps, np.clip(check.average, 0.1, 1000))
        seen = sim.seen.sum(axis=2).mean()
        text = R_TEXTS[R_FACTORS.index(r_factor)] if r_factor in R_FACTORS else f"R × {r_factor:g}"
        self.ax_map.set_title(
            f"{landmarks} landmark{'s' if landmarks != 1 else ''}, {seen:.1f} in view; σ {sim.range_sigma:g} in, {sim.bearing_sigma:g} rad", fontsize=8.5
        )
        self.ax_nees.set_title(f"assumes {text}: NEES {check.overall:.2g}, {100 * check.inside:.0f}% of steps in band", fontsize=8.5)
        err = np.hypot(res.error[..., 0], res.error[..., 1])
        self.result = {
            "sim": sim,
            "result": res,
            "check": check,
            "in_view": float(seen),
            "mean_error": float(err.mean()),
            "max_error": float(err.max()),
            "r_text": text,
        }
        return self.result

    def png(self) -> bytes:
        return self.canvas.png()


def plot_ekf(landmarks: int = 11, noise_scale: float = 1.0, r_factor: float = 1.0, runs: int = 20, seed: int = 0, world: str = "default"):
    """The EKF localization figure; returns ``(fig, result)`` (see :meth:`EKFFigure.update`)."""
    f = EKFFigure(world, blit=False)
    return f.fig, f.update(landmarks, noise_scale, r_factor, runs, seed)


_EKF_FIGURES: dict = {}


def draw_ekf_frame(landmarks: int = 11, noise_scale: float = 1.0, r_factor: float = 1.0, runs: int = 20, seed: int = 0, world: str = "default"):
    """One frame of :func:`ekf_twin`, encoded, with its alt text (one :class:`EKFFigure` per process and map, redrawn).

    Returns
    -------
    msslam_teach.viz.twin.Frame
    """
    from msslam_teach.viz.plots import encode_frame

    f = _EKF_FIGURES.get(world)
    if f is None:
        f = _EKF_FIGURES[world] = EKFFigure(world)
    result = f.update(landmarks, noise_scale, r_factor, runs, seed)
    values = {"landmarks": landmarks, "noise_scale": noise_scale, "r_factor": r_factor}
    return encode_frame(f.canvas, describe_ekf(values, (f.fig, result)))


def describe_ekf(values: dict, result) -> str:
    """Alt text of one EKF frame."""
    r = result[1]
    c = r["check"]
    verdict = (
        "inside the band most of the way"
        if c.inside >= 0.8
        else "above the band: the filter is over-confident"
        if c.above > c.below
        else "below the band: the filter is too cautious"
    )
    n = values["landmarks"]
    marks = "one corner landmark as a red square" if n == 1 else f"{n} corner landmarks as red squares"
    return (
        f"Left: the room with {marks} ({r['in_view']:.1f} in view a step), the true "
        f"route as a solid green loop, one run's estimate as a dashed blue line and its dotted 2σ ellipses every few steps, with "
        f"reading noise {values['noise_scale']:g} times 1.5 in and 0.04 rad; the position error averages {r['mean_error']:.1f} in. "
        f"Right: the NEES averaged over {r['sim'].runs} runs against the step on a log scale, with the shaded "
        f"95% band and the dotted expected value 3; the filter assumes {r['r_text']} and its NEES, {c.overall:.2g} on average, is "
        f"{verdict} ({100 * c.inside:.0f}% of steps in the band)."
    )


def ekf_panel(landmarks: int = 11, noise_scale: float = 1.0, r_factor: float = 1.0, runs: int = 20, seed: int = 0, world: str = "default"):
    """Controls for EKF localization (landmarks, reading noise, the filter's R, runs, seed); returns an ``ipywidgets.VBox``.

    The box has ``controls``, ``output``, ``redraws``, ``result`` and ``figure``.
    """
    import ipywidgets as w

    style = dict(continuous_update=False, style={"description_width": "10em"}, layout=w.Layout(width="27em"))
    n = len(kalman.corner_landmarks(world))
    controls = {
        "landmarks": w.IntSlider(value=landmarks, min=1, max=n, description="landmarks", **style),
        "noise_scale": w.FloatSlider(value=noise_scale, min=0.25, max=4.0, step=0.25, description="reading noise ×", **style),
        "r_factor": w.Dropdown(
            options=list(zip(R_TEXTS, R_FACTORS)), value=r_factor, description="filter assumes", style=style["style"], layout=style["layout"]
        ),
        "runs": w.IntSlider(value=runs, min=5, max=50, step=5, description="runs", **style),
        "seed": w.IntSlider(value=seed, min=0, max=50, description="first seed", **style),
    }
    layout = w.HBox([w.VBox([controls["landmarks"], controls["noise_scale"], controls["r_factor"]]), w.VBox([controls["runs"], controls["seed"]])])
    return _live_box(controls, layout, EKFFigure(world))


EKF_LANDMARKS = (1, 2, 4, 11)
EKF_NOISE = (0.5, 1.0, 2.0)


def ekf_twin(runs: int = 20, seed: int = 0):
    """The twin of :func:`ekf_panel`: 4 landmark counts × 3 noise levels × the filter's R true or ÷ 10."""
    from msslam_teach.viz.twin import Twin, select, slider

    return Twin(
        draw_ekf_frame,
        [
            slider("landmarks", EKF_LANDMARKS, "landmarks (room corners)", default=11),
            slider("noise_scale", EKF_NOISE, "reading noise × (1.5 in, 0.04 rad)", default=1.0, fmt="{:g}×"),
            select("r_factor", R_FACTORS[:2], "filter assumes", default=1.0, texts=R_TEXTS[:2]),
        ],
        fixed={"runs": runs, "seed": seed},
        describe=describe_ekf,
        title="EKF localization",
        jobs=1,  # the chapter's kernel has imported and simulated everything already; worker processes would start cold
    )


def _change_kf1d(panel, k: int) -> None:
    panel.controls["reading_sigma"].value = (0.5, 1.0, 2.0, 3.0)[k % 4]


def _change_ekf(panel, k: int) -> None:
    panel.controls["noise_scale"].value = (0.5, 1.0, 1.5, 2.0)[k % 4]


# live redraws timed by ``msslam-teach bench --only panels``
REDRAW_CASES = [
    ("kf1d", lambda: kf1d_panel(), _change_kf1d),
    ("ekf_localization", lambda: ekf_panel(runs=20), _change_ekf),
]
