"""Figures, the widget and its kernel-free twin for the joist-network chapter (thesis Figs. 4.3–4.23).

Plain functions draw on a matplotlib ``ax``; :func:`joist_panel` trains (or
reuses a cached) network for a set of widget values and draws the data, the
learned map and the learning curve side by side; :func:`joist_widget` puts it
under ipywidgets controls with ``continuous_update=False``, and
:func:`joist_twin` precomputes a small grid of training runs (encoding × map
× data) for the published book.

The widget and the twin draw into one figure laid out once
(:class:`JoistRunView`): a redraw changes only the data of its artists.
Readings over a joist are drawn as plus signs, the others as dots, and the
learning curves in solid, dashed and dotted lines, so that no colour carries
meaning alone.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from msslam_teach.experiments.runner import run_experiment
from msslam_teach.learning.data import JoistSamples
from msslam_teach.learning.experiments import JoistExperiment, JoistRun
from msslam_teach.viz.pf_panels import _in_place, canvas_frame, set_limits

# Settings the widget trains with: the full limits of the thesis would take
# half a minute per change on a shared laptop, these take a few seconds.
# Path data train the whole (short) budget, as every path experiment does
# (JoistExperiment.stop_patience); the patience applies to random data.
WIDGET_EPOCHS = 300
WIDGET_PATIENCE = 60
CURVES = (("train", "tab:blue", "-"), ("validation", "tab:green", "--"), ("test", "tab:red", ":"))


def _axes(ax=None, figsize=(4.5, 4.5)):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=figsize)
    return ax


def _epoch_axes(ax, ylabel: str, title: str | None):
    """Labels, legend and title of a plot against the training epoch."""
    ax.set_xlabel("epoch")
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    return ax


def _sample_groups(samples: JoistSamples):
    """Readings over a joist (reading > 0.5) and the others: positions and clipped values of each."""
    over = samples.readings > 0.5
    values = np.clip(samples.readings, -0.5, 1.5)
    return (samples.xy[over], values[over]), (samples.xy[~over], values[~over])


def plot_joist_samples(samples: JoistSamples, ax=None, title: str | None = "training data"):
    """Scatter of the readings at their recorded positions (like thesis Fig. 4.3).

    Red plus signs: joist readings, blue dots: no joist, coloured by the
    reading value; the green background is floor no sample has explored.
    """
    from matplotlib.patches import Rectangle

    ax = _axes(ax)
    w, h = samples.size
    ax.add_patch(Rectangle((0, 0), w, h, color="#cfe8cf", zorder=0))
    (xy_on, v_on), (xy_off, v_off) = _sample_groups(samples)
    ax.scatter(xy_on[:, 0], xy_on[:, 1], c=v_on, cmap="coolwarm", vmin=-0.25, vmax=1.25, s=12, marker="+", lw=0.8, zorder=2, label="joist reading")
    ax.scatter(xy_off[:, 0], xy_off[:, 1], c=v_off, cmap="coolwarm", vmin=-0.25, vmax=1.25, s=4, marker="o", lw=0, zorder=1, label="no joist")
    ax.set_xlim(0, w)
    ax.set_ylim(0, h)
    ax.set_aspect("equal")
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in)")
    if title:
        ax.set_title(title)
    return ax


def plot_joist_map(values, size=(100.0, 100.0), ax=None, title: str | None = "learned map", colorbar: bool = False):
    """A map on the 1-in grid, ``(ny, nx)`` values in [-1, 1] or booleans (like thesis Fig. 4.4 / 4.xa)."""
    ax = _axes(ax)
    v = np.asarray(values, dtype=float)
    if v.dtype == bool or set(np.unique(v)) <= {0.0, 1.0}:
        v = 2 * v - 1
    im = ax.imshow(v, origin="lower", extent=(0, size[0], 0, size[1]), cmap="coolwarm", vmin=-1, vmax=1, interpolation="nearest")
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in)")
    if title:
        ax.set_title(title)
    if colorbar:
        ax.figure.colorbar(im, ax=ax, fraction=0.046, pad=0.04, label="network output (+1 joist)")
    return ax


def plot_learning_curve(curve, best_epoch: int | None = None, ax=None, title: str | None = "learning curve"):
    """Training (solid), validation (dashed) and test (dotted) mean squared error per epoch (like thesis Fig. 4.xb)."""
    ax = _axes(ax, figsize=(5, 3.5))
    curve = np.asarray(curve, dtype=float)
    epochs = np.arange(len(curve))
    for col, (label, color, style) in enumerate(CURVES):
        if np.isfinite(curve[:, col]).any():
            ax.semilogy(epochs, np.maximum(curve[:, col], 1e-6), style, color=color, label=label, lw=1.2)
    if best_epoch is not None:
        ax.axvline(best_epoch, color="gray", ls="-.", label=f"best epoch {best_epoch}")
    return _epoch_axes(ax, "mean squared error", title)


def plot_validation_curves(
    curves, best_epochs, labels, ax=None, smooth: int = 25, stop_epoch: int | None = None, stop_label: str | None = None, title: str | None = "validation error"
):
    """Validation error per epoch of several runs, with each run's best epoch (early stopping, thesis §4.3.1).

    Parameters
    ----------
    curves : sequence of (E_i, 3) arrays
        Learning curves (train, validation, test MSE per epoch), as in
        :attr:`~msslam_teach.learning.network.TrainResult.curve`.
    best_epochs : sequence of int
        The epoch whose weights each run kept; marked with a dot (each run
        its own marker shape).
    labels : sequence of str
    smooth : int
        Width (epochs) of a moving average drawn over the raw curve, whose
        epoch-to-epoch jitter hides the trend on noisy data; 1 draws the raw
        curve only. Each run's average has its own line style.
    stop_epoch : int or None
        Where a shorter patience stopped training, drawn as a vertical line.
    stop_label : str or None
        Legend text of that line (default: "early stopping ended at epoch N").
    """
    ax = _axes(ax, figsize=(6, 3.8))
    if not (len(curves) == len(best_epochs) == len(labels)):
        raise ValueError(
            f"plot_validation_curves needs one best epoch and one label per curve, got {len(curves)} curves, {len(best_epochs)} best epochs, {len(labels)} labels"
        )
    if isinstance(smooth, bool) or not isinstance(smooth, (int, np.integer)) or smooth < 1:
        raise ValueError(f"smooth must be a whole number of epochs >= 1, got {smooth!r}")
    colors = ("tab:purple", "tab:orange", "tab:green", "tab:blue")
    styles = ("-", "--", "-.", ":")
    markers = ("o", "s", "^", "D")
    for i, (curve, best, label) in enumerate(zip(curves, best_epochs, labels)):
        val = np.asarray(curve, dtype=float)[:, 1]
        color = colors[i % len(colors)]
        epochs = np.arange(len(val))
        ax.plot(epochs, val, color=color, lw=0.6, alpha=0.35 if smooth > 1 else 1.0)
        if smooth > 1 and len(val) >= smooth:
            ax.plot(
                epochs[smooth - 1 :],
                np.convolve(val, np.ones(smooth) / smooth, mode="valid"),
                styles[i % len(styles)],
                color=color,
                lw=1.8,
                label=f"{label} ({smooth}-epoch mean)",
            )
        ax.plot([best], [val[best]], markers[i % len(markers)], color=color, ms=6, label=f"{label}: best epoch {best}")
    if stop_epoch is not None:
        ax.axvline(stop_epoch, color="gray", ls="--", label=stop_label or f"early stopping ended at epoch {stop_epoch}")
    # epoch 0 (the untrained network) is far above the rest; scale to the trained epochs
    rest = np.concatenate([np.asarray(c, dtype=float)[1:, 1] for c in curves if len(c) > 1] or [np.ones(1)])
    ax.set_ylim(0.95 * np.nanmin(rest), 1.05 * np.nanpercentile(rest, 99))
    return _epoch_axes(ax, "validation mean squared error", title)


def _accuracy_text(acc) -> str:
    text = f"balanced {acc['balanced']:.1%}, grid {acc['grid']:.1%}"
    if acc.get("crossings") is not None:
        text += f"\ncrossings {acc['crossings']:.1%}"
    return text


def plot_run(run: JoistRun, axes=None, mask: str | None = None):
    """Data, learned map and learning curve of one :class:`JoistRun` in three panels."""
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), gridspec_kw={"width_ratios": [1, 1, 1.3]})
    else:
        fig = axes[0].figure
    plot_joist_samples(run.samples, axes[0])
    plot_joist_map(run.predicted, run.samples.size, axes[1], title=f"{run.experiment.encoding}: {_accuracy_text(run.accuracy)}")
    if mask is not None and mask in run.masks:
        axes[1].contour(
            run.masks[mask].astype(float), levels=[0.5], colors="k", linewidths=0.6, origin="lower", extent=(0, run.samples.size[0], 0, run.samples.size[1])
        )
    plot_learning_curve(run.curve, run.train.best_epoch, axes[2])
    fig.tight_layout()
    return fig


class JoistRunView:
    """The three panels of :func:`plot_run`, laid out once; :meth:`update` changes only the artists' data.

    With ``blit`` (the widget, the twin's frames) the fixed part is
    rendered once and only the data, the map and the curves are drawn
    again, until the learning curve's axis limits change.
    """

    def __init__(self, size=(100.0, 100.0), pyplot: bool = False, blit: bool = False):
        from matplotlib.patches import Rectangle

        if pyplot:
            import matplotlib.pyplot as plt

            fig = plt.figure(figsize=(13, 4.2))
        else:
            from matplotlib.figure import Figure

            fig = Figure(figsize=(13, 4.2))
        self.figure = fig
        self.size = tuple(size)
        w, h = self.size
        gs = fig.add_gridspec(1, 3, width_ratios=[1, 1, 1.3], left=0.04, right=0.99, bottom=0.12, top=0.86, wspace=0.22)
        self.axes = [fig.add_subplot(gs[0, i]) for i in range(3)]
        a0, a1, a2 = self.axes
        a0.add_patch(Rectangle((0, 0), w, h, color="#cfe8cf", zorder=0))
        style = dict(cmap="coolwarm", vmin=-0.25, vmax=1.25)
        self.on = a0.scatter(np.zeros(0), np.zeros(0), c=np.zeros(0), s=12, marker="+", lw=0.8, zorder=2, label="joist reading", **style)
        self.off = a0.scatter(np.zeros(0), np.zeros(0), c=np.zeros(0), s=4, marker="o", lw=0, zorder=1, label="no joist", **style)
        for ax in (a0, a1):
            ax.set_xlim(0, w)
            ax.set_ylim(0, h)
            ax.set_aspect("equal")
            ax.set_xlabel("x (in)")
            ax.set_ylabel("y (in)")
        a0.set_title("training data", fontsize=10)
        self.image = a1.imshow(np.zeros((int(h), int(w))), origin="lower", extent=(0, w, 0, h), cmap="coolwarm", vmin=-1, vmax=1, interpolation="nearest")
        self.map_title = a1.set_title("", fontsize=10)
        self.contour = None
        self.curves = [a2.plot([], [], style_, color=color, label=label, lw=1.2)[0] for label, color, style_ in CURVES]
        self.best = a2.axvline(0, color="gray", ls="-.", label="best epoch (kept)")
        a2.set_yscale("log")
        a2.set_xlabel("epoch")
        a2.set_ylabel("mean squared error")
        self.legend = a2.legend(fontsize=8, loc="upper right")
        self.curve_title = a2.set_title(" ", fontsize=10)
        self.canvas = _in_place(fig, blit)
        self.canvas.moving(self.on, self.off, self.image, self.map_title, *self.curves, self.best, self.curve_title)

    def update(self, run: JoistRun, mask: str | None = None):
        a0, a1, a2 = self.axes
        (xy_on, v_on), (xy_off, v_off) = _sample_groups(run.samples)
        self.on.set_offsets(xy_on)
        self.on.set_array(v_on)
        self.off.set_offsets(xy_off)
        self.off.set_array(v_off)
        self.image.set_data(np.asarray(run.predicted, dtype=float))
        self.map_title.set_text(f"{run.experiment.encoding} on {run.experiment.map}: {_accuracy_text(run.accuracy)}")
        if self.contour is not None:
            self.canvas.forget(self.contour)
            self.contour.remove()
            self.contour = None
        if mask is not None and mask in run.masks:
            w, h = self.size
            self.contour = a1.contour(run.masks[mask].astype(float), levels=[0.5], colors="k", linewidths=0.6, origin="lower", extent=(0, w, 0, h))
            self.canvas.moving(self.contour)
        curve = np.asarray(run.curve, dtype=float)
        epochs = np.arange(len(curve))
        for col, line in enumerate(self.curves):
            line.set_data(epochs, np.maximum(curve[:, col], 1e-6))
        best = run.train.best_epoch
        self.best.set_xdata([best, best])
        finite = curve[np.isfinite(curve)]
        lo, hi = max(1e-6, float(finite.min())), float(finite.max())
        # limits in round steps (50 epochs, whole decades), so runs of a similar length share the rendered axes
        if set_limits(a2, (0, 50 * np.ceil(max(1, len(curve) - 1) / 50)), (10 ** np.floor(np.log10(lo / 1.3)), 10 ** np.ceil(np.log10(hi * 1.3)))):
            self.canvas.invalidate()
        stop = "stopped early" if run.train.stopped_early else "the whole budget"
        self.curve_title.set_text(f"{run.train.epochs} epochs ({stop}), weights of epoch {best} kept")
        return self.figure


@lru_cache(maxsize=64)
def _cached_run(encoding, map_name, data, pos_noise, sensor_noise, samples, optimizer, seed, max_epochs, patience) -> JoistRun:
    angle = "estimate" if (encoding == "bin1d" and data == "path" and map_name == "default") else "given"
    exp = JoistExperiment(
        figure="widget",
        encoding=encoding,
        map=map_name,
        data=data,
        pos_noise=float(pos_noise),
        sensor_noise=float(sensor_noise),
        samples=int(samples),
        optimizer=optimizer,
        angle=angle,
        max_epochs=int(max_epochs),
        patience=None if patience is None else int(patience),
    )
    return run_experiment(exp, seed=int(seed))


def train_for_widget(
    encoding="bin",
    map="default",
    data="random",
    pos_noise=0.0,
    sensor_noise=0.0,
    samples=2000,
    optimizer="sgd",
    seed=0,
    max_epochs=WIDGET_EPOCHS,
    patience=None,
) -> JoistRun:
    """The training run behind one setting of the widget (cached; see :func:`joist_panel`)."""
    if patience is None and data != "path":
        patience = WIDGET_PATIENCE  # path data: None, the experiment's own rule (the whole budget)
    return _cached_run(
        encoding,
        map,
        data,
        round(float(pos_noise), 3),
        round(float(sensor_noise), 3),
        int(samples),
        optimizer,
        int(seed),
        int(max_epochs),
        None if patience is None else int(patience),
    )


def joist_panel(
    encoding="bin",
    map="default",
    data="random",
    pos_noise=0.0,
    sensor_noise=0.0,
    samples=2000,
    optimizer="sgd",
    seed=0,
    max_epochs=WIDGET_EPOCHS,
    patience=None,
    view: JoistRunView | None = None,
):
    """Train (or reuse) one network for these settings and draw it.

    ``patience`` None: :data:`WIDGET_PATIENCE` epochs for random data, the
    whole ``max_epochs`` for path data (see
    :attr:`~msslam_teach.learning.experiments.JoistExperiment.stop_patience`).
    The 1-D encoding estimates the joist angle by line tracking where the
    data allow it (path data on the default map, whose route follows a
    joist) and uses the map's angle otherwise. Runs are cached, so moving a
    widget back to a setting answers at once. ``view``: redraw this
    :class:`JoistRunView` instead of making a figure.

    Returns
    -------
    (Figure, JoistRun)
    """
    run = train_for_widget(encoding, map, data, pos_noise, sensor_noise, samples, optimizer, seed, max_epochs, patience)
    mask = "crossings" if data == "path" else None
    if view is None:
        view = JoistRunView(run.samples.size, pyplot=True)
    return view.update(run, mask=mask), run


def joist_widget(max_epochs: int = WIDGET_EPOCHS, patience: int | None = None):
    """ipywidgets controls over :func:`joist_panel` (encoding, map, data, noise, samples, optimizer, seed).

    Every control has ``continuous_update=False`` (or is a drop-down), so a
    network is trained only when a value is let go. Returns an
    ``ipywidgets.VBox`` whose ``children`` are the controls and the output;
    ``.controls`` maps names to controls, ``.run`` is the last
    :class:`~msslam_teach.learning.experiments.JoistRun`, ``.result`` the
    figure (one figure, redrawn), ``.redraws`` a count. ``patience`` as in
    :func:`joist_panel`.
    """
    import ipywidgets as widgets

    from msslam_teach.learning.encodings import ENCODINGS
    from msslam_teach.world.builtin import BUILTIN_MAPS

    controls = {
        "encoding": widgets.Dropdown(options=list(ENCODINGS), value="bin", description="encoding"),
        "map": widgets.Dropdown(options=list(BUILTIN_MAPS), value="default", description="map"),
        "data": widgets.Dropdown(options=["random", "path"], value="random", description="data"),
        "pos_noise": widgets.FloatSlider(value=0.0, min=0.0, max=2.0, step=0.1, description="position σ", continuous_update=False),
        "sensor_noise": widgets.FloatSlider(value=0.0, min=0.0, max=1.0, step=0.05, description="sensor σ", continuous_update=False),
        "samples": widgets.IntSlider(value=2000, min=200, max=5000, step=100, description="samples", continuous_update=False),
        "optimizer": widgets.Dropdown(options=["sgd", "adam"], value="sgd", description="optimizer"),
        "seed": widgets.IntSlider(value=0, min=0, max=9, description="seed", continuous_update=False),
    }
    output = widgets.Output()
    box = widgets.VBox(list(controls.values()) + [output])
    box.controls, box.output, box.redraws, box.run, box.result = controls, output, 0, None, None
    view = box.view = JoistRunView(blit=True)

    def redraw(change=None):
        fig, run = joist_panel(**{k: c.value for k, c in controls.items()}, max_epochs=max_epochs, patience=patience, view=view)
        box.run, box.result = run, fig
        box.redraws += 1
        view.canvas.show(output)

    for c in controls.values():
        c.observe(redraw, names="value")
    redraw()
    return box


# ---------------------------------------------------------------------------
# the kernel-free twin
# ---------------------------------------------------------------------------

#: The twin's kinds of data: (data, position σ, sensor σ) and what the reader sees.
TWIN_DATA = {
    "random": (("random", 0.0, 0.0), "2,000 exact readings at random points"),
    "path": (("path", 0.5, 0.2), "2,000 readings along the route, σ 0.5 in / 0.2"),
}
ENCODING_TEXTS = {
    "continuous": "continuous (x, y)",
    "binary": "binary (7 + 7 bits)",
    "bin": "bins (100 + 100 one-hot)",
    "bin1d": "1-D bins (across the joists)",
}
_TWIN_VIEWS: dict = {}


def joist_twin_figure(
    encoding="bin",
    map="default",
    data="random",
    samples: int = 2000,
    optimizer: str = "sgd",
    seed: int = 0,
    max_epochs: int = WIDGET_EPOCHS,
    random_patience: int | None = None,
):
    """One frame of :func:`joist_twin`: train the widget's network for this setting, draw it into this process's view, encode it.

    ``random_patience`` is the early-stopping patience of random data (None:
    the widget's); path data train the whole ``max_epochs``, as always.
    """
    (kind, pos, sensor), _ = TWIN_DATA[data]
    view = _TWIN_VIEWS.get("view")
    if view is None:
        view = _TWIN_VIEWS["view"] = JoistRunView(blit=True)
    patience = random_patience if kind == "random" else None
    result = joist_panel(encoding, map, kind, pos, sensor, samples, optimizer, seed, max_epochs, patience, view=view)
    return canvas_frame(view.canvas, describe_joist_run({"data": data}, result))


def describe_joist_run(values: dict, result) -> str:
    """Alt text of one :func:`joist_twin_figure`: the data, what the network learned, how it trained."""
    run = result[1]
    acc = run.accuracy
    where = f", {acc['crossings']:.1%} near the path's joist crossings (outlined)" if acc.get("crossings") is not None else ""
    room = {"default": "joists 16 in apart, 2 in wide, along x", "tight": "joists 9 in apart, 1 in wide", "rotated": "joists 12 in apart at 45°"}.get(
        run.experiment.map, run.experiment.map
    )
    return (
        f"Left: {TWIN_DATA[values['data']][1]} on the {run.experiment.map} room ({room}); plus signs over a joist, dots elsewhere. "
        f"Middle: the map the {run.experiment.encoding} network learned, red for joist and blue for none: balanced accuracy {acc['balanced']:.1%}, "
        f"plain {acc['grid']:.1%}{where}. Right: training (solid), validation (dashed) and test (dotted) error per epoch over "
        f"{run.train.epochs} epochs, the weights of epoch {run.train.best_epoch} kept."
    )


def joist_twin(seed: int = 0, samples: int = 2000, max_epochs: int = 200, random_patience: int = 40):
    """The kernel-free twin of :func:`joist_widget`: 4 encodings × the default and rotated rooms × random or path data (16 networks).

    Over this grid the encoding decides: the continuous input learns no
    map, binary and bins learn the axis-aligned room from random readings,
    only the 1-D bins learn the rotated one, and path data with noise cost
    every encoding accuracy. The networks train on the chapter's own short
    budget (200 epochs, patience 40 for random data; path data the whole
    200), a little shorter than the live widget's 300, to keep the build
    quick: sixteen networks are most of the book's twin time.
    """
    from msslam_teach.learning.encodings import ENCODINGS
    from msslam_teach.viz.twin import Twin, select

    return Twin(
        joist_twin_figure,
        [
            select("encoding", tuple(ENCODINGS), "encoding", default="bin", texts=tuple(ENCODING_TEXTS.get(e, e) for e in ENCODINGS)),
            select("map", ("default", "rotated"), "map", default="default", texts=("default (joists along x)", "rotated (joists at 45°)")),
            select("data", tuple(TWIN_DATA), "data", default="random", texts=tuple(t for _, t in TWIN_DATA.values())),
        ],
        fixed={"samples": samples, "optimizer": "sgd", "seed": seed, "max_epochs": max_epochs, "random_patience": random_patience},
        title="Learning the joist map",
    )


# ---------------------------------------------------------------------------
# live redraws timed by ``msslam-teach bench --only panels``
# ---------------------------------------------------------------------------


def _change_seed_training(box, k: int) -> None:
    box.controls["seed"].value = k + 1  # a new seed: one network trained, then drawn


def _change_seed_cached(box, k: int) -> None:
    box.controls["seed"].value = (k + 1) % 2  # seeds 0 and 1, both trained after the warm-up: drawing only


REDRAW_CASES = [
    ("joist_train_and_draw", lambda: joist_widget(), _change_seed_training),
    ("joist_draw_cached", lambda: joist_widget(), _change_seed_cached),
]


# ---------------------------------------------------------------------------
# several seeds of one experiment, in worker processes (the chapter's five-seed figures)
# ---------------------------------------------------------------------------


def edge_readings(run: JoistRun) -> dict:
    """The training readings recorded in the 1-in bins at the edges of the joists the path crosses.

    For a room whose joists run along x (angle 0): each crossed joist
    covering bins ``y0, y0 + 1`` has edge bins ``y0 - 1 .. y0 + 2``; a joist
    that a horizontal leg of the route follows is left out. A reading is
    *on the other side* when its true position is over a joist and its bin
    is not, or the other way round (position noise moved it across the
    edge).

    Returns
    -------
    dict
        ``bins`` (the edge bins), ``counts`` and ``other`` (per bin),
        ``mean_count`` (readings per edge bin), ``other_fraction`` (of all
        edge-bin readings) and ``worst_bin_fraction`` (the largest share
        in one bin).
    """
    from msslam_teach.world.builtin import load_map

    world = load_map(run.experiment.map)
    layout = world.joists
    if abs(np.sin(layout.angle)) > 1e-9:
        raise ValueError(f"edge_readings needs joists along x (angle 0), the {run.experiment.map!r} map's are at {np.degrees(layout.angle):.0f}°")
    height = int(world.height)
    centres = np.arange(height) + 0.5
    on = layout.is_joist(np.zeros(height), centres)
    starts = [int(b) for b in np.flatnonzero(on & ~np.r_[False, on[:-1]])]
    route = np.asarray(world.route, dtype=float)
    legs_y = [float(a[1]) for a, b in zip(route[:-1], route[1:]) if abs(a[1] - b[1]) < 1e-9]
    followed = {s for s in starts for y in legs_y if s <= y < s + layout.width}
    crossed = [s for s in starts if s not in followed and s - 1 >= 0 and s + 2 < height]
    train = run.split.train
    y_rec, y_true = run.samples.xy[train, 1], run.samples.true_xy[train, 1]
    bin_of = np.floor(y_rec).astype(int)
    bins, counts, other = [], [], []
    for s in crossed:
        for b in range(s - 1, s + 3):
            inside = bin_of == b
            truth_on = layout.is_joist(np.zeros(int(inside.sum())), y_true[inside])
            bins.append(b)
            counts.append(int(inside.sum()))
            other.append(int(np.sum(truth_on != bool(on[b]))))
    counts, other = np.asarray(counts), np.asarray(other)
    share = np.where(counts > 0, other / np.maximum(counts, 1), 0.0)
    return {
        "bins": bins,
        "counts": counts.tolist(),
        "other": other.tolist(),
        "mean_count": float(counts.mean()) if len(counts) else 0.0,
        "other_fraction": float(other.sum() / max(1, counts.sum())),
        "worst_bin_fraction": float(share.max()) if len(share) else 0.0,
    }


def crossing_summary(run: JoistRun) -> dict:
    """What the chapter reports of one path-data run: accuracies, epochs, the joist-angle error and the readings at the joist edges."""
    from msslam_teach.world.builtin import load_map

    out = {
        "seed": run.seed,
        "encoding": run.experiment.encoding,
        "accuracy": dict(run.accuracy),
        "epochs": run.train.epochs,
        "best_epoch": run.train.best_epoch,
        "train_seconds": run.train.seconds,
        "angle_error_deg": None,
    }
    if run.angle is not None:
        d = np.mod(run.angle - load_map(run.experiment.map).joists.angle, np.pi)
        out["angle_error_deg"] = float(np.degrees(min(d, np.pi - d)))
    try:
        out["edges"] = edge_readings(run)
    except ValueError:
        out["edges"] = None
    return out


def _summary_of(spec, seed, overrides):
    return crossing_summary(run_experiment(spec, seed=int(seed), **overrides))


def start_runs(tasks) -> list:
    """Train ``(spec, seed, overrides)`` tasks in worker processes; one future per task, whose result is its :func:`crossing_summary`.

    The workers are the ones the page's twins draw in (one torch thread
    each), so submitting here and training something else meanwhile in
    the notebook keeps both cores busy.
    """
    from msslam_teach.viz.pf_panels import worker_pool

    pool = worker_pool()
    return [pool.submit(_summary_of, spec, int(seed), dict(overrides)) for spec, seed, overrides in tasks]
