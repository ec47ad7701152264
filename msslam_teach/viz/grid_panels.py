"""Figures and widget panels for the Bayes-filter and map-fusion chapters (3 and 4).

Plain functions draw (``plot_bayes1d``, ``plot_probability_map``,
``plot_belief_snapshots``); the panels wrap them in ipywidgets with
``continuous_update=False``. :class:`FusionFigure` keeps its matplotlib
artists and only swaps the image data, and its panel shows the canvas as a
PNG encoded straight from that render, so a redraw of the 100 x 100 maps is
a few tens of milliseconds (measured by ``msslam-teach bench --only grid``).
"""

from __future__ import annotations

import numpy as np

from msslam_teach.io.types import Reading
from msslam_teach.localization.bayes1d import boards_line, joist_line, run_bayes1d, simulate_line
from msslam_teach.localization.fusion import RULES, STATIC_WEIGHTS, fuse, weighted_argmax_estimate
from msslam_teach.sensing import GridSpec, encoder_reading, models_for
from msslam_teach.simconfig import NoiseConfig
from msslam_teach.viz.world_panel import simulate_readings
from msslam_teach.world.builtin import load_map

FUSION_SENSORS = ("ir", "joist", "light", "encoder")
"""The sensors with a position map (thesis Figs. 5.2–5.7)."""

FLOORS = {"joists": "the default map's joists (16 in gaps, 2 in boards)", "boards": "five irregular boards"}


def _wall_polyline(world):
    """All walls as one x, y polyline broken by NaN (a single artist draws fast)."""
    w = world.walls
    xs = np.column_stack([w[:, 0], w[:, 2], np.full(len(w), np.nan)]).ravel()
    ys = np.column_stack([w[:, 1], w[:, 3], np.full(len(w), np.nan)]).ravel()
    return xs, ys


def _axes(ax=None, figsize=(5, 5)):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=figsize)
    return ax


# -- chapter 3: the 1-D filter -------------------------------------------------


def floor_line(kind: str = "joists"):
    """The line of floor for the 1-D examples: the default map's joists or irregular boards."""
    if kind == "joists":
        return joist_line(load_map("default").joists)
    if kind == "boards":
        return boards_line([9, 25, 31, 52, 80])
    raise ValueError(f"floor {kind!r} is not known; expected one of {', '.join(FLOORS)}")


def bayes1d_run(motion_sigma=0.5, sensor_sigma=0.25, sensor_on=True, floor="joists", steps=40, seed=0, known_start=False):
    """Simulate and filter the robot on a line (Alg. 1); returns ``(line, run)``.

    The robot drives 2-in steps from 5 in; the truth uses the same noise the
    filter assumes (``motion_sigma`` per step, ``sensor_sigma`` on the
    reading).
    """
    line = floor_line(floor)
    rng = np.random.default_rng(seed)
    run = simulate_line(line, int(steps), rng, start=5.5, motion_sigma=motion_sigma, sensor_sigma=sensor_sigma)
    prior = None
    if known_start:
        prior = np.zeros(line.n)
        prior[5] = 1.0
    run_bayes1d(line, run, max(motion_sigma, 1e-3), max(sensor_sigma, 0.05), sensor_on, prior=prior)
    return line, run


class Bayes1DFigure:
    """The 1-D Bayes filter at one step, redrawn in place.

    Top, the floor (boards shaded brown) and the robot (solid green line);
    middle, the belief at the step (a filled blue histogram) with the true
    position (dashed green); bottom, the belief of every step as an image
    (bright = likely), the true positions as white dots and the step shown
    as a red line. :meth:`run` filters a new run; :meth:`show_step` moves to
    another step of it, which only redraws the moving artists.

    Parameters
    ----------
    axes : three matplotlib axes, optional
        A figure of its own otherwise.
    blit : bool
        Render the fixed part once (the live panel and the twin's frames).
    """

    def __init__(self, axes=None, blit: bool = True):
        from msslam_teach.viz.plots import InPlaceCanvas

        if axes is None:
            from matplotlib.figure import Figure

            fig = Figure(figsize=(8, 6), dpi=80)
            axes = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [1, 2, 2]})
            fig.subplots_adjust(left=0.09, right=0.98, bottom=0.09, top=0.95, hspace=0.12)
        self.axes = tuple(axes)
        self.fig = self.axes[0].figure
        self.canvas = InPlaceCanvas(self.fig, blit=blit)
        ax0, ax1, ax2 = self.axes
        self.floor_fill = None
        self.floor_name = None
        (self.robot,) = ax0.plot([], [], "-", color="tab:green", lw=2, label="robot")
        ax0.set_yticks([])
        ax0.set_ylim(0, 2.2)  # the boards fill the lower half, the legend the upper
        self.belief = ax1.stairs(np.zeros(1), np.array([0.0, 1.0]), fill=True, color="tab:blue", label="belief")
        (self.truth_mark,) = ax1.plot([], [], "--", color="tab:green", lw=1.2, label="true position")
        ax1.set_ylabel("belief")
        self.history = ax2.imshow(np.zeros((2, 2)), aspect="auto", origin="lower", cmap="viridis", interpolation="nearest")
        (self.truth_dots,) = ax2.plot([], [], ".", color="white", ms=3, label="truth")
        (self.step_line,) = ax2.plot([], [], "-", color="tab:red", lw=0.8)
        ax2.set_ylabel("step")
        ax2.set_xlabel("position along the line (in)")
        # layer 1 changes with the run (the belief's y axis follows its peak,
        # so a new run needs no full render; the history's legend is drawn over
        # the history), layer 2 with the step shown
        self.canvas.moving(ax1.yaxis, self.history, self.truth_dots, ax2.legend(loc="upper left", fontsize=7), layer=1)
        self.canvas.moving(self.robot, ax0.title, self.belief, self.truth_mark, self.step_line, layer=2)
        self.line = self.result = None
        self.step = 0

    def run(self, motion_sigma=0.5, sensor_sigma=0.25, sensor_on=True, floor="joists", steps=40, seed=0, known_start=False):
        """Filter a new run (:func:`bayes1d_run`) and draw its history; returns ``(line, run)``."""
        from msslam_teach.viz.plots import nice_bound

        line, run = bayes1d_run(motion_sigma, sensor_sigma, sensor_on, floor, steps, seed, known_start)
        ax0, ax1, ax2 = self.axes
        length = line.n * line.cell
        if floor != self.floor_name:
            if self.floor_fill is not None:
                self.floor_fill.remove()
            self.floor_fill = ax0.fill_between(line.positions, 0, line.expected, step="mid", color="#d9b38c", label="joist / board")
            # one legend for the top two rows, in the floor strip, which nothing covers
            ax0.legend(handles=[self.floor_fill, self.robot, self.belief, self.truth_mark], loc="upper right", fontsize=7, ncols=4)
            ax0.set_xlim(0, length)
            self.floor_name = floor
            self.canvas.invalidate()
        self.belief.set_data(run.beliefs[0], np.arange(line.n + 1) * line.cell)
        self.history.set_data(run.beliefs)
        self.history.set_extent((0, length, -0.5, len(run.beliefs) - 0.5))
        self.history.set_clim(0, float(run.beliefs.max()))
        self.truth_dots.set_data(run.truth, np.arange(1, len(run.truth) + 1))
        ax1.set_ylim(0.0, nice_bound(1.05 * float(run.beliefs.max())))  # in round values: frames of a run share it
        if ax2.get_ylim() != (-0.5, len(run.beliefs) - 0.5):  # the number of steps: the rendered axes change
            ax2.set_ylim(-0.5, len(run.beliefs) - 0.5)
            self.canvas.invalidate()
        self.canvas.changed(1)
        self.line, self.result = line, run
        return line, run

    def show_step(self, step: int) -> int:
        """Show the belief after ``step`` steps (0 = before the first move); returns the step shown."""
        line, run = self.line, self.result
        step = int(np.clip(step, 0, len(run.truth)))
        ax0 = self.axes[0]
        self.belief.set_data(run.beliefs[step], np.arange(line.n + 1) * line.cell)
        if step:
            x = float(run.truth[step - 1])
            self.robot.set_data([x, x], [0, 2.2])
            self.truth_mark.set_data([x, x], [0, self.axes[1].get_ylim()[1]])
            ax0.set_title(f"step {step}: reading {run.readings[step - 1]:.2f}", fontsize=9)
        else:
            self.robot.set_data([], [])
            self.truth_mark.set_data([], [])
            ax0.set_title(
                "step 0: before the first move, the belief is uniform" if np.ptp(run.beliefs[0]) == 0 else "step 0: before the first move", fontsize=9
            )
        self.step_line.set_data([0, line.n * line.cell], [step, step])
        self.step = step
        return step

    def update(self, motion_sigma=0.5, sensor_sigma=0.25, sensor_on=True, floor="joists", step=20, steps=40, seed=0, known_start=False):
        """Filter the run and show one step: what a redraw of the panel does. Returns ``(line, run)``."""
        key = (motion_sigma, sensor_sigma, sensor_on, floor, steps, seed, known_start)
        if key != getattr(self, "_key", None):
            self.run(*key)
            self._key = key
        self.show_step(step)
        return self.line, self.result

    def png(self) -> bytes:
        return self.canvas.png()


def plot_bayes1d(motion_sigma=0.5, sensor_sigma=0.25, sensor_on=True, floor="joists", step=20, steps=40, seed=0, known_start=False, axes=None):
    """The 1-D Bayes filter at one step: the floor, the belief, the belief over time.

    Parameters
    ----------
    motion_sigma : float
        Odometry error per 2-in step, in.
    sensor_sigma : float
        Joist-reading noise (and what the filter assumes).
    sensor_on : bool
        False: prediction only, the belief spreads.
    floor : {"joists", "boards"}
    step : int
        Which step to show (0 = before the first move).
    axes : three matplotlib axes, optional
        A new (pyplot) figure otherwise.

    Returns
    -------
    fig, axes, (line, run)
    """
    if axes is None:
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True, gridspec_kw={"height_ratios": [1, 2, 2]})
        fig.subplots_adjust(left=0.09, right=0.98, bottom=0.09, top=0.95, hspace=0.12)
    f = Bayes1DFigure(axes, blit=False)
    line, run = f.update(motion_sigma, sensor_sigma, sensor_on, floor, step, steps, seed, known_start)
    return f.fig, f.axes, (line, run)


BAYES1D_SENSORS = {"off": (False, 0.25), "σ 0.1": (True, 0.1), "σ 0.4": (True, 0.4)}
"""The twin's "joist sensor" control: off, or on with a sharp or a vague reading."""
BAYES1D_STEPS = (0, 1, 2, 3, 4, 6, 8, 10, 15, 20, 30, 40)
"""The steps the twin's player shows: every step while the first boards are met, then sparser."""


def describe_bayes1d(floor: str, sensor: str, motion_sigma: float, line, run, step: int) -> str:
    """Alt text of one frame of the 1-D filter: what the belief looks like at ``step``."""
    b = run.beliefs[step]
    x = line.positions
    peak = float(b.max())
    # the hypotheses: cells holding the top of the belief, grouped into runs of neighbours
    strong = b >= 0.5 * peak
    starts = int(np.sum(strong & ~np.concatenate([[False], strong[:-1]])))
    mass = float(b[np.abs(x - (run.truth[step - 1] if step else 0.0)) <= 5.0].sum()) if step else None
    where = f"the robot at {run.truth[step - 1]:.0f} in" if step else "the robot at the start, before its first move"
    text = (
        f"The 1-D Bayes filter on the {'irregular boards' if floor == 'boards' else 'regular joists'}, joist sensor "
        f"{sensor}, motion σ {motion_sigma:g} in, step {step} of {len(run.truth)}, {where}. "
    )
    if step == 0 or np.ptp(b) < 1e-12:
        text += "The belief is flat: every cell is equally likely."
    else:
        text += (
            f"The belief histogram has {starts} {'peak' if starts == 1 else 'peaks'} at half its height or more, "
            f"the highest at {x[int(np.argmax(b))]:.0f} in; {mass:.0%} of it lies within 5 in of the truth."
        )
    return text + " Below, the belief of every step as an image with the true positions as white dots."


_TWIN_FIGURES: dict = {}  # one figure per process for the twins' frames, redrawn for each


def draw_bayes1d_frames(floor="joists", sensor="σ 0.1", motion_sigma=0.5, seed=0):
    """The frames of :func:`bayes1d_twin` for one setting: one filter run, every step of
    :data:`BAYES1D_STEPS`, one figure redrawn (its fixed part once, the run's
    part once a run) and each frame encoded as it is drawn."""
    from msslam_teach.viz.plots import encode_frame

    on, sigma = BAYES1D_SENSORS[sensor]
    f = _TWIN_FIGURES.get("bayes1d")
    if f is None:
        f = _TWIN_FIGURES["bayes1d"] = Bayes1DFigure(blit=True)
    line, run = f.run(motion_sigma, sigma, on, floor, max(BAYES1D_STEPS), seed)
    frames = []
    for step in BAYES1D_STEPS:
        f.show_step(step)
        frames.append(encode_frame(f.canvas, describe_bayes1d(floor, sensor, motion_sigma, line, run, step)))
    return frames


def bayes1d_twin(seed: int = 0):
    """The kernel-free twin of :func:`bayes1d_panel`: floor × joist sensor × motion σ, and a player over the steps.

    2 floors × 3 sensor settings (off, σ 0.1, σ 0.4) × 2 motion σ (0.3 and
    1.5 in per step) = 12 filter runs, each played over
    :data:`BAYES1D_STEPS`.
    """
    from msslam_teach.viz.plots import in_process_twin
    from msslam_teach.viz.twin import player, select, slider

    return in_process_twin(
        draw_bayes1d_frames,
        [
            select("floor", tuple(FLOORS), "floor", default="boards", texts=("regular joists", "irregular boards")),
            select("sensor", tuple(BAYES1D_SENSORS), "joist sensor", default="σ 0.1"),
            slider("motion_sigma", (0.3, 1.5), "motion σ", default=0.3, unit="in"),
            player("step", len(BAYES1D_STEPS), "step", texts=[f"step {k}" for k in BAYES1D_STEPS]),
        ],
        fixed={"seed": seed},
        title="The Bayes filter on a line",
    )


# -- chapter 4: sensor maps and their fusion -------------------------------------


def sensor_maps_at(world, pose, sensors=FUSION_SENSORS, noise: NoiseConfig | None = None, seed: int = 0, grid: GridSpec | None = None, step: float = 5.0):
    """Every sensor's probability map for one reading taken at ``pose``.

    The readings are simulated (:func:`~msslam_teach.viz.world_panel.simulate_readings`);
    the encoder's reading is a ``step``-inch drive that ended at ``pose``,
    measured with the encoder's noise, from the previous position known to 1 in.

    Returns
    -------
    maps : dict of str -> (ny, nx) array
    readings : dict of str -> Reading
    """
    world = load_map(world)
    noise = noise or NoiseConfig()
    grid = grid or GridSpec.for_world(world)
    pose = np.asarray(pose, dtype=float)
    sensors = tuple(sensors)
    for s in sensors:
        if s not in FUSION_SENSORS:
            raise ValueError(f"sensor {s!r} has no position map; expected some of {', '.join(FUSION_SENSORS)}")
    scan_sensors = tuple(s for s in sensors if s != "encoder")
    raw = simulate_readings(world, pose, scan_sensors, noise, seed) if scan_sensors else {}
    readings = {name: Reading(name, 0.0, data) for name, data in raw.items() if data is not None}
    if "encoder" in sensors:
        rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(5)[4])
        prev = pose[:2] - step * np.array([np.cos(pose[2]), np.sin(pose[2])])
        measured = step + rng.normal(0.0, noise.encoder_sigma)
        readings["encoder"] = encoder_reading(abs(measured), prev, origin_sigma=1.0)
    models = models_for(world, list(readings), noise)
    maps = {name: models[name].likelihood_grid(r, grid, heading=pose[2]) for name, r in readings.items()}
    return maps, readings


def plot_probability_map(m, grid: GridSpec, world=None, ax=None, pose=None, title=None, cmap="viridis", estimate=None):
    """Draw a probability map (thesis Figs. 5.2–5.8) with the walls and the robot.

    NaN (no opinion) is drawn as a flat map with "no opinion" in the title.
    """
    ax = _axes(ax)
    a = np.asarray(m, dtype=float)
    if a.shape != grid.planar().shape:
        raise ValueError(f"map has shape {a.shape}, the grid {grid.planar().shape}")
    blank = np.all(np.isnan(a))
    ax.imshow(np.zeros_like(a) if blank else a, origin="lower", extent=grid.extent, cmap=cmap, interpolation="nearest")
    if world is not None:
        ax.plot(world.walls[:, [0, 2]].T, world.walls[:, [1, 3]].T, color="white", lw=1)
    if pose is not None:
        ax.plot(pose[0], pose[1], "o", mfc="none", mec="tab:red", ms=9, mew=2)
    if estimate is not None:
        ax.plot(estimate[0], estimate[1], "x", color="tab:orange", ms=9, mew=2)
    ax.set_title((title or "") + (" (no opinion)" if blank else ""), fontsize=9)
    ax.set_xticks([])
    ax.set_yticks([])
    return ax


class FusionFigure:
    """One figure of every sensor map and their fusion, redrawn in place.

    ``update(...)`` recomputes the maps for new parameters and swaps the image
    data of the existing artists; nothing is rebuilt, so redraws are fast.

    Parameters
    ----------
    map : str or WorldMap
    """

    def __init__(self, map="default"):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.ticker import NullLocator

        self.world = load_map(map)
        self.grid = GridSpec.for_world(self.world)
        names = FUSION_SENSORS + ("fused",)
        # a figure of its own on an Agg canvas (not one of pyplot's: the widget
        # panel shows it as an image, and nothing else displays it by surprise);
        # low dpi and no axis decorations: redraws cost the images, not the ticks
        self.fig = Figure(figsize=(2.3 * len(names), 2.6), dpi=72)
        FigureCanvasAgg(self.fig)
        axes = self.fig.subplots(1, len(names))
        self.axes = dict(zip(names, axes))
        self.images, self.marks = {}, {}
        empty = np.zeros(self.grid.shape)
        for name, ax in self.axes.items():
            self.images[name] = ax.imshow(empty, origin="lower", extent=self.grid.extent, cmap="viridis", interpolation="nearest", vmin=0, vmax=1)
            ax.plot(*_wall_polyline(self.world), color="white", lw=0.8)  # one artist for all walls
            (self.marks[name],) = ax.plot([], [], "o", mfc="none", mec="tab:red", ms=8, mew=1.5)
            ax.set_axis_off()
            ax.xaxis.set_major_locator(NullLocator())  # no tick layout on redraw
            ax.yaxis.set_major_locator(NullLocator())
        (self.est_mark,) = self.axes["fused"].plot([], [], "x", color="tab:orange", ms=9, mew=2)
        self.fig.tight_layout()
        self.maps, self.fused, self.estimate = {}, None, None

    def update(
        self,
        x=50.0,
        y=50.0,
        theta_deg=0.0,
        sensors=FUSION_SENSORS,
        weights=None,
        rule="weighted",
        ir_sigma=1.0,
        light_sigma=0.1,
        joist_sigma=0.0,
        encoder_sigma=1.0,
        seed=0,
    ):
        """Recompute the maps at pose ``(x, y, theta)`` and redraw them.

        ``sensors`` switches maps on; ``weights`` (default the static table)
        enter the ``weighted`` and ``product`` rules; the sigmas set both the
        simulated reading's noise and what the map assumes. Returns the fused
        map's neighbour-weighted arg-max ``[x, y]``.
        """
        if rule not in RULES:
            raise ValueError(f"fusion rule {rule!r} is not known; expected one of {', '.join(RULES)}")
        pose = np.array([x, y, np.radians(theta_deg)], dtype=float)
        noise = NoiseConfig(ir_sigma=ir_sigma, light_sigma=light_sigma, joist_sigma=joist_sigma, encoder_sigma=encoder_sigma)
        sensors = tuple(s for s in FUSION_SENSORS if s in tuple(sensors))
        maps, _ = sensor_maps_at(self.world, pose, sensors, noise, seed, self.grid)
        weights = dict(STATIC_WEIGHTS if weights is None else weights)
        self.maps = maps
        self.fused = fuse(maps, rule, weights) if maps else np.zeros(self.grid.shape)
        ok = np.isfinite(self.fused) & (self.fused > 0)
        self.estimate = weighted_argmax_estimate(self.fused, self.grid) if ok.any() else None
        for name in FUSION_SENSORS:
            m = maps.get(name)
            has = m is not None and not np.all(np.isnan(m))
            img = np.nan_to_num(m, nan=0.0) if has else np.zeros(self.grid.shape)
            self.images[name].set_data(img)
            self.images[name].set_clim(0, max(float(img.max()), 1e-12))
            w = weights.get(name, 1.0)
            if name not in sensors:
                title = f"{name}: off"
            elif not has:
                title = f"{name}: no opinion"
            else:
                title = f"{name} (w {w:g})"
            self.axes[name].set_title(title, fontsize=9)
        self.images["fused"].set_data(self.fused)
        self.images["fused"].set_clim(0, max(float(self.fused.max()), 1e-12))
        self.axes["fused"].set_title(f"{rule}", fontsize=9)
        for mark in self.marks.values():
            mark.set_data([x], [y])
        if self.estimate is not None:
            self.est_mark.set_data([self.estimate[0]], [self.estimate[1]])
        else:
            self.est_mark.set_data([], [])
        return self.estimate

    def draw(self) -> None:
        self.fig.canvas.draw()

    def png(self) -> bytes:
        """Draw and return the figure as PNG bytes, encoded straight from the
        canvas (one render, fast compression): what the widget panel shows."""
        import io

        from PIL import Image

        self.fig.canvas.draw()
        buf = io.BytesIO()
        Image.fromarray(np.asarray(self.fig.canvas.buffer_rgba())).save(buf, format="png", compress_level=1)
        return buf.getvalue()


def plot_fusion(
    x=50.0,
    y=50.0,
    theta_deg=0.0,
    sensors=FUSION_SENSORS,
    weights=None,
    rule="weighted",
    ir_sigma=1.0,
    light_sigma=0.1,
    joist_sigma=0.0,
    encoder_sigma=1.0,
    seed=0,
    map="default",
):
    """Every sensor's map and the fused map at one pose, as a new figure.

    Returns
    -------
    FusionFigure
        With ``fig`` (show it with ``IPython.display.display(f.fig)``),
        ``maps``, ``fused`` and ``estimate``.
    """
    f = FusionFigure(map)
    f.update(x, y, theta_deg, sensors, weights, rule, ir_sigma, light_sigma, joist_sigma, encoder_sigma, seed)
    return f


FUSION_PLACES = {
    "centre (50, 55)": (50.0, 55.0, -115.0),
    "right side (85, 50)": (85.0, 50.0, -143.0),
}
"""Poses ``(x in, y in, heading deg)`` of the fusion twin's "place" control
(the chapter's two poses, facing the lower left)."""


def draw_fusion_frame(
    map="default", place="centre (50, 55)", rule="weighted", joist=True, light=True, ir_sigma=1.0, light_sigma=0.1, joist_sigma=0.0, encoder_sigma=1.0, seed=0
):
    """One frame of :func:`fusion_twin`: the IR and encoder maps always, the
    joist and light maps when switched on, fused by ``rule`` with the static
    weights. One :class:`FusionFigure` per process and map is redrawn for
    every frame. Returns the encoded :class:`~msslam_teach.viz.twin.Frame`
    with its alt text (:func:`describe_fusion`)."""
    from msslam_teach.viz.plots import encode_frame

    if place not in FUSION_PLACES:
        raise ValueError(f"place {place!r} is not known; expected one of {', '.join(FUSION_PLACES)}")
    key = ("fusion", map) if isinstance(map, str) else None
    f = _TWIN_FIGURES.get(key) if key else None
    if f is None:
        f = FusionFigure(map)
        if key:
            _TWIN_FIGURES[key] = f
    x, y, deg = FUSION_PLACES[place]
    sensors = ("ir",) + (("joist",) if joist else ()) + (("light",) if light else ()) + ("encoder",)
    f.update(x, y, deg, sensors, None, rule, ir_sigma, light_sigma, joist_sigma, encoder_sigma, seed)
    return encode_frame(f.fig, describe_fusion({"place": place, "rule": rule}, (f.fig, f)))


def describe_fusion(values: dict, result) -> str:
    """Alt text of one fusion frame: which maps are on, the rule, and where the estimate landed."""
    f = result[1]
    x, y, _ = FUSION_PLACES[values["place"]]
    on = [n for n in FUSION_SENSORS if n in f.maps]
    off = [n for n in FUSION_SENSORS if n not in f.maps]
    text = (
        f"Five maps of the room side by side, bright where the reading fits: the IR, joist, light and encoder maps ({', '.join(off)} switched off and blank), "
        if off
        else "Five maps of the room side by side, bright where the reading fits: the IR, joist, light and encoder maps, "
    )
    text += f"and on the right their fusion by the {values['rule']} rule of the {', '.join(on)} maps. "
    text += f"A hollow red circle marks the robot at ({x:g}, {y:g}) in"
    if f.estimate is None:
        return text + "; the fused map is empty, so there is no estimate."
    err = float(np.hypot(f.estimate[0] - x, f.estimate[1] - y))
    return text + f"; an orange cross marks the fused estimate, {err:.1f} in from it."


def fusion_twin(map="default"):
    """The kernel-free twin of :func:`fusion_panel`: 2 places × 3 rules × the joist and light maps on or off.

    The IR corner map and the encoder ring are always on; the joist and
    light maps can be switched off, and the maps are added (Alg. 5), added
    with the static weights (Alg. 6) or multiplied (Bayes' rule).
    """
    from msslam_teach.viz.plots import in_process_twin
    from msslam_teach.viz.twin import select, toggle

    return in_process_twin(
        draw_fusion_frame,
        [
            select("place", tuple(FUSION_PLACES), "place"),
            select("rule", ("sum", "weighted", "product"), "fusion rule", default="weighted"),
            toggle("joist", "joist map", default=True),
            toggle("light", "light map", default=True),
        ],
        fixed={"map": map, "ir_sigma": 1.0, "light_sigma": 0.1, "joist_sigma": 0.0, "encoder_sigma": 1.0, "seed": 0},
        title="Sensor maps and their fusion",
    )


def plot_belief_snapshots(beliefs, steps, grid: GridSpec, world=None, truth=None, axes=None, titles=None):
    """The grid filter's x-y belief at a few steps, side by side.

    Parameters
    ----------
    beliefs : sequence of (ny, nx) arrays
        One belief per entry of ``steps`` (e.g. the recorder's ``grid_belief``).
    steps : sequence of int
        Step numbers (1-based) for the titles.
    truth : (T, 3) array, optional
        The true path; the true position at each step is circled.
    """
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(1, len(steps), figsize=(2.6 * len(steps), 2.8))
    axes = np.atleast_1d(axes)
    for i, (b, k, ax) in enumerate(zip(beliefs, steps, axes)):
        b = np.asarray(b)
        pose = None if truth is None else truth[k - 1]
        title = titles[i] if titles is not None else f"step {k}"
        plot_probability_map(np.sqrt(b / b.max()), grid, world, ax=ax, pose=pose, title=title)
    axes[0].figure.tight_layout()
    return axes


# -- widget panels -------------------------------------------------------------


def _slider_style():
    import ipywidgets as w

    return dict(continuous_update=False, style={"description_width": "8em"}, layout=w.Layout(width="24em"))


def bayes1d_panel(motion_sigma=0.5, sensor_sigma=0.25, sensor_on=True, floor="joists", step=20, seed=0):
    """An ipywidgets panel over :func:`plot_bayes1d`.

    Returns
    -------
    ipywidgets.VBox
        With ``.controls`` (name → widget), ``.redraws`` (count) and
        ``.last`` (the last ``(line, run)`` drawn).
    """
    import ipywidgets as w

    s = _slider_style()
    c = {
        "motion_sigma": w.FloatSlider(value=motion_sigma, min=0.0, max=3.0, step=0.1, description="motion σ (in)", **s),
        "sensor_sigma": w.FloatSlider(value=sensor_sigma, min=0.0, max=1.0, step=0.05, description="sensor σ", **s),
        "sensor_on": w.Checkbox(value=sensor_on, description="joist sensor on", indent=False),
        "floor": w.Dropdown(options=list(FLOORS), value=floor, description="floor"),
        "step": w.IntSlider(value=step, min=0, max=40, description="step", **s),
        "seed": w.IntSlider(value=seed, min=0, max=20, description="seed", **s),
    }
    out = w.Output()
    box = w.VBox([w.HBox([w.VBox([c["motion_sigma"], c["sensor_sigma"], c["step"]]), w.VBox([c["sensor_on"], c["floor"], c["seed"]])]), out])
    figure = Bayes1DFigure()
    box.controls, box.redraws, box.last, box.figure, box.output = c, 0, None, figure, out

    def redraw(change=None):
        last = figure.update(**{k: v.value for k, v in c.items()})
        box.redraws += 1
        box.last = last
        figure.canvas.show(out)

    for widget in c.values():
        widget.observe(redraw, names="value")
    redraw()
    return box


def fusion_panel(map="default", x=50.0, y=50.0, theta_deg=0.0, rule="weighted"):
    """An ipywidgets panel over :class:`FusionFigure`: sensor toggles, weights,
    noise per sensor, the robot's position and heading, the fusion rule.

    Returns
    -------
    ipywidgets.VBox
        With ``.controls``, ``.figure`` (the :class:`FusionFigure`) and ``.redraws``.
    """
    import ipywidgets as w

    fig = FusionFigure(map)
    s = _slider_style()
    c = {name: w.Checkbox(value=True, description=name, indent=False, layout=w.Layout(width="7em")) for name in FUSION_SENSORS}
    for name in FUSION_SENSORS:
        c[f"w_{name}"] = w.FloatSlider(value=STATIC_WEIGHTS[name], min=0.0, max=3.0, step=0.1, description=f"weight {name}", **s)
    c["ir_sigma"] = w.FloatSlider(value=1.0, min=0.0, max=4.0, step=0.25, description="IR σ (in)", **s)
    c["light_sigma"] = w.FloatSlider(value=0.1, min=0.01, max=0.5, step=0.01, description="light σ (rad)", **s)
    c["joist_sigma"] = w.FloatSlider(value=0.0, min=0.0, max=0.6, step=0.05, description="joist σ", **s)
    c["encoder_sigma"] = w.FloatSlider(value=1.0, min=0.1, max=4.0, step=0.1, description="encoder σ (in)", **s)
    c["x"] = w.FloatSlider(value=x, min=1.0, max=fig.world.width - 1, step=1.0, description="x (in)", **s)
    c["y"] = w.FloatSlider(value=y, min=1.0, max=fig.world.height - 1, step=1.0, description="y (in)", **s)
    c["theta_deg"] = w.FloatSlider(value=theta_deg, min=-180.0, max=180.0, step=5.0, description="θ (deg)", **s)
    c["rule"] = w.Dropdown(options=list(RULES), value=rule, description="fusion")
    out = w.Image(format="png")  # filled from the canvas, no second render
    box = w.VBox(
        [
            w.HBox([c[n] for n in FUSION_SENSORS] + [c["rule"]]),
            w.HBox(
                [
                    w.VBox([c[f"w_{n}"] for n in FUSION_SENSORS]),
                    w.VBox([c["ir_sigma"], c["light_sigma"], c["joist_sigma"], c["encoder_sigma"]]),
                    w.VBox([c["x"], c["y"], c["theta_deg"]]),
                ]
            ),
            out,
        ]
    )
    box.controls, box.figure, box.redraws = c, fig, 0

    def redraw(change=None):
        fig.update(
            x=c["x"].value,
            y=c["y"].value,
            theta_deg=c["theta_deg"].value,
            sensors=[n for n in FUSION_SENSORS if c[n].value],
            weights={n: c[f"w_{n}"].value for n in FUSION_SENSORS},
            rule=c["rule"].value,
            ir_sigma=c["ir_sigma"].value,
            light_sigma=c["light_sigma"].value,
            joist_sigma=c["joist_sigma"].value,
            encoder_sigma=c["encoder_sigma"].value,
        )
        box.redraws += 1
        out.value = fig.png()

    for widget in c.values():
        widget.observe(redraw, names="value")
    redraw()
    return box


def _change_bayes1d(panel, k: int) -> None:
    panel.controls["motion_sigma"].value = (0.3, 0.6, 0.9, 1.2)[k % 4]


def _change_fusion(panel, k: int) -> None:
    panel.controls["x"].value = (30.0, 45.0, 60.0, 75.0)[k % 4]


# live redraws timed by ``msslam-teach bench --only panels``
REDRAW_CASES = [
    ("bayes1d", lambda: bayes1d_panel(motion_sigma=0.5, sensor_sigma=0.25, floor="boards", step=20), _change_bayes1d),
    ("fusion", lambda: fusion_panel(x=50.0, y=55.0, theta_deg=-115.0), _change_fusion),
]
