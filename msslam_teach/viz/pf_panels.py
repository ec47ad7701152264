"""Figures, widget panels and their kernel-free twins for the particle-filter chapter and appendix A1.

Plain functions of their parameters draw every figure (the book calls them,
the widgets wrap them, pytest drives both):

* :func:`plot_prediction_spread` — the cloud after prediction only (thesis
  Figs. 5.9 and 5.12);
* :func:`run_pf` / :func:`plot_pf_run` — a full run: tracked path against
  the truth and the error per step (Figs. 5.10, 5.11), behind :func:`pf_panel`
  and :func:`pf_twin`;
* :func:`plot_error_comparison`, :func:`plot_heading` — several runs' errors,
  heading against the truth;
* :func:`plot_cloud` — particles over the fused probability map (Figs.
  5.13–5.15, C.3); :func:`cloud_history` keeps the cloud of every step, and
  :func:`cloud_panel` / :func:`unknown_start_twin` / :func:`kidnap_twin` play
  it as an animation (an unknown start, a kidnapping);
  :func:`convergence_movie` — the recorder's movie of an unknown start;
* :func:`plot_light_scans`, :func:`plot_cross_covariance`,
  :func:`plot_turn_tracking`, :func:`light_turn_panel`,
  :func:`light_turn_twin` — appendix A1.

Live panels and twins draw into one figure laid out once (a *view*: the
artists are made once and only their data change), saved at the figure's own
size, so a redraw costs the filter run, one render and one PNG encoding.
Every view draws lines and markers in distinct styles (solid, dashed,
dotted; dots, circles, crosses), so that no colour carries meaning alone.
"""

from __future__ import annotations

import numpy as np

from msslam_teach import seeds
from msslam_teach.experiments.light_turn import track_turn
from msslam_teach.experiments.simulate import simulate_run
from msslam_teach.io.types import SCAN_SENSORS, SENSORS, Control
from msslam_teach.localization.light_turn import cross_covariance, turn_from_scans
from msslam_teach.localization.motion import MotionNoise, prediction_spread
from msslam_teach.localization.particles import RESAMPLERS
from msslam_teach.localization.pf import make_pf
from msslam_teach.metrics import converged_index, heading_errors, position_errors
from msslam_teach.sim.light_scan import LightScanConfig, default_sources, light_scan
from msslam_teach.sim.robot import Simulator
from msslam_teach.simconfig import NoiseConfig, SimConfig
from msslam_teach.viz.plots import MapView, plot_map, plot_particles, plot_paths
from msslam_teach.world.builtin import load_map

PANEL_SENSORS = SCAN_SENSORS
LINESTYLES = ("-", "--", ":", "-.")
MARKERS = (".", "+", "x", "1", "^")


def _axes(ax=None, figsize=(5, 5)):
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=figsize)
    return ax


def _figure(figsize, pyplot: bool):
    """A new figure: through pyplot (shown by ``plt.show()``) or a bare one for a view that lives in a panel."""
    if pyplot:
        import matplotlib.pyplot as plt

        return plt.figure(figsize=figsize)
    from matplotlib.figure import Figure

    return Figure(figsize=figsize)


def nice_top(value: float) -> float:
    """An axis limit that stays put over many redraws (:func:`~msslam_teach.viz.plots.nice_bound`)."""
    from msslam_teach.viz.plots import nice_bound

    return nice_bound(value)


def set_limits(ax, xlim=None, ylim=None) -> bool:
    """Set an axes' limits; True if they changed (the fixed part of an in-place canvas must then be rendered again)."""
    changed = False
    if xlim is not None and tuple(float(v) for v in ax.get_xlim()) != tuple(float(v) for v in xlim):
        ax.set_xlim(*xlim)
        changed = True
    if ylim is not None and tuple(float(v) for v in ax.get_ylim()) != tuple(float(v) for v in ylim):
        ax.set_ylim(*ylim)
        changed = True
    return changed


def canvas_frame(canvas, alt: str, colors: int = 256):
    """Render ``canvas`` now and encode it as one twin frame (:func:`~msslam_teach.viz.plots.encode_frame`)."""
    from msslam_teach.viz.plots import encode_frame

    return encode_frame(canvas, alt, colors)


def _in_place(fig, blit: bool, dpi: int = 80):
    from msslam_teach.viz.plots import InPlaceCanvas

    fig.set_dpi(dpi)
    return InPlaceCanvas(fig, blit=blit)


def worker_pool():
    """The page's worker processes: the pool its twins draw in (one per core, one thread each), for sweeps too.

    A chapter that passes it to :func:`~msslam_teach.experiments.sweep.sweep`
    (``executor=worker_pool()``) starts its workers once for the whole page
    instead of once per sweep; the pool stays open for the twins.
    """
    import os

    from msslam_teach.viz.twin import _pool

    return _pool(max(1, os.cpu_count() or 1))


_VIEWS: dict = {}


def shared_view(kind, key, make):
    """The view ``make()`` of this process for ``(kind, key)``, made once.

    A twin draws many frames in one worker process; they all reuse one
    figure, each frame encoded before the next is drawn.
    """
    view = _VIEWS.get((kind, key))
    if view is None:
        view = _VIEWS[(kind, key)] = make()
    return view


def _sensor_text(sensors) -> str:
    sensors = tuple(sensors)
    if not sensors:
        return "no sensor (odometry only)"
    if len(sensors) == 1:
        return f"the {sensors[0].upper() if sensors[0] == 'ir' else sensors[0]} alone"
    names = [s.upper() if s == "ir" else s for s in sensors]
    return ", ".join(names[:-1]) + " and " + names[-1]


# ---------------------------------------------------------------------------
# prediction only (Figs. 5.9, 5.12)
# ---------------------------------------------------------------------------


def plot_prediction_spread(
    steps: int = 12,
    particles: int = 300,
    encoder_sigma: float = 1.0,
    gyro_sigma: float = 0.005,
    heading_known: bool = False,
    every: int = 3,
    seed: int = 0,
    ax=None,
):
    """The particle cloud after 1, 1 + every, ... prediction steps straight along +x.

    Alg. 8 (``heading_known=True``) stretches the cloud along the path;
    Alg. 9 bends it into a widening 2-D blob. Each step's cloud has its own
    marker shape.

    Returns
    -------
    ax, clouds : list of ParticleSet (one per step)
    """
    ax = _axes(ax, (7, 3.5))
    controls = [Control(turn=0.0, drive=5.0)] * int(steps)
    clouds = prediction_spread([10.0, 50.0, 0.0], controls, int(particles), MotionNoise(encoder_sigma, gyro_sigma), np.random.default_rng(seed), heading_known)
    for i, k in enumerate(range(0, len(clouds), max(1, int(every)))):
        c = clouds[k]
        ax.plot(c.x, c.y, MARKERS[i % len(MARKERS)], ms=3, alpha=0.5, label=f"after {k + 1} steps")
    ax.set_aspect("equal")
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in)")
    ax.set_title(
        ("Alg. 8 (known heading)" if heading_known else "Alg. 9 (gyro heading)") + f", σ_d = {encoder_sigma:g} in, σ_θ = {gyro_sigma:g} rad", fontsize=9
    )
    ax.legend(fontsize=7, markerscale=3, loc="upper left")
    return ax, clouds


# ---------------------------------------------------------------------------
# full runs (Figs. 5.10, 5.11)
# ---------------------------------------------------------------------------


def run_pf(
    sensors=PANEL_SENSORS,
    particles: int = 100,
    resampler: str = "systematic",
    interval: int = 1,
    encoder_sigma: float = 1.0,
    gyro_sigma: float = 0.005,
    ir_sigma: float = 1.0,
    light_sigma: float = 0.1,
    fusion: str = "product",
    unknown_start: bool = False,
    kidnap=None,
    seed: int = 0,
    map="default",
    **options,
):
    """Simulate the route and run the particle filter on it (one seed).

    The simulator's noise (``encoder_sigma``, ``gyro_sigma``, ``ir_sigma``,
    ``light_sigma``) is also what the filter assumes.

    Returns
    -------
    RunResult
        With ``extras["algorithm"]`` the filter.
    """
    noise = NoiseConfig(encoder_sigma=encoder_sigma, gyro_sigma=gyro_sigma, ir_sigma=ir_sigma, light_sigma=light_sigma)
    opts = dict(
        particles=int(particles),
        resample=resampler,
        fusion=fusion,
        unknown_start=bool(unknown_start),
        encoder_sigma=encoder_sigma,
        gyro_sigma=gyro_sigma,
        noise=noise,
    )
    if int(interval) > 1:
        opts.update(resampling="interval", interval=int(interval))
    opts.update(options)
    return simulate_run(map, tuple(sensors), int(seed), "pf", noise=noise, kidnap=kidnap, method_options=opts)


def plot_tracked_path(result, world, ax=None, particles=True):
    """The true path, the estimate and the final cloud on the map (Fig. 5.10)."""
    ax = _axes(ax)
    plot_map(world, ax=ax, route=False)
    algo = result.extras.get("algorithm")
    if particles and algo is not None:
        plot_particles(algo.particles.poses, ax=ax)
    plot_paths(result.truth, result.estimates, ax=ax)
    ax.legend(loc="upper right", fontsize=7)
    return ax


def plot_error_comparison(results: dict, ax=None):
    """Position error per step of several runs, ``{label: RunResult}`` (Fig. 5.11), each in its own line style."""
    ax = _axes(ax, (7, 3))
    for i, (label, r) in enumerate(results.items()):
        e = position_errors(r.estimates, r.truth)
        ax.plot(np.arange(len(e)), e, LINESTYLES[i % len(LINESTYLES)], label=f"{label} (MSE {np.mean(e**2):.2f} in²)")
    ax.set_xlabel("step")
    ax.set_ylabel("position error (in)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def plot_heading(result, ax=None):
    """Estimated and true heading per step, and the heading error (deg)."""
    ax = _axes(ax, (7, 3))
    t = np.arange(len(result.estimates))
    ax.plot(t, np.degrees(result.truth[:, 2]), "-", color="tab:green", lw=2, label="true heading")
    ax.plot(t, np.degrees(result.estimates[:, 2]), "--", color="tab:blue", label="estimate")
    err = np.degrees(heading_errors(result.estimates, result.truth))
    ax2 = ax.twinx()
    ax2.plot(t, err, ":", color="tab:red", label="|error|")
    ax2.set_ylabel("|heading error| (deg, dotted)", color="tab:red")
    ax.set_xlabel("step")
    ax.set_ylabel("heading (deg)")
    ax.legend(loc="upper left", fontsize=8)
    return ax


class PFRunView:
    """The figure of :func:`plot_pf_run`, laid out once: the map with path, estimate and cloud; the error per step.

    :meth:`update` changes only the data of its artists. With ``blit`` (a
    live panel) the fixed part (room, axes, ticks) is rendered once and
    only the moving artists are drawn again, until an axis limit changes.
    """

    def __init__(self, world, pyplot: bool = False, blit: bool = False):
        self.world = world
        self.figure = fig = _figure((11, 4.3), pyplot)
        self.ax_map = fig.add_axes([0.05, 0.11, 0.33, 0.81])
        self.ax_err = fig.add_axes([0.54, 0.12, 0.44, 0.79])
        plot_map(world, ax=self.ax_map, route=False)
        (self.cloud,) = self.ax_map.plot([], [], ".", color="tab:purple", ms=2, alpha=0.5, label="particles")
        (self.truth,) = self.ax_map.plot([], [], "-", color="tab:green", lw=2, label="truth")
        (self.estimate,) = self.ax_map.plot([], [], "--", color="tab:blue", lw=1.5, label="estimate")
        self.ax_map.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, markerscale=1.5)
        self.map_title = self.ax_map.set_title(" ", fontsize=9)
        (self.error,) = self.ax_err.plot([], [], "-", color="tab:blue", label="position error")
        self.ax_err.set_xlabel("step")
        self.ax_err.set_ylabel("position error (in)")
        self.ax_err.grid(alpha=0.3)
        self.ax_err.set_ylim(0, 5)
        self.err_title = self.ax_err.set_title(" ", fontsize=9)
        self.canvas = _in_place(fig, blit)
        self.canvas.moving(self.cloud, self.truth, self.estimate, self.error, self.map_title, self.err_title)

    @property
    def axes(self):
        return self.ax_map, self.ax_err

    def update(self, result, sensors, particles, resampler, interval):
        algo = result.extras.get("algorithm")
        poses = algo.particles.poses if algo is not None else np.zeros((0, 3))
        if len(poses) > 2000:
            poses = poses[:: int(np.ceil(len(poses) / 2000))]
        self.cloud.set_data(poses[:, 0], poses[:, 1])
        self.truth.set_data(result.truth[:, 0], result.truth[:, 1])
        self.estimate.set_data(result.estimates[:, 0], result.estimates[:, 1])
        e = position_errors(result.estimates, result.truth)
        self.error.set_data(np.arange(len(e)), e)
        if set_limits(self.ax_err, (0, max(1, len(e) - 1)), (0, nice_top(max(5.0, 1.05 * float(e.max()))))):
            self.canvas.invalidate()
        every = "every step" if int(interval) <= 1 else f"every {int(interval)} steps"
        label = ", ".join(sensors) if sensors else "no sensor"
        self.map_title.set_text(f"{particles} particles, {resampler}, resample {every}")
        self.err_title.set_text(f"{label}: MSE {np.mean(e**2):.2f} in², largest error {e.max():.1f} in")
        return self.figure


def plot_pf_run(
    sensors=PANEL_SENSORS,
    particles: int = 100,
    resampler: str = "systematic",
    interval: int = 1,
    encoder_sigma: float = 1.0,
    ir_sigma: float = 1.0,
    light_sigma: float = 0.1,
    fusion: str = "product",
    seed: int = 0,
    map="default",
    view: PFRunView | None = None,
):
    """The widget's figure: tracked path on the map and error per step.

    Parameters
    ----------
    view : PFRunView, optional
        Redraw this view instead of making a figure.

    Returns
    -------
    fig, axes, result
    """
    unknown = [s for s in sensors if s not in PANEL_SENSORS]
    if unknown:
        raise ValueError(f"sensor(s) {', '.join(unknown)} cannot weight particles; expected some of {', '.join(PANEL_SENSORS)}")
    if resampler not in RESAMPLERS:
        raise ValueError(f"unknown resampler {resampler!r}; expected one of {', '.join(RESAMPLERS)}")
    world = load_map(map) if view is None else view.world
    result = run_pf(sensors, particles, resampler, interval, encoder_sigma, 0.005, ir_sigma, light_sigma, fusion, seed=seed, map=world)
    if view is None:
        view = PFRunView(world, pyplot=True)
    fig = view.update(result, tuple(sensors), particles, resampler, interval)
    return fig, view.axes, result


def describe_pf_run(values: dict, result) -> str:
    """Alt text of one :func:`plot_pf_run` figure: what was run and how far the estimate strayed."""
    run = result[2]
    sensors = values.get("sensors", PANEL_SENSORS)
    n = values.get("particles", 100)
    interval = int(values.get("interval", 1))
    every = "every step" if interval <= 1 else f"every {interval} steps"
    e = position_errors(run.estimates, run.truth)
    return (
        f"Left: the room with the true path (solid green), the particle filter's estimate (dashed blue) and its final cloud of {n} "
        f"particles (purple dots); the particles are weighted by {_sensor_text(sensors)} and resampled {every}. Right: the position "
        f"error per step, mean squared error {np.mean(e**2):.2f} in², largest {e.max():.1f} in at step {int(np.argmax(e))}."
    )


class _Panel:
    """Mixin: redraw a plotting function into an Output widget on every change, reusing one view."""

    view = None

    def _build(self, controls, rows):
        import ipywidgets as w

        self.controls = controls
        self.output = w.Output()
        self.redraws = 0
        self.result = None
        for widget in controls.values():
            widget.observe(lambda change: self.redraw(), names="value")
        return rows + [self.output]

    def redraw(self) -> None:
        if self.view is None:
            self.view = self.make_view()
        _, _, result = self.plot(**self.parameters(), view=self.view)
        self.redraws += 1
        self.result = result
        self.view.canvas.show(self.output)


def _vbox():
    import ipywidgets

    return ipywidgets.VBox


class PFPanel(_vbox(), _Panel):
    """Sensor toggles, noise sliders, particles, resampler and resampling interval over :func:`plot_pf_run`."""

    def __init__(self, sensors=PANEL_SENSORS, particles=100, resampler="systematic", interval=1, encoder_sigma=1.0, ir_sigma=1.0, light_sigma=0.1, seed=0):
        import ipywidgets as w

        slider = dict(continuous_update=False, style={"description_width": "9em"}, layout=w.Layout(width="24em"))
        c = {name: w.Checkbox(value=name in sensors, description=name, indent=False, layout=w.Layout(width="7em")) for name in PANEL_SENSORS}
        c["particles"] = w.IntSlider(value=particles, min=10, max=2000, step=10, description="particles", **slider)
        c["resampler"] = w.Dropdown(options=list(RESAMPLERS), value=resampler, description="resampler", style=slider["style"])
        c["interval"] = w.IntSlider(value=interval, min=1, max=10, description="resample every", **slider)
        c["encoder_sigma"] = w.FloatSlider(value=encoder_sigma, min=0.0, max=3.0, step=0.1, description="encoder σ (in)", **slider)
        c["ir_sigma"] = w.FloatSlider(value=ir_sigma, min=0.0, max=5.0, step=0.1, description="IR σ (in)", **slider)
        c["light_sigma"] = w.FloatSlider(value=light_sigma, min=0.01, max=0.5, step=0.01, description="light σ (rad)", **slider)
        c["seed"] = w.IntSlider(value=seed, min=0, max=50, description="seed", **slider)
        rows = [
            w.HBox([c[n] for n in PANEL_SENSORS]),
            w.HBox([w.VBox([c["particles"], c["resampler"], c["interval"]]), w.VBox([c["encoder_sigma"], c["ir_sigma"], c["light_sigma"], c["seed"]])]),
        ]
        super().__init__(self._build(c, rows))
        self.redraw()

    plot = staticmethod(plot_pf_run)

    def make_view(self):
        return PFRunView(load_map("default"), blit=True)

    def parameters(self) -> dict:
        c = self.controls
        return {
            "sensors": tuple(n for n in PANEL_SENSORS if c[n].value),
            "particles": c["particles"].value,
            "resampler": c["resampler"].value,
            "interval": c["interval"].value,
            "encoder_sigma": c["encoder_sigma"].value,
            "ir_sigma": c["ir_sigma"].value,
            "light_sigma": c["light_sigma"].value,
            "seed": c["seed"].value,
        }


def pf_panel(**kwargs) -> PFPanel:
    """The chapter's widget panel (``continuous_update=False`` everywhere); see :class:`PFPanel`."""
    return PFPanel(**kwargs)


def pf_twin_figure(sensors=PANEL_SENSORS, particles: int = 100, interval: int = 1, map="default", **kwargs):
    """One frame of :func:`pf_twin`: :func:`plot_pf_run` into this process's shared view, encoded with its alt text."""
    view = shared_view("pf", map, lambda: PFRunView(load_map(map), blit=True))
    result = plot_pf_run(sensors, particles, interval=interval, map=map, view=view, **kwargs)
    return canvas_frame(view.canvas, describe_pf_run({"sensors": tuple(sensors), "particles": particles, "interval": interval}, result))


PF_TWIN_SENSORS = ((), ("ir",), ("joist", "light", "compass"), PANEL_SENSORS)


def pf_twin(seed: int = 3, map="default"):
    """The kernel-free twin of :func:`pf_panel`: 4 sensor sets × 10/100/1,000 particles × resampling every step or every 5.

    The sensor sets run from none (the cloud drifts like dead reckoning)
    through the weak sensors alone to all four; the particle counts and the
    resampling interval show what a small cloud costs. Seed 3 is a route on
    which 10 particles lose the robot with every sensor while 100 do not.
    """
    from msslam_teach.viz.twin import Twin, select, slider

    return Twin(
        pf_twin_figure,
        [
            select(
                "sensors", PF_TWIN_SENSORS, "sensors", default=PANEL_SENSORS, texts=("none (odometry only)", "IR only", "joist, light and compass", "all four")
            ),
            slider("particles", (10, 100, 1000), "particles", default=100),
            select("interval", (1, 5), "resampling", default=1, texts=("every step", "every 5 steps")),
        ],
        fixed={"seed": seed, "map": map, "resampler": "systematic", "encoder_sigma": 1.0, "ir_sigma": 1.0, "light_sigma": 0.1},
        title="Particle filter on the route",
    )


# ---------------------------------------------------------------------------
# unknown start, kidnapping: particles over the probability map
# ---------------------------------------------------------------------------


def cloud_image(pf, scan):
    """The filter's fused probability map of ``scan`` as an image over the room, scaled to [0, 1], and its extent.

    With several candidate headings (an unknown start without a compass)
    each cell shows its best heading. Without a scan the image is blank.
    """
    cell = pf.config.generation_cell
    w, h = pf.world.width, pf.world.height
    nx, ny = int(np.ceil(w / cell)), int(np.ceil(h / cell))
    img = np.full((ny, nx), np.nan)
    extent = (0, nx * cell, 0, ny * cell)
    if scan is None:
        return np.zeros_like(img), extent
    cells, fused = pf.probability_map(scan)
    f = len(pf._free)
    if fused is not None and fused.size > f:  # several headings: the best one per cell
        fused = np.nanmax(fused.reshape(-1, f), axis=0) if np.isfinite(fused).any() else fused[:f]
        cells = cells[:f]
    ix = np.clip((cells[:, 0] // cell).astype(int), 0, nx - 1)
    iy = np.clip((cells[:, 1] // cell).astype(int), 0, ny - 1)
    img[iy, ix] = fused if fused is not None else np.nan
    if np.all(np.isnan(img)):
        img = np.zeros_like(img)
    top = np.nanmax(img)
    return (img / top if top > 0 else img), extent


def plot_cloud(pf, scan, truth=None, ax=None, title=None):
    """The filter's particles over its fused probability map of ``scan`` (Figs. 5.13–5.15, C.3)."""
    ax = _axes(ax)
    img, extent = cloud_image(pf, scan)
    ax.imshow(img, origin="lower", extent=extent, cmap="Greys", alpha=0.8)
    plot_map(pf.world, ax=ax, joists=False, route=False)
    plot_particles(pf.particles.poses, ax=ax, color="tab:purple")
    if truth is not None:
        ax.plot([truth[0]], [truth[1]], "o", mfc="none", mec="tab:green", ms=12, mew=2, label="robot")
    est = pf.estimate()
    ax.plot([est[0]], [est[1]], "x", color="tab:blue", ms=10, mew=2, label="estimate")
    ax.legend(loc="upper right", fontsize=7)
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def cloud_history(seed: int = 0, sensors=SENSORS, particles: int = 100, kidnap=None, map="default", **options) -> dict:
    """Run the filter over the route and keep its cloud before the first step and after every step.

    Returns
    -------
    dict
        ``frames``: one dict per kept moment (``step``: -1 before the
        first step, then 0, 1, ...; ``particles``, a ParticleSet copy;
        ``scan``, None before the first step; ``truth``; ``estimate``),
        ``pf`` (the filter, at the end of the run), ``errors`` (in, per
        step), ``truth`` and ``estimates`` ((T, 3) arrays), ``kidnap``.
    """
    world = load_map(map)
    sim = Simulator(world, SimConfig(sensors=tuple(sensors) + tuple(s for s in ("gyro", "encoder") if s not in sensors), kidnap=kidnap), seed=seed)
    # the filter's generator as simulate_run makes it, so seed k here is seed k of a sweep
    rng = seeds.stream(seed, "method")
    pf = make_pf(world, world.start, tuple(sensors), rng, particles=particles, **options)
    frames = [{"step": -1, "particles": pf.particles.copy(), "scan": None, "truth": sim.true_pose(), "estimate": pf.estimate()}]
    est, truth = [], []
    for t, (turn, drive) in enumerate(sim.planned_controls()):
        c = Control(sim.turn(turn), sim.drive(drive), turn, drive)
        scan = sim.scan()
        pf.step(c, scan)
        est.append(pf.estimate())
        truth.append(sim.true_pose())
        frames.append({"step": t, "particles": pf.particles.copy(), "scan": scan, "truth": truth[-1], "estimate": est[-1]})
    est, truth = np.asarray(est), np.asarray(truth)
    return {"frames": frames, "pf": pf, "errors": position_errors(est, truth), "truth": truth, "estimates": est, "kidnap": kidnap}


def snapshots(steps_at=(0, 20, None), seed: int = 0, sensors=SENSORS, particles: int = 100, kidnap=None, map="default", **options):
    """Run the filter and keep ``(step, filter copy state, scan, truth)`` at some steps.

    ``None`` in ``steps_at`` means the last step. Used for the unknown-start
    and kidnap figures.

    Returns
    -------
    list of dict
        ``step``, ``particles`` (ParticleSet copy), ``scan``, ``truth``, plus
        the filter ``pf`` (shared, at the end of the run) and the run's
        ``errors`` (in, per step) in the first entry.
    """
    hist = cloud_history(seed, sensors, particles, kidnap, map, **options)
    last = len(hist["errors"]) - 1
    wanted = {last if s is None else int(s) for s in steps_at}
    keep = [dict(f) for f in hist["frames"][1:] if f["step"] in wanted]
    keep[0]["errors"] = hist["errors"]
    keep[0]["pf"] = hist["pf"]
    return keep


def plot_snapshots(snaps, axes=None, label="step"):
    """One :func:`plot_cloud` panel per snapshot of :func:`snapshots`."""
    import matplotlib.pyplot as plt

    pf = snaps[0]["pf"]
    if axes is None:
        _, axes = plt.subplots(1, len(snaps), figsize=(4.2 * len(snaps), 4.2), squeeze=False)
        axes = axes[0]
    final = pf.particles
    for ax, s in zip(axes, snaps):
        pf.particles = s["particles"]
        pf._estimate = s["estimate"]
        plot_cloud(pf, s["scan"], s["truth"], ax=ax, title=f"after {label} {s['step']}: error {np.hypot(*(s['estimate'][:2] - s['truth'][:2])):.1f} in")
    pf.particles = final
    return axes


def _spread(particles) -> float:
    """Weighted RMS distance of a cloud's particles from their weighted mean (in)."""
    w = particles.weights()
    w = w / w.sum()
    mx, my = float(w @ particles.x), float(w @ particles.y)
    return float(np.sqrt(w @ ((particles.x - mx) ** 2 + (particles.y - my) ** 2)))


class CloudView:
    """One figure for a cloud animation, laid out once: the cloud over the probability map, optionally the error so far.

    Parameters
    ----------
    world : WorldMap
    errors : bool
        Add a panel with the position error per step (the kidnap).
    blit : bool
        Keep the fixed part rendered and draw only what moves (panels and
        twin frames); False renders everything each time.
    """

    def __init__(self, world, errors: bool = False, pyplot: bool = False, blit: bool = True):
        self.world = world
        self.has_errors = errors
        self._run = None
        self.figure = fig = _figure((10.6, 4.3) if errors else (5.8, 4.6), pyplot)
        self.ax = ax = fig.add_axes([0.07, 0.1, 0.37, 0.8] if errors else [0.11, 0.08, 0.62, 0.8])
        ny, nx = int(np.ceil(world.height / 2.0)), int(np.ceil(world.width / 2.0))
        self.image = ax.imshow(np.zeros((ny, nx)), origin="lower", extent=(0, nx * 2.0, 0, ny * 2.0), cmap="Greys", alpha=0.8, vmin=0, vmax=1)
        first = len(ax.lines)
        plot_map(world, ax=ax, joists=False, route=False)
        room = ax.lines[first:]  # drawn over the image, so they move with it when blitting
        (self.cloud,) = ax.plot([], [], ".", color="tab:purple", ms=3, alpha=0.6, label="particles")
        (self.robot,) = ax.plot([], [], "o", mfc="none", mec="tab:green", ms=12, mew=2, label="robot")
        (self.est,) = ax.plot([], [], "x", color="tab:blue", ms=10, mew=2, label="estimate")
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, markerscale=0.8)
        self.title = ax.set_title(" ", fontsize=9)
        self.canvas = _in_place(fig, blit)
        self.canvas.moving(self.image, *room, self.cloud, self.robot, self.est, self.title)
        if errors:
            self.ax_err = ae = fig.add_axes([0.59, 0.12, 0.39, 0.78])
            (self.whole,) = ae.plot([], [], ":", color="gray", lw=1, label="whole run")
            (self.so_far,) = ae.plot([], [], "-", color="tab:blue", lw=1.8, label="up to this step")
            (self.now,) = ae.plot([], [], "o", color="tab:blue", ms=6)
            self.jump = ae.axvline(0, color="tab:red", ls=":", lw=1.5, label="kidnapped")
            self.alarm = ae.axvline(0, color="tab:orange", ls="--", lw=1.5, label="alarm")
            ae.set_xlabel("step")
            ae.set_ylabel("position error (in)")
            ae.grid(alpha=0.3)
            ae.legend(fontsize=8, loc="upper right")
            self.err_title = ae.set_title(" ", fontsize=9)
            self.canvas.moving(self.so_far, self.now, self.alarm, self.err_title)

    def show_run(self, hist) -> None:
        """Set what stays the same across a run's frames (the whole error curve, the kidnap step)."""
        if not self.has_errors or self._run is hist:
            return
        self._run = hist
        e = hist["errors"]
        self.whole.set_data(np.arange(len(e)), e)
        set_limits(self.ax_err, (0, len(e) - 1), (0, nice_top(max(5.0, 1.05 * float(e.max())))))
        kid = hist.get("kidnap")
        self.jump.set_xdata([kid[0], kid[0]] if kid is not None else [np.nan, np.nan])
        self.jump.set_visible(kid is not None)
        self.canvas.invalidate()

    def update(self, hist, k: int, title: str):
        """Draw frame ``k`` of ``hist`` (a :func:`cloud_history`)."""
        self.show_run(hist)
        f = hist["frames"][k]
        pf = hist["pf"]
        final = pf.particles
        pf.particles = f["particles"]  # the map's headings follow the cloud of that step
        try:
            img, _ = cloud_image(pf, f["scan"])
        finally:
            pf.particles = final
        self.image.set_data(np.nan_to_num(img))
        p = f["particles"]
        self.cloud.set_data(p.x, p.y)
        self.robot.set_data([f["truth"][0]], [f["truth"][1]])
        self.est.set_data([f["estimate"][0]], [f["estimate"][1]])
        self.title.set_text(title)
        if self.has_errors:
            e = hist["errors"]
            t = f["step"]
            self.so_far.set_data(np.arange(t + 1), e[: t + 1])
            self.now.set_data([t] if t >= 0 else [], [e[t]] if t >= 0 else [])
            alarms = [a for a in hist["pf"].kidnap_alarms if a <= t]
            self.alarm.set_visible(bool(alarms))
            if alarms:
                self.alarm.set_xdata([alarms[0], alarms[0]])
            self.err_title.set_text(f"error {e[t]:.1f} in after step {t}" if t >= 0 else "before the first step")
        return self.figure


def _frame_error(f) -> float:
    return float(np.hypot(*(np.asarray(f["estimate"][:2]) - np.asarray(f["truth"][:2]))))


def describe_cloud_frame(hist, k: int, what: str) -> str:
    """Alt text of frame ``k`` of a cloud animation: the step, where the cloud is and how far the estimate is from the robot."""
    f = hist["frames"][k]
    p = f["particles"]
    t = f["step"]
    when = "Before the first step" if t < 0 else f"After step {t}"
    text = (
        f"{when} of {what}: {p.n} particles (purple dots) spread {_spread(p):.0f} in (RMS) around their mean; the estimate "
        f"(blue cross) is {_frame_error(f):.1f} in from the robot (green circle) at ({f['truth'][0]:.0f}, {f['truth'][1]:.0f})."
    )
    if f["scan"] is not None:
        text += " Grey shading: where this step's readings fit, the fused probability map."
    kid = hist.get("kidnap")
    if kid is not None and t >= 0:
        alarms = [a for a in hist["pf"].kidnap_alarms if a <= t]
        text += (
            f" Right: the position error up to this step ({hist['errors'][t]:.1f} in now)"
            + (f"; the robot was carried off at step {kid[0]}" if t >= kid[0] else f"; the kidnapping comes at step {kid[0]}")
            + (f", the alarm came at step {alarms[0]}." if alarms else ".")
        )
    return text


def cloud_frames(hist, first: int = 0, last: int | None = None, what: str = "the run", view: CloudView | None = None, label: str = "") -> list:
    """Frames ``first..last`` of a :func:`cloud_history` as encoded twin frames (one figure redrawn, only what moves).

    ``label``, if given, is a first title line on every frame (what sets this run apart).
    """
    frames = hist["frames"]
    last = len(frames) - 1 if last is None else int(last)
    if view is None:
        view = CloudView(hist["pf"].world, errors=hist.get("kidnap") is not None)
    out = []
    for k in range(int(first), last + 1):
        view.update(hist, k, (label + "\n" if label else "") + _cloud_title(frames[k]))
        out.append(canvas_frame(view.canvas, describe_cloud_frame(hist, k, what)))
    return out


def _cloud_title(f) -> str:
    return "start: particles everywhere" if f["step"] < 0 else f"after step {f['step']}: error {_frame_error(f):.1f} in"


UNKNOWN_SOURCES = {"map": "drawn from the probability map", "uniform": "scattered at random"}


def unknown_start_frames(injection_source: str = "map", seed: int = 1, steps: int = 20, particles: int = 100, map="default"):
    """The frames of an unknown start (before the first step, then ``steps`` steps): what :func:`unknown_start_twin` plays."""
    hist = cloud_history(seed, SENSORS, particles, None, map, unknown_start=True, injection_source=injection_source)
    view = shared_view("cloud", (map, False), lambda: CloudView(hist["pf"].world))
    return cloud_frames(
        hist,
        0,
        steps,
        what=f"an unknown start, new particles {UNKNOWN_SOURCES[injection_source]}",
        view=view,
        label=f"new particles {UNKNOWN_SOURCES[injection_source]}",
    )


def unknown_start_twin(seed: int = 1, steps: int = 20, particles: int = 100, map="default"):
    """The unknown start as a kernel-free animation, new particles drawn from the probability map or at random (§5.2.2.1)."""
    from msslam_teach.viz.twin import Twin, player, select

    n = int(steps) + 1
    return Twin(
        unknown_start_frames,
        [
            select("injection_source", tuple(UNKNOWN_SOURCES), "new particles", default="map", texts=tuple(UNKNOWN_SOURCES.values())),
            player("frame", n, "step", texts=["start"] + [str(k) for k in range(int(steps))]),
        ],
        fixed={"seed": seed, "steps": int(steps), "particles": particles, "map": map},
        title="Unknown start: the cloud over the probability map",
    )


def kidnap_frames(seed: int = 2, kidnap=(32, 48), first: int = 28, last: int = 46, particles: int = 100, map="default"):
    """The frames of a kidnapping, steps ``first..last``: what :func:`kidnap_twin` plays."""
    hist = cloud_history(seed, SENSORS, particles, tuple(kidnap), map)
    view = shared_view("cloud", (map, True), lambda: CloudView(hist["pf"].world, errors=True))
    return cloud_frames(hist, first + 1, last + 1, what=f"a run kidnapped at step {kidnap[0]}", view=view)


def kidnap_twin(seed: int = 2, kidnap=(32, 48), first: int = 28, last: int = 46, particles: int = 100, map="default"):
    """The kidnapped robot (App. C.2) as a kernel-free animation over steps ``first..last``."""
    from msslam_teach.viz.twin import Twin, player

    n = int(last) - int(first) + 1
    return Twin(
        kidnap_frames,
        [player("frame", n, "step", texts=[str(k) for k in range(int(first), int(last) + 1)])],
        fixed={"seed": seed, "kidnap": tuple(kidnap), "first": int(first), "last": int(last), "particles": particles, "map": map},
        title=f"Kidnapped at step {kidnap[0]}: the cloud and the error",
    )


class CloudPanel(_vbox()):
    """A live animation of :func:`cloud_history` in Jupyter: play, step, and (for an unknown start) the injection source.

    Parameters
    ----------
    kind : str
        ``unknown`` (an unknown start, with the source of new particles as
        a drop-down) or ``kidnap``.
    """

    def __init__(self, kind: str = "unknown", seed: int | None = None, steps: int = 20, kidnap=(32, 48), first: int = 28, last: int = 46, map="default"):
        import ipywidgets as w

        if kind not in ("unknown", "kidnap"):
            raise ValueError(f"cloud panel kind must be 'unknown' or 'kidnap', got {kind!r}")
        self.kind, self.map = kind, map
        self.seed = (1 if kind == "unknown" else 2) if seed is None else int(seed)
        self.kidnap = tuple(kidnap)
        self.first, self.last = (-1, int(steps) - 1) if kind == "unknown" else (int(first), int(last))
        self.view = CloudView(load_map(map), errors=kind == "kidnap")
        self.runs: dict = {}
        self.redraws = 0
        self.output = w.Output()
        n = self.last - self.first
        self.controls = {
            "step": w.IntSlider(value=0, min=0, max=n, description="frame", continuous_update=True),
            "play": w.Play(value=0, min=0, max=n, interval=400, description="play"),
        }
        w.jslink((self.controls["play"], "value"), (self.controls["step"], "value"))
        rows = [self.controls["play"], self.controls["step"]]
        if kind == "unknown":
            self.controls["source"] = w.Dropdown(options=[(t, k) for k, t in UNKNOWN_SOURCES.items()], value="map", description="new particles")
            rows.append(self.controls["source"])
        for c in ("step", "source"):
            if c in self.controls:
                self.controls[c].observe(lambda change: self.redraw(), names="value")
        super().__init__([w.HBox(rows), self.output])
        self.redraw()

    def history(self):
        key = self.controls["source"].value if self.kind == "unknown" else "kidnap"
        if key not in self.runs:
            if self.kind == "unknown":
                self.runs[key] = cloud_history(self.seed, SENSORS, 100, None, self.map, unknown_start=True, injection_source=key)
            else:
                self.runs[key] = cloud_history(self.seed, SENSORS, 100, self.kidnap, self.map)
        return self.runs[key]

    def redraw(self) -> None:
        hist = self.history()
        k = self.first + 1 + self.controls["step"].value
        label = f"new particles {UNKNOWN_SOURCES[self.controls['source'].value]}\n" if self.kind == "unknown" else ""
        self.view.update(hist, k, label + _cloud_title(hist["frames"][k]))
        self.redraws += 1
        self.result = hist
        self.view.canvas.show(self.output)


def cloud_panel(kind: str = "unknown", **kwargs) -> CloudPanel:
    """The live animation of an unknown start or a kidnapping; see :class:`CloudPanel`."""
    return CloudPanel(kind, **kwargs)


def convergence_movie(seed: int = 0, steps: int = 20, particles: int = 100, sensors=SENSORS, every: int = 1, map="default"):
    """A recorder in movie mode over an unknown start: particles gathering on the robot.

    Returns
    -------
    Recorder
        ``recorder.twin(title)`` is the kernel-free player the book shows;
        ``recorder.animation()`` a matplotlib animation (GIF or MP4 files).
    """
    from msslam_teach.experiments.runner import run
    from msslam_teach.viz.recorder import Recorder

    world = load_map(map)
    rec = Recorder(mode="movie", every=every, figsize=(4.5, 4.5))
    rec.subscribe(MapView(world))
    sim = Simulator(world, SimConfig(sensors=tuple(sensors) + tuple(s for s in ("gyro", "encoder") if s not in sensors)), seed=seed)
    # the filter's generator as simulate_run makes it, so seed k here is seed k of a sweep
    rng = seeds.stream(seed, "method")
    pf = make_pf(world, world.start, tuple(sensors), rng, recorder=rec, particles=particles, unknown_start=True)
    rec.add("particles", pf.particles.poses)
    rec.step()  # the first frame: the particles spread over the free space
    import matplotlib.pyplot as plt

    open_before = set(plt.get_fignums())
    run(pf, sim, recorder=rec, max_steps=steps)
    for num in set(plt.get_fignums()) - open_before:  # the runner's final figure: the movie is the output
        plt.close(num)
    return rec


# ---------------------------------------------------------------------------
# studies over many seeds (the chapter's figures about convergence and recovery)
# ---------------------------------------------------------------------------


class UnknownStartTrial:
    """``seed -> dict``: one unknown start; when it converged and what the filter did.

    Converged means the error stays under 5 in for 3 steps (the library's
    one definition, :func:`~msslam_teach.metrics.converged_index`);
    ``steps`` is that step, -1 if never. ``sensors`` as for
    :func:`~msslam_teach.experiments.simulate.simulate_run` (``"all"``: every
    sensor); ``options`` go to the filter. Picklable, for
    :func:`~msslam_teach.experiments.sweep.sweep`.
    """

    def __init__(self, sensors="all", **options):
        self.sensors = sensors
        self.options = {"unknown_start": True, **options}

    def __call__(self, seed):
        r = simulate_run("default", self.sensors, seed, "pf", method_options=dict(self.options))
        e = position_errors(r.estimates, r.truth)
        t = converged_index(e, start=0, tolerance=5.0, hold=3)
        return {
            "steps": -1 if t is None else int(t),
            "alarms": [int(a) for a in r.extras["algorithm"].kidnap_alarms],
            "errors": e.tolist(),
            "truth": r.truth[:, :2].tolist(),
        }


class KidnapTrial:
    """``seed -> dict``: one kidnapped run (known start); its detection delay, false alarms and re-convergence delay."""

    def __init__(self, kidnap=(32, 48)):
        self.kidnap = tuple(kidnap)

    def __call__(self, seed):
        from msslam_teach.localization.kidnap import recovery_steps

        r = simulate_run("default", "all", seed, "pf", kidnap=self.kidnap)
        out = recovery_steps(position_errors(r.estimates, r.truth), self.kidnap[0], r.extras["algorithm"].kidnap_alarms, tolerance=5.0, hold=3)
        return {k: (-1 if v is None else int(v)) for k, v in out.items()}


# ---------------------------------------------------------------------------
# appendix A1: light turns
# ---------------------------------------------------------------------------


def light_scan_pair(turn_deg: float = 72.0, two_sources: bool = True, noise_sigma: float = 0.05, seed: int = 0, pose=(40.0, 50.0, 0.3), map="default"):
    """Two simulated 360° scans, before and after turning ``turn_deg`` in place."""
    world = load_map(map)
    rng = np.random.default_rng(seed)
    cfg = LightScanConfig(noise_sigma=noise_sigma)
    pose = np.asarray(pose, dtype=float)
    src = default_sources(two_sources)
    before = light_scan(pose, src, cfg, rng, world.walls)
    after = light_scan(pose + [0.0, 0.0, np.radians(turn_deg)], src, cfg, rng, world.walls)
    return before, after


def plot_light_scans(before, after, turn=None, ax=None):
    """The two scans against the sensor angle (Fig. A.2); shifted to match if ``turn`` (rad) is given (Fig. A.4)."""
    ax = _axes(ax, (7, 3))
    n = len(before)
    deg = np.arange(n) * 360.0 / n
    ax.plot(deg, before, "-", label="before the turn")
    if turn is None:
        ax.plot(deg, after, "--", label="after the turn")
    else:
        shift = int(round(turn / (2 * np.pi) * n))
        ax.plot(deg, np.roll(after, shift), "--", label=f"after, shifted back by {np.degrees(turn):.1f}°")
    ax.set_xlabel("sensor angle from the heading (deg)")
    ax.set_ylabel("intensity")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def plot_cross_covariance(before, after, ax=None, circular: bool = False):
    """Eq. A.1 over all lags (the thesis' 720-long Fig. A.3 when not circular), with its peak."""
    ax = _axes(ax, (7, 3))
    lags, c = cross_covariance(before, after, circular=circular)
    n = len(before)
    x = lags + (n if not circular else 0)  # the thesis plots index 1..2N, zero lag at N
    ax.plot(x, c)
    k = int(np.argmax(c))
    ax.axvline(x[k], color="tab:red", ls=":")
    turn = np.degrees(turn_from_scans(before, after))
    ax.set_title(f"peak at index {x[k]} → turn {turn:.1f}°", fontsize=9)
    ax.set_xlabel(f"index (zero lag at {0 if circular else n})")
    ax.set_ylabel("cross-covariance")
    ax.grid(alpha=0.3)
    return ax, turn


def plot_turn_tracking(result, target_deg: float, ax=None):
    """The Alg. 10 tracker's estimate against the true turn, step by step."""
    ax = _axes(ax, (7, 3))
    h = np.degrees(result["history"])
    k = np.arange(1, len(h) + 1)
    ax.plot(k, h[:, 0], "-", color="tab:green", lw=2, label="true turn")
    ax.plot(k, h[:, 1], "--", color="tab:blue", label="tracker estimate")
    rate = result["commanded"] / max(1, result["steps"])
    ax.plot(k, np.degrees(rate) * k, ":", color="gray", label="commands alone")
    ax.axhline(target_deg, color="tab:red", ls="-.", lw=0.8, label="wanted turn")
    ax.set_xlabel("turn interval")
    ax.set_ylabel("turn (deg)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def light_turn_data(turn_deg: float = 72.0, two_sources: bool = True, noise_sigma: float = 0.05, slip_sigma: float = 0.15, seed: int = 0) -> dict:
    """Appendix A1's computations for one setting: the two scans, their cross-covariance, the turn, and a tracked turn."""
    if not 1.0 <= float(turn_deg) <= 180.0:
        raise ValueError(f"turn_deg must be between 1 and 180 degrees, got {turn_deg!r}")
    before, after = light_scan_pair(turn_deg, two_sources, noise_sigma, seed)
    world = load_map("default")
    tracked = track_turn(
        np.radians(turn_deg),
        (40.0, 50.0, 0.3),
        default_sources(two_sources),
        slip_sigma=slip_sigma,
        scan_config=LightScanConfig(noise_sigma=noise_sigma),
        rng=np.random.default_rng(seed),
        walls=world.walls,
    )
    lags, cov = cross_covariance(before, after, circular=False)
    return {
        "before": before,
        "after": after,
        "lags": lags,
        "cov": cov,
        "scan_turn_deg": float(np.degrees(turn_from_scans(before, after))),
        "tracked": tracked,
        "turn_deg": float(turn_deg),
    }


def _padded(lo: float, hi: float, pad: float = 0.05):
    span = (hi - lo) or 1.0
    return lo - pad * span, hi + pad * span


def _rounded(lo: float, hi: float, step: float):
    """``(lo, hi)`` widened to multiples of ``step``: limits that stay put over small changes."""
    return float(np.floor(lo / step) * step), float(np.ceil(hi / step) * step)


class LightTurnView:
    """The three panels of :func:`plot_light_turn`, laid out once (scans, cross-covariance, tracked turn)."""

    def __init__(self, pyplot: bool = False, blit: bool = False):
        self.figure = fig = _figure((15, 3.4), pyplot)
        gs = fig.add_gridspec(1, 3, left=0.045, right=0.99, bottom=0.16, top=0.9, wspace=0.22)
        self.axes = [fig.add_subplot(gs[0, i]) for i in range(3)]
        a0, a1, a2 = self.axes
        (self.before,) = a0.plot([], [], "-", label="before the turn")
        (self.after,) = a0.plot([], [], "--", label="after the turn")
        a0.set_xlabel("sensor angle from the heading (deg)")
        a0.set_ylabel("intensity")
        a0.set_xlim(0, 360)
        a0.legend(fontsize=8, loc="upper right")
        a0.grid(alpha=0.3)
        (self.cov,) = a1.plot([], [], "-")
        self.peak = a1.axvline(0, color="tab:red", ls=":")
        self.cov_title = a1.set_title(" ", fontsize=9)
        a1.set_ylabel("cross-covariance")
        a1.grid(alpha=0.3)
        (self.true,) = a2.plot([], [], "-", color="tab:green", lw=2, label="true turn")
        (self.est,) = a2.plot([], [], "--", color="tab:blue", label="tracker estimate")
        (self.cmd,) = a2.plot([], [], ":", color="gray", label="commands alone")
        self.target = a2.axhline(0, color="tab:red", ls="-.", lw=0.8, label="wanted turn")
        a2.set_xlabel("turn interval")
        a2.set_ylabel("turn (deg)")
        a2.legend(fontsize=8, loc="upper left")
        a2.grid(alpha=0.3)
        self.track_title = a2.set_title(" ", fontsize=9)
        self.canvas = _in_place(fig, blit)
        self.canvas.moving(self.before, self.after, self.cov, self.peak, self.cov_title, self.true, self.est, self.cmd, self.target, self.track_title)

    def update(self, d: dict):
        a0, a1, a2 = self.axes
        n = len(d["before"])
        deg = np.arange(n) * 360.0 / n
        self.before.set_data(deg, d["before"])
        self.after.set_data(deg, d["after"])
        lo, hi = float(min(d["before"].min(), d["after"].min())), float(max(d["before"].max(), d["after"].max()))
        changed = set_limits(a0, None, _rounded(*_padded(lo, hi), 0.5))
        x = d["lags"] + n  # the thesis plots index 1..2N, zero lag at N
        self.cov.set_data(x, d["cov"])
        k = int(np.argmax(d["cov"]))
        self.peak.set_xdata([x[k], x[k]])
        step = nice_top(float(d["cov"].max() - d["cov"].min()) / 4)
        changed |= set_limits(a1, (x[0], x[-1]), _rounded(*_padded(float(d["cov"].min()), float(d["cov"].max())), step))
        if a1.get_xlabel() != f"index (zero lag at {n})":
            a1.set_xlabel(f"index (zero lag at {n})")
            changed = True
        self.cov_title.set_text(f"peak at index {x[k]} → turn {d['scan_turn_deg']:.1f}°")
        tr = d["tracked"]
        h = np.degrees(tr["history"])
        steps = np.arange(1, len(h) + 1)
        rate = tr["commanded"] / max(1, tr["steps"])
        self.true.set_data(steps, h[:, 0])
        self.est.set_data(steps, h[:, 1])
        self.cmd.set_data(steps, np.degrees(rate) * steps)
        self.target.set_ydata([d["turn_deg"], d["turn_deg"]])
        top = max(float(h.max()), d["turn_deg"], float(np.degrees(rate) * len(h)))
        # limits in coarse steps (20 intervals, 45°), so that a small change of the turn keeps the rendered axes
        changed |= set_limits(a2, (0, 20 * np.ceil((len(h) + 1) / 20)), (min(0.0, 45 * np.floor(float(h.min()) / 45)), 45 * np.ceil(top * 1.05 / 45)))
        if changed:
            self.canvas.invalidate()
        self.track_title.set_text(f"Alg. 10: true {np.degrees(tr['true_turn']):.1f}°, tracked {np.degrees(tr['estimate']):.1f}°")
        return self.figure


def plot_light_turn(
    turn_deg: float = 72.0, two_sources: bool = True, noise_sigma: float = 0.05, slip_sigma: float = 0.15, seed: int = 0, view: LightTurnView | None = None
):
    """Appendix A1's widget figure: the two scans, their cross-covariance and a tracked turn.

    Returns
    -------
    fig, axes, result
        ``result``: :func:`light_turn_data` (``scan_turn_deg``, ``tracked``, ...).
    """
    d = light_turn_data(turn_deg, two_sources, noise_sigma, slip_sigma, seed)
    if view is None:
        view = LightTurnView(pyplot=True)
    return view.update(d), view.axes, d


def describe_light_turn(values: dict, result) -> str:
    """Alt text of one :func:`plot_light_turn` figure."""
    d = result[2]
    tr = d["tracked"]
    sources = "the lamp and the window" if values.get("two_sources", True) else "the lamp only"
    return (
        f"Three panels for a {d['turn_deg']:g}° turn with {sources}, sensor noise σ {values.get('noise_sigma', 0.05):g} and wheel slip σ "
        f"{values.get('slip_sigma', 0.15):g}. Left: the light scan before (solid) and after (dashed) the turn against the sensor angle. "
        f"Middle: their cross-covariance, peaking (dotted line) at a turn of {d['scan_turn_deg']:.1f}°. Right: the Alg. 10 tracker turning "
        f"in steps: true turn (solid green) {np.degrees(tr['true_turn']):.1f}°, tracked (dashed blue) {np.degrees(tr['estimate']):.1f}°, "
        f"the commands alone (dotted grey) {np.degrees(tr['commanded']):.1f}°."
    )


class LightTurnPanel(_vbox(), _Panel):
    """Turn angle, one or two sources, sensor noise and wheel slip over :func:`plot_light_turn`."""

    def __init__(self, turn_deg=72.0, two_sources=True, noise_sigma=0.05, slip_sigma=0.15, seed=0):
        import ipywidgets as w

        slider = dict(continuous_update=False, style={"description_width": "9em"}, layout=w.Layout(width="24em"))
        c = {
            "turn_deg": w.FloatSlider(value=turn_deg, min=5.0, max=180.0, step=1.0, description="turn (deg)", **slider),
            "two_sources": w.Checkbox(value=two_sources, description="two light sources", indent=False),
            "noise_sigma": w.FloatSlider(value=noise_sigma, min=0.0, max=0.5, step=0.01, description="sensor noise σ", **slider),
            "slip_sigma": w.FloatSlider(value=slip_sigma, min=0.0, max=0.5, step=0.01, description="wheel slip σ", **slider),
            "seed": w.IntSlider(value=seed, min=0, max=50, description="seed", **slider),
        }
        rows = [w.HBox([w.VBox([c["turn_deg"], c["two_sources"]]), w.VBox([c["noise_sigma"], c["slip_sigma"], c["seed"]])])]
        super().__init__(self._build(c, rows))
        self.redraw()

    plot = staticmethod(plot_light_turn)

    def make_view(self):
        return LightTurnView(blit=True)

    def parameters(self) -> dict:
        return {k: v.value for k, v in self.controls.items()}


def light_turn_panel(**kwargs) -> LightTurnPanel:
    """Appendix A1's widget panel; see :class:`LightTurnPanel`."""
    return LightTurnPanel(**kwargs)


def light_turn_twin_figure(**values):
    """One frame of :func:`light_turn_twin`: :func:`plot_light_turn` into this process's shared view, encoded with its alt text."""
    view = shared_view("light_turn", None, lambda: LightTurnView(blit=True))
    result = plot_light_turn(**values, view=view)
    return canvas_frame(view.canvas, describe_light_turn(values, result))


def light_turn_twin(turn_deg: float = 72.0, seed: int = 0):
    """The kernel-free twin of :func:`light_turn_panel`: one or two sources × 3 sensor noises × 3 wheel slips."""
    from msslam_teach.viz.twin import Twin, slider, toggle

    return Twin(
        light_turn_twin_figure,
        [
            toggle("two_sources", "two light sources", default=True),
            slider("noise_sigma", (0.05, 0.2, 0.5), "sensor noise σ", default=0.05),
            slider("slip_sigma", (0.0, 0.15, 0.4), "wheel slip σ", default=0.15),
        ],
        fixed={"turn_deg": float(turn_deg), "seed": seed},
        title="Turning with a light sensor",
    )


# ---------------------------------------------------------------------------
# live redraws timed by ``msslam-teach bench --only panels``
# ---------------------------------------------------------------------------


def _change_particles(panel, k: int) -> None:
    panel.controls["particles"].value = (90, 100, 110, 120, 130, 140)[k % 6]


def _change_turn(panel, k: int) -> None:
    panel.controls["turn_deg"].value = (70.0, 72.0, 74.0, 76.0, 78.0, 80.0)[k % 6]  # the turn slider dragged a few degrees at a time


def _change_frame(panel, k: int) -> None:
    panel.controls["step"].value = (k + 1) % (panel.controls["step"].max + 1)


REDRAW_CASES = [
    ("pf", lambda: pf_panel(), _change_particles),
    ("pf_unknown_start", lambda: cloud_panel("unknown"), _change_frame),
    ("pf_kidnap", lambda: cloud_panel("kidnap"), _change_frame),
    ("light_turn", lambda: light_turn_panel(), _change_turn),
]


__all__ = [
    "worker_pool",
    "plot_prediction_spread",
    "run_pf",
    "plot_tracked_path",
    "plot_error_comparison",
    "plot_heading",
    "PFRunView",
    "plot_pf_run",
    "describe_pf_run",
    "PFPanel",
    "pf_panel",
    "pf_twin",
    "pf_twin_figure",
    "cloud_image",
    "plot_cloud",
    "cloud_history",
    "snapshots",
    "plot_snapshots",
    "CloudView",
    "describe_cloud_frame",
    "cloud_frames",
    "unknown_start_frames",
    "unknown_start_twin",
    "kidnap_frames",
    "kidnap_twin",
    "CloudPanel",
    "cloud_panel",
    "convergence_movie",
    "UnknownStartTrial",
    "KidnapTrial",
    "light_scan_pair",
    "plot_light_scans",
    "plot_cross_covariance",
    "plot_turn_tracking",
    "light_turn_data",
    "LightTurnView",
    "plot_light_turn",
    "describe_light_turn",
    "LightTurnPanel",
    "light_turn_panel",
    "light_turn_twin",
    "light_turn_twin_figure",
    "REDRAW_CASES",
]
