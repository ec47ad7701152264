"""Figures and the widget of the joist-network chapter (thesis Figs. 4.3–4.23).

Plain functions draw on a matplotlib ``ax``; :func:`joist_panel` trains (or
reuses a cached) network for a set of widget values and draws the data, the
learned map and the learning curve side by side; :func:`joist_widget` wraps
it in ipywidgets with ``continuous_update=False``.
"""

from __future__ import annotations

from msslam_teach.viz.widgets import static_interactive

from functools import lru_cache

import numpy as np

from msslam_teach.learning.data import JoistSamples
from msslam_teach.learning.experiments import JoistExperiment, JoistRun, run_experiment

# Settings the widget trains with: the full limits of the thesis would take
# half a minute per change on a shared laptop, these take a few seconds.
# Path data train the whole (short) budget, as every path experiment does
# (JoistExperiment.stop_patience); the patience applies to random data.
WIDGET_EPOCHS = 300
WIDGET_PATIENCE = 60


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


def plot_joist_samples(samples: JoistSamples, ax=None, title: str | None = "training data"):
    """Scatter of the readings at their recorded positions (like thesis Fig. 4.3).

    Red: joist reading, blue: no joist, coloured by the reading value; the
    green background is floor no sample has explored.
    """
    ax = _axes(ax)
    w, h = samples.size
    ax.add_patch(__import__("matplotlib.patches", fromlist=["Rectangle"]).Rectangle((0, 0), w, h, color="#cfe8cf", zorder=0))
    ax.scatter(samples.xy[:, 0], samples.xy[:, 1], c=np.clip(samples.readings, -0.5, 1.5), cmap="coolwarm", vmin=-0.25, vmax=1.25, s=4, zorder=1)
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
    """Training, validation and test mean squared error per epoch (like thesis Fig. 4.xb)."""
    ax = _axes(ax, figsize=(5, 3.5))
    curve = np.asarray(curve, dtype=float)
    epochs = np.arange(len(curve))
    for col, (label, color) in enumerate((("train", "tab:blue"), ("validation", "tab:green"), ("test", "tab:red"))):
        if np.isfinite(curve[:, col]).any():
            ax.semilogy(epochs, np.maximum(curve[:, col], 1e-6), color=color, label=label, lw=1.2)
    if best_epoch is not None:
        ax.axvline(best_epoch, color="gray", ls=":", label=f"best epoch {best_epoch}")
    return _epoch_axes(ax, "mean squared error", title)


def plot_validation_curves(curves, best_epochs, labels, ax=None, smooth: int = 25, stop_epoch: int | None = None, stop_label: str | None = None, title: str | None = "validation error"):
    """Validation error per epoch of several runs, with each run's best epoch (early stopping, thesis §4.3.1).

    Parameters
    ----------
    curves : sequence of (E_i, 3) arrays
        Learning curves (train, validation, test MSE per epoch), as in
        :attr:`~msslam_teach.learning.network.TrainResult.curve`.
    best_epochs : sequence of int
        The epoch whose weights each run kept; marked with a dot.
    labels : sequence of str
    smooth : int
        Width (epochs) of a moving average drawn over the raw curve, whose
        epoch-to-epoch jitter hides the trend on noisy data; 1 draws the raw
        curve only.
    stop_epoch : int or None
        Where a shorter patience stopped training, drawn as a vertical line.
    stop_label : str or None
        Legend text of that line (default: "early stopping ended at epoch N").
    """
    ax = _axes(ax, figsize=(6, 3.8))
    if not (len(curves) == len(best_epochs) == len(labels)):
        raise ValueError(f"plot_validation_curves needs one best epoch and one label per curve, got {len(curves)} curves, {len(best_epochs)} best epochs, {len(labels)} labels")
    if isinstance(smooth, bool) or not isinstance(smooth, (int, np.integer)) or smooth < 1:
        raise ValueError(f"smooth must be a whole number of epochs >= 1, got {smooth!r}")
    colors = ("tab:purple", "tab:orange", "tab:green", "tab:blue")
    for i, (curve, best, label) in enumerate(zip(curves, best_epochs, labels)):
        val = np.asarray(curve, dtype=float)[:, 1]
        color = colors[i % len(colors)]
        epochs = np.arange(len(val))
        ax.plot(epochs, val, color=color, lw=0.6, alpha=0.35 if smooth > 1 else 1.0)
        if smooth > 1 and len(val) >= smooth:
            ax.plot(epochs[smooth - 1:], np.convolve(val, np.ones(smooth) / smooth, mode="valid"), color=color, lw=1.8, label=f"{label} ({smooth}-epoch mean)")
        ax.plot([best], [val[best]], "o", color=color, ms=6, label=f"{label}: best epoch {best}")
    if stop_epoch is not None:
        ax.axvline(stop_epoch, color="gray", ls="--", label=stop_label or f"early stopping ended at epoch {stop_epoch}")
    # epoch 0 (the untrained network) is far above the rest; scale to the trained epochs
    rest = np.concatenate([np.asarray(c, dtype=float)[1:, 1] for c in curves if len(c) > 1] or [np.ones(1)])
    ax.set_ylim(0.95 * np.nanmin(rest), 1.05 * np.nanpercentile(rest, 99))
    return _epoch_axes(ax, "validation mean squared error", title)


def plot_run(run: JoistRun, axes=None, mask: str | None = None):
    """Data, learned map and learning curve of one :class:`JoistRun` in three panels."""
    import matplotlib.pyplot as plt

    if axes is None:
        fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), gridspec_kw={"width_ratios": [1, 1, 1.3]})
    else:
        fig = axes[0].figure
    plot_joist_samples(run.samples, axes[0])
    acc = run.accuracy
    text = f"balanced {acc['balanced']:.1%}, grid {acc['grid']:.1%}"
    if acc.get("crossings") is not None:
        text += f"\ncrossings {acc['crossings']:.1%}"
    plot_joist_map(run.predicted, run.samples.size, axes[1], title=f"{run.experiment.encoding}: {text}")
    if mask is not None and mask in run.masks:
        axes[1].contour(run.masks[mask].astype(float), levels=[0.5], colors="k", linewidths=0.6, origin="lower", extent=(0, run.samples.size[0], 0, run.samples.size[1]))
    plot_learning_curve(run.curve, run.train.best_epoch, axes[2])
    fig.tight_layout()
    return fig


@lru_cache(maxsize=64)
def _cached_run(encoding, map_name, data, pos_noise, sensor_noise, samples, optimizer, seed, max_epochs, patience) -> JoistRun:
    angle = "estimate" if (encoding == "bin1d" and data == "path" and map_name == "default") else "given"
    exp = JoistExperiment(
        figure="widget", encoding=encoding, map=map_name, data=data, pos_noise=float(pos_noise), sensor_noise=float(sensor_noise),
        samples=int(samples), optimizer=optimizer, angle=angle, max_epochs=int(max_epochs), patience=None if patience is None else int(patience),
    )
    return run_experiment(exp, seed=int(seed))


def joist_panel(encoding="bin", map="default", data="random", pos_noise=0.0, sensor_noise=0.0, samples=2000, optimizer="sgd", seed=0, max_epochs=WIDGET_EPOCHS, patience=None):
    """Train (or reuse) one network for these settings and draw it.

    ``patience`` None: :data:`WIDGET_PATIENCE` epochs for random data, the
    whole ``max_epochs`` for path data (see
    :attr:`~msslam_teach.learning.experiments.JoistExperiment.stop_patience`).
    The 1-D encoding estimates the joist angle by line tracking where the
    data allow it (path data on the default map, whose route follows a
    joist) and uses the map's angle otherwise. Runs are cached, so moving a
    widget back to a setting answers at once.

    Returns
    -------
    (Figure, JoistRun)
    """
    if patience is None and data != "path":
        patience = WIDGET_PATIENCE  # path data: None, the experiment's own rule (the whole budget)
    run = _cached_run(encoding, map, data, round(float(pos_noise), 3), round(float(sensor_noise), 3), int(samples), optimizer, int(seed), int(max_epochs),
                      None if patience is None else int(patience))
    return plot_run(run, mask="crossings" if data == "path" else None), run


def joist_widget(max_epochs: int = WIDGET_EPOCHS, patience: int | None = None):
    """ipywidgets controls over :func:`joist_panel` (encoding, map, data, noise, samples, optimizer).

    Every control has ``continuous_update=False`` (or is a drop-down), so a
    network is trained only when a value is let go. Returns the
    ``ipywidgets.interactive``; ``.children`` holds the controls and
    ``.result`` the last figure. ``patience`` as in :func:`joist_panel`.
    """
    import ipywidgets as widgets
    import matplotlib.pyplot as plt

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

    def show(**values):
        fig, _ = joist_panel(**values, max_epochs=max_epochs, patience=patience)
        return fig

    return static_interactive(show, **controls)
