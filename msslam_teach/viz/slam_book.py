"""Figures and widget panels of the FastSLAM chapters (book chapters 7 and 8; thesis Ch. 6, App. C).

Nothing here filters: every run goes through the library's
:func:`msslam_teach.slam.experiments.run_experiment`, which drives
:class:`~msslam_teach.slam.fastslam.FastSLAM` over the simulator. This
module only adds what the book needs around it:

* :class:`History`, a recorder that keeps every particle cloud and landmark
  map the filter reports (and passes everything on to a second recorder, so
  the movie mode still works);
* :func:`run_slam`, one run with the book's knobs (sensors, fusion rule,
  sensor weights, noise, particles, a failure, a kidnapping);
* plain plotting functions (paths and errors as in thesis Figs. 6.4–6.9,
  C.2, C.3; the result tables with confidence intervals; landmark maps
  with their covariance ellipses; data association; fusion with NaN);
* ipywidgets panels over those functions (``continuous_update=False``),
  each with ``controls``, ``parameters()``, ``redraw()`` and ``redraws``
  so tests can drive them.

Units are inches and radians; poses ``[x, y, theta]``.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from msslam_teach.experiments.metrics import heading_errors, position_errors
from msslam_teach.viz.plots import plot_map
from msslam_teach.world.builtin import load_map
from msslam_teach.world.maps import map_from_dict

SLAM_SENSORS = ("ir", "joist", "light")
"""The sensors of thesis Table 6.1 (``ir`` is the thesis' distance sensor)."""

SENSOR_COLORS = {"ir": "tab:red", "joist": "tab:brown", "light": "goldenrod", "compass": "tab:green"}
SENSOR_HATCHES = {"ir": "//", "joist": "..", "light": "xx", "compass": "\\\\"}
"""Bar hatching per sensor, so the bars do not tell the sensors apart by colour alone."""
_LINESTYLES = ("-", "--", ":", "-.")
HEADING_COLOR = "#a34700"
"""The heading-error axis: a dark orange, 6:1 against white (matplotlib's tab:orange is under 3:1 for its tick labels)."""


# -- running -----------------------------------------------------------------------
class History:
    """A recorder that keeps everything, step by step (thesis §3.1.3, the ``out`` module).

    It has the recorder's small surface (``add``, ``step``, ``finish``), so
    the runner can feed it (``estimate``, ``true_pose``), and it is also a
    FastSLAM hook (``attach``, ``__call__``): at the end of every step it
    stores the filter's ``particles`` ``(P, 3)``, the heaviest particle's
    ``landmarks`` ``(n, 2)`` (IR runs) and the fused ``log_weights`` ``(P,)``
    in ``data[kind]``, one item per step; ``scans`` keeps every step's
    :class:`~msslam_teach.io.types.Scan`.

    Parameters
    ----------
    inner : Recorder, optional
        Every ``add`` and ``step`` is passed on to it (e.g. a movie-mode
        recorder); the per-step filter state is added to it too, so its
        ``MapView`` can draw the particle cloud.
    """

    def __init__(self, inner=None):
        self.inner = inner
        self.data = defaultdict(list)
        self.steps = 0
        self.slam = None
        self.scans: list = []
        self._this_step: set = set()

    # the FastSLAM hook side
    def attach(self, slam) -> None:
        self.slam = slam

    def __call__(self, slam, control, scan) -> None:
        self.slam = slam
        self.scans.append(scan)

    # the recorder side
    def add(self, kind: str, data) -> None:
        self.data[kind].append(data.copy() if isinstance(data, np.ndarray) else data)
        self._this_step.add(kind)
        if self.inner is not None:
            self.inner.add(kind, data)

    def step(self) -> None:
        """End of a step: store what the filter did not report itself this step, then pass the step on."""
        slam = self.slam
        if slam is not None:
            if "particles" not in self._this_step:
                self.add("particles", slam.particles.poses)
            if "landmarks" not in self._this_step:
                ir = slam.sensors.get("ir")
                maps = getattr(ir, "maps", None)
                self.add("landmarks", maps.landmarks(int(np.argmax(slam.particles.log_w))) if maps is not None else np.zeros((0, 2)))
            self.add("log_weights", slam.particles.log_w.copy())
        self._this_step = set()
        self.steps += 1
        if self.inner is not None:
            self.inner.step()

    def finish(self):
        if self.inner is not None:
            return self.inner.finish()
        return None


@dataclass
class BookRun:
    """One FastSLAM run with everything the chapters plot.

    Attributes
    ----------
    name : str
        A label (``"ir+joist"``).
    sensors : tuple of str
    seed : int
    metrics : dict
        The library's metrics (``mse``, ``max_error``, and for failures and
        kidnappings their extra keys).
    estimates, truth : (T, 3) arrays
    slam : FastSLAM
        The filter after the run (its sensors, particles, landmark maps).
    monitor : KidnapMonitor or None
    particles : list of (P, 3) arrays
        The particle cloud after every step.
    landmarks : list of (n, 2) arrays
        The heaviest particle's landmarks after every step (IR runs).
    scans : list of Scan
        The readings of every step.
    failures : dict
    kidnap : tuple or None
    world : WorldMap
    """

    name: str
    sensors: tuple
    seed: int
    metrics: dict
    estimates: np.ndarray
    truth: np.ndarray
    slam: object
    monitor: object = None
    particles: list = field(default_factory=list)
    landmarks: list = field(default_factory=list)
    failures: dict = field(default_factory=dict)
    kidnap: tuple | None = None
    world: object = None
    scans: list = field(default_factory=list)

    @property
    def errors(self) -> np.ndarray:
        """Position error after each step, in ``(T,)``."""
        return position_errors(self.estimates, self.truth)

    @property
    def heading_errors(self) -> np.ndarray:
        """Absolute heading error after each step, rad ``(T,)``."""
        return heading_errors(self.estimates, self.truth)


def _sensor_tuple(sensors) -> tuple:
    if isinstance(sensors, str):
        sensors = () if sensors in ("", "none") else tuple(s.strip() for s in sensors.split(",") if s.strip())
    out = tuple(sensors)
    for s in out:
        if s not in ("ir", "joist", "light", "compass"):
            raise ValueError(f"unknown SLAM sensor {s!r}; expected some of ir, joist, light, compass")
    if len(set(out)) != len(out):
        raise ValueError(f"sensors lists a sensor twice: {out!r}")
    return out


def config_name(sensors) -> str:
    """``("ir", "joist")`` → ``"ir+joist"``; ``()`` → ``"none"``."""
    s = _sensor_tuple(sensors)
    return "+".join(s) if s else "none"


def run_slam(sensors=SLAM_SENSORS, seed: int = 0, particles: int = 100, fusion: str = "product", sensor_weights: dict | None = None,
             ir_sigma: float = 1.0, encoder_sigma: float = 1.0, failures: dict | None = None, kidnap=None, kidnap_config=None,
             map="default", recorder=None, name: str | None = None, **options) -> BookRun:
    """Run the library's FastSLAM once on the simulated route and keep every step.

    Parameters
    ----------
    sensors : sequence of str or str
        Which sensors the filter uses (``"ir,joist"`` works too; ``()`` is
        the thesis' "no sensors" run).
    seed : int
    particles : int
        Number of particles (thesis: 100).
    fusion : str
        ``product`` (the library's default), ``sum`` (the thesis'),
        ``mean`` or ``median``.
    sensor_weights : dict, optional
        The central weight table ``{sensor: c_s}`` (thesis §6.1.2).
    ir_sigma, encoder_sigma : float
        The simulator's IR range noise (in) and encoder noise per 5-in step
        (in); the filter assumes the same (its motion noise, and its
        landmark range σ is raised in proportion when ``ir_sigma > 1``).
    failures : dict, optional
        ``{sensor: (first_step, last_step or None)}`` (App. C.3.2).
    kidnap : (step, route_step), optional
        Carry the robot off before ``step`` (App. C.3.3); a
        :class:`~msslam_teach.slam.robustness.KidnapMonitor` then runs.
    kidnap_config : KidnapConfig, optional
    map : str or WorldMap
    recorder : Recorder, optional
        Receives everything too (e.g. ``Recorder(mode="movie")``).
    name : str, optional
        Label; by default from the sensors.
    options : dict
        More :class:`~msslam_teach.slam.fastslam.FastSLAMConfig` fields.

    Returns
    -------
    BookRun
    """
    from msslam_teach.localization.motion import MotionNoise
    from msslam_teach.sim.config import NoiseConfig
    from msslam_teach.experiments.slam_runs import run_slam as run_experiment
    from msslam_teach.slam.experiments import SlamExperiment
    from msslam_teach.slam.landmarks import LandmarkConfig

    sensors = _sensor_tuple(sensors)
    noise = NoiseConfig(ir_sigma=float(ir_sigma), encoder_sigma=float(encoder_sigma))
    opts = dict(options)
    if float(encoder_sigma) != MotionNoise().encoder_sigma:
        opts.setdefault("motion", MotionNoise(encoder_sigma=float(encoder_sigma)))
    if float(ir_sigma) > 1.0:
        base = LandmarkConfig()
        opts.setdefault("landmarks", LandmarkConfig(range_sigma=base.range_sigma * float(ir_sigma)))
    if sensor_weights is not None:
        opts["sensor_weights"] = dict(sensor_weights)
    label = name or config_name(sensors)
    exp = SlamExperiment(label, label, sensors, failures=dict(failures or {}), kidnap=None if kidnap is None else tuple(kidnap))
    world = load_map(map)
    history = History(recorder)
    hooks = list(opts.pop("hooks", None) or []) + [history]
    run = run_experiment(exp, seed=int(seed), particles=particles, fusion=fusion, map=world, noise=noise, recorder=history,
                         kidnap_config=kidnap_config, hooks=hooks, **opts)
    return BookRun(label, sensors, int(seed), dict(run.metrics), run.estimates, run.truth, run.slam, run.monitor,
                   list(history.data.get("particles", [])), list(history.data.get("landmarks", [])), dict(exp.failures), exp.kidnap, world, list(history.scans))


def run_configurations(configs=None, seed: int = 0, **kw) -> dict:
    """One :func:`run_slam` per configuration of thesis Table 6.1, ``{name: BookRun}``.

    Parameters
    ----------
    configs : sequence of SlamExperiment, optional
        Default: the rows of Table 6.1 (``TABLES["6.1"]``).
    """
    from msslam_teach.slam.experiments import TABLES

    rows = TABLES["6.1"] if configs is None else configs
    return {e.name: run_slam(e.sensors, seed=seed, name=e.name, failures=dict(e.failures), **kw) for e in rows}


# -- the architecture (Figs. 6.1, 6.3) ---------------------------------------------------------
ESTIMATE_STEPS = {
    "weighted_mean": "estimate = weighted mean of the particles (the thesis: heaviest k-means cluster)",
    "mean": "estimate = unweighted mean of the particles",
    "best": "estimate = the heaviest particle",
    "kmeans": "estimate = centroid of the heaviest of 3 k-means clusters (the thesis' rule)",
    "kmeans_merged": "estimate = heaviest of 3 k-means clusters, close clusters merged",
}
"""How the flow of Fig. 6.3 reads each of the library's estimators (``FastSLAMConfig.estimate``)."""


def flow(config=None) -> tuple:
    """The steps of thesis Fig. 6.3 as the library runs them for ``config``: ``(who, what, code)`` rows.

    The estimate row is the one ``config.estimate`` (default: the filter's
    default, :data:`~msslam_teach.slam.fastslam.DEFAULT_ESTIMATE`) names,
    before or after the resampling as ``config.estimate_before_resampling``
    says, so the figure cannot drift from the code.
    """
    from msslam_teach.slam.fastslam import FastSLAMConfig

    cfg = FastSLAMConfig() if config is None else config
    if cfg.estimate not in ESTIMATE_STEPS:
        raise ValueError(f"no flow text for the estimate {cfg.estimate!r}; expected one of {', '.join(ESTIMATE_STEPS)}")
    rows = [
        ("robot", "robot moves (turn, drive)", "RobotSource.turn / drive"),
        ("robot", "robot scans all sensors (z)", "RobotSource.scan -> Scan"),
        ("core", "predict every particle from the control + noise (Alg. 9)", "FastSLAM.predict"),
        ("sensor", "each sensor with a reading: one log-weight per particle, NaN = no opinion", "SlamSensor.log_weight (created lazily)"),
        ("core", f"fuse the weights with the central weight table ({cfg.fusion} rule)", "fuse_log"),
        ("sensor", "each sensor trains its map", "SlamSensor.update"),
        ("core", "weight filter between resamplings (eq. 5.4)", "filter_weights"),
    ]
    resample = ("core", "resample; every sensor copies its per-particle state by the same index", "FastSLAM.resample")
    estimate = ("core", ESTIMATE_STEPS[cfg.estimate], f"extract_estimate({cfg.estimate!r})")
    rows += [estimate, resample] if cfg.estimate_before_resampling else [resample, estimate]
    return tuple(rows)


FLOW = flow()
"""The steps of thesis Fig. 6.3 with the filter's defaults: (who, what, the library code that does it)."""


def flow_table(config=None) -> str:
    """:func:`flow` as a Markdown table (the text of the right half of :func:`plot_architecture`)."""
    who = {"robot": "robot", "core": "core filter", "sensor": "sensor algorithm"}
    lines = ["| step | part | what happens | library code |", "|---|---|---|---|"]
    for k, (part, what, code) in enumerate(flow(config), 1):
        lines.append(f"| {k} | {who[part]} | {what} | `{code}` |")
    return "\n".join(lines)


_FLOW_COLORS = {"robot": "#333333", "core": "tab:blue", "sensor": "tab:red"}


def plot_architecture(config=None):
    """Thesis Figs. 6.1 and 6.3 with the library's names: the class structure (left) and one step's flow (right).

    The flow is :func:`flow` of ``config`` (the filter's defaults if None).

    Black boxes are the robot, blue the core filter and red the sensor
    algorithms, the colours of thesis Fig. 6.3.

    Returns
    -------
    Figure
    """
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 6.2), gridspec_kw={"width_ratios": [1, 1.45]})
    for ax in (a, b):
        ax.set_axis_off()
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)

    def box(ax, x, y, text, color, width=0.9, size=8):
        ax.text(x, y, text, ha="center", va="center", fontsize=size, color="white", wrap=True,
                bbox=dict(boxstyle="round,pad=0.45", fc=color, ec="none"))

    box(a, 0.5, 0.9, "FastSLAM\nparticles: x, y, θ, log w  (P,) arrays\nsensors: {type: algorithm}", "tab:blue")
    box(a, 0.5, 0.6, "SlamSensor (abstract)\nlog_weight · update · resample\n[likelihood_grid · candidates]", "tab:red")
    subs = (("IRLandmarkSensor\nper particle: means (P, L, 2)\ncovariances (P, L, 2, 2)", 0.17),
            ("ModelSensor(JoistModel)\nknown or learned\njoist map", 0.5),
            ("ModelSensor(LightModel)\nknown beacon", 0.83))
    for text, x in subs:
        box(a, x, 0.25, text, "#b22222", size=7)
        a.annotate("", xy=(0.5, 0.53), xytext=(x, 0.33), arrowprops=dict(arrowstyle="-|>", fc="white", ec="black"))
    a.annotate("", xy=(0.5, 0.67), xytext=(0.5, 0.82), arrowprops=dict(arrowstyle="-", ec="black"))
    a.plot([0.5], [0.82], "D", color="black", ms=8, mfc="white")
    a.text(0.53, 0.745, "has many (one per sensor type)", fontsize=7)
    a.text(0.5, 0.06, "◆ has-a     ▷ is-a   (Fig. 6.1)", ha="center", fontsize=8)
    steps = flow(config)
    n = len(steps)
    ys = np.linspace(0.95, 0.05, n)
    for (who, what, code), y in zip(steps, ys):
        box(b, 0.42, y, what, _FLOW_COLORS[who], size=7.5)
        b.text(0.86, y, code, ha="left", va="center", fontsize=7, family="monospace", color=_FLOW_COLORS[who])
    for y0, y1 in zip(ys[:-1], ys[1:]):
        b.annotate("", xy=(0.42, y1 + 0.035), xytext=(0.42, y0 - 0.035), arrowprops=dict(arrowstyle="-|>", ec="black"))
    b.annotate("", xy=(0.02, ys[0]), xytext=(0.02, ys[-1]), arrowprops=dict(arrowstyle="-|>", ec="gray", connectionstyle="arc3,rad=0"))
    b.text(0.0, 0.5, "next step", rotation=90, va="center", fontsize=7, color="gray")
    b.set_title("one step (Fig. 6.3)", fontsize=9)
    a.set_title("the classes (Fig. 6.1)", fontsize=9)
    fig.tight_layout()
    return fig


# -- paths and errors (Figs. 6.4–6.9) ---------------------------------------------------
def _axes(ax=None, figsize=(5, 4)):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=figsize)
    return ax


def plot_error(run: BookRun, ax=None, heading: bool = True, shade=None, title: str | None = None):
    """Position error (and heading error on a second axis) over the steps: panel (A) of Figs. 6.4–6.9.

    Parameters
    ----------
    run : BookRun
    heading : bool
        Also draw the heading error in degrees, on a twin axis.
    shade : (first, last) or list of them, optional
        Step windows to shade (a failure, a leg of the route), 0-based.
    """
    ax = _axes(ax, (6, 3))
    err = run.errors
    steps = np.arange(err.size)
    ax.plot(steps, err, color="tab:blue", lw=1.5, label="position error (in)")
    for window in _windows(shade):
        ax.axvspan(window[0] - 0.5, window[1] + 0.5, color="tab:red", alpha=0.12)
    ax.set_xlabel("step")
    ax.set_ylabel("position error (in)")
    ax.set_xlim(-0.5, err.size - 0.5)
    ax.set_ylim(0, max(1.0, float(err.max()) * 1.1))
    ax.grid(alpha=0.3)
    if heading:
        tw = ax.twinx()
        tw.plot(steps, np.degrees(run.heading_errors), "--", color=HEADING_COLOR, lw=0.8, alpha=0.8)
        tw.set_ylabel("heading error (deg, dashed)", color=HEADING_COLOR, fontsize=8)
        tw.tick_params(axis="y", labelsize=7, colors=HEADING_COLOR)
    m = run.metrics
    ax.set_title(title if title is not None else f"{run.name}: MSE {m['mse']:.2f} in², max {m['max_error']:.2f} in", fontsize=9)
    return ax


def _windows(shade):
    if shade is None:
        return []
    if len(shade) == 2 and not isinstance(shade[0], (tuple, list)):
        return [tuple(shade)]
    return [tuple(s) for s in shade]


def plot_path(run: BookRun, ax=None, particles: bool = True, landmarks: bool = True, step: int | None = None, title: str | None = None):
    """The true and estimated paths over the map: panel (B) of Figs. 6.4–6.9.

    Parameters
    ----------
    run : BookRun
    particles : bool
        Draw the particle cloud at ``step`` (default: the last).
    landmarks : bool
        Draw the heaviest particle's IR landmarks at ``step`` (crosses).
    step : int, optional
        0-based step whose cloud and map to show; the paths are drawn up to it.
    """
    ax = _axes(ax, (4.5, 4.5))
    world = run.world or load_map("default")
    last = run.estimates.shape[0] - 1 if step is None else int(step)
    if not 0 <= last < run.estimates.shape[0]:
        raise ValueError(f"step {step!r} is outside the run's {run.estimates.shape[0]} steps")
    plot_map(world, ax=ax, route=False)
    t, e = run.truth[: last + 1], run.estimates[: last + 1]
    if particles and len(run.particles) > last:
        p = run.particles[last]
        ax.plot(p[:, 0], p[:, 1], ".", color="tab:purple", ms=2, alpha=0.5, label="particles")
    ax.plot(t[:, 0], t[:, 1], "-", color="tab:green", lw=2, label="truth")
    ax.plot(e[:, 0], e[:, 1], "--", color="tab:blue", lw=1.5, label="estimate")
    if landmarks and len(run.landmarks) > last and len(run.landmarks[last]):
        lm = run.landmarks[last]
        ax.plot(lm[:, 0], lm[:, 1], "x", color="black", ms=6, mew=1.5, label="landmarks")
    ax.set_title(title if title is not None else run.name, fontsize=9)
    return ax


def plot_run(run: BookRun, title: str | None = None, shade=None):
    """Error plot and path side by side (one thesis figure, panels A and B). Returns the figure."""
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.8), gridspec_kw={"width_ratios": [1.5, 1]})
    plot_error(run, ax=a, shade=shade)
    plot_path(run, ax=b, title=title)
    b.legend(loc="upper left", fontsize=6)
    fig.tight_layout()
    return fig


def plot_configurations(runs: dict, thesis: dict | None = None):
    """Every configuration's path and error, two panels each, three configurations a row (Figs. 6.4–6.9).

    Parameters
    ----------
    runs : dict of name -> BookRun
    thesis : dict, optional
        ``{name: {"mse": .., "max_error": ..}}`` to quote in the titles.

    Returns
    -------
    Figure
    """
    import matplotlib.pyplot as plt

    names = list(runs)
    if not names:
        raise ValueError("plot_configurations needs at least one run")
    rows = int(np.ceil(len(names) / 3))
    fig, axes = plt.subplots(rows * 2, 3, figsize=(13, 7.2 * rows), gridspec_kw={"height_ratios": [1, 1.6] * rows}, squeeze=False)
    for i, name in enumerate(names):
        r, c = divmod(i, 3)
        run = runs[name]
        m = run.metrics
        ref = (thesis or {}).get(name)
        extra = f"\nthesis {ref['mse']:.2f} in², max {ref['max_error']:.2f}" if ref else ""
        plot_error(run, ax=axes[2 * r, c], heading=False, title=f"{name}: MSE {m['mse']:.2f} in², max {m['max_error']:.2f} in{extra}")
        plot_path(run, ax=axes[2 * r + 1, c], title="")
    for j in range(len(names), rows * 3):
        r, c = divmod(j, 3)
        axes[2 * r, c].axis("off")
        axes[2 * r + 1, c].axis("off")
    axes[1, 0].legend(loc="upper left", fontsize=6)
    fig.tight_layout()
    return fig


# -- result tables ------------------------------------------------------------------------
def table_frame(result: dict, metrics=("mse", "max_error")):
    """A pandas DataFrame of a :func:`~msslam_teach.slam.experiments.table` result.

    One row per configuration: for each metric the mean, its 95%
    confidence interval, the median over the seeds, and the thesis'
    single-run figure.
    """
    import pandas as pd

    records = []
    for name, row in result["rows"].items():
        rec = {"configuration": row["label"], "sensors": "+".join(row["sensors"]) or "none"}
        for m in metrics:
            s = row["summary"][m]
            rec[f"{m} mean"] = s["mean"]
            rec[f"{m} 95% CI"] = f"[{s['ci_low']:.2f}, {s['ci_high']:.2f}]"
            rec[f"{m} median"] = s["median"]
            rec[f"{m} thesis"] = row["thesis"].get(m, np.nan)
        records.append(rec)
    frame = pd.DataFrame.from_records(records).set_index("configuration")
    return frame.round(2)


def comparison_frame(result: dict):
    """The paired differences of a table result as a DataFrame (``a - b``, negative: ``a`` better)."""
    import pandas as pd

    records = []
    for d in result["comparisons"]:
        records.append({"a": d["a"], "b": d["b"], "metric": d["metric"], "mean a - b": d["mean"],
                        "95% CI": f"[{d['ci_low']:.2f}, {d['ci_high']:.2f}]", "p": d["p_value"], "b / a": d["ratio"]})
    return pd.DataFrame.from_records(records).round(3)


def plot_table(result: dict, metric: str = "mse", ax=None, log: bool = False):
    """Each configuration's ``metric`` over the seeds: the seeds (dots), mean and 95% CI (bar), thesis (diamond).

    Parameters
    ----------
    result : dict
        From :func:`~msslam_teach.slam.experiments.table`.
    metric : str
        A metric every row summarizes (``mse``, ``max_error``,
        ``mse_after`` ...).
    log : bool
        Logarithmic x axis.
    """
    ax = _axes(ax, (7, 3.5))
    names = list(result["rows"])
    for i, name in enumerate(names):
        row = result["rows"][name]
        if metric not in row["summary"]:
            raise ValueError(f"metric {metric!r} is not in row {name!r}; it has {', '.join(row['summary'])}")
        s = row["summary"][metric]
        vals = np.asarray(row["values"][metric], dtype=float)
        y = len(names) - 1 - i
        jitter = np.linspace(-0.12, 0.12, vals.size) if vals.size > 1 else np.zeros(1)
        ax.plot(vals, y + jitter, "o", color="tab:gray", ms=3, alpha=0.6)
        ax.errorbar([s["mean"]], [y], xerr=[[s["mean"] - s["ci_low"]], [s["ci_high"] - s["mean"]]], fmt="s", color="tab:blue", capsize=4, ms=6,
                    label="mean, 95% CI" if i == 0 else None)
        if metric in row["thesis"]:
            ax.plot([row["thesis"][metric]], [y], "D", color="tab:red", ms=7, mfc="none", mew=1.5, label="thesis (one run)" if i == 0 else None)
    ax.set_yticks(range(len(names)), [result["rows"][n]["label"] for n in names][::-1], fontsize=8)
    if log:
        ax.set_xscale("log")
    n = result["rows"][names[0]]["summary"][metric]["n"]
    ax.set_xlabel(f"{metric} ({'in²' if metric.startswith('mse') else 'in'}) over {n} seeds")
    ax.grid(alpha=0.3, axis="x")
    ax.legend(loc="best", fontsize=7)
    return ax


# -- the IR landmark filter ------------------------------------------------------------
def plot_landmarks(slam, ax=None, particle: int | None = None, sigma: float = 2.0, world=None, all_particles: bool = False):
    """One particle's landmark map with ``sigma``-σ covariance ellipses, over the true corners.

    Parameters
    ----------
    slam : FastSLAM
        A filter that used the IR sensor.
    particle : int, optional
        Whose map (default: the heaviest particle).
    sigma : float
        Ellipse size in standard deviations.
    all_particles : bool
        Also draw every particle's landmark means (small dots): how much the
        particles' maps differ.
    """
    from matplotlib.collections import EllipseCollection

    ax = _axes(ax, (4.5, 4.5))
    ir = slam.sensors.get("ir")
    if ir is None or not hasattr(ir, "maps"):
        raise ValueError("plot_landmarks needs a filter that used the IR landmark sensor")
    maps = ir.maps
    p = int(np.argmax(slam.particles.log_w)) if particle is None else int(particle)
    if not 0 <= p < maps.particles:
        raise ValueError(f"particle {particle!r} is outside 0..{maps.particles - 1}")
    world = world or slam.world
    plot_map(world, ax=ax, route=False, beacon=False)
    if all_particles:
        pts = maps.mean[maps.valid]
        ax.plot(pts[:, 0], pts[:, 1], ".", color="tab:purple", ms=1.5, alpha=0.3, label="all particles' landmarks")
    valid = maps.valid[p]
    mean, cov = maps.mean[p][valid], maps.cov[p][valid]
    if len(mean):
        vals, vecs = np.linalg.eigh(cov)  # ascending
        width = 2 * sigma * np.sqrt(np.maximum(vals[:, 1], 0))
        height = 2 * sigma * np.sqrt(np.maximum(vals[:, 0], 0))
        angle = np.degrees(np.arctan2(vecs[:, 1, 1], vecs[:, 0, 1]))
        ax.add_collection(EllipseCollection(width, height, angle, units="xy", offsets=mean, offset_transform=ax.transData,
                                            facecolors="none", edgecolors="tab:blue", linewidths=1.2))
        ax.plot(mean[:, 0], mean[:, 1], "+", color="tab:blue", ms=8, label=f"particle {p}'s landmarks ({sigma:g}σ)")
    ax.set_title(f"landmark map of particle {p}: {len(mean)} landmarks", fontsize=9)
    ax.legend(loc="upper left", fontsize=6)
    return ax


def plot_association(maps, pose, z, ax=None, particle: int = 0):
    """The thesis' two-threshold data association (§6.2.1) for one particle, drawn.

    Each landmark of particle ``particle`` gets two circles, ``match_distance``
    (solid) and ``new_distance`` (dashed); each observation (range-bearing
    ``z (K, 2)`` seen from ``pose``) is drawn where it lands in the world,
    coloured by what :meth:`LandmarkMaps.associate` decided: a match (green,
    with a line to its landmark), a new landmark (red) or ignored (grey,
    between the thresholds).

    Returns
    -------
    ax, dict
        The axes and ``{"match": (K,) slots or -1, "new": (K,) bool}``.
    """
    from msslam_teach.slam.landmarks import observation_to_world

    ax = _axes(ax, (4.5, 4.5))
    pose = np.asarray(pose, dtype=float)
    z = np.asarray(z, dtype=float).reshape(-1, 2)
    poses = np.repeat(pose[None, :], maps.particles, axis=0)
    match, new = maps.associate(poses, z)
    match, new = match[particle], new[particle]
    cfg = maps.config
    lm = maps.mean[particle][maps.valid[particle]]
    t = np.linspace(0, 2 * np.pi, 100)
    for m in lm:
        ax.plot(m[0] + cfg.match_distance * np.cos(t), m[1] + cfg.match_distance * np.sin(t), "-", color="tab:green", lw=0.8)
        ax.plot(m[0] + cfg.new_distance * np.cos(t), m[1] + cfg.new_distance * np.sin(t), "--", color="tab:red", lw=0.8)
    if len(lm):
        ax.plot(lm[:, 0], lm[:, 1], "k+", ms=10, mew=2, label="landmarks")
    obs = observation_to_world(pose, z)
    for k, o in enumerate(obs):
        if match[k] >= 0:
            target = maps.mean[particle, match[k]]
            ax.plot([o[0], target[0]], [o[1], target[1]], "-", color="tab:green", lw=1)
            ax.plot(*o, "o", color="tab:green", ms=6, label="match" if "match" not in ax.get_legend_handles_labels()[1] else None)
        elif new[k]:
            ax.plot(*o, "o", color="tab:red", ms=6, label="new landmark" if "new landmark" not in ax.get_legend_handles_labels()[1] else None)
        else:
            ax.plot(*o, "o", color="tab:gray", ms=6, label="ignored" if "ignored" not in ax.get_legend_handles_labels()[1] else None)
        ax.plot([pose[0], o[0]], [pose[1], o[1]], ":", color="tab:gray", lw=0.6)
    ax.plot(*pose[:2], "^", color="tab:blue", ms=9, label="robot")
    ax.set_aspect("equal")
    ax.set_title(f"match < {cfg.match_distance:g} in, new > {cfg.new_distance:g} in", fontsize=9)
    ax.legend(loc="best", fontsize=6)
    return ax, {"match": match.copy(), "new": new.copy()}


def plot_landmark_counts(run: BookRun, ax=None):
    """How many landmarks the heaviest particle holds after each step (landmark management, §6.2.1)."""
    ax = _axes(ax, (6, 2.6))
    counts = np.array([len(m) for m in run.landmarks])
    ax.step(np.arange(counts.size), counts, where="mid", color="tab:blue")
    world = run.world or load_map("default")
    ax.axhline(len(world.corners), color="tab:red", ls="--", lw=1, label=f"corners in the room ({len(world.corners)})")
    ax.set_xlabel("step")
    ax.set_ylabel("landmarks")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=7)
    return ax


# -- fusion with NaN (§6.1.2) -----------------------------------------------------------
def plot_fusion(weights: dict, rule: str = "sum", sensor_weights: dict | None = None, normalize: str = "max", ax=None):
    """Each sensor's weight per particle and the fused weight (``fuse_weights``), NaN shown as a gap.

    Parameters
    ----------
    weights : dict of str -> (P,) array
        Linear likelihoods per sensor, NaN for no opinion.
    rule, sensor_weights, normalize
        As for :func:`msslam_teach.localization.fusion.fuse`.

    Returns
    -------
    ax, (P,) array
        The axes and the fused weights, scaled to sum to 1 over the
        particles that have any opinion.
    """
    from msslam_teach.localization.fusion import fuse as fuse_weights

    ax = _axes(ax, (7, 3))
    fused = fuse_weights(weights, rule, sensor_weights, normalize)
    names = list(weights)
    P = len(fused)
    x = np.arange(P)
    width = 0.8 / (len(names) + 1)
    for i, name in enumerate(names):
        w = np.asarray(weights[name], dtype=float)
        top = np.nanmax(w) if np.any(np.isfinite(w)) and np.nanmax(w) > 0 else 1.0
        shown = w / top if normalize == "max" else w
        ax.bar(x + i * width, np.nan_to_num(shown, nan=0.0), width, color=SENSOR_COLORS.get(name, f"C{i}"), hatch=SENSOR_HATCHES.get(name),
               edgecolor="white", lw=0, label=name)
        for j in np.flatnonzero(np.isnan(w)):
            ax.text(x[j] + i * width, 0.02, "NaN", rotation=90, fontsize=6, ha="center", va="bottom")
    total = np.nansum(fused)
    share = fused / total if total > 0 else fused
    ax.bar(x + len(names) * width, np.nan_to_num(share, nan=0.0) * max(1.0, len(names)), width, color="black", label=f"fused ({rule}), share × {max(1, len(names))}")
    ax.set_xticks(x + 0.4 - width / 2, [f"p{j}" for j in range(P)], fontsize=7)
    ax.set_ylabel("weight" + (" (each sensor / its max)" if normalize == "max" else ""))
    ax.legend(loc="upper right", fontsize=6)
    ax.set_title(f"fusion rule {rule!r}, weights {sensor_weights or 'all 1'}", fontsize=8)
    return ax, share


# -- robustness (App. C) ----------------------------------------------------------------------
def plot_failure(runs: dict):
    """Thesis Fig. C.2: paths (top) and errors (bottom) of runs in which a sensor fails.

    Each run's own failure window (``run.failures``, from :func:`run_slam`)
    is shaded in its error plot, and the pose where the sensor failed is
    marked on its path; a run without a failure is drawn plain, for
    comparison.

    Parameters
    ----------
    runs : dict of label -> BookRun
        E.g. ``{"all sensors": .., "distance only": ..}``.

    Returns
    -------
    Figure
    """
    import matplotlib.pyplot as plt

    if not runs:
        raise ValueError("plot_failure needs at least one run")
    n = len(runs)
    fig, axes = plt.subplots(2, n, figsize=(5.2 * n, 8), gridspec_kw={"height_ratios": [1.5, 1]}, squeeze=False)
    for i, (label, run) in enumerate(runs.items()):
        ax = axes[0, i]
        plot_path(run, ax=ax, title=label)
        windows = []
        for first, last in run.failures.values():
            end = run.errors.size - 1 if last is None else min(int(last), run.errors.size - 1)
            windows.append((int(first), end))
            f = min(int(first), run.truth.shape[0] - 1)
            ax.plot(*run.truth[f, :2], "X", color="tab:red", ms=11, mec="black", label="sensor fails" if len(windows) == 1 else None)
        ax.legend(loc="upper left", fontsize=6)
        m = run.metrics
        plot_error(run, ax=axes[1, i], heading=False, shade=windows or None,
                   title=f"MSE before {m['mse_before']:.2f}, after {m['mse_after']:.2f} in²" if "mse_after" in m else None)
    fig.tight_layout()
    return fig


def plot_feature_ratio(ratios, threshold: float, detections=(), kidnap_step: int | None = None, ax=None):
    """The missed / expected feature ratio per step with the detector's threshold (App. C.2).

    Parameters
    ----------
    ratios : (T,) sequence of float
        From ``KidnapMonitor.ratios`` (NaN where nothing was expected).
    threshold : float
    detections : sequence of int
        Steps at which a kidnapping was declared.
    kidnap_step : int, optional
        When the robot really was carried off.
    """
    ax = _axes(ax, (6, 2.6))
    r = np.asarray(ratios, dtype=float)
    ax.plot(np.arange(r.size), r, ".-", color="tab:blue", lw=1, ms=3, label="missed / expected")
    ax.axhline(threshold, color="tab:red", ls="--", lw=1, label=f"threshold {threshold:g}")
    if kidnap_step is not None:
        ax.axvline(kidnap_step, color="black", lw=1.5, label="kidnapped")
    for j, d in enumerate(detections):
        ax.axvline(d, color="tab:red", lw=2, alpha=0.6, label="detected" if j == 0 else None)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("step")
    ax.set_ylabel("feature ratio")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=6)
    return ax


def plot_kidnap(run: BookRun):
    """Thesis Fig. C.3: (A) the particles just after the kidnapping is detected; (B) the whole run; (C) the feature ratio.

    Returns
    -------
    Figure
    """
    import matplotlib.pyplot as plt

    if run.monitor is None or run.kidnap is None:
        raise ValueError("plot_kidnap needs a run with a kidnapping (run_slam(..., kidnap=(step, route_step)))")
    fig = plt.figure(figsize=(11, 7.5))
    grid = fig.add_gridspec(2, 2, height_ratios=[1.6, 1])
    a, b, c = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, :])
    dets = list(run.monitor.detections)
    k = run.kidnap[0]
    after = [d for d in dets if d >= k]
    show = after[0] if after else min(k, run.truth.shape[0] - 1)
    plot_path(run, ax=a, step=show, title=f"(A) step {show}: " + ("particles re-drawn from the joist + light map" if after else "no detection"))
    a.plot(*run.truth[k - 1, :2], "o", color="black", ms=7, mfc="none", mew=2, label="carried from")
    a.plot(*run.truth[k, :2], "o", color="tab:red", ms=7, mfc="none", mew=2, label="carried to")
    a.legend(loc="upper left", fontsize=6)
    plot_path(run, ax=b, title=f"(B) end of route: MSE {run.metrics['mse']:.1f} in²")
    plot_feature_ratio(run.monitor.ratios, run.monitor.config.threshold, dets, k, ax=c)
    m = run.metrics
    c.set_title(f"detected {m.get('steps_to_detect', float('nan')):g} steps after the kidnapping; "
                f"re-converged (< 5 in) after {m.get('steps_to_converge', float('nan')):g}", fontsize=9)
    fig.tight_layout()
    return fig


def plot_recovery_map(run: BookRun, ax=None, step: int | None = None):
    """The combined joist + light probability map the kidnap recovery draws from (App. C.2), at a detection.

    Parameters
    ----------
    run : BookRun
        A kidnapped run (its monitor and its scans are used).
    step : int, optional
        0-based step whose scan builds the map (default: the first
        detection at or after the kidnapping).

    Returns
    -------
    ax, (ny, nx) array
        The axes and the map (normalised to sum 1).
    """
    from msslam_teach.sensing.base import GridSpec
    from msslam_teach.slam.robustness import recovery_map

    if run.monitor is None or run.kidnap is None:
        raise ValueError("plot_recovery_map needs a kidnapped run (run_slam(..., kidnap=(step, route_step)))")
    if step is None:
        after = [d for d in run.monitor.detections if d >= run.kidnap[0]]
        if not after:
            raise ValueError("the kidnapping was never detected in this run; pass step=")
        step = after[0]
    step = int(step)
    if not 0 <= step < len(run.scans):
        raise ValueError(f"step {step} is outside the run's {len(run.scans)} steps")
    ax = _axes(ax, (4.5, 4.5))
    world = run.world or load_map("default")
    grid = GridSpec.for_world(world)
    cfg = run.monitor.config
    prob = recovery_map(run.slam, run.scans[step], grid, cfg.rule, sensors=cfg.map_sensors)
    if prob is None:
        raise ValueError(f"no sensor with a room map had a reading at step {step}")
    prob = prob / prob.sum()
    ax.imshow(prob, origin="lower", extent=(grid.x0, grid.x0 + grid.nx * grid.cell, grid.y0, grid.y0 + grid.ny * grid.cell), cmap="viridis")
    segs = world.walls
    ax.plot(segs[:, [0, 2]].T, segs[:, [1, 3]].T, color="white", lw=1.5)
    if step + 1 < len(run.particles):
        p = run.particles[step + 1]
        ax.plot(p[:, 0], p[:, 1], ".", color="tab:red", ms=2.5, label=f"particles after step {step + 1}")
    ax.plot(*run.truth[step, :2], "*", color="white", mec="black", ms=14, label="true position")
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in)")
    ax.set_title(f"recovery map at step {step} ({cfg.rule} of {' + '.join(cfg.map_sensors)})", fontsize=9)
    ax.legend(loc="lower left", fontsize=6)
    return ax, prob


# -- following a joist (App. C.3.1) --------------------------------------------------------
def shifted_joists(world="default", shift: float = 8.0):
    """The same room with its joists moved ``shift`` inches across their direction (a control for joist following)."""
    w = load_map(world)
    d = w.to_dict()
    d["joists"] = dict(d["joists"])
    d["joists"]["offset"] = float(d["joists"]["offset"]) + float(shift)
    d["name"] = f"{w.name} (joists shifted {shift:g} in)"
    return map_from_dict(d)


def track_errors(run: BookRun) -> np.ndarray:
    """The position error split along and across the robot's true heading, ``(T, 2)`` in.

    Column 0 is the along-track error (ahead positive), column 1 the
    cross-track error (left positive). On a leg that runs along a joist the
    joist sensor pins the cross-track error.
    """
    d = run.estimates[:, :2] - run.truth[:, :2]
    th = run.truth[:, 2]
    along = d[:, 0] * np.cos(th) + d[:, 1] * np.sin(th)
    across = -d[:, 0] * np.sin(th) + d[:, 1] * np.cos(th)
    return np.column_stack([along, across])


def joist_leg(world, truth, tol: float = 0.75) -> np.ndarray:
    """Which steps the robot drives along (on top of) a joist, ``(T,)`` bool.

    A step counts when the true heading is parallel to the joists (within
    0.1 rad) and the true position is over a joist widened by ``tol`` in.
    """
    world = load_map(world)
    j = world.joists
    truth = np.asarray(truth, dtype=float)
    direction = -j.angle  # across the joists is (sin a, cos a), so they run along (cos a, -sin a)
    parallel = np.abs(np.sin(truth[:, 2] - direction)) < 0.1
    period = j.spacing + j.width
    u = np.mod(truth[:, 0] * np.sin(j.angle) + truth[:, 1] * np.cos(j.angle) + j.offset, period)
    on = (u < j.width + tol) | (u > period - tol)
    return parallel & on


def plot_joist_following(runs: dict, world="default", ax=None):
    """|cross-track error| over the steps for several runs, with the steps along a joist shaded.

    Parameters
    ----------
    runs : dict of label -> BookRun
    world : the map whose joists define the shading (the first run's by default)
    """
    ax = _axes(ax, (7, 3))
    first = next(iter(runs.values()))
    on = joist_leg(first.world if first.world is not None else world, first.truth)
    steps = np.arange(on.size)
    for s in steps[on]:
        ax.axvspan(s - 0.5, s + 0.5, color="#d9b38c", alpha=0.5, lw=0)
    for i, (label, run) in enumerate(runs.items()):
        ax.plot(np.arange(run.errors.size), np.abs(track_errors(run)[:, 1]), _LINESTYLES[i % len(_LINESTYLES)], lw=1.5, color=f"C{i}", label=label)
    ax.set_xlabel("step (shaded: driving along a joist)")
    ax.set_ylabel("|cross-track error| (in)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=7)
    return ax


def joist_following(seeds=range(5), sensors_list=(("joist",), SLAM_SENSORS), shift: float = 8.0, world="default"):
    """Cross-track error while driving along a joist, with the real joists and with them shifted off the route.

    For every seed and sensor list, runs the default room and the same
    room with its joists moved ``shift`` in (:func:`shifted_joists`), and
    averages |cross-track error| over the steps the robot drives along a
    joist in the real room (:func:`joist_leg`; the same steps in both).

    Returns
    -------
    pandas.DataFrame
        One row per sensor list and seed: ``sensors, seed, on_joist,
        shifted, difference`` (in; ``difference = on_joist - shifted``,
        negative: the joist helped).
    """
    import pandas as pd

    real = load_map(world)
    moved = shifted_joists(real, shift)
    records = []
    for sensors in sensors_list:
        for seed in seeds:
            a = run_slam(sensors, seed=int(seed), map=real)
            b = run_slam(sensors, seed=int(seed), map=moved)
            on = joist_leg(real, a.truth)
            if not on.any():
                raise ValueError("the route never drives along a joist of this map")
            ea = float(np.mean(np.abs(track_errors(a)[on, 1])))
            eb = float(np.mean(np.abs(track_errors(b)[on, 1])))
            records.append({"sensors": config_name(sensors), "seed": int(seed), "on_joist": ea, "shifted": eb, "difference": ea - eb})
    return pd.DataFrame.from_records(records)


# -- learning the joist map during SLAM (§6.3) -------------------------------------------------
def book_run(result, name: str, world=None, sensors=()) -> BookRun:
    """A :class:`BookRun` from a runner ``RunResult`` (no per-step clouds), e.g. the runs of §6.3."""
    from msslam_teach.experiments.metrics import trajectory_metrics

    if result.truth is None:
        raise ValueError("book_run needs a run with the true poses (a simulated run)")
    return BookRun(name, tuple(sensors), -1, trajectory_metrics(result.estimates, result.truth), result.estimates, result.truth,
                   result.extras.get("algorithm"), world=load_map(world) if world is not None else None)


def plot_training(result, world="default"):
    """Thesis Figs. 6.10–6.13 for one :class:`~msslam_teach.slam.training.TrainingResult`.

    (A) the IR-only run that collected the data, with the 2,000 positions
    drawn in proportion to particle weight (Figs. 6.10, 6.11; filled: the
    joist sensor read 1); (B) the learned joist map (Fig. 6.12a) over the
    true joists; (C) the training curve (Fig. 6.12b); (D) the error of the
    IR-only run and of the rerun with the learned map (Fig. 6.13).

    Returns
    -------
    Figure
    """
    import matplotlib.pyplot as plt

    world = load_map(world)
    ir = book_run(result.ir_only, "IR only", world, ("ir",))
    learned = book_run(result.with_map, "IR + learned joist map", world, ("ir", "joist"))
    fig, axes = plt.subplots(2, 2, figsize=(11, 9.5))
    a, b, c, d = axes.ravel()
    plot_path(ir, ax=a, particles=False, landmarks=False, title="")
    xy, z = result.samples.xy, np.asarray(result.samples.readings) > 0.5
    a.plot(xy[~z, 0], xy[~z, 1], ".", color="tab:gray", ms=2, alpha=0.4, label="drawn, no joist")
    a.plot(xy[z, 0], xy[z, 1], ".", color="tab:red", ms=3, label="drawn, joist read")
    a.set_title(f"(A) IR-only run, MSE {ir.metrics['mse']:.2f} in², and {len(xy)} drawn samples", fontsize=9)
    a.legend(loc="upper left", fontsize=6)
    grid = result.joist_map.grid()
    im = b.imshow(grid, origin="lower", extent=(0, world.width, 0, world.height), cmap="RdBu_r", vmin=-1, vmax=1)
    xs, ys = np.meshgrid(np.linspace(0, world.width, 201), np.linspace(0, world.height, 201))
    b.contour(xs, ys, world.joists.is_joist(xs, ys).astype(float), levels=[0.5], colors="black", linewidths=0.6)
    fig.colorbar(im, ax=b, fraction=0.046, label="network output (+1 joist)")
    b.set_title(f"(B) learned joist map; sign agrees with the truth on {result.metrics['map_accuracy']:.0%}", fontsize=9)
    b.set_xlabel("x (in)")
    b.set_ylabel("y (in)")
    curve = np.asarray(result.train.curve)
    for k, label in enumerate(("training", "validation", "test")):
        c.plot(np.arange(curve.shape[0]), curve[:, k], _LINESTYLES[k], label=label)
    c.axvline(result.train.best_epoch, color="black", ls=":", lw=1, label=f"best epoch {result.train.best_epoch}")
    c.set_yscale("log")
    c.set_xlabel("epoch")
    c.set_ylabel("mean squared error")
    c.set_title(f"(C) training the 1-D bin network ({result.train.epochs} epochs, {result.train.seconds:.1f} s)", fontsize=9)
    c.grid(alpha=0.3)
    c.legend(fontsize=7)
    d.plot(ir.errors, "-", label=f"IR only: MSE {ir.metrics['mse']:.2f} in²")
    d.plot(learned.errors, "--", label=f"IR + learned joist map: MSE {learned.metrics['mse']:.2f} in²")
    d.set_xlabel("step")
    d.set_ylabel("position error (in)")
    d.set_title("(D) rerun with the learned map (Fig. 6.13)", fontsize=9)
    d.grid(alpha=0.3)
    d.legend(fontsize=7)
    fig.tight_layout()
    return fig


# -- EKF-SLAM against FastSLAM (§2.1.3.1, Ch. 6) -----------------------------------------------
def run_ekf_slam(seed: int = 0, map="default", **options) -> BookRun:
    """The library's EKF-SLAM (``--method ekf_slam``) on the IR corners of the simulated route, as a :class:`BookRun`."""
    from msslam_teach.experiments.simulate import simulate_run

    world = load_map(map)
    result = simulate_run(world, ("ir",), int(seed), "ekf_slam", method_options=dict(options))
    run = book_run(result, "EKF-SLAM", world, ("ir",))
    run.seed = int(seed)
    return run


def plot_ekf_comparison(ekf: BookRun, fast: BookRun, sigma: float = 2.0):
    """EKF-SLAM beside IR-only FastSLAM on the same seed: paths with each one's landmark map, and the errors.

    EKF-SLAM's landmarks get ``sigma``-σ ellipses from their 2 × 2 blocks of
    the joint covariance; FastSLAM's are the heaviest particle's.

    Returns
    -------
    Figure
    """
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection

    algo = ekf.slam
    if algo is None or not hasattr(algo, "sigma"):
        raise ValueError("plot_ekf_comparison needs an EKF-SLAM run (run_ekf_slam)")
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.4), gridspec_kw={"width_ratios": [1, 1, 1.3]})
    plot_path(ekf, ax=axes[0], particles=False, landmarks=False, title=f"EKF-SLAM: MSE {ekf.metrics['mse']:.2f} in²")
    marks = algo.landmarks
    if len(marks):
        n = len(marks)
        idx = 3 + 2 * np.arange(n)
        blocks = np.empty((n, 2, 2))
        blocks[:, 0, 0] = algo.sigma[idx, idx]
        blocks[:, 1, 1] = algo.sigma[idx + 1, idx + 1]
        blocks[:, 0, 1] = blocks[:, 1, 0] = algo.sigma[idx, idx + 1]
        vals, vecs = np.linalg.eigh(blocks)
        width = 2 * sigma * np.sqrt(np.maximum(vals[:, 1], 0))
        height = 2 * sigma * np.sqrt(np.maximum(vals[:, 0], 0))
        angle = np.degrees(np.arctan2(vecs[:, 1, 1], vecs[:, 0, 1]))
        axes[0].add_collection(EllipseCollection(width, height, angle, units="xy", offsets=marks, offset_transform=axes[0].transData,
                                                 facecolors="none", edgecolors="black", linewidths=1.0))
        axes[0].plot(marks[:, 0], marks[:, 1], "x", color="black", ms=6, label=f"landmarks ({sigma:g}σ)")
    axes[0].legend(loc="upper left", fontsize=6)
    plot_path(fast, ax=axes[1], title=f"FastSLAM, IR only: MSE {fast.metrics['mse']:.2f} in²")
    axes[2].plot(ekf.errors, "-", label="EKF-SLAM")
    axes[2].plot(fast.errors, "--", label="FastSLAM (100 particles)")
    axes[2].set_xlabel("step")
    axes[2].set_ylabel("position error (in)")
    axes[2].grid(alpha=0.3)
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_two_hypotheses(case: dict, ax=None):
    """The §2.1.3.1 case from :func:`~msslam_teach.slam.ekf_slam.two_hypothesis_case`, drawn along y.

    The weighted particle posterior (histogram) has one mode on each
    joist; the best single Gaussian (moment-matched, dashed) and the EKF
    after its linearized update (dotted, unchanged from the prior) put
    their mass between the joists, where the robot cannot be.
    """
    ax = _axes(ax, (7, 3))
    ys = case["particles"][:, 1]
    w = case["weights"]
    lo, hi = case["prior_mean"][1] - 4 * case["prior_sigma"], case["prior_mean"][1] + 4 * case["prior_sigma"]
    grid = np.linspace(lo, hi, 400)
    for c in case["modes"]:
        ax.axvspan(c - 1, c + 1, color="#d9b38c", alpha=0.5, lw=0, zorder=0)
    ax.hist(ys, bins=np.arange(lo, hi + 0.5, 0.5), weights=w / 0.5, color="tab:purple", alpha=0.8, zorder=2, label="particles, weighted by the joist reading")

    def gauss(mu, sd):
        return np.exp(-0.5 * ((grid - mu) / sd) ** 2) / (sd * np.sqrt(2 * np.pi))

    ax.plot(grid, gauss(case["gaussian_mean"], case["gaussian_sigma"]), "--", color="black", label="best single Gaussian")
    ax.plot(grid, gauss(case["ekf_mean"], case["ekf_sigma"]), ":", color="tab:blue", lw=2, label="EKF after the update")
    ax.axvline(case["truth"][1], color="tab:green", lw=2, label="true y")
    ax.set_xlabel("y (in); shaded: joists")
    ax.set_ylabel("density (1/in)")
    ax.legend(fontsize=7, loc="upper right")
    return ax


# -- fast figures: drawn once, then updated (the live panels, their twins, the animations) -------
def nice_top(value: float, floor: float = 1.0) -> float:
    """The smallest of 1, 2, 5 × 10^k at or above ``value`` (and ``floor``): an axis top that stays put.

    The live panels and their twins round their error axes up to this
    ladder, so the axes change only when a run's error crosses a step of
    it, and frames of a twin compare at a glance.
    """
    v = max(float(value), float(floor))
    if not np.isfinite(v):
        return float(floor)
    k = np.floor(np.log10(v))
    for m in (1.0, 2.0, 5.0, 10.0):
        top = m * 10.0 ** k
        if top >= v * (1 - 1e-12):
            return float(top)
    return float(10.0 ** (k + 1))


class FastFigure:
    """A figure whose changing artists are drawn over a cached background (blitting).

    The static part (axes, ticks, labels, the room, the legends) is
    rendered once; :meth:`render` restores it and draws only the artists
    registered with :meth:`dynamic`. A view calls :meth:`invalidate` when
    something static changed (an axis limit), and the next render draws
    everything again. The figure is not registered with pyplot, so nobody
    has to close it.
    """

    def __init__(self, figsize, dpi: int = 80):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.figure = Figure(figsize=figsize, dpi=dpi)
        FigureCanvasAgg(self.figure)
        self._dynamic: list = []
        self._background = None
        self.full_draws = 0

    def dynamic(self, artist):
        """Register ``artist`` as changing from frame to frame; returns it."""
        artist.set_animated(True)
        self._dynamic.append(artist)
        return artist

    def invalidate(self) -> None:
        self._background = None

    def render(self) -> None:
        canvas = self.figure.canvas
        if self._background is None:
            canvas.draw()  # animated artists are left out
            self._background = canvas.copy_from_bbox(self.figure.bbox)
            self.full_draws += 1
        else:
            canvas.restore_region(self._background)
        renderer = canvas.get_renderer()
        for artist in self._dynamic:
            if artist.get_visible():
                artist.draw(renderer)

    def rgb(self) -> np.ndarray:
        """The rendered figure, ``(h, w, 3)`` uint8."""
        self.render()
        return np.ascontiguousarray(np.asarray(self.figure.canvas.buffer_rgba())[..., :3])

    def png(self, colors: int = 0) -> bytes:
        """The figure as PNG bytes; ``colors`` > 0 quantises to a palette (smaller, slower)."""
        return _png_of(self.rgb(), colors)[0]

    def frame(self, alt: str, colors: int = 256):
        """The figure as a twin's :class:`~msslam_teach.viz.twin.Frame` with alt text (palette PNG, as the twins use)."""
        from msslam_teach.viz.twin import Frame

        png, w, h = _png_of(self.rgb(), colors)
        return Frame(png, w, h, alt)


def _png_of(rgb: np.ndarray, colors: int = 0):
    import io

    from PIL import Image

    img = Image.fromarray(rgb)
    out = io.BytesIO()
    if colors:
        # octree: about ten times faster than median cut here, and no larger
        img = img.quantize(colors=colors, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
        img.save(out, format="PNG", compress_level=6)  # level 9 is 10% smaller and 7 times slower
    else:
        img.save(out, format="PNG", compress_level=1)
    return out.getvalue(), img.width, img.height


class _PathArtists:
    """Panel (B) of Figs. 6.4–6.9 on an axis: the room once, then the paths, the cloud and the landmarks of any run."""

    def __init__(self, fast: FastFigure, ax, world, legend: str | None = "upper left"):
        self.ax = ax
        plot_map(world, ax=ax, route=False)
        self.cloud = fast.dynamic(ax.plot([], [], ".", color="tab:purple", ms=2, alpha=0.5, label="particles")[0])
        self.truth = fast.dynamic(ax.plot([], [], "-", color="tab:green", lw=2, label="truth")[0])
        self.estimate = fast.dynamic(ax.plot([], [], "--", color="tab:blue", lw=1.5, label="estimate")[0])
        self.landmarks = fast.dynamic(ax.plot([], [], "x", color="black", ms=6, mew=1.5, label="landmarks")[0])
        self.title = fast.dynamic(ax.title)
        ax.title.set_fontsize(9)
        if legend:
            ax.legend(loc=legend, fontsize=6)

    def set(self, run: BookRun, step: int | None = None, title: str = "") -> None:
        T = run.estimates.shape[0]
        last = T - 1 if step is None else int(step)
        if not 0 <= last < T:
            raise ValueError(f"step {step!r} is outside the run's {T} steps")
        cloud = run.particles[last] if len(run.particles) > last else np.zeros((0, 3))
        marks = run.landmarks[last] if len(run.landmarks) > last else np.zeros((0, 2))
        self.cloud.set_data(cloud[:, 0], cloud[:, 1])
        self.truth.set_data(run.truth[: last + 1, 0], run.truth[: last + 1, 1])
        self.estimate.set_data(run.estimates[: last + 1, 0], run.estimates[: last + 1, 1])
        self.landmarks.set_data(marks[:, 0], marks[:, 1])
        self.title.set_text(title)


class _ErrorArtists:
    """Panel (A) of Figs. 6.4–6.9 on an axis: position error (and heading error) of any run, failure windows shaded."""

    def __init__(self, fast: FastFigure, ax, heading: bool = True, windows: int = 2, top: float | None = None, head_top: float | None = None):
        self.fast, self.ax = fast, ax
        self.top, self.head_top = top, head_top  # fixed axis tops (a run above them gets its own)
        self.line = fast.dynamic(ax.plot([], [], "-", color="tab:blue", lw=1.5, label="position error (in)")[0])
        self.spans = [fast.dynamic(ax.axvspan(0, 1, color="tab:red", alpha=0.12, visible=False)) for _ in range(windows)]
        ax.set_xlabel("step")
        ax.set_ylabel("position error (in)")
        ax.grid(alpha=0.3)
        ax.title.set_fontsize(9)
        self.title = fast.dynamic(ax.title)
        self.heading = None
        if heading:
            tw = ax.twinx()
            self.heading = fast.dynamic(tw.plot([], [], "--", color=HEADING_COLOR, lw=0.8, alpha=0.9)[0])
            tw.set_ylabel("heading error (deg, dashed)", color=HEADING_COLOR, fontsize=8)
            tw.tick_params(axis="y", labelsize=7, colors=HEADING_COLOR)
            self.twin = tw

    def set(self, run: BookRun, step: int | None = None, shade=None, title: str = "") -> None:
        err = run.errors
        T = err.size
        last = T - 1 if step is None else int(step)
        steps = np.arange(last + 1)
        self.line.set_data(steps, err[: last + 1])
        # the limits come from the whole run, so an animation's axes stay put
        top = self.top if self.top is not None and err.max() <= self.top else nice_top(float(err.max()) * 1.1)
        xlim = (-0.5, T - 0.5)
        if tuple(self.ax.get_xlim()) != xlim or self.ax.get_ylim()[1] != top:
            self.ax.set_xlim(*xlim)
            self.ax.set_ylim(0, top)
            self.fast.invalidate()
        if self.heading is not None:
            deg = np.degrees(run.heading_errors)
            self.heading.set_data(steps, deg[: last + 1])
            htop = self.head_top if self.head_top is not None and deg.max() <= self.head_top else nice_top(float(deg.max()) * 1.1)
            if self.twin.get_ylim() != (0.0, htop):
                self.twin.set_ylim(0, htop)
                self.fast.invalidate()
        windows = _windows(shade)
        if len(windows) > len(self.spans):
            raise ValueError(f"this view shades at most {len(self.spans)} windows, got {len(windows)}")
        for k, span in enumerate(self.spans):
            if k < len(windows):
                a, b = windows[k]
                span.set_x(a - 0.5)
                span.set_width(b - a + 1)
            span.set_visible(k < len(windows))
        self.title.set_text(title)


def _run_title(run: BookRun, name: str | None = None) -> str:
    m = run.metrics
    return f"{run.name if name is None else name}: MSE {m['mse']:.2f} in², max {m['max_error']:.2f} in"


class RunView:
    """:func:`plot_run` as a figure drawn once and updated: error (A) and path (B) of any run, or of a run up to a step.

    One view serves the live FastSLAM panel (every redraw updates it), the
    panel's twin (every frame of a worker process) and the animation of a
    run (one frame per step; the background is drawn once for the whole
    run).
    """

    def __init__(self, world="default", figsize=(10, 3.8), heading: bool = True, top: float | None = None, head_top: float | None = None):
        self.world = load_map(world)
        self.fast = FastFigure(figsize)
        fig = self.fast.figure
        grid = fig.add_gridspec(1, 2, width_ratios=[1.5, 1], left=0.06, right=0.985, bottom=0.13, top=0.9, wspace=0.3 if heading else 0.15)
        self.error = _ErrorArtists(self.fast, fig.add_subplot(grid[0, 0]), heading=heading, top=top, head_top=head_top)
        self.path = _PathArtists(self.fast, fig.add_subplot(grid[0, 1]), self.world)

    @property
    def figure(self):
        return self.fast.figure

    def update(self, run: BookRun, title: str | None = None, step: int | None = None, shade=None, name: str | None = None) -> "RunView":
        """Show ``run`` (up to ``step``): the error panel titled by ``name`` (the run's) and its MSE, the path panel by ``title``."""
        self.error.set(run, step=step, shade=shade, title=_run_title(run, name))
        self.path.set(run, step=step, title=run.name if title is None else title)
        return self


class FailureView:
    """:func:`plot_failure` as a figure drawn once and updated: ``columns`` runs, path above error, failure windows shaded."""

    def __init__(self, world="default", columns: int = 2, size=(4.4, 6.4), top: float | None = None):
        self.world = load_map(world)
        self.columns = int(columns)
        self.fast = FastFigure((size[0] * self.columns, size[1]))
        fig = self.fast.figure
        grid = fig.add_gridspec(2, self.columns, height_ratios=[1.5, 1], left=0.06, right=0.99, bottom=0.08, top=0.95, hspace=0.32, wspace=0.28)
        self.paths, self.errors, self.fails = [], [], []
        for i in range(self.columns):
            path = _PathArtists(self.fast, fig.add_subplot(grid[0, i]), self.world, legend=None)
            self.fails.append(self.fast.dynamic(path.ax.plot([], [], "X", color="tab:red", ms=11, mec="black", label="sensor fails")[0]))
            path.ax.legend(loc="upper left", fontsize=6)
            self.paths.append(path)
            self.errors.append(_ErrorArtists(self.fast, fig.add_subplot(grid[1, i]), heading=False, top=top))

    @property
    def figure(self):
        return self.fast.figure

    def update(self, runs: dict) -> "FailureView":
        if len(runs) != self.columns:
            raise ValueError(f"this view has {self.columns} columns, got {len(runs)} runs")
        for (label, run), path, error, fail in zip(runs.items(), self.paths, self.errors, self.fails):
            path.set(run, title=label)
            windows = []
            for first, last in run.failures.values():
                windows.append((int(first), run.errors.size - 1 if last is None else min(int(last), run.errors.size - 1)))
            f = [min(int(first), run.truth.shape[0] - 1) for first, _ in run.failures.values()]
            fail.set_data(run.truth[f, 0], run.truth[f, 1])
            m = run.metrics
            error.set(run, shade=windows or None,
                      title=f"MSE before {m['mse_before']:.2f}, after {m['mse_after']:.2f} in²" if "mse_after" in m else _run_title(run))
        return self


class KidnapView:
    """:func:`plot_kidnap` as a figure drawn once and updated (Fig. C.3: the cloud after the detection, the whole run, the feature ratio)."""

    def __init__(self, world="default", figsize=(10, 6.8)):
        self.world = load_map(world)
        self.fast = FastFigure(figsize)
        fig = self.fast.figure
        grid = fig.add_gridspec(2, 2, height_ratios=[1.6, 1], left=0.07, right=0.98, bottom=0.08, top=0.95, hspace=0.3, wspace=0.15)
        self.after = _PathArtists(self.fast, fig.add_subplot(grid[0, 0]), self.world, legend=None)
        a = self.after.ax
        self.carried_from = self.fast.dynamic(a.plot([], [], "o", color="black", ms=7, mfc="none", mew=2, label="carried from")[0])
        self.carried_to = self.fast.dynamic(a.plot([], [], "s", color="tab:red", ms=7, mfc="none", mew=2, label="carried to")[0])
        a.legend(loc="upper left", fontsize=6)
        self.end = _PathArtists(self.fast, fig.add_subplot(grid[0, 1]), self.world, legend=None)
        c = self.ratio_ax = fig.add_subplot(grid[1, :])
        self.ratio = self.fast.dynamic(c.plot([], [], ".-", color="tab:blue", lw=1, ms=3, label="missed / expected")[0])
        self.threshold = self.fast.dynamic(c.plot([], [], "--", color="tab:red", lw=1, label="threshold")[0])
        self.kidnap = self.fast.dynamic(c.plot([], [], "-", color="black", lw=1.5, transform=c.get_xaxis_transform(), label="kidnapped")[0])
        self.detections = self.fast.dynamic(c.plot([], [], ":", color="tab:red", lw=2.5, transform=c.get_xaxis_transform(), label="detected")[0])
        c.set_ylim(-0.02, 1.02)
        c.set_xlabel("step")
        c.set_ylabel("feature ratio")
        c.grid(alpha=0.3)
        c.legend(loc="upper left", fontsize=6)
        c.title.set_fontsize(9)
        self.title = self.fast.dynamic(c.title)

    @property
    def figure(self):
        return self.fast.figure

    def update(self, run: BookRun) -> "KidnapView":
        if run.monitor is None or run.kidnap is None:
            raise ValueError("KidnapView needs a run with a kidnapping (run_slam(..., kidnap=(step, route_step)))")
        dets = list(run.monitor.detections)
        k = run.kidnap[0]
        after = [d for d in dets if d >= k]
        show = after[0] if after else min(k, run.truth.shape[0] - 1)
        self.after.set(run, step=show, title=f"(A) step {show}: " + ("particles re-drawn from the joist + light map" if after else "no detection"))
        self.carried_from.set_data(run.truth[k - 1, :1], run.truth[k - 1, 1:2])
        self.carried_to.set_data(run.truth[k, :1], run.truth[k, 1:2])
        self.end.set(run, title=f"(B) end of route: MSE {run.metrics['mse']:.1f} in²")
        r = np.asarray(run.monitor.ratios, dtype=float)
        xlim = (-0.5, r.size - 0.5)
        if tuple(self.ratio_ax.get_xlim()) != xlim:
            self.ratio_ax.set_xlim(*xlim)
            self.fast.invalidate()
        self.ratio.set_data(np.arange(r.size), r)
        t = run.monitor.config.threshold
        self.threshold.set_data(list(xlim), [t, t])
        self.threshold.set_label(f"threshold {t:g}")
        self.kidnap.set_data([k, k], [0, 1])
        xs = np.array([[d, d, np.nan] for d in dets], dtype=float).ravel()
        ys = np.tile([0.0, 1.0, np.nan], len(dets))
        self.detections.set_data(xs, ys)
        m = run.metrics
        self.title.set_text(f"threshold {t:g}, {run.monitor.config.patience} consecutive steps, recovery map: {run.monitor.config.rule}. "
                            f"Detected {m.get('steps_to_detect', float('nan')):g} steps after the kidnapping; "
                            f"re-converged (< 5 in) after {m.get('steps_to_converge', float('nan')):g}; false alarms {m.get('false_alarms', 0)}")
        return self


class _FusionArtists:
    """:func:`plot_fusion`'s bars on an axis, for fixed per-sensor weights: the rule, the table and the scaling change."""

    def __init__(self, fast: FastFigure, ax, weights: dict):
        self.fast, self.ax, self.weights = fast, ax, {k: np.asarray(v, dtype=float) for k, v in weights.items()}
        names = list(self.weights)
        P = len(next(iter(self.weights.values())))
        x = np.arange(P)
        width = 0.8 / (len(names) + 1)
        self.bars = {}
        for i, name in enumerate(names):
            self.bars[name] = ax.bar(x + i * width, np.zeros(P), width, color=SENSOR_COLORS.get(name, f"C{i}"), hatch=SENSOR_HATCHES.get(name),
                                     edgecolor="white", lw=0, label=name)
            for j in np.flatnonzero(np.isnan(self.weights[name])):
                ax.text(x[j] + i * width, 0.02, "NaN", rotation=90, fontsize=6, ha="center", va="bottom")
        self.scale = max(1, len(names))
        self.fused = ax.bar(x + len(names) * width, np.zeros(P), width, color="black", label=f"fused, share × {self.scale}")
        for container in (*self.bars.values(), self.fused):
            for rect in container:
                fast.dynamic(rect)
        ax.set_xticks(x + 0.4 - width / 2, [f"p{j}" for j in range(P)], fontsize=7)
        ax.legend(loc="upper right", fontsize=6)
        ax.title.set_fontsize(8)
        self.title = fast.dynamic(ax.title)
        self.normalize = None

    def set(self, rule: str, sensor_weights: dict | None, normalize: str):
        from msslam_teach.localization.fusion import fuse as fuse_weights

        fused = fuse_weights(self.weights, rule, sensor_weights, normalize)
        top_bar = 0.0
        for name, w in self.weights.items():
            top = np.nanmax(w) if np.any(np.isfinite(w)) and np.nanmax(w) > 0 else 1.0
            shown = np.nan_to_num(w / top if normalize == "max" else w, nan=0.0)
            for rect, h in zip(self.bars[name], shown):
                rect.set_height(h)
            top_bar = max(top_bar, float(shown.max()))
        total = np.nansum(fused)
        share = fused / total if total > 0 else fused
        heights = np.nan_to_num(share, nan=0.0) * self.scale
        for rect, h in zip(self.fused, heights):
            rect.set_height(h)
        top = nice_top(max(top_bar, float(heights.max())) * 1.25, floor=1.0)
        if self.ax.get_ylim() != (0.0, top) or self.normalize != normalize:
            self.ax.set_ylim(0, top)
            self.ax.set_ylabel("weight" + (" (each sensor / its max)" if normalize == "max" else ""))
            self.normalize = normalize
            self.fast.invalidate()
        self.title.set_text(f"fusion rule {rule!r}, weights {sensor_weights or 'all 1'}")
        return share


class FusionView:
    """:func:`plot_fusion_panel` as a figure drawn once and updated."""

    def __init__(self, weights: dict | None = None, figsize=(8, 3)):
        self.fast = FastFigure(figsize)
        fig = self.fast.figure
        ax = fig.add_axes((0.08, 0.1, 0.9, 0.8))
        self.artists = _FusionArtists(self.fast, ax, example_weights() if weights is None else weights)
        self.share = None

    @property
    def figure(self):
        return self.fast.figure

    def update(self, fusion: str = "sum", ir_weight: float = 1.0, joist_weight: float = 1.0, light_weight: float = 1.0, normalize: str = "max") -> "FusionView":
        self.share = self.artists.set(fusion, {"ir": ir_weight, "joist": joist_weight, "light": light_weight}, normalize)
        return self


def _show_png(output, png: bytes) -> None:
    """Put PNG bytes into an ``ipywidgets.Output`` as one display_data (as :func:`~msslam_teach.viz.widgets.show_figure` does)."""
    import base64

    data = base64.b64encode(png).decode("ascii")
    output.outputs = ({"output_type": "display_data", "data": {"image/png": data, "text/plain": "<Figure>"}, "metadata": {}},)


# -- panels -------------------------------------------------------------------------------
def _widgets():
    import ipywidgets

    return ipywidgets


class _Panel(_widgets().VBox):
    """An ``ipywidgets.VBox`` with ``controls``, an ``output``, and a redraw on every change.

    Subclasses define ``draw(**params) -> Figure``; :meth:`redraw` calls it with the widget values.
    A panel with a ``view`` (a figure drawn once and updated, see :class:`FastFigure`) keeps that
    figure and sends only its new pixels; any other figure is shown and closed.
    """

    view = None

    def _finish(self, rows):
        self.output = _widgets().Output()
        self.redraws = 0
        self.figure = None
        for widget in self.controls.values():
            widget.observe(self._on_change, names="value")
        super().__init__(list(rows) + [self.output])
        self.redraw()

    def _on_change(self, change) -> None:
        self.redraw()

    def redraw(self) -> None:
        """Draw with the current widget values into the output (no capture: see :mod:`msslam_teach.viz.widgets`)."""
        from msslam_teach.viz.widgets import show_figure

        fig = self.draw(**self.parameters())
        self.redraws += 1
        self.figure = fig
        if self.view is not None and fig is self.view.figure:
            _show_png(self.output, self.view.fast.png())
        else:
            show_figure(self.output, fig)


def _slider_style():
    w = _widgets()
    return dict(continuous_update=False, style={"description_width": "9em"}, layout=w.Layout(width="24em"))


def plot_slam(sensors=SLAM_SENSORS, fusion: str = "product", ir_weight: float = 1.0, joist_weight: float = 1.0, light_weight: float = 1.0,
              ir_sigma: float = 1.0, encoder_sigma: float = 1.0, particles: int = 100, seed: int = 0):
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


def slam_run(sensors=SLAM_SENSORS, fusion: str = "product", ir_weight: float = 1.0, joist_weight: float = 1.0, light_weight: float = 1.0,
             ir_sigma: float = 1.0, encoder_sigma: float = 1.0, particles: int = 100, seed: int = 0, map="default") -> BookRun:
    """The run :func:`plot_slam` draws (same arguments), without drawing it."""
    return run_slam(sensors, seed=seed, particles=int(particles), fusion=fusion,
                    sensor_weights={"ir": float(ir_weight), "joist": float(joist_weight), "light": float(light_weight)},
                    ir_sigma=ir_sigma, encoder_sigma=encoder_sigma, map=map)


def _slam_title(run, fusion, particles, seed) -> str:
    return f"{run.name}, {fusion}, {int(particles)} particles, seed {seed}"


class SlamPanel(_Panel):
    """Widgets over :func:`plot_slam`: sensor toggles, fusion rule, sensor weights, noise, particles, seed."""

    def __init__(self, sensors=SLAM_SENSORS, fusion="product", ir_weight=1.0, joist_weight=1.0, light_weight=1.0, ir_sigma=1.0,
                 encoder_sigma=1.0, particles=100, seed=0):
        w = _widgets()
        from msslam_teach.localization.fusion import RULES

        sensors = _sensor_tuple(sensors)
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
        self._finish([w.HBox([left, right])])

    def parameters(self) -> dict:
        """The keyword arguments of :func:`plot_slam` the widgets hold now."""
        c = self.controls
        return {"sensors": tuple(n for n in SLAM_SENSORS if c[n].value), "fusion": c["fusion"].value, "ir_weight": c["ir_weight"].value,
                "joist_weight": c["joist_weight"].value, "light_weight": c["light_weight"].value, "ir_sigma": c["ir_sigma"].value,
                "encoder_sigma": c["encoder_sigma"].value, "particles": c["particles"].value, "seed": c["seed"].value}

    def draw(self, **params):
        self.run = slam_run(**params)
        if self.view is None:
            self.view = RunView()
        self.view.update(self.run, title=_slam_title(self.run, params["fusion"], params["particles"], params["seed"]))
        return self.view.figure


def slam_panel(**kw) -> SlamPanel:
    """The FastSLAM panel of chapter 7 (see :class:`SlamPanel`)."""
    return SlamPanel(**kw)


def example_weights(particles: int = 8, seed: int = 0) -> dict:
    """Made-up per-sensor weights for the fusion panel: IR abstains on two particles, light on one."""
    rng = np.random.default_rng(seed)
    x = np.linspace(-1.5, 1.5, particles)
    ir = np.exp(-0.5 * ((x - 0.4) / 0.5) ** 2)
    joist = np.where(np.abs(x + 0.2) < 0.8, 0.9, 0.1) + 0.05 * rng.random(particles)
    light = np.exp(-0.5 * ((x - 0.1) / 1.0) ** 2)
    ir[[0, 1]] = np.nan
    light[-1] = np.nan
    return {"ir": ir, "joist": joist, "light": light}


def plot_fusion_panel(fusion: str = "sum", ir_weight: float = 1.0, joist_weight: float = 1.0, light_weight: float = 1.0, normalize: str = "max"):
    """:func:`plot_fusion` of :func:`example_weights` with a weight table; returns the figure."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3))
    plot_fusion(example_weights(), fusion, {"ir": ir_weight, "joist": joist_weight, "light": light_weight}, normalize, ax=ax)
    fig.tight_layout()
    return fig


class FusionPanel(_Panel):
    """Widgets over :func:`plot_fusion_panel`: fusion rule, normalization and the three sensor weights."""

    def __init__(self, fusion="sum", ir_weight=1.0, joist_weight=1.0, light_weight=1.0, normalize="max"):
        w = _widgets()
        from msslam_teach.localization.fusion import NORMALIZE, RULES

        s = _slider_style()
        c = {"fusion": w.Dropdown(options=list(RULES), value=fusion, description="fusion rule", style=s["style"]),
             "normalize": w.Dropdown(options=list(NORMALIZE), value=normalize, description="normalize", style=s["style"]),
             "ir_weight": w.FloatSlider(value=ir_weight, min=0.0, max=3.0, step=0.1, description="IR weight", **s),
             "joist_weight": w.FloatSlider(value=joist_weight, min=0.0, max=3.0, step=0.1, description="joist weight", **s),
             "light_weight": w.FloatSlider(value=light_weight, min=0.0, max=3.0, step=0.1, description="light weight", **s)}
        self.controls = c
        self._finish([w.HBox([w.VBox([c["fusion"], c["normalize"]]), w.VBox([c["ir_weight"], c["joist_weight"], c["light_weight"]])])])

    def parameters(self) -> dict:
        return {k: v.value for k, v in self.controls.items()}

    def draw(self, **params):
        if self.view is None:
            self.view = FusionView()
        return self.view.update(**params).figure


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


def failure_runs(sensors=SLAM_SENSORS, fail_step: int = 32, recover_step: int | None = None, seed: int = 0, particles: int = 100,
                 run_slam=run_slam) -> dict:
    """The runs :func:`plot_failure_run` draws (same arguments), ``{label: BookRun}``, without drawing them.

    ``run_slam`` may be a caching stand-in with the same signature (the twins share runs that way).
    """
    sensors = _sensor_tuple(sensors)
    last = None if recover_step is None or recover_step < 0 else int(recover_step)
    if last is not None and last < int(fail_step):
        raise ValueError(f"recover_step ({recover_step!r}) must be >= fail_step ({fail_step!r}) or None")
    name = config_name(sensors)
    runs = {f"{name}, no failure": run_slam(sensors, seed=seed, particles=particles)}
    runs[f"{name}, IR fails at {fail_step}"] = run_slam(sensors, seed=seed, particles=particles, failures={"ir": (int(fail_step), None)})
    if last is not None:
        runs[f"{name}, IR fails at {fail_step}, back after {last}"] = run_slam(sensors, seed=seed, particles=particles, failures={"ir": (int(fail_step), last)})
    return runs


class FailurePanel(_Panel):
    """Widgets over :func:`plot_failure_run`: sensor toggles, failure step, the step the sensor returns, seed."""

    def __init__(self, sensors=SLAM_SENSORS, fail_step=32, recover_step=-1, seed=0):
        w = _widgets()
        sensors = _sensor_tuple(sensors)
        s = _slider_style()
        c = {name: w.Checkbox(value=name in sensors, description=name, indent=False, layout=w.Layout(width="7em")) for name in SLAM_SENSORS}
        c["fail_step"] = w.IntSlider(value=fail_step, min=1, max=62, description="IR fails at step", **s)
        c["recover_step"] = w.IntSlider(value=-1 if recover_step is None else recover_step, min=-1, max=63, description="IR back after (-1: never)", **s)
        c["seed"] = w.IntSlider(value=seed, min=0, max=30, description="seed", **s)
        self.controls = c
        self.runs = None
        self._finish([w.HBox([c[n] for n in SLAM_SENSORS]), w.HBox([w.VBox([c["fail_step"], c["recover_step"]]), c["seed"]])])

    def parameters(self) -> dict:
        c = self.controls
        rec = c["recover_step"].value
        return {"sensors": tuple(n for n in SLAM_SENSORS if c[n].value), "fail_step": c["fail_step"].value,
                "recover_step": None if rec < c["fail_step"].value else rec, "seed": c["seed"].value}

    def draw(self, **params):
        # the runs without the return step are the same for every return step: remembered, not rerun
        self.runs = failure_runs(**params, run_slam=_shared_run)
        n = len(self.runs)
        views = self.__dict__.setdefault("_views", {})
        if n not in views:
            views[n] = FailureView(columns=n)
        self.view = views[n]
        return self.view.update(self.runs).figure


def failure_panel(**kw) -> FailurePanel:
    return FailurePanel(**kw)


class RunPlayer(_Panel):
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
        step = w.IntSlider(value=T - 1, min=0, max=T - 1, step=int(every), description="step (0-based)", continuous_update=False,
                           style={"description_width": "9em"}, layout=w.Layout(width="30em"))
        self.play = w.Play(value=T - 1, min=0, max=T - 1, step=int(every), interval=int(interval), description="play")
        w.jslink((self.play, "value"), (step, "value"))
        self.controls = {"step": step}
        self._finish([w.HBox([self.play, step])])

    def parameters(self) -> dict:
        return {"step": self.controls["step"].value}

    def draw(self, step: int):
        if self.view is None:
            self.view = RunView(self.run.world or "default")
        T = self.run.estimates.shape[0]
        return self.view.update(self.run, step=int(step), title=f"{self.title}, step {int(step) + 1} of {T}", name=f"{self.title}, whole run").figure


def run_player(run: BookRun, **kw) -> RunPlayer:
    """The live player of a run (see :class:`RunPlayer`); :func:`run_animation` is its kernel-free twin."""
    return RunPlayer(run, **kw)


def plot_kidnap_run(threshold: float = 0.6, consecutive: int = 2, rule: str = "product", map_feature_weight: float = 3.0, seed: int = 0,
                    kidnap=(60, 28)):
    """The kidnapped-robot run of Fig. C.3 with the detector's settings; returns ``fig, BookRun``."""
    run = kidnap_run(threshold, consecutive, rule, map_feature_weight, seed, kidnap)
    return plot_kidnap(run), run


def kidnap_run(threshold: float = 0.6, consecutive: int = 2, rule: str = "product", map_feature_weight: float = 3.0, seed: int = 0,
               kidnap=(60, 28)) -> BookRun:
    """The run :func:`plot_kidnap_run` draws (same arguments), without drawing it."""
    from msslam_teach.localization.kidnap import FeatureMissConfig

    cfg = FeatureMissConfig(threshold=float(threshold), patience=int(consecutive), rule=rule, map_feature_weight=float(map_feature_weight))
    return run_slam(("ir", "joist", "light", "compass"), seed=seed, kidnap=tuple(kidnap), kidnap_config=cfg, name="kidnap")


class KidnapPanel(_Panel):
    """Widgets over :func:`plot_kidnap_run`: threshold, consecutive steps, recovery rule, map-feature weight, seed."""

    def __init__(self, threshold=0.6, consecutive=2, rule="product", map_feature_weight=3.0, seed=0):
        w = _widgets()
        s = _slider_style()
        c = {"threshold": w.FloatSlider(value=threshold, min=0.05, max=0.95, step=0.05, description="threshold", **s),
             "consecutive": w.IntSlider(value=consecutive, min=1, max=8, description="consecutive steps", **s),
             "rule": w.Dropdown(options=["product", "sum"], value=rule, description="recovery map", style=s["style"]),
             "map_feature_weight": w.FloatSlider(value=map_feature_weight, min=0.0, max=6.0, step=0.5, description="map feature weight", **s),
             "seed": w.IntSlider(value=seed, min=0, max=30, description="seed", **s)}
        self.controls = c
        self.run = None
        self._finish([w.HBox([w.VBox([c["threshold"], c["consecutive"], c["rule"]]), w.VBox([c["map_feature_weight"], c["seed"]])])])

    def parameters(self) -> dict:
        return {k: v.value for k, v in self.controls.items()}

    def draw(self, **params):
        self.run = kidnap_run(**params)
        if self.view is None:
            self.view = KidnapView()
        return self.view.update(self.run).figure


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
    key = (_sensor_tuple(sensors), _hashable(kw))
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
    text = (f"FastSLAM with {_sensor_words(run.sensors)}, {fusion} rule, {int(particles)} particles, seed {seed}. "
            f"Left: the position error at each of the {T} steps (solid blue line; dashed dark orange: heading error), "
            f"MSE {m['mse']:.2f} square inches, largest error {m['max_error']:.2f} in. Right: the room with the true path (solid green), "
            f"the estimate (dashed blue) and the final particle cloud (purple dots, spread {_spread(run.particles[-1]):.1f} in)")
    if "ir" in run.sensors:
        text += f", with the heaviest particle's {marks} IR landmarks (black crosses)"
    return text + "."


def slam_frame(ir: bool = True, joist: bool = True, light: bool = True, fusion: str = "product", particles: int = 100, seed: int = 1,
               ir_weight: float = 1.0, joist_weight: float = 1.0, light_weight: float = 1.0, ir_sigma: float = 1.0, encoder_sigma: float = 1.0):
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
        [toggle("ir", "IR (distance)"), toggle("joist", "joist"), toggle("light", "light"),
         select("fusion", ("product", "sum"), "fusion rule", texts=("product (library default)", "sum (thesis)")),
         slider("particles", (10, 100, 1000), "particles", default=100, fmt="{:,}")],
        fixed={"seed": int(seed), "ir_weight": 1.0, "joist_weight": 1.0, "light_weight": 1.0, "ir_sigma": 1.0, "encoder_sigma": 1.0},
        title="FastSLAM run",
    )


def describe_fusion(view: "FusionView", fusion: str, light_weight: float, normalize: str) -> str:
    share = view.share
    best = int(np.nanargmax(share))
    return (f"Bar chart over 8 particles p0 to p7: each sensor's weight (IR red with slanted hatching, joist brown dotted, light gold "
            f"cross-hatched; the IR sensor has no opinion, NaN, on p0 and p1, the light sensor on p7) and the fused share (black) "
            f"under the {fusion} rule with light weight {light_weight:g}, normalization {normalize}. "
            f"The fused share is largest on p{best} ({share[best]:.0%}); p0 gets {share[0]:.0%} and p7 {share[-1]:.0%}.")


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
        [select("fusion", RULES, "fusion rule", default="sum"), select("normalize", NORMALIZE, "normalize", default="max"),
         slider("light_weight", (0.0, 1.0, 3.0), "light weight", default=1.0)],
        fixed={"ir_weight": 1.0, "joist_weight": 1.0},
        title="Fusing the sensors' weights",
        jobs=1,  # 30 bar charts draw in a few seconds here, sooner than a process pool starts
    )


def describe_failure(runs: dict) -> str:
    parts = []
    for label, run in runs.items():
        m = run.metrics
        err = f"MSE before the failure {m['mse_before']:.2f}, after it {m['mse_after']:.2f} square inches" if "mse_after" in m else f"MSE {m['mse']:.2f} square inches"
        parts.append(f"{label}: {err}, final particle spread {_spread(run.particles[-1]):.1f} in")
    return ("Columns of runs, each the room with the true path (solid green), the estimate (dashed blue), the final particles (purple dots) "
            "and a red X where the IR scanner failed, above its position error with the time without the scanner shaded. " + "; ".join(parts) + ".")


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
        [toggle("joist", "joist", default=False), toggle("light", "light", default=False),
         slider("recover_step", (39, 47, 55), "IR back after step", default=47, fmt="{:d}")],
        fixed={"fail_step": int(fail_step), "seed": int(seed), "particles": 100},
        title="A sensor fails and comes back",
    )


def describe_kidnap(run: BookRun) -> str:
    m, mon = run.metrics, run.monitor
    cfg = mon.config
    k = run.kidnap[0]
    dets = list(mon.detections)
    found = (f"detected {m['steps_to_detect']:g} steps after the kidnapping" if m.get("detected") else "the kidnapping is never detected")
    back = (f"the error is back under 5 in after {m['steps_to_converge']:g} steps" if m.get("recovered") else "the filter does not find the robot again")
    return (f"Kidnapped robot, detector threshold {cfg.threshold:g}, {cfg.patience} consecutive steps, recovery map by {cfg.rule}. "
            f"(A) the room with the particles at step {dets[0] if dets else k}, (B) the whole run with the true path (solid green, with the jump "
            f"at step {k}) and the estimate (dashed blue), MSE {m['mse']:.1f} square inches; (C) the feature ratio per step (blue dots) "
            f"against the dashed threshold, with detections at steps {', '.join(map(str, dets)) or 'none'} (dotted red). "
            f"{m.get('false_alarms', 0)} false alarms; {found}; {back}.")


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
        [slider("threshold", (0.3, 0.6, 0.9), "threshold", default=0.6),
         slider("consecutive", (1, 2, 4), "consecutive steps", default=2),
         select("rule", ("product", "sum"), "recovery map", default="product")],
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
    text = (f"{label or run.name} after step {step + 1} of {T}: left, the position error so far (solid blue), now {err[step]:.1f} in, "
            f"largest so far {err[: step + 1].max():.1f} in; right, the true path (solid green) and the estimate (dashed blue) so far, "
            f"the particle cloud (purple dots, spread {_spread(run.particles[step]):.1f} in)")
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

    twin = Twin(draw, [player("step", len(steps), "step", texts=[f"{s + 1} / {T}" for s in steps])], title=title or f"FastSLAM, {run.name}, step by step", jobs=1)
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
        return (f"{title}, after step {s + 1} of {T}. Left: the room with the true path (solid green), the estimate (dashed blue) and "
                f"the particle cloud (purple dots, spread {_spread(run.particles[s]):.1f} in). Right: the position error so far, now "
                f"{run.errors[s]:.1f} in." + (" " + " ".join(said) if said else ""))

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
