"""Figures and widget panels for the particle-filter chapter and appendix A1.

Plain functions of their parameters draw every figure (the book calls them,
the widgets wrap them, pytest drives both):

* :func:`plot_prediction_spread` — the cloud after prediction only (thesis
  Figs. 5.9 and 5.12);
* :func:`run_pf` / :func:`plot_pf_run` — a full run: tracked path against
  the truth and the error per step (Figs. 5.10, 5.11), behind :func:`pf_panel`;
* :func:`plot_error_comparison`, :func:`plot_heading` — several runs' errors,
  heading against the truth;
* :func:`plot_cloud` — particles over the fused probability map (Figs.
  5.13–5.15, C.3); :func:`convergence_movie` — the recorder's movie of an
  unknown start;
* :func:`plot_light_scans`, :func:`plot_cross_covariance`,
  :func:`plot_turn_tracking`, :func:`light_turn_panel` — appendix A1.
"""

from __future__ import annotations

import numpy as np

from msslam_teach.experiments.metrics import heading_errors, position_errors
from msslam_teach.experiments.simulate import simulate_run
from msslam_teach.io.types import SENSORS, Control
from msslam_teach.localization.light_turn import cross_covariance, track_turn, turn_from_scans
from msslam_teach.localization.motion import MotionNoise, prediction_spread
from msslam_teach.localization.particles import RESAMPLERS
from msslam_teach.localization.pf import WEIGHT_SENSORS, make_pf
from msslam_teach.sim.config import NoiseConfig, SimConfig
from msslam_teach.sim.light_scan import LightScanConfig, default_sources, light_scan
from msslam_teach.sim.robot import Simulator
from msslam_teach.viz.plots import MapView, plot_map, plot_particles, plot_paths
from msslam_teach.world.builtin import load_map

PANEL_SENSORS = WEIGHT_SENSORS


def _axes(ax=None, figsize=(5, 5)):
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=figsize)
    return ax


# ---------------------------------------------------------------------------
# prediction only (Figs. 5.9, 5.12)
# ---------------------------------------------------------------------------


def plot_prediction_spread(steps: int = 12, particles: int = 300, encoder_sigma: float = 1.0, gyro_sigma: float = 0.005, heading_known: bool = False,
                           every: int = 3, seed: int = 0, ax=None):
    """The particle cloud after 1, 1 + every, ... prediction steps straight along +x.

    Alg. 8 (``heading_known=True``) stretches the cloud along the path;
    Alg. 9 bends it into a widening 2-D blob.

    Returns
    -------
    ax, clouds : list of ParticleSet (one per step)
    """
    ax = _axes(ax, (7, 3.5))
    controls = [Control(turn=0.0, drive=5.0)] * int(steps)
    clouds = prediction_spread([10.0, 50.0, 0.0], controls, int(particles), MotionNoise(encoder_sigma, gyro_sigma), np.random.default_rng(seed), heading_known)
    for k in range(0, len(clouds), max(1, int(every))):
        c = clouds[k]
        ax.plot(c.x, c.y, ".", ms=2, alpha=0.5, label=f"after {k + 1} steps")
    ax.set_aspect("equal")
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in)")
    ax.set_title(("Alg. 8 (known heading)" if heading_known else "Alg. 9 (gyro heading)") + f", σ_d = {encoder_sigma:g} in, σ_θ = {gyro_sigma:g} rad", fontsize=9)
    ax.legend(fontsize=7, markerscale=4, loc="upper left")
    return ax, clouds


# ---------------------------------------------------------------------------
# full runs (Figs. 5.10, 5.11)
# ---------------------------------------------------------------------------


def run_pf(sensors=PANEL_SENSORS, particles: int = 100, resampler: str = "systematic", interval: int = 1, encoder_sigma: float = 1.0, gyro_sigma: float = 0.005,
           ir_sigma: float = 1.0, light_sigma: float = 0.1, fusion: str = "product", unknown_start: bool = False, kidnap=None, seed: int = 0, map="default", **options):
    """Simulate the route and run the particle filter on it (one seed).

    The simulator's noise (``encoder_sigma``, ``gyro_sigma``, ``ir_sigma``,
    ``light_sigma``) is also what the filter assumes.

    Returns
    -------
    RunResult
        With ``extras["algorithm"]`` the filter.
    """
    noise = NoiseConfig(encoder_sigma=encoder_sigma, gyro_sigma=gyro_sigma, ir_sigma=ir_sigma, light_sigma=light_sigma)
    opts = dict(particles=int(particles), resample=resampler, fusion=fusion, unknown_start=bool(unknown_start), encoder_sigma=encoder_sigma, gyro_sigma=gyro_sigma, noise=noise)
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
    """Position error per step of several runs, ``{label: RunResult}`` (Fig. 5.11)."""
    ax = _axes(ax, (7, 3))
    for label, r in results.items():
        e = position_errors(r.estimates, r.truth)
        ax.plot(np.arange(len(e)), e, label=f"{label} (MSE {np.mean(e ** 2):.2f} in²)")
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
    ax2.set_ylabel("|heading error| (deg)", color="tab:red")
    ax.set_xlabel("step")
    ax.set_ylabel("heading (deg)")
    ax.legend(loc="upper left", fontsize=8)
    return ax


def plot_pf_run(sensors=PANEL_SENSORS, particles: int = 100, resampler: str = "systematic", interval: int = 1, encoder_sigma: float = 1.0, ir_sigma: float = 1.0,
                light_sigma: float = 0.1, fusion: str = "product", seed: int = 0, map="default"):
    """The widget's figure: tracked path on the map and error per step.

    Returns
    -------
    fig, axes, result
    """
    import matplotlib.pyplot as plt

    unknown = [s for s in sensors if s not in PANEL_SENSORS]
    if unknown:
        raise ValueError(f"sensor(s) {', '.join(unknown)} cannot weight particles; expected some of {', '.join(PANEL_SENSORS)}")
    if resampler not in RESAMPLERS:
        raise ValueError(f"unknown resampler {resampler!r}; expected one of {', '.join(RESAMPLERS)}")
    world = load_map(map)
    result = run_pf(sensors, particles, resampler, interval, encoder_sigma, 0.005, ir_sigma, light_sigma, fusion, seed=seed, map=world)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.3), gridspec_kw={"width_ratios": [1, 1.4]})
    plot_tracked_path(result, world, ax=axes[0])
    label = ",".join(sensors) if sensors else "no sensors"
    plot_error_comparison({label: result}, ax=axes[1])
    axes[0].set_title(f"{particles} particles, {resampler}, resample every {interval}", fontsize=9)
    fig.tight_layout()
    return fig, axes, result


class _Panel:
    """Mixin: redraw a plotting function into an Output widget on every change."""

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
        import matplotlib.pyplot as plt
        from msslam_teach.viz.widgets import show_figure

        fig, _, result = self.plot(**self.parameters())
        self.redraws += 1
        self.result = result
        show_figure(self.output, fig)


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
        rows = [w.HBox([c[n] for n in PANEL_SENSORS]),
                w.HBox([w.VBox([c["particles"], c["resampler"], c["interval"]]), w.VBox([c["encoder_sigma"], c["ir_sigma"], c["light_sigma"], c["seed"]])])]
        super().__init__(self._build(c, rows))
        self.redraw()

    plot = staticmethod(plot_pf_run)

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


# ---------------------------------------------------------------------------
# unknown start, kidnapping: particles over the probability map
# ---------------------------------------------------------------------------


def plot_cloud(pf, scan, truth=None, ax=None, title=None):
    """The filter's particles over its fused probability map of ``scan`` (Figs. 5.13–5.15, C.3)."""
    ax = _axes(ax)
    cells, fused = pf.probability_map(scan)
    f = len(pf._free)
    if fused is not None and fused.size > f:  # several headings: the best one per cell
        fused = np.nanmax(fused.reshape(-1, f), axis=0) if np.isfinite(fused).any() else fused[:f]
        cells = cells[:f]
    cell = pf.config.generation_cell
    w, h = pf.world.width, pf.world.height
    nx, ny = int(np.ceil(w / cell)), int(np.ceil(h / cell))
    img = np.full((ny, nx), np.nan)
    ix = np.clip((cells[:, 0] // cell).astype(int), 0, nx - 1)
    iy = np.clip((cells[:, 1] // cell).astype(int), 0, ny - 1)
    img[iy, ix] = fused if fused is not None else np.nan
    if np.all(np.isnan(img)):
        img = np.zeros_like(img)
    ax.imshow(img / np.nanmax(img) if np.nanmax(img) > 0 else img, origin="lower", extent=(0, nx * cell, 0, ny * cell), cmap="Greys", alpha=0.8)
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
    world = load_map(map)
    sim = Simulator(world, SimConfig(sensors=tuple(sensors) + tuple(s for s in ("gyro", "encoder") if s not in sensors), kidnap=kidnap), seed=seed)
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0].spawn(1)[0])
    pf = make_pf(world, world.start, tuple(sensors), rng, particles=particles, **options)
    controls = sim.planned_controls()
    wanted = {len(controls) - 1 if s is None else int(s) for s in steps_at}
    keep, est, truth = [], [], []
    for t, (turn, drive) in enumerate(controls):
        c = Control(sim.turn(turn), sim.drive(drive), turn, drive)
        scan = sim.scan()
        pf.step(c, scan)
        est.append(pf.estimate())
        truth.append(sim.true_pose())
        if t in wanted:
            keep.append({"step": t, "particles": pf.particles.copy(), "scan": scan, "truth": truth[-1], "estimate": est[-1]})
    errors = position_errors(np.asarray(est), np.asarray(truth))
    keep[0]["errors"] = errors
    keep[0]["pf"] = pf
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


def convergence_movie(seed: int = 0, steps: int = 20, particles: int = 100, sensors=SENSORS, every: int = 1, map="default"):
    """A recorder in movie mode over an unknown start: particles gathering on the robot.

    Returns
    -------
    Recorder
        ``recorder.animation()`` is the animation; the book embeds it with
        ``to_jshtml()`` so it plays in the static HTML.
    """
    from msslam_teach.experiments.runner import run
    from msslam_teach.viz.recorder import Recorder

    world = load_map(map)
    rec = Recorder(mode="movie", every=every, figsize=(4.5, 4.5))
    rec.subscribe(MapView(world))
    sim = Simulator(world, SimConfig(sensors=tuple(sensors) + tuple(s for s in ("gyro", "encoder") if s not in sensors)), seed=seed)
    # the filter's generator as simulate_run makes it, so seed k here is seed k of a sweep
    rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0].spawn(1)[0])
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
    ax.plot(deg, before, label="before the turn")
    if turn is None:
        ax.plot(deg, after, label="after the turn")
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
    ax.set_xlabel("index (zero lag at %d)" % (0 if circular else n))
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
    ax.axhline(target_deg, color="tab:red", lw=0.8)
    ax.set_xlabel("turn interval")
    ax.set_ylabel("turn (deg)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def plot_light_turn(turn_deg: float = 72.0, two_sources: bool = True, noise_sigma: float = 0.05, slip_sigma: float = 0.15, seed: int = 0):
    """Appendix A1's widget figure: the two scans, their cross-covariance and a tracked turn.

    Returns
    -------
    fig, axes, result
        ``result``: ``turn_from_scans`` (deg) and the tracker's dict.
    """
    import matplotlib.pyplot as plt

    if not 1.0 <= float(turn_deg) <= 180.0:
        raise ValueError(f"turn_deg must be between 1 and 180 degrees, got {turn_deg!r}")
    before, after = light_scan_pair(turn_deg, two_sources, noise_sigma, seed)
    world = load_map("default")
    tracked = track_turn(np.radians(turn_deg), (40.0, 50.0, 0.3), default_sources(two_sources), slip_sigma=slip_sigma,
                         scan_config=LightScanConfig(noise_sigma=noise_sigma), rng=np.random.default_rng(seed), walls=world.walls)
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.4))
    plot_light_scans(before, after, ax=axes[0])
    _, turn = plot_cross_covariance(before, after, ax=axes[1])
    plot_turn_tracking(tracked, turn_deg, ax=axes[2])
    axes[2].set_title(f"Alg. 10: true {np.degrees(tracked['true_turn']):.1f}°, tracked {np.degrees(tracked['estimate']):.1f}°", fontsize=9)
    fig.tight_layout()
    return fig, axes, {"scan_turn_deg": turn, "tracked": tracked}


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

    def parameters(self) -> dict:
        return {k: v.value for k, v in self.controls.items()}


def light_turn_panel(**kwargs) -> LightTurnPanel:
    """Appendix A1's widget panel; see :class:`LightTurnPanel`."""
    return LightTurnPanel(**kwargs)


__all__ = [
    "plot_prediction_spread", "run_pf", "plot_tracked_path", "plot_error_comparison", "plot_heading", "plot_pf_run", "PFPanel", "pf_panel",
    "plot_cloud", "snapshots", "plot_snapshots", "convergence_movie", "light_scan_pair", "plot_light_scans", "plot_cross_covariance",
    "plot_turn_tracking", "plot_light_turn", "LightTurnPanel", "light_turn_panel",
]
