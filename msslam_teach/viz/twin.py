"""Kernel-free twins of the book's widget panels.

A widget panel needs a running kernel: its slider calls Python, Python draws.
The published book has no kernel, so every panel there is replaced by its
*twin*: the same controls, offered only over a grid of values that were
evaluated when the book was built, and a few lines of JavaScript that switch
between the precomputed figures in the browser.

The twin is built from the same plain drawing function the live panel calls
(``draw(**values) -> Figure``), so it cannot show anything the live widget
would not. What a twin holds:

* its controls (:func:`slider`, :func:`select`, :func:`toggle`), each with
  the values it was built with, and optionally one :func:`player` that steps
  through the frames of an animation (play, pause, step);
* one PNG per combination of values (all combinations: no control can show a
  figure for settings that were not computed), each with alt text saying
  what it shows;
* a caption saying that it was precomputed, over which values, and which
  settings were held fixed.

In the page the controls stay hidden until the script runs; without
JavaScript the default figure shows with a line saying so. The script and its
stylesheet are ``book/_static/msslam-twin.js`` and ``msslam-twin.css``.

:func:`panel` is what a chapter calls: in Jupyter it returns the live widget;
while the book is being built (``MSSLAM_BOOK_BUILD=1``, set by the book's
Sphinx extension) it returns the twin instead, so the build never draws a
widget nobody will see and the reader of the notebook never waits for frames
they will not see.
"""

from __future__ import annotations

import base64
import hashlib
import html
import io
import itertools
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

BUILD_ENV = "MSSLAM_BOOK_BUILD"
KINDS = ("slider", "select", "toggle", "player")


def building_book() -> bool:
    """True while the Jupyter Book build executes the chapters."""
    return os.environ.get(BUILD_ENV, "") not in ("", "0")


@dataclass(frozen=True)
class Control:
    """One control of a twin: a keyword of the drawing function and its values.

    Parameters
    ----------
    name : str
        The keyword argument of ``draw``.
    label : str
        What the reader sees next to the control (with its unit).
    kind : str
        ``slider``, ``select``, ``toggle`` or ``player``.
    values : tuple
        The values the twin was built with, in the order the control offers them.
    texts : tuple of str
        How each value reads (the slider's readout, the option's text).
    default : int
        Index of the value shown first.
    """

    name: str
    label: str
    kind: str
    values: tuple
    texts: tuple
    default: int = 0

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"control kind must be one of {KINDS}, got {self.kind!r}")
        if not self.name.isidentifier():
            raise ValueError(f"control name must be a Python identifier, got {self.name!r}")
        if len(self.values) == 0:
            raise ValueError(f"control {self.name!r} needs at least one value")
        if len(self.texts) != len(self.values):
            raise ValueError(f"control {self.name!r}: {len(self.texts)} texts for {len(self.values)} values")
        if not 0 <= self.default < len(self.values):
            raise ValueError(f"control {self.name!r}: default index {self.default} outside 0..{len(self.values) - 1}")
        if self.kind == "toggle" and tuple(self.values) != (False, True):
            raise ValueError(f"toggle {self.name!r} takes the values (False, True), got {self.values!r}")

    @property
    def value(self):
        """The default value."""
        return self.values[self.default]


def _index_of(values, default, name):
    if default is None:
        return 0
    for i, v in enumerate(values):
        if v == default or (isinstance(v, float) and isinstance(default, (int, float)) and abs(v - default) < 1e-12):
            return i
    raise ValueError(f"control {name!r}: default {default!r} is not among its values {tuple(values)!r}")


def slider(name: str, values: Sequence, label: str | None = None, default=None, fmt: str = "{:g}", unit: str = "") -> Control:
    """A slider over ``values`` (numbers, in increasing order)."""
    values = tuple(values)
    suffix = f" {unit}" if unit else ""
    return Control(name, label or name, "slider", values, tuple(fmt.format(v) + suffix for v in values), _index_of(values, default, name))


def select(name: str, values: Sequence, label: str | None = None, default=None, texts: Sequence[str] | None = None) -> Control:
    """A drop-down list over ``values``."""
    values = tuple(values)
    texts = tuple(texts) if texts is not None else tuple(str(v) for v in values)
    return Control(name, label or name, "select", values, texts, _index_of(values, default, name))


def toggle(name: str, label: str | None = None, default: bool = True) -> Control:
    """A check box: the drawing function receives ``False`` or ``True``."""
    return Control(name, label or name, "toggle", (False, True), ("off", "on"), 1 if default else 0)


def player(name: str, count: int, label: str = "step", texts: Sequence[str] | None = None) -> Control:
    """The frames of an animation, with play, pause and step buttons.

    With a player, ``draw(**other values)`` returns the whole sequence of
    ``count`` frames (figures, ``(figure, alt text)`` pairs, or
    :class:`Frame` objects already encoded, e.g. by :func:`frame_of`).
    """
    if int(count) < 1:
        raise ValueError(f"player {name!r} needs at least one frame, got {count!r}")
    values = tuple(range(int(count)))
    texts = tuple(texts) if texts is not None else tuple(str(v) for v in values)
    return Control(name, label, "player", values, texts, 0)


@dataclass(frozen=True)
class Frame:
    """One precomputed figure: PNG bytes, pixel size and alt text."""

    png: bytes
    width: int
    height: int
    alt: str


def png_bytes(fig, dpi: int = 80, colors: int = 256) -> tuple[bytes, int, int]:
    """``fig`` as a palette PNG (adaptive ``colors``), its width and height in pixels.

    Figures are saved at their own size (no tight bounding box: the plotting
    functions lay themselves out), then quantised, which makes a line plot
    about three times smaller with no visible change.
    """
    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    buf.seek(0)
    img = Image.open(buf).convert("RGB")
    if colors:
        img = img.quantize(colors=colors, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    out = io.BytesIO()
    img.save(out, format="PNG", optimize=True)
    return out.getvalue(), img.width, img.height


def frame_of(fig, alt: str, dpi: int = 80) -> Frame:
    """Encode ``fig`` now as one :class:`Frame` (for animations that redraw one figure)."""
    png, w, h = png_bytes(fig, dpi=dpi)
    return Frame(png, w, h, alt)


def _figure_of(result):
    """The figure in whatever a drawing function returned, and the rest."""
    from matplotlib.figure import Figure

    if isinstance(result, Figure):
        return result, None
    if isinstance(result, (tuple, list)) and result and isinstance(result[0], Figure):
        rest = tuple(result[1:])
        return result[0], (rest[0] if len(rest) == 1 else rest)
    if hasattr(result, "figure") and isinstance(result.figure, Figure):
        return result.figure, result
    raise TypeError(f"a twin's drawing function must return a matplotlib Figure (or a tuple starting with one), got {type(result).__name__}")


def _render(draw, fixed, params, describe, dpi, has_player):
    """Draw one combination of values; return its frame(s).

    Runs in a worker process (whose backend :func:`_init_worker` set to Agg)
    or in the kernel itself, whose backend it leaves alone.
    """
    import matplotlib.pyplot as plt

    result = draw(**fixed, **params)
    items = list(result) if has_player else [result]
    frames = []
    for item in items:
        if isinstance(item, Frame):  # already encoded (e.g. one figure redrawn frame by frame)
            frames.append(item)
            continue
        alt = None
        if has_player and isinstance(item, tuple) and len(item) == 2 and isinstance(item[1], str):
            item, alt = item
        fig, _ = _figure_of(item)
        png, w, h = png_bytes(fig, dpi=dpi)
        plt.close(fig)
        if alt is None:
            alt = describe(params, item) if describe is not None else None
        frames.append(Frame(png, w, h, alt or ""))
    return frames


def _init_worker():
    """Worker set-up: Agg, one thread per numeric library (the workers share the cores), no SIGINT.

    The thread limits go into the environment before torch or any BLAS a
    drawing function needs is first imported (importing torch here would
    cost seconds a worker may never need), and through threadpoolctl for the
    BLAS NumPy has already loaded. The notebook runner interrupts the
    kernel's process group when a chapter ends; the pool is shut down by the
    kernel's exit, so a worker has nothing to do with the signal but print a
    traceback into the build log.
    """
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    import matplotlib

    matplotlib.use("Agg")
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:  # pragma: no cover - scikit-learn brings threadpoolctl
        pass


_POOL = None


def _pool(jobs: int):
    """One process pool per kernel, reused by every twin of a page."""
    global _POOL
    if _POOL is None or _POOL._max_workers != jobs:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        if _POOL is not None:
            _POOL.shutdown()
        _POOL = ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker)
    return _POOL


def default_jobs() -> int:
    """Worker processes for a twin's frames: every core while building the book, else one."""
    env = os.environ.get("MSSLAM_TWIN_JOBS")
    if env:
        return max(1, int(env))
    return max(1, os.cpu_count() or 1) if building_book() else 1


class Twin:
    """The kernel-free twin of one widget panel.

    Parameters
    ----------
    draw : callable
        The panel's plain drawing function, ``draw(**fixed, **values)``,
        returning a figure (or a tuple starting with one, or a :class:`Frame`
        it encoded itself, e.g. with :func:`frame_of` from a figure it
        reuses). With a :func:`player` control it returns the animation's
        frames instead.
        It must be importable (a module-level function or a
        ``functools.partial`` of one) when frames are drawn in parallel.
    controls : sequence of Control
        At most one of them a player, which must come last.
    fixed : dict
        Keyword arguments held fixed (the caption lists them).
    describe : callable
        ``describe(values, result) -> str``: the alt text of a frame, from its
        control values and whatever ``draw`` returned for it (the figure, or
        the tuple that starts with it).
    title : str
        What the panel shows, in a few words (used in the alt text and caption).
    dpi : int
    jobs : int
        Worker processes (see :func:`default_jobs`).
    """

    def __init__(
        self,
        draw: Callable,
        controls: Sequence[Control],
        *,
        fixed: dict | None = None,
        describe: Callable[[dict, Any], str] | None = None,
        title: str = "",
        dpi: int = 80,
        jobs: int | None = None,
    ):
        controls = tuple(controls)
        if not controls:
            raise ValueError("a twin needs at least one control")
        names = [c.name for c in controls]
        if len(set(names)) != len(names):
            raise ValueError(f"control names must be unique, got {names}")
        players = [i for i, c in enumerate(controls) if c.kind == "player"]
        if len(players) > 1 or (players and players[0] != len(controls) - 1):
            raise ValueError("a twin takes at most one player control, and it comes last")
        self.draw = draw
        self.controls = controls
        self.fixed = dict(fixed or {})
        clash = set(self.fixed) & set(names)
        if clash:
            raise ValueError(f"fixed settings {sorted(clash)} are also controls")
        self.describe = describe
        self.title = title
        self.dpi = int(dpi)
        self.jobs = default_jobs() if jobs is None else max(1, int(jobs))
        self._frames: list[Frame] | None = None

    # -- the grid -------------------------------------------------------
    @property
    def player(self) -> Control | None:
        return self.controls[-1] if self.controls[-1].kind == "player" else None

    @property
    def settings(self) -> tuple[Control, ...]:  # noqa: D401
        """The controls that select a computed run (all but the player)."""
        return self.controls[:-1] if self.player is not None else self.controls

    def combinations(self) -> list[dict]:
        """Every combination of the non-player values, in frame order (last control fastest)."""
        return [dict(zip([c.name for c in self.settings], combo)) for combo in itertools.product(*(c.values for c in self.settings))]

    def index(self, **values) -> int:
        """The frame index of a combination of values (player value included, if any)."""
        idx = 0
        for c in self.controls:
            v = values.get(c.name, c.value)
            idx = idx * len(c.values) + _index_of(c.values, v, c.name)
        return idx

    @property
    def default_index(self) -> int:
        return self.index()

    def frames(self) -> list[Frame]:
        """Draw every frame (once; cached)."""
        if self._frames is not None:
            return self._frames
        combos = self.combinations()
        has_player = self.player is not None
        args = [(self.draw, self.fixed, p, self.describe, self.dpi, has_player) for p in combos]
        if self.jobs > 1 and len(combos) > 1:
            results = list(_pool(self.jobs).map(_render, *zip(*args)))
        else:
            results = [_render(*a) for a in args]
        frames = []
        for params, got in zip(combos, results):
            if has_player and len(got) != len(self.player.values):
                raise ValueError(f"the animation for {params} has {len(got)} frames, the player expects {len(self.player.values)}")
            for k, fr in enumerate(got):
                if not fr.alt:
                    fr = Frame(fr.png, fr.width, fr.height, self._default_alt(params, k if has_player else None))
                frames.append(fr)
        self._frames = frames
        return frames

    def _default_alt(self, params, step):
        parts = [f"{c.label} {c.texts[c.values.index(params[c.name])]}" for c in self.settings]
        if step is not None:
            parts.append(f"{self.player.label} {self.player.texts[step]}")
        return f"{self.title or 'Figure'}: " + ", ".join(parts)

    # -- the page -------------------------------------------------------
    def caption(self) -> str:
        """Plain text: precomputed, over which values, what was held fixed."""
        n = len(self.combinations())
        if not self.settings:  # an animation alone
            text = f"An animation of {len(self.player.values)} frames, precomputed when the book was built: play, pause or step through it, no kernel needed."
        else:
            grid = " × ".join(f"{c.label} ∈ {{{', '.join(c.texts)}}}" for c in self.settings)
            text = f"Precomputed when the book was built, without a kernel: {grid}"
            text += f" ({n} {'run' if n == 1 else 'runs'}"
            if self.player is not None:
                text += f", {len(self.player.values)} frames each"
            text += ")."
        if self.fixed:
            text += " Held fixed: " + ", ".join(f"{k} = {_short(v)}" for k, v in self.fixed.items()) + "."
        text += " Run the notebook in Jupyter for the live version, which takes any setting."
        return text

    def html(self) -> str:
        """The twin as one self-contained HTML block (its script is the book's ``msslam-twin.js``)."""
        frames = self.frames()
        first = frames[self.default_index]
        key = hashlib.sha1(b"".join(f.png[:64] for f in frames[:4]) + self.title.encode()).hexdigest()[:10]
        uid = f"twin-{key}"
        rows = []
        for i, c in enumerate(self.controls):
            cid = f"{uid}-c{i}"
            label = html.escape(c.label)
            if c.kind in ("slider", "player"):
                rng = (
                    f'<input type="range" id="{cid}" data-control="{i}" min="0" max="{len(c.values) - 1}" step="1" '
                    f'value="{c.default}" aria-valuetext="{html.escape(c.texts[c.default])}">'
                    f'<output for="{cid}" id="{cid}-out">{html.escape(c.texts[c.default])}</output>'
                )
                if c.kind == "player":
                    buttons = (
                        f'<button type="button" data-action="prev" aria-controls="{uid}-img">◀ step back</button>'
                        f'<button type="button" data-action="play" aria-controls="{uid}-img" aria-pressed="false">▶ play</button>'
                        f'<button type="button" data-action="next" aria-controls="{uid}-img">step ▶</button>'
                    )
                    rows.append(f'<div class="msslam-twin-control msslam-twin-player"><label for="{cid}">{label}</label>{rng}{buttons}</div>')
                else:
                    rows.append(f'<div class="msslam-twin-control"><label for="{cid}">{label}</label>{rng}</div>')
            elif c.kind == "select":
                opts = "".join(f'<option value="{k}"{" selected" if k == c.default else ""}>{html.escape(t)}</option>' for k, t in enumerate(c.texts))
                rows.append(f'<div class="msslam-twin-control"><label for="{cid}">{label}</label><select id="{cid}" data-control="{i}">{opts}</select></div>')
            else:
                checked = " checked" if c.default == 1 else ""
                rows.append(
                    f'<div class="msslam-twin-control msslam-twin-toggle"><input type="checkbox" id="{cid}" data-control="{i}"{checked}><label for="{cid}">{label}</label></div>'
                )
        data = {
            "sizes": [len(c.values) for c in self.controls],
            "texts": [list(c.texts) for c in self.controls],
            "frames": [None if k == self.default_index else "data:image/png;base64," + base64.b64encode(f.png).decode("ascii") for k, f in enumerate(frames)],
            "alts": [f.alt for f in frames],
        }
        blob = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
        src = "data:image/png;base64," + base64.b64encode(first.png).decode("ascii")
        return (
            f'<figure class="msslam-twin" id="{uid}" data-twin>'
            f'<div class="msslam-twin-controls" role="group" aria-label="{html.escape(self.title or "figure")} controls" hidden>{"".join(rows)}</div>'
            f'<img id="{uid}-img" class="msslam-twin-frame" src="{src}" alt="{html.escape(first.alt)}" width="{first.width}" height="{first.height}">'
            f'<noscript><p class="msslam-twin-noscript">The controls of this figure need JavaScript; it shows the default settings.</p></noscript>'
            f'<figcaption class="msslam-twin-caption">{html.escape(self.caption())}</figcaption>'
            f'<script type="application/json" class="msslam-twin-data">{blob}</script>'
            f"</figure>"
        )

    def _repr_html_(self) -> str:
        return self.html()

    def _repr_mimebundle_(self, include=None, exclude=None):
        return {"text/html": self.html(), "text/plain": f"<twin: {self.title}; {self.caption()}>"}

    @property
    def size(self) -> int:
        """Bytes the twin adds to its page."""
        return len(self.html().encode())


def _short(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, (tuple, list)):
        return "(" + ", ".join(_short(x) for x in v) + ")"
    return str(v)


def panel(live: Callable[[], Any], twin: Callable[[], Twin] | Twin):
    """What a chapter displays: the live widget in Jupyter, its twin in the built book.

    Parameters
    ----------
    live : callable
        Makes the live ``ipywidgets`` panel (called only outside the build).
    twin : Twin or callable returning one
        Made and drawn only while the book is built.
    """
    if building_book():
        return twin() if callable(twin) and not isinstance(twin, Twin) else twin
    return live()
