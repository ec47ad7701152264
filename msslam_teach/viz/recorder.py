"""The recorder: one place that collects everything worth plotting (thesis §3.1.3).

Algorithms and sources never plot. They call ``recorder.add(kind, data)``;
visualizations subscribe to the kinds they draw. The recorder's mode decides
when drawing happens:

``live``
    redraw in the notebook every ``every`` steps (slowest, for exploring);
``file``
    save a PNG every ``every`` steps into ``outdir``;
``movie``
    keep a frame every ``every`` steps and make an animation at the end
    (:meth:`Recorder.animation`, saved as GIF/MP4 or shown in Jupyter with
    ``to_jshtml``; :meth:`Recorder.twin`, a player that needs no kernel, in
    the published book);
``last``
    draw once, when the run finishes (fastest).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import defaultdict
from pathlib import Path

from msslam_teach.io.record import Record

MODES = ("live", "file", "movie", "last")


class Visualization(ABC):
    """A single plot that subscribes to some kinds of data.

    Subclasses set :attr:`kinds` and implement :meth:`draw`; the default
    :meth:`new_data` keeps every item of the subscribed kinds in
    :attr:`data`.
    """

    kinds: tuple = ()

    def __init__(self):
        self.data = defaultdict(list)

    def new_data(self, kind: str, data) -> None:
        if kind in self.kinds:
            self.data[kind].append(data)

    @abstractmethod
    def draw(self, ax) -> None:
        """Draw the data so far on the matplotlib axis ``ax``."""

    def snapshot(self) -> dict:
        """A copy of the data so far (what a movie frame needs)."""
        return {k: list(v) for k, v in self.data.items()}


class Recorder(Record):
    """Collects ``add(kind, data)`` calls (its store, ``history``, is :class:`~msslam_teach.io.record.Record`'s) and drives the visualizations.

    Parameters
    ----------
    mode : str
        One of ``live``, ``file``, ``movie``, ``last``.
    every : int
        Draw (or save, or keep a frame) every ``every`` steps.
    outdir : path, optional
        Where ``file`` mode writes ``step_0000.png`` ...
    figsize : tuple
    """

    def __init__(self, mode: str = "last", every: int = 1, outdir=None, figsize=(5, 5)):
        if mode not in MODES:
            raise ValueError(f"recorder mode {mode!r} is not one of {', '.join(MODES)}")
        if int(every) < 1:
            raise ValueError(f"recorder every must be >= 1 step, got {every!r}")
        if mode == "file" and outdir is None:
            raise ValueError("recorder mode 'file' needs an outdir")
        super().__init__()
        self.mode = mode
        self.every = int(every)
        self.outdir = Path(outdir) if outdir is not None else None
        self.figsize = figsize
        self.visualizations: list[Visualization] = []
        self.frames: list[list[dict]] = []
        self.files: list[Path] = []
        self._live_handle = None

    def subscribe(self, viz: Visualization) -> Visualization:
        """Add a visualization; it receives every later ``add`` of its kinds."""
        self.visualizations.append(viz)
        return viz

    def add(self, kind: str, data) -> None:
        """Record one item of ``kind`` (e.g. ``"estimate"``, ``"particles"``)."""
        data = super().add(kind, data)
        for viz in self.visualizations:
            viz.new_data(kind, data)

    def step(self) -> None:
        """Mark the end of a step: draw, save or keep a frame as the mode says."""
        super().step()
        if self.steps % self.every:
            return
        if self.mode == "file":
            self._save(self.outdir / f"step_{self.steps:04d}.png")
        elif self.mode == "movie":
            self.frames.append([viz.snapshot() for viz in self.visualizations])
        elif self.mode == "live":
            self._show_live()

    def finish(self):
        """The run is over: in ``last`` mode draw now; return the figure."""
        if self.mode == "file" and self.steps % self.every:
            self._save(self.outdir / f"step_{self.steps:04d}.png")
        if self.mode == "movie" and (not self.frames or self.steps % self.every):
            self.frames.append([viz.snapshot() for viz in self.visualizations])
        return self.figure()

    # -- drawing ----------------------------------------------------------
    def figure(self, frame: list[dict] | None = None):
        """A matplotlib figure with one axis per visualization."""
        import matplotlib.pyplot as plt

        n = max(1, len(self.visualizations))
        fig, axes = plt.subplots(1, n, figsize=(self.figsize[0] * n, self.figsize[1]), squeeze=False)
        for i, (viz, ax) in enumerate(zip(self.visualizations, axes[0])):
            if frame is not None:
                saved = viz.data
                viz.data = defaultdict(list, frame[i])
                viz.draw(ax)
                viz.data = saved
            else:
                viz.draw(ax)
        fig.tight_layout()
        return fig

    def _save(self, path: Path) -> None:
        import matplotlib.pyplot as plt

        path.parent.mkdir(parents=True, exist_ok=True)
        fig = self.figure()
        fig.savefig(path, dpi=80)
        plt.close(fig)
        self.files.append(path)

    def _show_live(self) -> None:
        import matplotlib.pyplot as plt
        from IPython.display import display

        fig = self.figure()
        if self._live_handle is None:
            self._live_handle = display(fig, display_id=True)
        else:
            self._live_handle.update(fig)
        plt.close(fig)

    def twin(self, title: str, describe=None, label: str = "frame"):
        """The kept frames (movie mode) as a kernel-free player for the published book.

        One figure is redrawn frame by frame and each frame encoded at once,
        so a movie of any length costs one figure. ``describe(k)`` gives the
        alt text of frame ``k`` (what the reader would see in it); by default
        it names the title and the frame number.

        Returns
        -------
        msslam_teach.viz.twin.Twin
            With a single :func:`~msslam_teach.viz.twin.player` control.
        """
        import matplotlib.pyplot as plt

        from msslam_teach.viz.plots import InProcessTwin, encode_frame
        from msslam_teach.viz.twin import player

        self._check_movie("a twin")
        count = len(self.frames)

        def draw():
            # drawn at the twin's resolution and encoded from the canvas: one render a frame
            fig, axes = self._movie_axes(dpi=80)
            out = []
            for k in range(count):
                self._draw_frame(axes, k)
                if k == 0:
                    fig.tight_layout()
                alt = describe(k) if describe is not None else f"{title}, frame {k + 1} of {count}"
                out.append(encode_frame(fig, alt))
            plt.close(fig)
            return out

        # drawn here (the frames need this recorder's data), keeping the kernel's backend
        return InProcessTwin(draw, [player("frame", count, label, texts=[f"{k + 1} / {count}" for k in range(count)])], title=title)

    def animation(self, interval: int = 150):
        """A ``matplotlib.animation.FuncAnimation`` over the kept frames (movie mode).

        Save it with ``anim.save("run.gif", writer="pillow")`` or embed it in
        a notebook with ``anim.to_jshtml()``.
        """
        import matplotlib.pyplot as plt
        from matplotlib.animation import FuncAnimation

        self._check_movie("animation")
        fig, axes = self._movie_axes()

        def draw(k):
            self._draw_frame(axes, k)
            return list(axes[0])

        anim = FuncAnimation(fig, draw, frames=len(self.frames), interval=interval, blit=False)
        plt.close(fig)
        return anim

    def _check_movie(self, what: str) -> None:
        if self.mode != "movie":
            raise ValueError(f"{what} needs recorder mode 'movie', this one is {self.mode!r}")
        if not self.frames:
            raise ValueError("no frames recorded yet: run some steps first")

    def _movie_axes(self, **kw):
        """One figure with an axes per visualization, side by side (a movie's frame)."""
        import matplotlib.pyplot as plt

        n = max(1, len(self.visualizations))
        return plt.subplots(1, n, figsize=(self.figsize[0] * n, self.figsize[1]), squeeze=False, **kw)

    def _draw_frame(self, axes, k: int) -> None:
        """Draw kept frame ``k`` into ``axes`` (from :meth:`_movie_axes`)."""
        for i, (viz, ax) in enumerate(zip(self.visualizations, axes[0])):
            ax.clear()
            saved = viz.data
            viz.data = defaultdict(list, self.frames[k][i])
            viz.draw(ax)
            viz.data = saved
