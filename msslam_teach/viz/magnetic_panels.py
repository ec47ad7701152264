"""Figures and panels of the chapter *Adding a sensor* (the downward magnetometer).

* :func:`plot_field`: the room's magnetic anomaly with the route, and the
  known-field likelihood of two readings on the whole floor (a strong one
  that few places share, a weak one that most of the floor shares);
* :func:`learned_run`: one FastSLAM run (the chapter's two-lap setting, IR
  failing in the second lap) with or without the magnetometer, recording at
  every step the truth, the estimate and the field map learned by the
  heaviest particle;
* :class:`LearnedMapFigure`: that run drawn at one step (the true field and
  both paths; the heaviest particle's learned map; the error of this run
  against the run with the other sensor set), built once and redrawn in
  place; :func:`learned_map_panel` is the live widget (noise, magnetometer
  on/off, step) and :func:`learned_map_twin` its kernel-free twin
  (noise × on/off × a player over the steps).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

SETTING = "slam_ir_failed"
TWIN_SIGMAS = (0.5, 1.0, 3.0)
TWIN_STEP_EVERY = 8


# -- the static figure ------------------------------------------------------------
def plot_field(map="default", readings=None, axes=None):
    """The anomaly over the floor (left) and the known-field likelihood of two readings (middle, right).

    ``readings``: two readings in µT; by default the anomaly at the route's
    strongest point and 0.3 µT (most of the floor reads about that). Returns
    ``(fig, axes, info)`` with ``info["share"]``: the fraction of the floor
    where each reading's likelihood is above half its best.
    """
    from msslam_teach.io.types import Reading
    from msslam_teach.sensing import GridSpec
    from msslam_teach.sensing.magnetic import MagneticModel
    from msslam_teach.viz.plots import plot_map
    from msslam_teach.world.builtin import load_map
    from msslam_teach.world.route import plan_route

    world = load_map(map)
    model = MagneticModel(world)
    grid = GridSpec.for_world(world)
    b = model.field.on_grid(grid)
    if readings is None:
        poses = np.asarray(plan_route(world.route, world.start, 5.0).poses)
        on_route = model.field.value(poses[:, 0], poses[:, 1])
        readings = (float(np.round(on_route[np.argmax(np.abs(on_route))], 1)), 0.3)
    if axes is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(13, 4.3), dpi=80)
        axes = fig.subplots(1, 3)
        fig.subplots_adjust(left=0.05, right=0.98, bottom=0.12, top=0.9, wspace=0.42)
    fig = axes[0].figure
    lim = float(np.ceil(np.abs(b).max() / 5) * 5)
    im = axes[0].imshow(b, origin="lower", extent=grid.extent, cmap="RdBu_r", vmin=-lim, vmax=lim)
    plot_map(world, ax=axes[0], joists=False, corners=False, beacon=False, route=False)
    axes[0].plot(world.route[:, 0], world.route[:, 1], "--", color="black", lw=1.2, label="route")
    axes[0].legend(loc="upper right", fontsize=7)
    fig.colorbar(im, ax=axes[0], fraction=0.046, pad=0.03, label="anomaly (µT)")
    axes[0].set_title(f"the floor's anomaly, map {world.name}", fontsize=9)
    share = []
    for ax, z in zip(axes[1:], readings):
        w = model.likelihood_grid(Reading("magnetic", 0.0, z), grid)
        share.append(float(np.mean(w > 0.5 * w.max())))
        ax.imshow(w, origin="lower", extent=grid.extent, cmap="Greys", vmin=0, vmax=1)
        plot_map(world, ax=ax, joists=False, corners=False, beacon=False, route=False)
        ax.set_title(f"likelihood of {z:g} µT: above half on {100 * share[-1]:.1f}% of the floor", fontsize=9)
    return fig, axes, {"readings": tuple(readings), "share": tuple(share), "range": (float(b.min()), float(b.max()))}


def describe_field(info) -> str:
    z, share = info["readings"], info["share"]
    return (
        f"Left: the simulated magnetic anomaly over the floor, from {info['range'][0]:.0f} to {info['range'][1]:.0f} µT, blue negative, "
        f"red positive, a few bumps over buried steel and near zero elsewhere, with the walls and the route (dashed). Middle: the likelihood "
        f"of a {z[0]:g} µT reading, high (dark) on {100 * share[0]:.1f}% of the floor, in thin rings around a few bumps. Right: the likelihood of a "
        f"{z[1]:g} µT reading, high on {100 * share[1]:.0f}% of the floor: most places share it."
    )


# -- the run the panel shows ---------------------------------------------------------
@lru_cache(maxsize=16)
def learned_run(magnetic: bool = True, sigma: float = 1.0, seed: int = 0, setting: str = SETTING) -> dict:
    """One run of the chapter's setting, step by step (deterministic, so cached per process).

    Returns ``truth`` and ``estimates`` ``(T, 3)``, ``errors`` ``(T,)`` in,
    ``maps`` ``(T, ny, nx)`` (the heaviest particle's learned field after each
    step, NaN where it never read; all NaN without the magnetometer),
    ``extent``, ``mse`` and the setting.
    """
    from msslam_teach.experiments.magnetic import MagneticNoise, run_setting
    from msslam_teach.experiments.magnetic import setting as get_setting

    s = get_setting(setting)
    maps = []

    def hook(slam, control, scan):
        algo = slam.sensors.get("magnetic")
        if algo is None:
            maps.append(None)
        else:
            maps.append(algo.field(int(np.argmax(slam.particles.log_w))).astype(np.float32))

    opts = dict(s.options, hooks=[hook])
    from dataclasses import replace

    res = run_setting(replace(s, options=opts), seed, magnetic, noise=MagneticNoise(magnetic_sigma=float(sigma)))
    shape = next((m.shape for m in maps if m is not None), (20, 20))
    stack = np.stack([m if m is not None else np.full(shape, np.nan, np.float32) for m in maps])
    err = np.hypot(*(res.estimates[:, :2] - res.truth[:, :2]).T)
    return {
        "truth": res.truth,
        "estimates": res.estimates,
        "errors": err,
        "maps": stack,
        "mse": float(res.metrics["mse"]),
        "setting": s,
        "magnetic": bool(magnetic),
        "sigma": float(sigma),
        "seed": int(seed),
    }


class LearnedMapFigure:
    """The learned-map figure, built once and redrawn in place.

    Left: the true field (fixed), the true path (solid green) and the estimate
    up to the step (dashed blue). Middle: the heaviest particle's learned map
    at the step (grey where it never read) with its estimate. Right: this
    run's error (solid) and the error of the same seed with the other sensor
    set (dotted grey), a marker at the step, the IR failure shaded.
    """

    def __init__(self, map="default", blit: bool = True):
        from matplotlib.figure import Figure

        from msslam_teach.sensing import GridSpec
        from msslam_teach.viz.plots import InPlaceCanvas, plot_map
        from msslam_teach.world.builtin import load_map
        from msslam_teach.world.magnetic_field import field_for

        self.world = load_map(map)
        grid = GridSpec.for_world(self.world, cell=2.0)
        b = field_for(self.world).on_grid(grid)
        self.lim = float(np.ceil(np.abs(b).max() / 5) * 5)
        self.fig = Figure(figsize=(12, 4.0), dpi=80)
        self.ax_true, self.ax_learned, self.ax_err = self.fig.subplots(1, 3, gridspec_kw={"width_ratios": [1, 1, 1.25]})
        self.fig.subplots_adjust(left=0.05, right=0.98, bottom=0.13, top=0.9, wspace=0.25)
        self.canvas = InPlaceCanvas(self.fig, blit=blit)
        kw = dict(origin="lower", cmap="RdBu_r", vmin=-self.lim, vmax=self.lim, interpolation="nearest")
        self.ax_true.imshow(b, extent=grid.extent, **kw)
        self.ax_true.set_title("true field, paths", fontsize=9)
        import matplotlib

        cmap = matplotlib.colormaps["RdBu_r"].with_extremes(bad="#c8c8c8")
        self.learned = self.ax_learned.imshow(np.full((20, 20), np.nan), extent=(0, self.world.width, 0, self.world.height), **dict(kw, cmap=cmap))
        for ax in (self.ax_true, self.ax_learned):
            plot_map(self.world, ax=ax, joists=False, corners=False, beacon=False, route=False)
        (self.truth_line,) = self.ax_true.plot([], [], "-", color="tab:green", lw=2.2, label="true path")
        (self.est_line,) = self.ax_true.plot([], [], "--", color="tab:blue", lw=1.4, label="estimate")
        (self.est_learned,) = self.ax_learned.plot([], [], "--", color="black", lw=1.0)
        (self.robot,) = self.ax_learned.plot([], [], "o", color="black", ms=5, mfc="white")
        self.ax_true.legend(loc="upper right", fontsize=7)
        (self.err_line,) = self.ax_err.plot([], [], "-", color="tab:blue", lw=1.8, label="this run")
        (self.other_line,) = self.ax_err.plot([], [], ":", color="dimgray", lw=1.6, label="other sensors")
        (self.marker,) = self.ax_err.plot([], [], "s", color="tab:blue", ms=6)
        self.span = None
        self.ax_err.set_xlabel("step")
        self.ax_err.set_ylabel("position error (in)")
        self.ax_err.grid(alpha=0.3)
        self.legend = self.ax_err.legend(loc="upper left", fontsize=8)
        self.canvas.moving(self.learned, self.est_line, self.est_learned, self.robot, self.marker, self.ax_learned.title, layer=2)
        self.canvas.moving(self.truth_line, self.err_line, self.other_line, self.ax_err.title, self.legend, layer=1)
        self._run_key = None

    def set_run(self, run: dict, other: dict) -> None:
        """Show ``run`` against ``other`` (the same seed with the other sensor set)."""
        from msslam_teach.viz.plots import nice_bound

        key = (run["magnetic"], run["sigma"], run["seed"], other["magnetic"])
        if key == self._run_key:
            return
        self._run_key = key
        T = len(run["errors"])
        steps = np.arange(1, T + 1)
        self.truth_line.set_data(run["truth"][:, 0], run["truth"][:, 1])
        self.err_line.set_data(steps, run["errors"])
        self.other_line.set_data(steps, other["errors"])
        self.err_line.set_label("with magnetometer" if run["magnetic"] else "without")
        self.other_line.set_label("without" if run["magnetic"] else "with magnetometer")
        self.canvas.forget(self.legend)
        self.legend.remove()
        self.legend = self.ax_err.legend(handles=[self.err_line, self.other_line], loc="upper left", fontsize=8)
        top = nice_bound(1.05 * max(run["errors"].max(), other["errors"].max()))
        fails = run["setting"].failures.get("ir")
        relayout = self.ax_err.get_xlim() != (0.0, T + 1.0) or self.ax_err.get_ylim() != (0.0, top)
        if relayout:
            self.ax_err.set_xlim(0.0, T + 1.0)
            self.ax_err.set_ylim(0.0, top)
            if self.span is not None:
                self.span.remove()
            if fails is not None:
                self.span = self.ax_err.axvspan(fails[0], T + 1 if fails[1] is None else fails[1], color="#f4d6c4", alpha=0.6, zorder=0)
                self.ax_err.text(fails[0] + 1, 0.93 * top, "IR failed", fontsize=8, color="#8a3b12")
            self.canvas.invalidate()
        self.ax_err.set_title(
            f"seed {run['seed']}, magnetometer σ {run['sigma']:g} µT: MSE {run['mse']:.1f} in² "
            f"({'without' if run['magnetic'] else 'with'}: {other['mse']:.1f})",
            fontsize=9,
        )
        self.canvas.moving(self.legend, layer=1)
        self.canvas.changed(1)
        self.run = run

    def show_step(self, step: int) -> None:
        """Draw the run after step ``step`` (1-based)."""
        run = self.run
        k = int(np.clip(step, 1, len(run["errors"]))) - 1
        est = run["estimates"][: k + 1]
        self.est_line.set_data(est[:, 0], est[:, 1])
        self.est_learned.set_data(est[:, 0], est[:, 1])
        self.robot.set_data([est[-1, 0]], [est[-1, 1]])
        self.learned.set_data(run["maps"][k])
        seen = int(np.isfinite(run["maps"][k]).sum())
        self.ax_learned.set_title(
            f"heaviest particle's learned field, step {k + 1}: {seen} cells read" if run["magnetic"] else f"no magnetometer: nothing learned (step {k + 1})",
            fontsize=9,
        )
        self.marker.set_data([k + 1], [run["errors"][k]])
        self.canvas.changed(2)


def describe_learned(run: dict, other: dict, step: int) -> str:
    k = int(np.clip(step, 1, len(run["errors"]))) - 1
    seen = int(np.isfinite(run["maps"][k]).sum())
    what = (
        f"Middle: the heaviest particle's learned field map after step {k + 1}, {seen} of {run['maps'][k].size} cells read, the rest grey."
        if run["magnetic"]
        else "Middle: no magnetometer, so no learned map (all grey)."
    )
    return (
        f"FastSLAM on two laps of the route, IR failing from step 70, seed {run['seed']}, "
        f"{'with' if run['magnetic'] else 'without'} the magnetometer (σ {run['sigma']:g} µT). Left: the true field, the true path "
        f"(solid green) and the estimate so far (dashed blue). {what} Right: position error of this run (solid), "
        f"{run['errors'][k]:.1f} in at step {k + 1}, MSE {run['mse']:.1f} in², against the run {'without' if run['magnetic'] else 'with'} "
        f"it (dotted), MSE {other['mse']:.1f} in²."
    )


_FIGURES: dict = {}


def _figure(map="default") -> LearnedMapFigure:
    f = _FIGURES.get(map)
    if f is None:
        f = _FIGURES[map] = LearnedMapFigure(map)
    return f


def learned_map_frames(magnetic: bool = True, sigma: float = 1.0, seed: int = 0, every: int = TWIN_STEP_EVERY):
    """The twin's frames of one run: every ``every``-th step, each (frame, alt)."""
    from msslam_teach.viz.plots import encode_frame

    run, other = learned_run(bool(magnetic), float(sigma), int(seed)), learned_run(not magnetic, float(sigma), int(seed))
    f = _figure()
    f.set_run(run, other)
    out = []
    for step in range(every, len(run["errors"]) + 1, every):
        f.show_step(step)
        out.append(encode_frame(f.canvas, describe_learned(run, other, step), colors=64))
    return out


def learned_map_twin(seed: int = 0, sigmas=TWIN_SIGMAS, every: int = TWIN_STEP_EVERY):
    """The kernel-free twin: magnetometer noise × on/off × a player over every ``every``-th step."""
    from msslam_teach.viz.plots import in_process_twin
    from msslam_teach.viz.twin import player, select, toggle

    T = len(learned_run(True, float(sigmas[0]), int(seed))["errors"])
    steps = list(range(every, T + 1, every))
    return in_process_twin(
        learned_map_frames,
        [
            select(
                "sigma",
                tuple(float(s) for s in sigmas),
                "magnetometer σ",
                default=1.0 if 1.0 in sigmas else float(sigmas[0]),
                texts=[f"{s:g} µT" for s in sigmas],
            ),
            toggle("magnetic", "magnetometer on", default=True),
            player("step", len(steps), "step", texts=[str(s) for s in steps]),
        ],
        fixed={"seed": int(seed), "every": int(every)},
        title="FastSLAM learns the floor's magnetic field",
    )


def learned_map_panel(seed: int = 0, sigma: float = 1.0, magnetic: bool = True, step: int | None = None):
    """The live widget: magnetometer σ, on/off and the step; returns an ``ipywidgets.VBox``.

    The box has ``controls``, ``output``, ``redraws`` and ``figure``.
    """
    import ipywidgets as w

    first = learned_run(bool(magnetic), float(sigma), int(seed))
    T = len(first["errors"])
    style = dict(continuous_update=False, style={"description_width": "10em"}, layout=w.Layout(width="28em"))
    controls = {
        "sigma": w.SelectionSlider(options=[0.25, 0.5, 1.0, 2.0, 3.0, 5.0], value=float(sigma), description="magnetometer σ (µT)", **style),
        "magnetic": w.Checkbox(value=bool(magnetic), description="magnetometer on"),
        "step": w.IntSlider(value=T if step is None else int(step), min=1, max=T, description="step", **style),
    }
    output = w.Output()
    box = w.VBox([w.HBox([controls["sigma"], controls["magnetic"]]), controls["step"], output])
    figure = LearnedMapFigure()
    box.controls, box.output, box.redraws, box.figure = controls, output, 0, figure

    def redraw(change=None):
        m, s = controls["magnetic"].value, float(controls["sigma"].value)
        figure.set_run(learned_run(m, s, int(seed)), learned_run(not m, s, int(seed)))
        figure.show_step(controls["step"].value)
        box.redraws += 1
        figure.canvas.show(output)

    for c in controls.values():
        c.observe(redraw, names="value")
    redraw()
    return box


def _change_step(panel, k: int) -> None:
    panel.controls["step"].value = 8 + (k * 13) % 120


def _change_sigma(panel, k: int) -> None:
    panel.controls["sigma"].value = (0.5, 1.0, 2.0)[k % 3]


# live redraws timed by ``msslam-teach bench --only panels``: a step (drawing only), a noise level (a new run the first time)
REDRAW_CASES = [("magnetic step", lambda: learned_map_panel(), _change_step), ("magnetic sigma", lambda: learned_map_panel(), _change_sigma)]
