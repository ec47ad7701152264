"""Why a robot needs sensors: dead reckoning drifts (book chapter *Introduction*).

:func:`drift_runs` drives the map's route a few times with different seeds,
integrates only the gyro and wheel-encoder readings (the relative sensors of
thesis §5.1.2.2), and :func:`plot_drift` draws the true path against each
dead-reckoned one. :class:`DriftFigure` keeps its figure and artists and
only swaps their data, so :func:`drift_panel` (the two noise levels of
thesis §3.3.1 and the number of runs on sliders, ``continuous_update=False``)
redraws without building a figure; :func:`drift_twin` is the panel's
kernel-free twin for the published book.
"""

from __future__ import annotations

import numpy as np

from msslam_teach.sim.robot import Simulator
from msslam_teach.simconfig import NoiseConfig, SimConfig


class _MotionOnly(Simulator):
    """The simulator without its scans.

    Dead reckoning never reads a scan, and the gyro and encoder draw from
    their own streams, so skipping the scans (the 180-beam ray cast is most
    of a simulated step) leaves the run exactly the one
    ``simulate_run(..., method="deadreckoning")`` makes.
    """

    def scan(self):
        from msslam_teach.io.types import Scan

        self.step_index += 1
        return Scan(())


def drift_runs(map="default", encoder_sigma: float = 1.0, gyro_sigma: float = 0.005, runs: int = 5, seed: int = 0):
    """Dead-reckoning runs of the map's route, one per seed ``seed .. seed+runs-1``.

    Parameters
    ----------
    map : str or WorldMap
    encoder_sigma : float
        Wheel-encoder error per 5-in step, in (thesis §3.3.1: 1.0).
    gyro_sigma : float
        Gyro error per turn, rad (thesis §3.3.1: 0.005).
    runs : int
        How many seeds.
    seed : int
        The first seed.

    Returns
    -------
    truth : (T, 3) array
        The true path (the same for every seed: the robot follows its route).
    estimates : (runs, T, 3) array
        The dead-reckoned paths.
    errors : (runs, T) array
        Position error per step, in.
    """
    from msslam_teach.experiments.baselines import DeadReckoning
    from msslam_teach.experiments.runner import run
    from msslam_teach.experiments.simulate import simulation_sensors
    from msslam_teach.world.builtin import load_map

    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise ValueError(f"runs must be a whole number >= 1, got {runs!r}")
    world = load_map(map)
    config = SimConfig(sensors=simulation_sensors(()), noise=NoiseConfig(encoder_sigma=encoder_sigma, gyro_sigma=gyro_sigma))
    results = [run(DeadReckoning(world.start), _MotionOnly(world, config, seed=int(seed) + k)) for k in range(int(runs))]
    truth = results[0].truth
    estimates = np.stack([r.estimates for r in results])
    errors = np.hypot(estimates[..., 0] - truth[None, :, 0], estimates[..., 1] - truth[None, :, 1])
    return truth, estimates, errors


class DriftFigure:
    """The drift figure, built once and redrawn in place.

    Left, the room with the true path (thick solid green) and each
    dead-reckoned path (thin dashed blue); right, each run's position error
    against the step (thin blue) and their mean (thick black). :meth:`update`
    reruns :func:`drift_runs` and swaps the lines' data; the layout is fixed
    and the room, the axes and their ticks are rendered once
    (:class:`~msslam_teach.viz.plots.InPlaceCanvas`), so a redraw costs the
    runs, the moving lines and the PNG.

    Parameters
    ----------
    map : str or WorldMap
    axes : pair of matplotlib axes, optional
        (map axes, error axes) to draw on; a figure of its own otherwise
        (not a pyplot figure: nothing displays it by surprise).
    blit : bool
        Render the fixed part once (the live panel); False renders all of
        it every time, so the figure also saves with ``savefig``.
    """

    def __init__(self, map="default", axes=None, blit: bool = True):
        from msslam_teach.viz.plots import InPlaceCanvas, plot_map
        from msslam_teach.world.builtin import load_map

        self.world = load_map(map)
        if axes is None:
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=(10, 4.5), dpi=80)
            axes = self.fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.2]})
            self.fig.subplots_adjust(left=0.06, right=0.98, bottom=0.12, top=0.92, wspace=0.22)
        else:
            self.fig = axes[0].figure
        self.canvas = InPlaceCanvas(self.fig, blit=blit)
        self.ax_map, self.ax_err = axes
        plot_map(self.world, ax=self.ax_map, corners=False, beacon=False, route=False)
        (self.truth_line,) = self.ax_map.plot([], [], "-", color="tab:green", lw=2.5, label="true path", zorder=3)
        self.path_lines, self.error_lines = [], []
        (self.mean_line,) = self.ax_err.plot([], [], "-", color="black", lw=2.2, label="mean", zorder=3)
        self.ax_err.set_xlabel("step")
        self.ax_err.set_ylabel("position error (in)")
        self.ax_err.grid(alpha=0.3)
        # the error axis's y limit follows the runs: its ticks and grid are drawn
        # with the moving lines, so a new limit needs no full render
        self.canvas.moving(self.ax_err.yaxis, self.truth_line, self.mean_line, self.ax_map.title, self.ax_err.title)
        self.map_legend = None
        self.err_legend = None
        self.errors = None

    def _ensure_runs(self, runs: int) -> None:
        changed = len(self.path_lines) != runs
        while len(self.path_lines) < runs:
            first = not self.path_lines
            (p,) = self.ax_map.plot([], [], "--", color="tab:blue", lw=0.9, alpha=0.7, label="dead reckoning" if first else None)
            (e,) = self.ax_err.plot([], [], "-", color="tab:blue", lw=0.9, alpha=0.6, label="one run" if first else None)
            self.path_lines.append(p)
            self.error_lines.append(e)
            self.canvas.moving(p, e)
        while len(self.path_lines) > runs:
            for line in (self.path_lines.pop(), self.error_lines.pop()):
                self.canvas.forget(line)
                line.remove()
        if changed:
            self.mean_line.set_label(f"mean of {runs} runs")
            if self.map_legend is None:
                self.map_legend = self.ax_map.legend(handles=[self.truth_line, self.path_lines[0]], loc="upper right", fontsize=7)
            self.err_legend = self.ax_err.legend(handles=[self.error_lines[0], self.mean_line], loc="upper left", fontsize=8)
            self.canvas.invalidate()

    def update(self, encoder_sigma: float = 1.0, gyro_sigma: float = 0.005, runs: int = 5, seed: int = 0) -> np.ndarray:
        """Rerun the drift with these settings and redraw; returns the ``(runs, T)`` errors."""
        from msslam_teach.viz.plots import nice_bound

        truth, estimates, errors = drift_runs(self.world, encoder_sigma, gyro_sigma, runs, seed)
        self._ensure_runs(len(errors))
        self.truth_line.set_data(truth[:, 0], truth[:, 1])
        steps = np.arange(1, errors.shape[1] + 1)
        for line, est in zip(self.path_lines, estimates):
            line.set_data(est[:, 0], est[:, 1])
        for line, err in zip(self.error_lines, errors):
            line.set_data(steps, err)
        self.mean_line.set_data(steps, errors.mean(axis=0))
        self.ax_err.set_ylim(0.0, nice_bound(1.05 * errors.max()))  # round values: the axis stays put over many redraws
        if self.ax_err.get_xlim() != (0.0, float(steps[-1]) + 1.0):  # the route's length: the rendered axes change
            self.ax_err.set_xlim(0.0, float(steps[-1]) + 1.0)
            self.canvas.invalidate()
        self.ax_map.set_title(f"encoder σ {encoder_sigma:g} in, gyro σ {gyro_sigma:g} rad", fontsize=9)
        self.ax_err.set_title(f"final error {errors[:, -1].mean():.1f} in on average", fontsize=9)
        self.errors = errors
        return errors

    def png(self) -> bytes:
        """The figure as PNG bytes (what the live panel shows)."""
        return self.canvas.png()


def plot_drift(map="default", encoder_sigma: float = 1.0, gyro_sigma: float = 0.005, runs: int = 5, seed: int = 0, axes=None):
    """Draw the true route and ``runs`` dead-reckoned paths, and their error over time.

    Parameters
    ----------
    map, encoder_sigma, gyro_sigma, runs, seed
        As in :func:`drift_runs`.
    axes : pair of matplotlib axes, optional
        (map axes, error axes); a new figure otherwise.

    Returns
    -------
    fig, axes, errors
        The figure, its two axes, and the ``(runs, T)`` position errors drawn.
    """
    if axes is None:
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(10, 4.5), gridspec_kw={"width_ratios": [1, 1.2]})
        fig.subplots_adjust(left=0.06, right=0.98, bottom=0.12, top=0.92, wspace=0.22)
    f = DriftFigure(map, axes=axes, blit=False)
    errors = f.update(encoder_sigma, gyro_sigma, runs, seed)
    return f.fig, (f.ax_map, f.ax_err), errors


_TWIN_FIGURES: dict = {}


def draw_drift_frame(map="default", encoder_sigma: float = 1.0, gyro_sigma: float = 0.005, runs: int = 5, seed: int = 0):
    """One frame of :func:`drift_twin`, encoded, with its alt text.

    One :class:`DriftFigure` per process and map is redrawn for every frame
    (what the live panel does: the room and the axes are rendered once).

    Returns
    -------
    msslam_teach.viz.twin.Frame
    """
    from msslam_teach.viz.plots import encode_frame

    f = _TWIN_FIGURES.get(map) if isinstance(map, str) else None
    if f is None:
        f = DriftFigure(map)
        if isinstance(map, str):
            _TWIN_FIGURES[map] = f
    errors = f.update(encoder_sigma, gyro_sigma, runs, seed)
    alt = describe_drift({"encoder_sigma": encoder_sigma, "gyro_sigma": gyro_sigma}, (f.fig, (f.ax_map, f.ax_err), errors))
    return encode_frame(f.canvas, alt)


def drift_panel(map="default", encoder_sigma: float = 1.0, gyro_sigma: float = 0.005, runs: int = 5, seed: int = 0):
    """Sliders for :func:`plot_drift`; returns an ``ipywidgets.VBox``.

    The box has ``controls`` (``encoder_sigma``, ``gyro_sigma``, ``runs``,
    ``seed``), ``output``, ``redraws`` (a count), ``errors`` (the last
    drawn errors) and ``figure`` (the :class:`DriftFigure` it redraws).
    """
    import ipywidgets as w

    NoiseConfig(encoder_sigma=encoder_sigma, gyro_sigma=gyro_sigma)
    style = dict(continuous_update=False, style={"description_width": "9em"}, layout=w.Layout(width="26em"))
    controls = {
        "encoder_sigma": w.FloatSlider(value=encoder_sigma, min=0.0, max=max(3.0, encoder_sigma), step=0.1, description="encoder σ (in)", **style),
        "gyro_sigma": w.FloatSlider(
            value=gyro_sigma, min=0.0, max=max(0.05, gyro_sigma), step=0.001, readout_format=".3f", description="gyro σ (rad)", **style
        ),
        "runs": w.IntSlider(value=runs, min=1, max=max(10, runs), description="runs", **style),
        "seed": w.IntSlider(value=seed, min=0, max=50, description="first seed", **style),
    }
    output = w.Output()
    box = w.VBox([w.HBox([w.VBox([controls["encoder_sigma"], controls["gyro_sigma"]]), w.VBox([controls["runs"], controls["seed"]])]), output])
    figure = DriftFigure(map)
    box.controls, box.output, box.redraws, box.errors, box.figure = controls, output, 0, None, figure

    def redraw(change=None):
        errors = figure.update(**{k: c.value for k, c in controls.items()})
        box.redraws += 1
        box.errors = errors
        figure.canvas.show(output)

    for c in controls.values():
        c.observe(redraw, names="value")
    redraw()
    return box


def describe_drift(values: dict, result) -> str:
    """Alt text of one drift figure: the noise levels and the mean final error."""
    errors = result[2]
    return (
        f"Left: the true route (thick solid green) and {errors.shape[0]} dead-reckoned paths (thin dashed blue) with encoder σ "
        f"{values['encoder_sigma']:g} in and gyro σ {values['gyro_sigma']:g} rad. Right: each run's position error "
        f"against the step and their mean (thick black), ending at {errors[:, -1].mean():.1f} in on average."
    )


def drift_twin(map="default", runs: int = 5, seed: int = 0):
    """The kernel-free twin of :func:`drift_panel`: 4 encoder × 4 gyro noise levels.

    The levels run from none to well above the thesis' (§3.3.1: 1 in and
    0.005 rad), so the reader sees that a gyro error, carried into every
    later step, outgrows any encoder error.
    """
    from msslam_teach.viz.plots import in_process_twin
    from msslam_teach.viz.twin import slider

    return in_process_twin(
        draw_drift_frame,
        [
            slider("encoder_sigma", (0.0, 0.5, 1.0, 2.0), "encoder σ", default=1.0, unit="in"),
            slider("gyro_sigma", (0.0, 0.005, 0.02, 0.05), "gyro σ", default=0.005, unit="rad"),
        ],
        fixed={"map": map, "runs": runs, "seed": seed},
        title="Dead reckoning drift",
    )


def _change_drift(panel, k: int) -> None:
    panel.controls["encoder_sigma"].value = (0.5, 1.0, 1.5, 2.0)[k % 4]


# live redraws timed by ``msslam-teach bench --only panels``
REDRAW_CASES = [("drift", lambda: drift_panel(runs=5), _change_drift)]
