"""Widget panels of the FastSLAM chapters and their kernel-free twins (book chapters 7 and 8).

The panels are ``ipywidgets`` boxes on the one panel base of the book's
particle panels (:class:`msslam_teach.viz.pf_panels._Panel`): ``controls``,
``parameters()``, ``redraw()`` and ``redraws``, ``continuous_update=False``,
and a view drawn once and updated (:mod:`msslam_teach.viz.slam_plots`).
Their twins (:func:`slam_twin`, :func:`fusion_twin`, :func:`failure_twin`,
:func:`kidnap_twin`) are the same figures drawn ahead for the published
book; :func:`run_animation` and :func:`movie_twin` play a run step by step.
The runs are :mod:`msslam_teach.experiments.book_runs`.
"""

from __future__ import annotations

import numpy as np

from msslam_teach.experiments.book_runs import failure_runs, kidnap_run, run_slam, slam_run
from msslam_teach.slam.book_runs import SLAM_SENSORS, BookRun, sensor_tuple
from msslam_teach.viz.pf_panels import _Panel, _vbox
from msslam_teach.viz.slam_plots import (
    FailureView,
    FusionView,
    KidnapView,
    RunView,
    example_weights,
    plot_failure,
    plot_fusion,
    plot_kidnap,
    plot_run,
)


# -- panels -------------------------------------------------------------------------------
def _widgets():
    import ipywidgets

    return ipywidgets


def _slider_style():
    w = _widgets()
    return dict(continuous_update=False, style={"description_width": "9em"}, layout=w.Layout(width="24em"))


def plot_slam(
    sensors=SLAM_SENSORS,
    fusion: str = "product",
    ir_weight: float = 1.0,
    joist_weight: float = 1.0,
    light_weight: float = 1.0,
    ir_sigma: float = 1.0,
    encoder_sigma: float = 1.0,
    particles: int = 100,
    seed: int = 0,
):
    """One FastSLAM run with the chapter's knobs, drawn as error plot and path.

    Parameters
    ----------
    sensors : sequence of str
    fusion : str
        ``product``, ``sum``, ``mean``, ``median``.
    ir_weight, joist_weight, light_weight : float
        The central per-sensor weight table (thesis §6.1.2).
    ir_sigma, encoder_sigma : float
        Simulated (and assumed) IR and encoder noise, in.
    particles : int
    seed : int

    Returns
    -------
    fig, BookRun
    """
    run = slam_run(sensors, fusion, ir_weight, joist_weight, light_weight, ir_sigma, encoder_sigma, particles, seed)
    fig = plot_run(run, title=_slam_title(run, fusion, particles, seed))
    return fig, run


def _slam_title(run, fusion, particles, seed) -> str:
    return f"{run.name}, {fusion}, {int(particles)} particles, seed {seed}"


class SlamPanel(_vbox(), _Panel):
    """Widgets over :func:`plot_slam`: sensor toggles, fusion rule, sensor weights, noise, particles, seed."""

    def __init__(
        self, sensors=SLAM_SENSORS, fusion="product", ir_weight=1.0, joist_weight=1.0, light_weight=1.0, ir_sigma=1.0, encoder_sigma=1.0, particles=100, seed=0
    ):
        w = _widgets()
        from msslam_teach.localization.fusion import RULES

        sensors = sensor_tuple(sensors)
        if fusion not in RULES:
            raise ValueError(f"fusion must be one of {', '.join(RULES)}, got {fusion!r}")
        s = _slider_style()
        c = {name: w.Checkbox(value=name in sensors, description=name, indent=False, layout=w.Layout(width="7em")) for name in SLAM_SENSORS}
        c["fusion"] = w.Dropdown(options=list(RULES), value=fusion, description="fusion rule", style=s["style"])
        c["ir_weight"] = w.FloatSlider(value=ir_weight, min=0.0, max=3.0, step=0.1, description="IR weight", **s)
        c["joist_weight"] = w.FloatSlider(value=joist_weight, min=0.0, max=3.0, step=0.1, description="joist weight", **s)
        c["light_weight"] = w.FloatSlider(value=light_weight, min=0.0, max=3.0, step=0.1, description="light weight", **s)
        c["ir_sigma"] = w.FloatSlider(value=ir_sigma, min=0.2, max=5.0, step=0.1, description="IR σ (in)", **s)
        c["encoder_sigma"] = w.FloatSlider(value=encoder_sigma, min=0.1, max=3.0, step=0.1, description="encoder σ (in/step)", **s)
        c["particles"] = w.IntSlider(value=particles, min=10, max=400, step=10, description="particles", **s)
        c["seed"] = w.IntSlider(value=seed, min=0, max=30, description="seed", **s)
        self.controls = c
        self.run = None
        left = w.VBox([w.HBox([c[n] for n in SLAM_SENSORS]), c["fusion"], c["ir_weight"], c["joist_weight"], c["light_weight"]])
        right = w.VBox([c["ir_sigma"], c["encoder_sigma"], c["particles"], c["seed"]])
        super().__init__(self._build(self.controls, [w.HBox([left, right])]))
        self.redraw()

    def parameters(self) -> dict:
        """The keyword arguments of :func:`plot_slam` the widgets hold now."""
        c = self.controls
        return {
            "sensors": tuple(n for n in SLAM_SENSORS if c[n].value),
            "fusion": c["fusion"].value,
            "ir_weight": c["ir_weight"].value,
            "joist_weight": c["joist_weight"].value,
            "light_weight": c["light_weight"].value,
            "ir_sigma": c["ir_sigma"].value,
            "encoder_sigma": c["encoder_sigma"].value,
            "particles": c["particles"].value,
            "seed": c["seed"].value,
        }

    def make_view(self):
        return RunView()

    def plot(self, view, **params):
        """Run :func:`slam_run` with ``params`` and draw it on ``view``; returns ``(figure, view, run)``."""
        self.run = slam_run(**params)
        view.update(self.run, title=_slam_title(self.run, params["fusion"], params["particles"], params["seed"]))
        self.figure = view.figure
        return self.figure, view, self.run


def slam_panel(**kw) -> SlamPanel:
    """The FastSLAM panel of chapter 7 (see :class:`SlamPanel`)."""
    return SlamPanel(**kw)


def plot_fusion_panel(fusion: str = "sum", ir_weight: float = 1.0, joist_weight: float = 1.0, light_weight: float = 1.0, normalize: str = "max"):
    """:func:`plot_fusion` of :func:`example_weights` with a weight table; returns the figure."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3))
    plot_fusion(example_weights(), fusion, {"ir": ir_weight, "joist": joist_weight, "light": light_weight}, normalize, ax=ax)
    fig.tight_layout()
    return fig


class FusionPanel(_vbox(), _Panel):
    """Widgets over :func:`plot_fusion_panel`: fusion rule, normalization and the three sensor weights."""

    def __init__(self, fusion="sum", ir_weight=1.0, joist_weight=1.0, light_weight=1.0, normalize="max"):
        w = _widgets()
        from msslam_teach.localization.fusion import NORMALIZE, RULES

        s = _slider_style()
        c = {
            "fusion": w.Dropdown(options=list(RULES), value=fusion, description="fusion rule", style=s["style"]),
            "normalize": w.Dropdown(options=list(NORMALIZE), value=normalize, description="normalize", style=s["style"]),
            "ir_weight": w.FloatSlider(value=ir_weight, min=0.0, max=3.0, step=0.1, description="IR weight", **s),
            "joist_weight": w.FloatSlider(value=joist_weight, min=0.0, max=3.0, step=0.1, description="joist weight", **s),
            "light_weight": w.FloatSlider(value=light_weight, min=0.0, max=3.0, step=0.1, description="light weight", **s),
        }
        self.controls = c
        super().__init__(
            self._build(self.controls, [w.HBox([w.VBox([c["fusion"], c["normalize"]]), w.VBox([c["ir_weight"], c["joist_weight"], c["light_weight"]])])])
        )
        self.redraw()

    def parameters(self) -> dict:
        return {k: v.value for k, v in self.controls.items()}

    def make_view(self):
        return FusionView()

    def plot(self, view, **params):
        """The fusion of :func:`example_weights` with ``params`` on ``view``; returns ``(figure, view, None)``."""
        self.figure = view.update(**params).figure
        return self.figure, view, None


def fusion_panel(**kw) -> FusionPanel:
    return FusionPanel(**kw)


def plot_failure_run(sensors=SLAM_SENSORS, fail_step: int = 32, recover_step: int | None = None, seed: int = 0, particles: int = 100):
    """Runs whose IR sensor fails at ``fail_step``, beside the same run without the failure (same seed).

    With ``recover_step`` the IR sensor returns after that step, and a third
    run, where it never returns, is drawn too.

    Returns
    -------
    fig, dict of label -> BookRun
    """
    runs = failure_runs(sensors, fail_step, recover_step, seed, particles)
    fig = plot_failure(runs)
    return fig, runs


class FailurePanel(_vbox(), _Panel):
    """Widgets over :func:`plot_failure_run`: sensor toggles, failure step, the step the sensor returns, seed."""

    def __init__(self, sensors=SLAM_SENSORS, fail_step=32, recover_step=-1, seed=0):
        w = _widgets()
        sensors = sensor_tuple(sensors)
        s = _slider_style()
        c = {name: w.Checkbox(value=name in sensors, description=name, indent=False, layout=w.Layout(width="7em")) for name in SLAM_SENSORS}
        c["fail_step"] = w.IntSlider(value=fail_step, min=1, max=62, description="IR fails at step", **s)
        c["recover_step"] = w.IntSlider(value=-1 if recover_step is None else recover_step, min=-1, max=63, description="IR back after (-1: never)", **s)
        c["seed"] = w.IntSlider(value=seed, min=0, max=30, description="seed", **s)
        self.controls = c
        self.runs = None
        super().__init__(self._build(self.controls, [w.HBox([c[n] for n in SLAM_SENSORS]), w.HBox([w.VBox([c["fail_step"], c["recover_step"]]), c["seed"]])]))
        self.redraw()

    def parameters(self) -> dict:
        c = self.controls
        rec = c["recover_step"].value
        return {
            "sensors": tuple(n for n in SLAM_SENSORS if c[n].value),
            "fail_step": c["fail_step"].value,
            "recover_step": None if rec < c["fail_step"].value else rec,
            "seed": c["seed"].value,
        }

    def make_view(self):
        return None  # one view per number of runs, chosen by plot

    def plot(self, view, **params):
        """The runs of :func:`failure_runs` on the view with one column per run (kept as ``view``); returns ``(figure, view, runs)``."""
        # the runs without the return step are the same for every return step: remembered, not rerun
        self.runs = failure_runs(**params, run_slam=_shared_run)
        n = len(self.runs)
        views = self.__dict__.setdefault("_views", {})
        if n not in views:
            views[n] = FailureView(columns=n)
        self.view = views[n]
        self.figure = self.view.update(self.runs).figure
        return self.figure, self.view, self.runs


def failure_panel(**kw) -> FailurePanel:
    return FailurePanel(**kw)


class RunPlayer(_vbox(), _Panel):
    """A run the chapter already made, step by step: a play button and a step slider over one :class:`RunView`.

    Each step redraws only the changing artists (the room and the axes are
    drawn once for the run), so playing it costs no filter run at all.
    """

    def __init__(self, run: BookRun, every: int = 1, interval: int = 300, title: str | None = None):
        w = _widgets()
        if not run.particles:
            raise ValueError("RunPlayer needs a run with its per-step clouds (run_slam)")
        self.run, self.title = run, title or run.name
        T = run.estimates.shape[0]
        step = w.IntSlider(
            value=T - 1,
            min=0,
            max=T - 1,
            step=int(every),
            description="step (0-based)",
            continuous_update=False,
            style={"description_width": "9em"},
            layout=w.Layout(width="30em"),
        )
        self.play = w.Play(value=T - 1, min=0, max=T - 1, step=int(every), interval=int(interval), description="play")
        w.jslink((self.play, "value"), (step, "value"))
        self.controls = {"step": step}
        super().__init__(self._build(self.controls, [w.HBox([self.play, step])]))
        self.redraw()

    def parameters(self) -> dict:
        return {"step": self.controls["step"].value}

    def make_view(self):
        return RunView(self.run.world or "default")

    def plot(self, view, step: int):
        """The run up to ``step`` on ``view``; returns ``(figure, view, run)``."""
        T = self.run.estimates.shape[0]
        self.figure = view.update(self.run, step=int(step), title=f"{self.title}, step {int(step) + 1} of {T}", name=f"{self.title}, whole run").figure
        return self.figure, view, self.run


def run_player(run: BookRun, **kw) -> RunPlayer:
    """The live player of a run (see :class:`RunPlayer`); :func:`run_animation` is its kernel-free twin."""
    return RunPlayer(run, **kw)


def plot_kidnap_run(threshold: float = 0.6, consecutive: int = 2, rule: str = "product", map_feature_weight: float = 3.0, seed: int = 0, kidnap=(60, 28)):
    """The kidnapped-robot run of Fig. C.3 with the detector's settings; returns ``fig, BookRun``."""
    run = kidnap_run(threshold, consecutive, rule, map_feature_weight, seed, kidnap)
    return plot_kidnap(run), run


class KidnapPanel(_vbox(), _Panel):
    """Widgets over :func:`plot_kidnap_run`: threshold, consecutive steps, recovery rule, map-feature weight, seed."""

    def __init__(self, threshold=0.6, consecutive=2, rule="product", map_feature_weight=3.0, seed=0):
        w = _widgets()
        s = _slider_style()
        c = {
            "threshold": w.FloatSlider(value=threshold, min=0.05, max=0.95, step=0.05, description="threshold", **s),
            "consecutive": w.IntSlider(value=consecutive, min=1, max=8, description="consecutive steps", **s),
            "rule": w.Dropdown(options=["product", "sum"], value=rule, description="recovery map", style=s["style"]),
            "map_feature_weight": w.FloatSlider(value=map_feature_weight, min=0.0, max=6.0, step=0.5, description="map feature weight", **s),
            "seed": w.IntSlider(value=seed, min=0, max=30, description="seed", **s),
        }
        self.controls = c
        self.run = None
        super().__init__(
            self._build(self.controls, [w.HBox([w.VBox([c["threshold"], c["consecutive"], c["rule"]]), w.VBox([c["map_feature_weight"], c["seed"]])])])
        )
        self.redraw()

    def parameters(self) -> dict:
        return {k: v.value for k, v in self.controls.items()}

    def make_view(self):
        return KidnapView()

    def plot(self, view, **params):
        """Run :func:`kidnap_run` with ``params`` and draw it on ``view``; returns ``(figure, view, run)``."""
        self.run = kidnap_run(**params)
        self.figure = view.update(self.run).figure
        return self.figure, view, self.run


def kidnap_panel(**kw) -> KidnapPanel:
    return KidnapPanel(**kw)


# -- kernel-free twins of the panels, and animations of runs (the published book) -------------------
_VIEWS: dict = {}


def _hashable(v):
    if isinstance(v, dict):
        return tuple(sorted((k, _hashable(x)) for k, x in v.items()))
    if isinstance(v, (list, tuple)):
        return tuple(_hashable(x) for x in v)
    return v


_RUNS: dict = {}


def _shared_run(sensors=SLAM_SENSORS, **kw) -> BookRun:
    """:func:`run_slam`, remembered in this process (a few runs): frames of one twin that show the same run compute it once.

    Runs are deterministic for a seed, so a remembered run is the run.
    """
    key = (sensor_tuple(sensors), _hashable(kw))
    if key not in _RUNS:
        if len(_RUNS) >= 8:
            _RUNS.pop(next(iter(_RUNS)))
        _RUNS[key] = run_slam(sensors, **kw)
    return _RUNS[key]


def _view(kind, *args, **kw):
    """One view per kind and arguments in this process: the frames a worker draws reuse one figure."""
    key = (kind.__name__,) + tuple(args) + tuple(sorted(kw.items()))
    if key not in _VIEWS:
        _VIEWS[key] = kind(*args, **kw)
    return _VIEWS[key]


TWIN_ERROR_TOP = 20.0
"""The error axis of the SLAM and failure twins, in: one scale for every frame, so frames compare at a glance."""
TWIN_HEADING_TOP = 10.0
"""The heading-error axis of the SLAM twin, degrees (a run beyond either top gets its own scale)."""


def _drawn(twin):
    """Draw a twin's frames now and keep pyplot's backend.

    A twin drawn in this process (an animation of a run the chapter already
    has) switches matplotlib to Agg while it renders, which in a notebook
    would hide every later figure; the backend is put back afterwards.
    """
    import matplotlib
    import matplotlib.pyplot as plt

    backend = matplotlib.get_backend()
    try:
        twin.frames()
    finally:
        if matplotlib.get_backend() != backend:
            plt.switch_backend(backend)
    return twin


class _Started:
    """A twin whose frames are being drawn by a background thread; calling it waits for them and returns the twin."""

    def __init__(self, twin, thread, errors):
        self.twin, self.thread, self.errors = twin, thread, errors

    def __call__(self):
        self.thread.join()
        if self.errors:
            raise self.errors[0]
        return self.twin


def start_twins(**makers) -> dict:
    """Start drawing the twins of a chapter's panels now, so the chapter goes on while the process pool works.

    While the book is built, each ``maker()`` makes its twin at once and one
    background thread asks the pool for their frames, in the order given
    (the order the panels appear in). The chapter's own cells keep running
    meanwhile; the pool's workers use the cores the kernel leaves idle.
    Outside the build nothing is made: the makers come back unchanged, for
    :func:`~msslam_teach.viz.twin.panel`, which then shows the live widget.

    Returns
    -------
    dict
        ``{name: callable}``: pass ``result[name]`` to ``panel(live, ...)``;
        calling it waits for that twin's frames (and raises what drawing them
        raised).
    """
    import threading

    from msslam_teach.viz.twin import building_book

    if not building_book():
        return dict(makers)
    twins = {name: make() for name, make in makers.items()}
    pooled = [t for t in twins.values() if t.jobs > 1]  # a twin drawn in this process stays with the main thread
    errors: list = []

    def work():
        for t in pooled:
            try:
                t.frames()
            except BaseException as exc:  # handed to whoever shows the twin
                errors.append(exc)
                return

    thread = threading.Thread(target=work, name="msslam-twins", daemon=True)
    thread.start()
    return {name: _Started(t, thread, errors) if t in pooled else (lambda t=t: _drawn(t)) for name, t in twins.items()}


def _sensor_words(sensors) -> str:
    names = {"ir": "the IR scanner", "joist": "the joist sensor", "light": "the light sensor", "compass": "the compass"}
    s = [names[x] for x in sensors]
    if not s:
        return "no sensors (prediction only)"
    return s[0] if len(s) == 1 else ", ".join(s[:-1]) + " and " + s[-1]


def _spread(cloud) -> float:
    """RMS distance of a particle cloud from its mean, in."""
    c = np.asarray(cloud, dtype=float)[:, :2]
    return float(np.sqrt(np.sum(np.var(c, axis=0)))) if len(c) else float("nan")


def describe_slam(run: BookRun, fusion: str, particles: int, seed: int) -> str:
    """Alt text of one FastSLAM panel figure: the settings, the errors, what the path panel holds."""
    m = run.metrics
    T = run.estimates.shape[0]
    marks = len(run.landmarks[-1]) if run.landmarks else 0
    text = (
        f"FastSLAM with {_sensor_words(run.sensors)}, {fusion} rule, {int(particles)} particles, seed {seed}. "
        f"Left: the position error at each of the {T} steps (solid blue line; dashed dark orange: heading error), "
        f"MSE {m['mse']:.2f} square inches, largest error {m['max_error']:.2f} in. Right: the room with the true path (solid green), "
        f"the estimate (dashed blue) and the final particle cloud (purple dots, spread {_spread(run.particles[-1]):.1f} in)"
    )
    if "ir" in run.sensors:
        text += f", with the heaviest particle's {marks} IR landmarks (black crosses)"
    return text + "."


def slam_frame(
    ir: bool = True,
    joist: bool = True,
    light: bool = True,
    fusion: str = "product",
    particles: int = 100,
    seed: int = 1,
    ir_weight: float = 1.0,
    joist_weight: float = 1.0,
    light_weight: float = 1.0,
    ir_sigma: float = 1.0,
    encoder_sigma: float = 1.0,
):
    """One frame of the FastSLAM panel's twin: :func:`slam_run` drawn on this process' :class:`RunView`."""
    sensors = tuple(s for s, on in (("ir", ir), ("joist", joist), ("light", light)) if on)
    run = slam_run(sensors, fusion, ir_weight, joist_weight, light_weight, ir_sigma, encoder_sigma, particles, seed)
    view = _view(RunView, top=TWIN_ERROR_TOP, head_top=TWIN_HEADING_TOP).update(run, title=_slam_title(run, fusion, particles, seed))
    return view.fast.frame(describe_slam(run, fusion, particles, seed))


def slam_twin(seed: int = 1):
    """The kernel-free twin of :func:`slam_panel`: every sensor set × the sum and product rules × 10, 100, 1,000 particles (48 runs).

    The sensor weights (1), the noise (§3.3) and the seed are held fixed.
    """
    from msslam_teach.viz.twin import Twin, select, slider, toggle

    return Twin(
        slam_frame,
        [
            toggle("ir", "IR (distance)"),
            toggle("joist", "joist"),
            toggle("light", "light"),
            select("fusion", ("product", "sum"), "fusion rule", texts=("product (library default)", "sum (thesis)")),
            slider("particles", (10, 100, 1000), "particles", default=100, fmt="{:,}"),
        ],
        fixed={"seed": int(seed), "ir_weight": 1.0, "joist_weight": 1.0, "light_weight": 1.0, "ir_sigma": 1.0, "encoder_sigma": 1.0},
        title="FastSLAM run",
    )


def describe_fusion(view: FusionView, fusion: str, light_weight: float, normalize: str) -> str:
    share = view.share
    best = int(np.nanargmax(share))
    return (
        f"Bar chart over 8 particles p0 to p7: each sensor's weight (IR red with slanted hatching, joist brown dotted, light gold "
        f"cross-hatched; the IR sensor has no opinion, NaN, on p0 and p1, the light sensor on p7) and the fused share (black) "
        f"under the {fusion} rule with light weight {light_weight:g}, normalization {normalize}. "
        f"The fused share is largest on p{best} ({share[best]:.0%}); p0 gets {share[0]:.0%} and p7 {share[-1]:.0%}."
    )


def fusion_frame(fusion: str = "sum", normalize: str = "max", light_weight: float = 1.0, ir_weight: float = 1.0, joist_weight: float = 1.0):
    """One frame of the fusion panel's twin."""
    view = _view(FusionView).update(fusion, ir_weight, joist_weight, light_weight, normalize)
    return view.fast.frame(describe_fusion(view, fusion, light_weight, normalize))


def fusion_twin():
    """The twin of :func:`fusion_panel`: the five rules × both normalizations × light weight 0, 1, 3 (30 frames)."""
    from msslam_teach.localization.fusion import NORMALIZE, RULES
    from msslam_teach.viz.twin import Twin, select, slider

    return Twin(
        fusion_frame,
        [
            select("fusion", RULES, "fusion rule", default="sum"),
            select("normalize", NORMALIZE, "normalize", default="max"),
            slider("light_weight", (0.0, 1.0, 3.0), "light weight", default=1.0),
        ],
        fixed={"ir_weight": 1.0, "joist_weight": 1.0},
        title="Fusing the sensors' weights",
        jobs=1,  # 30 bar charts draw in a few seconds here, sooner than a process pool starts
    )


def describe_failure(runs: dict) -> str:
    parts = []
    for label, run in runs.items():
        m = run.metrics
        err = (
            f"MSE before the failure {m['mse_before']:.2f}, after it {m['mse_after']:.2f} square inches"
            if "mse_after" in m
            else f"MSE {m['mse']:.2f} square inches"
        )
        parts.append(f"{label}: {err}, final particle spread {_spread(run.particles[-1]):.1f} in")
    return (
        "Columns of runs, each the room with the true path (solid green), the estimate (dashed blue), the final particles (purple dots) "
        "and a red X where the IR scanner failed, above its position error with the time without the scanner shaded. " + "; ".join(parts) + "."
    )


def failure_frame(joist: bool = False, light: bool = False, recover_step: int = 47, fail_step: int = 32, seed: int = 0, particles: int = 100):
    """One frame of the failure panel's twin: the IR scanner fails at ``fail_step`` (and comes back after ``recover_step``)."""
    sensors = ("ir",) + tuple(s for s, on in (("joist", joist), ("light", light)) if on)
    runs = failure_runs(sensors, fail_step, recover_step, seed, particles, run_slam=_shared_run)
    view = _view(FailureView, "default", len(runs), top=TWIN_ERROR_TOP).update(runs)
    return view.fast.frame(describe_failure(runs))


def failure_twin(fail_step: int = 32, seed: int = 0):
    """The twin of :func:`failure_panel`: joist and light on or off × the IR scanner back after step 39, 47 or 55 (12 frames).

    The IR scanner (the sensor that fails) stays on and fails at ``fail_step``.
    """
    from msslam_teach.viz.twin import Twin, slider, toggle

    return Twin(
        failure_frame,
        [
            toggle("joist", "joist", default=False),
            toggle("light", "light", default=False),
            slider("recover_step", (39, 47, 55), "IR back after step", default=47, fmt="{:d}"),
        ],
        fixed={"fail_step": int(fail_step), "seed": int(seed), "particles": 100},
        title="A sensor fails and comes back",
    )


def describe_kidnap(run: BookRun) -> str:
    m, mon = run.metrics, run.monitor
    cfg = mon.config
    k = run.kidnap[0]
    dets = list(mon.detections)
    found = f"detected {m['steps_to_detect']:g} steps after the kidnapping" if m.get("detected") else "the kidnapping is never detected"
    back = f"the error is back under 5 in after {m['steps_to_converge']:g} steps" if m.get("recovered") else "the filter does not find the robot again"
    return (
        f"Kidnapped robot, detector threshold {cfg.threshold:g}, {cfg.patience} consecutive steps, recovery map by {cfg.rule}. "
        f"(A) the room with the particles at step {dets[0] if dets else k}, (B) the whole run with the true path (solid green, with the jump "
        f"at step {k}) and the estimate (dashed blue), MSE {m['mse']:.1f} square inches; (C) the feature ratio per step (blue dots) "
        f"against the dashed threshold, with detections at steps {', '.join(map(str, dets)) or 'none'} (dotted red). "
        f"{m.get('false_alarms', 0)} false alarms; {found}; {back}."
    )


def kidnap_frame(threshold: float = 0.6, consecutive: int = 2, rule: str = "product", map_feature_weight: float = 3.0, seed: int = 0):
    """One frame of the kidnap panel's twin."""
    run = kidnap_run(threshold, consecutive, rule, map_feature_weight, seed)
    view = _view(KidnapView).update(run)
    return view.fast.frame(describe_kidnap(run))


def kidnap_twin(seed: int = 0):
    """The twin of :func:`kidnap_panel`: threshold 0.3, 0.6, 0.9 × 1, 2, 4 consecutive steps × product or sum recovery map (18 runs)."""
    from msslam_teach.viz.twin import Twin, select, slider

    return Twin(
        kidnap_frame,
        [
            slider("threshold", (0.3, 0.6, 0.9), "threshold", default=0.6),
            slider("consecutive", (1, 2, 4), "consecutive steps", default=2),
            select("rule", ("product", "sum"), "recovery map", default="product"),
        ],
        fixed={"map_feature_weight": 3.0, "seed": int(seed)},
        title="The kidnapped robot",
    )


def animation_steps(T: int, every: int) -> list:
    """The 0-based steps an animation of a ``T``-step run shows: the first, every ``every``-th after it, and the last."""
    if int(every) < 1:
        raise ValueError(f"every must be >= 1 step, got {every!r}")
    steps = list(range(0, int(T), int(every)))
    if not steps or steps[-1] != T - 1:
        steps.append(T - 1)
    return steps


def describe_run_step(run: BookRun, step: int, label: str | None = None) -> str:
    err = run.errors
    T = err.size
    marks = len(run.landmarks[step]) if len(run.landmarks) > step else 0
    text = (
        f"{label or run.name} after step {step + 1} of {T}: left, the position error so far (solid blue), now {err[step]:.1f} in, "
        f"largest so far {err[: step + 1].max():.1f} in; right, the true path (solid green) and the estimate (dashed blue) so far, "
        f"the particle cloud (purple dots, spread {_spread(run.particles[step]):.1f} in)"
    )
    if "ir" in run.sensors:
        text += f" and the heaviest particle's {marks} IR landmarks (black crosses)"
    return text + "."


def run_animation(run: BookRun, every: int = 2, title: str | None = None, label: str | None = None):
    """A run the chapter already made, step by step, as a kernel-free player (no new filter run).

    ``label`` names the run in the figure and the alt texts (default: its
    name), ``title`` the whole animation.

    One :class:`RunView` is drawn once for the whole run; each frame
    redraws only the paths, the cloud, the landmarks and the error so far.

    Returns
    -------
    Twin
        With one player control; its frames are drawn already.
    """
    from msslam_teach.viz.twin import Twin, player

    if not run.particles:
        raise ValueError("run_animation needs a run with its per-step clouds (run_slam)")
    steps = animation_steps(run.estimates.shape[0], every)
    T = run.estimates.shape[0]

    name = label or run.name

    def draw():
        view = RunView(run.world or "default")
        frames = []
        for s in steps:
            view.update(run, step=s, title=f"{name}, step {s + 1} of {T}", name=f"{name}, whole run")
            frames.append(view.fast.frame(describe_run_step(run, s, name)))
        return frames

    twin = Twin(
        draw, [player("step", len(steps), "step", texts=[f"{s + 1} / {T}" for s in steps])], title=title or f"FastSLAM, {run.name}, step by step", jobs=1
    )
    return _drawn(twin)


def movie_twin(recorder, run: BookRun, title: str, events: dict | None = None):
    """A movie-mode :class:`~msslam_teach.viz.recorder.Recorder` of ``run`` as a player, each frame's alt text from the run.

    Parameters
    ----------
    recorder : Recorder
        In movie mode, fed by ``run_slam(..., recorder=recorder)`` for ``run``.
    run : BookRun
        The same run (its errors and clouds give each frame's alt text).
    title : str
    events : dict, optional
        ``{0-based step: what happens}``; a frame at or after the step says so.

    Returns
    -------
    Twin
        :meth:`Recorder.twin`, drawn already.
    """
    T = run.estimates.shape[0]
    n = len(recorder.frames)
    every = recorder.every
    steps = [min((k + 1) * every, T) - 1 for k in range(n)]
    if steps[-1] != T - 1:
        raise ValueError(f"the recorder's {n} frames do not cover the run's {T} steps (was it fed by this run?)")
    events = dict(events or {})

    def describe(k):
        s = steps[k]
        said = [text for when, text in sorted(events.items()) if s >= when]
        return (
            f"{title}, after step {s + 1} of {T}. Left: the room with the true path (solid green), the estimate (dashed blue) and "
            f"the particle cloud (purple dots, spread {_spread(run.particles[s]):.1f} in). Right: the position error so far, now "
            f"{run.errors[s]:.1f} in." + (" " + " ".join(said) if said else "")
        )

    return _drawn(recorder.twin(title, describe=describe, label="frame"))


# -- live redraws timed by ``msslam-teach bench --only panels`` ---------------------------------
def _change_fusion(panel, k: int) -> None:
    panel.controls["fusion"].value = ("product", "sum", "mean", "median")[k % 4]


def _change_slam(panel, k: int) -> None:
    panel.controls["seed"].value = 1 + k  # a new run of the chapter's default (all sensors, 100 particles)


def _change_failure(panel, k: int) -> None:
    panel.controls["recover_step"].value = 40 + k


def _change_kidnap(panel, k: int) -> None:
    panel.controls["threshold"].value = (0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8)[k % 7]


REDRAW_CASES = [
    ("slam_fusion", lambda: fusion_panel(fusion="sum"), _change_fusion),
    ("slam", lambda: slam_panel(seed=1), _change_slam),
    ("slam_failure", lambda: failure_panel(sensors=("ir",), fail_step=32, recover_step=47), _change_failure),
    ("slam_kidnap", lambda: kidnap_panel(), _change_kidnap),
]
