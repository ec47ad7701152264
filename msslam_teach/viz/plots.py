"""Plain plotting functions: the map, paths, particles, error over time.

Every function draws on a matplotlib ``ax`` it is given (or a new one) and
returns it, so the book, the widgets and the tests all call the same code.
Lines and markers differ in style as well as colour (solid truth, dashed
estimate, dots for particles), so no reader needs to tell colours apart.

:class:`InPlaceCanvas` is what the widget panels redraw with: the figure's
fixed part (the map, the axes, their ticks) is rendered once and the
artists that move are drawn over a copy of it.
"""

from __future__ import annotations

import numpy as np

from msslam_teach.viz.recorder import Visualization
from msslam_teach.viz.twin import Twin
from msslam_teach.world.maps import WorldMap


class InPlaceCanvas:
    """Redraw a figure fast: its fixed part once, its moving artists over it.

    A panel's figure is mostly fixed (the room, the axes, their ticks and
    labels) and only a few artists change with a slider. The artists given
    to :meth:`moving` are left out of the full render (matplotlib's
    ``animated`` flag); :meth:`render` draws the rest once, keeps a copy,
    and from then on restores that copy and draws only the moving artists
    over it. Call :meth:`invalidate` after changing anything else (axis
    limits, a legend's text): the next render is a full one again.

    Moving artists come in layers, drawn in increasing order: an animation
    whose frames share a run puts what changes with the run in layer 1 and
    what changes every frame in layer 2, and calls :meth:`changed` (1) when
    the run changes. Every layer but the last is kept rendered until it
    changes, so a frame costs only the last layer.

    With ``blit=False`` nothing is left out and every render is a full one:
    the figure then also saves normally with ``savefig`` (what the book's
    twins do with the figures they are given).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Needs an Agg canvas (``FigureCanvasAgg(fig)``, or any pyplot figure
        under the Agg backend).
    blit : bool
    """

    def __init__(self, fig, blit: bool = True):
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        if not isinstance(fig.canvas, FigureCanvasAgg):
            FigureCanvasAgg(fig)
        self.fig = fig
        self.blit = bool(blit)
        self.layers: dict[int, list] = {}
        self._saved: dict[int, object] = {}  # layer -> the canvas with every layer up to it drawn
        self.full_renders = 0

    @property
    def artists(self) -> list:
        """Every moving artist, in drawing order."""
        return [a for k in sorted(self.layers) for a in self.layers[k]]

    def moving(self, *artists, layer: int = 1):
        """Mark ``artists`` as ones that change between renders (in ``layer`` >= 1); returns them."""
        if int(layer) < 1:
            raise ValueError(f"a moving layer is numbered from 1, got {layer!r}")
        for a in artists:
            if self.blit:
                a.set_animated(True)
            self.layers.setdefault(int(layer), []).append(a)
        self.changed(int(layer))
        return artists

    def forget(self, artist) -> None:
        """Stop treating ``artist`` as moving (before removing it from its axes)."""
        for k, items in self.layers.items():
            if any(a is artist for a in items):
                self.layers[k] = [a for a in items if a is not artist]
                self.changed(k)

    def changed(self, layer: int) -> None:
        """The artists of ``layer`` (and so every layer above it) need drawing again."""
        for k in [k for k in self._saved if k >= layer]:
            del self._saved[k]

    def invalidate(self) -> None:
        """The fixed part changed: render it again next time."""
        self._saved.clear()

    def render(self) -> np.ndarray:
        """Draw and return the canvas as an ``(H, W, 4)`` RGBA array (a view)."""
        canvas = self.fig.canvas
        if not self.blit:
            canvas.draw()
            self.full_renders += 1
            return np.asarray(canvas.buffer_rgba())
        order = sorted(self.layers)
        kept = [0] + [k for k in order if k in self._saved]
        start = 0
        for k in kept:  # the highest layer kept with every layer below it
            if k in self._saved:
                start = k
            else:
                break
        if 0 not in self._saved:
            canvas.draw()  # everything but the moving artists
            self._saved[0] = canvas.copy_from_bbox(self.fig.bbox)
            self.full_renders += 1
            start = 0
        else:
            canvas.restore_region(self._saved[start])
        renderer = canvas.get_renderer()
        for k in order:
            if k <= start:
                continue
            for a in self.layers[k]:
                if a.get_visible() and a.figure is not None:
                    a.draw(renderer)
            if k != order[-1]:
                self._saved[k] = canvas.copy_from_bbox(self.fig.bbox)
        return np.asarray(canvas.buffer_rgba())

    def png(self, compress_level: int = 1) -> bytes:
        """The rendered figure as PNG bytes (fast compression: for a live panel)."""
        import io

        from PIL import Image

        buf = io.BytesIO()
        Image.fromarray(self.render()).save(buf, format="png", compress_level=compress_level)
        return buf.getvalue()

    def show(self, output) -> None:
        """Put the rendered figure into ``output`` (an ``ipywidgets.Output``) as its only output."""
        import base64

        data = base64.b64encode(self.png()).decode("ascii")
        output.outputs = ({"output_type": "display_data", "data": {"image/png": data, "text/plain": "<Figure>"}, "metadata": {}},)


class InProcessTwin(Twin):
    """A :class:`~msslam_teach.viz.twin.Twin` whose frames are drawn in this process (``jobs=1``).

    For twins whose frames are cheap (one figure redrawn in place): drawing
    them here costs less than starting worker processes. The backend the
    process had is checked again once the frames are drawn, so a drawing
    function that switches it cannot leave a chapter's later ``plt.show()``
    without a figure.
    """

    def __init__(self, *args, **kwargs):
        kwargs["jobs"] = 1
        super().__init__(*args, **kwargs)

    def frames(self):
        import matplotlib

        backend = matplotlib.get_backend()
        try:
            return super().frames()
        finally:
            if matplotlib.get_backend() != backend:
                matplotlib.use(backend)


def in_process_twin(*args, **kwargs) -> InProcessTwin:
    """An :class:`InProcessTwin` (arguments as for ``Twin``)."""
    return InProcessTwin(*args, **kwargs)


def nice_bound(value: float) -> float:
    """The smallest of 1, 2, 2.5, 5 × 10^k at or above ``value``: an axis limit
    that stays put over many redraws (and frames of a run share it)."""
    value = max(float(value), 1e-6)
    k = np.floor(np.log10(value))
    for m in (1.0, 2.0, 2.5, 5.0, 10.0):
        if m * 10**k >= value * (1 - 1e-9):
            return float(m * 10**k)
    return float(10 ** (k + 1))


def encode_frame(canvas, alt: str, colors: int = 256):
    """The canvas, rendered now, as one frame of a book twin (a palette PNG, as the twins store every frame).

    For animations that redraw one figure: the fixed part stays rendered
    and only the moving artists are drawn for each frame. The palette comes
    from Pillow's fast octree quantizer: a tenth of the time of median cut
    on these plots, for files as small or smaller.

    A twin's drawing function may return such a frame instead of a figure
    (the twin then stores it as it is), which lets it keep one figure per
    process and draw only what moves.

    Parameters
    ----------
    canvas : InPlaceCanvas or matplotlib Figure
        A figure is rendered whole (its Agg canvas).
    alt : str
        What the frame shows, in words.
    colors : int
        Palette size (0: keep full colour).

    Returns
    -------
    msslam_teach.viz.twin.Frame
    """
    import io

    from PIL import Image

    from msslam_teach.viz.twin import Frame

    if isinstance(canvas, InPlaceCanvas):
        rgba = canvas.render()
    else:
        canvas.canvas.draw()
        rgba = np.asarray(canvas.canvas.buffer_rgba())
    img = Image.fromarray(rgba).convert("RGB")
    if colors:
        img = img.quantize(colors=colors, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
    out = io.BytesIO()
    img.save(out, format="PNG", compress_level=6)  # a tenth of the time of optimize=True, files about 10 % larger
    return Frame(out.getvalue(), img.width, img.height, alt)


def _axes(ax=None, figsize=(5, 5)):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=figsize)
    return ax


def plot_map(world: WorldMap, ax=None, joists: bool = True, corners: bool = True, beacon: bool = True, route: bool = True):
    """Draw the room: joists (shaded), walls, corners, the beacon and the route."""
    ax = _axes(ax)
    if joists:
        xs = np.linspace(0, world.width, 201)
        ys = np.linspace(0, world.height, 201)
        gx, gy = np.meshgrid(xs, ys)
        ax.contourf(gx, gy, world.joists.is_joist(gx, gy).astype(float), levels=[0.5, 1.5], colors=["#d9b38c"], alpha=0.6)
    segs = world.walls
    ax.plot(segs[:, [0, 2]].T, segs[:, [1, 3]].T, color="black", lw=2)
    if corners and len(world.corners):
        ax.plot(world.corners[:, 0], world.corners[:, 1], "s", color="tab:red", ms=5, label="corners")
    if beacon and world.beacon is not None:
        ax.plot(*world.beacon, "*", color="gold", mec="black", ms=14, label="beacon")
    if route:
        ax.plot(world.route[:, 0], world.route[:, 1], ":", color="gray", lw=1, label="route")
    ax.set_xlim(-2, world.width + 2)
    ax.set_ylim(-2, world.height + 2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in)")
    return ax


def plot_pose(pose, ax=None, color="tab:blue", size=4.0, label=None):
    """Draw a pose as a dot with a heading arrow."""
    ax = _axes(ax)
    x, y, th = pose
    ax.plot([x], [y], "o", color=color, label=label)
    ax.arrow(x, y, size * np.cos(th), size * np.sin(th), head_width=1.5, color=color, length_includes_head=True)
    return ax


def plot_paths(truth=None, estimate=None, ax=None, labels=("truth", "estimate")):
    """Draw the true path and the estimated path."""
    ax = _axes(ax)
    if truth is not None and len(truth):
        t = np.asarray(truth)
        ax.plot(t[:, 0], t[:, 1], "-", color="tab:green", lw=2, label=labels[0])
    if estimate is not None and len(estimate):
        e = np.asarray(estimate)
        ax.plot(e[:, 0], e[:, 1], "--", color="tab:blue", lw=1.5, label=labels[1])
    return ax


def plot_particles(particles, ax=None, color="tab:purple", max_points: int = 2000):
    """Draw particles ``(P, >=2)`` as small dots (at most ``max_points``)."""
    ax = _axes(ax)
    p = np.asarray(particles)
    if len(p) > max_points:
        p = p[:: int(np.ceil(len(p) / max_points))]
    ax.plot(p[:, 0], p[:, 1], ".", color=color, ms=2, alpha=0.5)
    return ax


def plot_scan(scan, pose, ax=None, color="tab:red"):
    """Draw an IR :class:`~msslam_teach.io.types.RangeScan` from ``pose``: beams and end points."""
    ax = _axes(ax)
    pts = scan.endpoints(pose)
    if len(pts):
        ax.plot(
            np.column_stack([np.full(len(pts), pose[0]), pts[:, 0]]).T,
            np.column_stack([np.full(len(pts), pose[1]), pts[:, 1]]).T,
            color=color,
            lw=0.3,
            alpha=0.3,
        )
        ax.plot(pts[:, 0], pts[:, 1], ".", color=color, ms=3)
    return ax


def plot_errors(errors, ax=None, label=None, ylabel="position error (in)"):
    """Draw an error-per-step curve."""
    ax = _axes(ax, figsize=(6, 3))
    ax.plot(np.arange(1, len(errors) + 1), errors, label=label)
    ax.set_xlabel("step")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    return ax


class MapView(Visualization):
    """The map with the true and estimated paths and the latest particle cloud."""

    kinds = ("true_pose", "estimate", "particles")

    def __init__(self, world: WorldMap):
        super().__init__()
        self.world = world

    def new_data(self, kind, data):
        if kind == "particles":
            self.data[kind] = [data]  # only the latest cloud matters
        else:
            super().new_data(kind, data)

    def draw(self, ax):
        plot_map(self.world, ax=ax)
        if self.data.get("particles"):
            plot_particles(self.data["particles"][-1], ax=ax)
        plot_paths(self.data.get("true_pose"), self.data.get("estimate"), ax=ax)
        ax.legend(loc="upper right", fontsize=7)

    @staticmethod
    def describe(snapshot: dict) -> str:
        """What a frame of this view shows, in words (the alt text of a movie frame).

        ``snapshot`` is one visualization's part of a kept frame
        (``recorder.frames[k][i]``).
        """
        truth = np.asarray(snapshot.get("true_pose", []), dtype=float).reshape(-1, 3)
        est = np.asarray(snapshot.get("estimate", []), dtype=float).reshape(-1, 3)
        text = "The room with its walls, joists and beacon"
        n = min(len(truth), len(est))
        if n:
            gap = float(np.hypot(*(est[n - 1, :2] - truth[n - 1, :2])))
            text += (
                f", the true path (solid green) and the estimated path (dashed blue) over the first {n} steps; "
                f"the estimate ends {gap:.1f} in from the true position"
            )
        elif len(truth):
            text += f", the true path (solid green) over the first {len(truth)} steps"
        if snapshot.get("particles"):
            text += f", and a cloud of {len(snapshot['particles'][-1])} particles (dots)"
        return text + "."


class ErrorView(Visualization):
    """Position error over time."""

    kinds = ("true_pose", "estimate")

    def draw(self, ax):
        t, e = self.data.get("true_pose", []), self.data.get("estimate", [])
        n = min(len(t), len(e))
        if n:
            err = np.hypot(*(np.asarray(e)[:n, :2] - np.asarray(t)[:n, :2]).T)
            plot_errors(err, ax=ax)
        ax.set_title("position error")

    @staticmethod
    def describe(snapshot: dict) -> str:
        """What a frame of this view shows, in words (see :meth:`MapView.describe`)."""
        t = np.asarray(snapshot.get("true_pose", []), dtype=float).reshape(-1, 3)
        e = np.asarray(snapshot.get("estimate", []), dtype=float).reshape(-1, 3)
        n = min(len(t), len(e))
        if not n:
            return "An empty plot of the position error."
        err = np.hypot(*(e[:n, :2] - t[:n, :2]).T)
        return f"The position error against the step for the first {n} steps: {err[-1]:.1f} in at the last, {err.max():.1f} in at most."
