"""Kernel-free twins and fast views of the FastSLAM chapters (7 and 8): ``msslam_teach.viz.slam_panels`` and ``msslam_teach.viz.slam_plots``.

Each twin's grid is checked against what its caption claims; every control
must change the frame it selects (PNG bytes compared); the alt texts carry
the numbers of the run they describe; frames of one twin share one pixel
size (the page swaps them in one <img>); the page budget holds on an
estimate from sampled frames. The fast views are checked against a full
redraw pixel for pixel, and the Fig. 6.3 flow against the filter's code.
Runs use few particles where the twin's value does not matter, so the file
stays quick; the real pages are checked by the book build's tests.
"""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from msslam_teach.experiments import book_runs as br
from msslam_teach.slam import book_runs as sbr
from msslam_teach.viz import slam_panels as spanels
from msslam_teach.viz import slam_plots as sp
from msslam_teach.viz.twin import Frame

BOOK = Path(__file__).resolve().parents[1] / "book"
PAGE_BUDGET = 4_000_000


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def ir_run():
    return br.run_slam(("ir",), seed=0, particles=20, name="distance")


def _png_size(png: bytes) -> tuple[int, int]:
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")


def _check_frame(fr) -> Frame:
    assert isinstance(fr, Frame)
    assert (fr.width, fr.height) == _png_size(fr.png)
    assert len(fr.alt) > 80
    return fr


# -- the grids ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "make, names, sizes",
    [
        (spanels.slam_twin, ["ir", "joist", "light", "fusion", "particles"], [2, 2, 2, 2, 3]),
        (spanels.fusion_twin, ["fusion", "normalize", "light_weight"], [5, 2, 3]),
        (spanels.failure_twin, ["joist", "light", "recover_step"], [2, 2, 3]),
        (spanels.kidnap_twin, ["threshold", "consecutive", "rule"], [3, 3, 2]),
    ],
)
def test_twin_grids_are_what_their_captions_say(make, names, sizes):
    twin = make()
    assert [c.name for c in twin.controls] == names
    assert [len(c.values) for c in twin.controls] == sizes
    assert len(twin.combinations()) == int(np.prod(sizes))
    cap = twin.caption()
    assert f"({int(np.prod(sizes))} runs)" in cap and "Held fixed" in cap
    for c in twin.controls:
        assert c.label in cap and all(t in cap for t in c.texts)
    # the drawing function takes every control and every fixed setting
    params = inspect.signature(twin.draw).parameters
    assert set(names) | set(twin.fixed) <= set(params)


def test_slam_twin_values_teach_the_section():
    twin = spanels.slam_twin(seed=1)
    c = {k.name: k for k in twin.controls}
    assert c["particles"].values == (10, 100, 1000) and c["particles"].value == 100
    assert c["fusion"].values == ("product", "sum") and c["fusion"].value == "product"
    assert all(c[s].value is True for s in ("ir", "joist", "light"))
    assert twin.fixed["seed"] == 1 and twin.fixed["encoder_sigma"] == 1.0
    # the default frame is the chapter's default run
    assert twin.combinations()[twin.default_index] == {"ir": True, "joist": True, "light": True, "fusion": "product", "particles": 100}


# -- every control changes the frame -------------------------------------------------------
def test_slam_frame_every_control_changes_the_figure():
    base = dict(ir=True, joist=True, light=True, fusion="product", particles=10, seed=1)
    ref = _check_frame(spanels.slam_frame(**base))
    for key, value in (("ir", False), ("joist", False), ("light", False), ("fusion", "sum"), ("particles", 100)):
        other = _check_frame(spanels.slam_frame(**{**base, key: value}))
        assert other.png != ref.png, key
        assert other.alt != ref.alt, key
        assert (other.width, other.height) == (ref.width, ref.height)
    run = br.slam_run(("ir", "joist", "light"), "product", particles=10, seed=1)
    assert f"MSE {run.metrics['mse']:.2f} square inches" in ref.alt
    assert "10 particles" in ref.alt and "product rule" in ref.alt and "IR landmarks" in ref.alt
    none = spanels.slam_frame(**{**base, "ir": False, "joist": False, "light": False})
    assert "no sensors" in none.alt and "landmarks" not in none.alt


def test_with_one_sensor_the_fusion_rule_gives_the_same_run():
    """What the chapter tells the reader about the twin's fusion control."""
    for sensors in (("ir",), ("light",), ()):
        a = br.slam_run(sensors, "product", particles=15, seed=3)
        b = br.slam_run(sensors, "sum", particles=15, seed=3)
        assert np.array_equal(a.estimates, b.estimates)
    a = br.slam_run(("ir", "joist", "light"), "product", particles=15, seed=3)
    b = br.slam_run(("ir", "joist", "light"), "sum", particles=15, seed=3)
    assert not np.array_equal(a.estimates, b.estimates)


def test_fusion_frame_every_control_changes_the_figure():
    from msslam_teach.localization.fusion import fuse

    ref = _check_frame(spanels.fusion_frame("weighted", "max", 1.0))  # the sensor table acts in the weighted sum and the product
    for kw in (
        {"fusion": "sum"},
        {"fusion": "product"},
        {"fusion": "mean"},
        {"fusion": "median"},
        {"normalize": "none"},
        {"light_weight": 0.0},
        {"light_weight": 3.0},
    ):
        other = _check_frame(spanels.fusion_frame(**{"fusion": "weighted", "normalize": "max", "light_weight": 1.0, **kw}))
        assert other.png != ref.png, kw
        assert (other.width, other.height) == (ref.width, ref.height)
    # the alt text quotes the library's fused shares
    w = sp.example_weights()
    fused = fuse(w, "product", {"ir": 1.0, "joist": 1.0, "light": 0.0}, "max")
    share = fused / np.nansum(fused)
    best = int(np.nanargmax(share))
    alt = spanels.fusion_frame("product", "max", 0.0).alt
    assert f"largest on p{best} ({share[best]:.0%})" in alt and "product rule with light weight 0" in alt


def test_failure_frame_every_control_changes_the_figure():
    base = dict(joist=False, light=False, recover_step=47, particles=20)
    ref = _check_frame(spanels.failure_frame(**base))
    for key, value in (("joist", True), ("light", True), ("recover_step", 39)):
        other = _check_frame(spanels.failure_frame(**{**base, key: value}))
        assert other.png != ref.png and other.alt != ref.alt, key
        assert (other.width, other.height) == (ref.width, ref.height)
    runs = br.failure_runs(("ir",), 32, 47, 0, 20)
    assert len(runs) == 3
    for label in runs:
        assert label in ref.alt
    back = runs["ir, IR fails at 32, back after 47"]
    assert f"after it {back.metrics['mse_after']:.2f} square inches" in ref.alt


def test_kidnap_frame_every_control_changes_the_figure():
    ref = _check_frame(spanels.kidnap_frame(0.6, 2, "product"))
    run = br.kidnap_run(0.6, 2, "product")
    assert f"MSE {run.metrics['mse']:.1f} square inches" in ref.alt
    assert ", ".join(map(str, run.monitor.detections)) in ref.alt
    seen = {ref.png}
    for kw in ({"threshold": 0.3}, {"consecutive": 4}, {"rule": "sum"}):
        other = _check_frame(spanels.kidnap_frame(**{"threshold": 0.6, "consecutive": 2, "rule": "product", **kw}))
        assert other.png not in seen, kw
        assert (other.width, other.height) == (ref.width, ref.height)
        seen.add(other.png)
    # a low threshold fires before the kidnapping: the alt text says how often
    low = br.kidnap_run(0.3, 1, "product")
    assert low.metrics["false_alarms"] > 0
    assert f"{low.metrics['false_alarms']} false alarms" in spanels.kidnap_frame(0.3, 1, "product").alt


def test_page_budget_from_sampled_frames():
    """Bytes each chapter's twins add, estimated from frames that differ most (base64 adds a third)."""
    samples = {
        "slam": (48, [spanels.slam_frame(particles=p, ir=i) for p, i in ((10, False), (1000, True))]),
        "fusion": (24, [spanels.fusion_frame("product", "none", 3.0)]),
        "failure": (12, [spanels.failure_frame(joist=True, light=True, recover_step=55, particles=20)]),
        "kidnap": (18, [spanels.kidnap_frame(0.3, 1, "sum")]),
    }
    est = {k: n * max(len(f.png) for f in frames) * 4 / 3 for k, (n, frames) in samples.items()}
    # chapter 7 also holds a 33-frame animation, chapter 8 two recorder movies (about 30 frames in all)
    anim = 33 * len(sp.RunView().update(br.run_slam(("ir",), seed=0, particles=20), step=40).fast.frame("x").png) * 4 / 3
    assert est["slam"] + est["fusion"] + anim < PAGE_BUDGET
    assert est["failure"] + est["kidnap"] + 30 * 40_000 < PAGE_BUDGET


# -- the animations ------------------------------------------------------------------------
def test_animation_steps():
    assert spanels.animation_steps(64, 2) == list(range(0, 64, 2)) + [63]
    assert spanels.animation_steps(10, 3) == [0, 3, 6, 9]
    assert spanels.animation_steps(5, 10) == [0, 4]
    with pytest.raises(ValueError, match="every"):
        spanels.animation_steps(10, 0)


def test_run_animation_plays_the_run_and_keeps_the_backend(ir_run):
    plt.switch_backend("svg")  # stands in for the notebook's inline backend
    try:
        twin = spanels.run_animation(ir_run, every=8, label="IR only")
        assert matplotlib.get_backend().lower() == "svg"
    finally:
        plt.switch_backend("agg")
    steps = spanels.animation_steps(64, 8)
    frames = twin.frames()
    assert len(frames) == len(steps) == len(twin.player.values)
    assert twin.player.texts[-1] == "64 / 64"
    assert len({f.png for f in frames}) == len(frames)
    assert len({(f.width, f.height) for f in frames}) == 1
    for s, f in zip(steps, frames):
        assert f"after step {s + 1} of 64" in f.alt and f"now {ir_run.errors[s]:.1f} in" in f.alt
        assert f"{len(ir_run.landmarks[s])} IR landmarks" in f.alt
    assert "frames" in twin.caption() and str(len(steps)) in twin.caption()


def test_movie_twin_alt_texts_follow_the_recorded_run():
    from msslam_teach.viz import ErrorView, MapView, Recorder

    movie = Recorder(mode="movie", every=16, figsize=(2.5, 2.5))
    movie.subscribe(MapView(br.load_map("default")))
    movie.subscribe(ErrorView())
    run = br.run_slam(("ir", "joist"), seed=0, particles=15, failures={"ir": (32, None)}, recorder=movie)
    plt.close("all")
    twin = spanels.movie_twin(movie, run, "IR fails", events={32: "The IR scanner is silent."})
    frames = twin.frames()
    assert len(frames) == len(movie.frames) == 4
    for k, f in enumerate(frames):
        s = min((k + 1) * 16, 64)
        assert f"after step {s} of 64" in f.alt and f"now {run.errors[s - 1]:.1f} in" in f.alt
        assert ("The IR scanner is silent." in f.alt) == (s - 1 >= 32)
    other = br.run_slam(("ir",), seed=0, particles=15, name="short", kidnap=None)
    with pytest.raises(ValueError, match="cover"):
        spanels.movie_twin(movie, sbr.BookRun("x", (), 0, {}, other.estimates[:80].repeat(2, axis=0), other.truth.repeat(2, axis=0), None), "x")


# -- the fast views -------------------------------------------------------------------------
def _full(view):
    view.fast.invalidate()
    return view.fast.rgb()


def test_blitted_frames_equal_a_full_redraw(ir_run):
    """The cached background plus the changing artists is pixel for pixel a full draw."""
    view = sp.RunView()
    view.update(ir_run, step=5)
    view.fast.rgb()
    for step in (20, 40, 63):
        view.update(ir_run, step=step, title=f"step {step}")
        fast = view.fast.rgb()
        assert np.array_equal(fast, _full(view))
    draws = view.fast.full_draws
    view.update(ir_run, step=10)
    view.fast.rgb()
    assert view.fast.full_draws == draws  # same run: the background was reused
    fusion = sp.FusionView().update("sum")
    fusion.fast.rgb()
    fusion.update("product", light_weight=0.0, normalize="none")
    assert np.array_equal(fusion.fast.rgb(), _full(fusion))


def test_views_show_the_run(ir_run):
    view = sp.RunView().update(ir_run, step=30, shade=(10, 20))
    err = view.error
    assert np.allclose(err.line.get_ydata(), ir_run.errors[:31])
    assert view.error.ax.get_ylim()[1] == sp.nice_top(ir_run.errors.max() * 1.1)
    assert np.allclose(view.path.cloud.get_xdata(), ir_run.particles[30][:, 0])
    assert len(view.path.landmarks.get_xdata()) == len(ir_run.landmarks[30])
    assert err.spans[0].get_visible() and not err.spans[1].get_visible()
    assert err.spans[0].get_x() == pytest.approx(9.5) and err.spans[0].get_width() == pytest.approx(11)
    assert f"{ir_run.metrics['mse']:.2f}" in err.title.get_text()
    with pytest.raises(ValueError, match="step"):
        view.update(ir_run, step=64)
    with pytest.raises(ValueError, match="columns"):
        sp.FailureView(columns=2).update({"a": ir_run})


def test_nice_top_ladder():
    assert [sp.nice_top(v) for v in (0.3, 1.0, 1.2, 2.5, 7.0, 10.0, 11.0, 140.0)] == [1.0, 1.0, 2.0, 5.0, 10.0, 10.0, 20.0, 200.0]
    assert sp.nice_top(float("nan")) == 1.0


def test_live_panels_reuse_their_figure():
    panel = spanels.slam_panel(particles=15, seed=2)
    fig = panel.figure
    panel.controls["light"].value = False
    assert panel.figure is fig and panel.redraws == 2
    assert np.allclose(panel.view.error.line.get_ydata(), panel.run.errors)
    assert panel.output.outputs[0]["data"]["image/png"]
    fusion = spanels.fusion_panel(fusion="sum")
    fig = fusion.figure
    fusion.controls["normalize"].value = "none"
    assert fusion.figure is fig and "weights" in fig.axes[0].get_title()


def test_run_player_steps_through_the_run(ir_run):
    player = spanels.run_player(ir_run, title="IR only")
    assert player.redraws == 1 and player.controls["step"].max == 63
    player.controls["step"].value = 12
    assert player.redraws == 2
    assert len(player.view.path.truth.get_xdata()) == 13
    assert "step 13 of 64" in player.view.path.title.get_text()
    with pytest.raises(ValueError, match="clouds"):
        spanels.run_player(sbr.BookRun("x", (), 0, {}, ir_run.estimates, ir_run.truth, None))


def test_redraw_cases_redraw():
    cases = {name: (make, change) for name, make, change in spanels.REDRAW_CASES}
    assert set(cases) == {"slam_fusion", "slam", "slam_failure", "slam_kidnap"}
    make, change = cases["slam_fusion"]
    panel = make()
    for k in range(3):
        change(panel, k)
    assert panel.redraws == 4


# -- the architecture against the code ----------------------------------------------------------
def test_flow_is_the_filters_step():
    from msslam_teach.slam.fastslam import DEFAULT_ESTIMATE, FastSLAM, FastSLAMConfig

    assert sbr.FLOW == sbr.flow()
    assert sbr.FLOW[-1][2] == f"extract_estimate({DEFAULT_ESTIMATE!r})"
    assert "k-means" not in sbr.FLOW[-1][1].split("(")[0]  # the default is not the thesis' k-means
    assert sbr.flow(FastSLAMConfig(estimate="kmeans"))[-1][2] == "extract_estimate('kmeans')"
    before = sbr.flow(FastSLAMConfig(estimate_before_resampling=True))
    assert [r[2] for r in before[-2:]] == [f"extract_estimate({DEFAULT_ESTIMATE!r})", "FastSLAM.resample"]
    # the core and sensor rows follow FastSLAM.step's calls in order
    src = inspect.getsource(FastSLAM.step)
    calls = {
        "FastSLAM.predict": "self.predict(",
        "SlamSensor.log_weight": "self.weigh(",
        "fuse_log": "fuse_log(",
        "SlamSensor.update": "algo.update(",
        "filter_weights": "filter_weights(",
        "FastSLAM.resample": "self.resample()",
        "extract_estimate": "extract_estimate(",
    }
    positions = []
    for who, _, code in sbr.FLOW:
        if who == "robot":
            continue
        token = calls[code.split(" ")[0].split("(")[0]]
        at = [m.start() for m in re.finditer(re.escape(token), src)]
        assert at, token
        positions.append(at[-1] if token == "extract_estimate(" else at[0])
    assert positions == sorted(positions)
    assert "log_weight(" in inspect.getsource(FastSLAM.weigh)
    table = sbr.flow_table()
    assert table.count("\n") == len(sbr.FLOW) + 1 and f"`extract_estimate({DEFAULT_ESTIMATE!r})`" in table


def test_chapter_7_class_table_names_the_library():
    import msslam_teach.slam.sensors as sensors
    from msslam_teach.slam import FastSLAM

    text = (BOOK / "07_fastslam.md").read_text()
    table = text[text.index("| part (Fig. 6.1) | library |") :]
    table = table[: table.index("\n\n")]
    names = set(re.findall(r"`(\w+)`", table))
    assert {"FastSLAM", "SlamSensor", "IRLandmarkSensor", "ModelSensor", "JoistModel", "LightModel", "ParticleSet"} <= names
    import msslam_teach.localization.particles as particles
    import msslam_teach.sensing as sensing

    for name in names:
        assert any(hasattr(m, name) for m in (sensors, particles, sensing)) or name == FastSLAM.__name__, name
    assert issubclass(sensors.IRLandmarkSensor, sensors.SlamSensor) and issubclass(sensors.ModelSensor, sensors.SlamSensor)


def test_chapters_use_twins_not_jshtml():
    for name in ("07_fastslam.md", "08_sensor_failure.md"):
        text = (BOOK / name).read_text()
        code = "\n".join(re.findall(r"```\{code-cell\}[^\n]*\n(.*?)```", text, flags=re.S))
        # every animation or panel is shown through panel(...): the twin in the book, the widget in Jupyter
        for call in ("fusion_panel(", "slam_panel(", "failure_panel(", "kidnap_panel", "to_jshtml("):
            for line in code.splitlines():
                if call in line and "def " not in line:
                    assert "panel(" in line or "lambda" in line, (name, line)
    ch8 = (BOOK / "08_sensor_failure.md").read_text()
    assert ch8.count("spanels.movie_twin(") == 2 and ch8.count("panel(") >= 4


def test_start_twins_draws_in_the_background_while_building(monkeypatch):
    from msslam_teach.viz.twin import Twin, select

    makers = {"fusion": spanels.fusion_twin}
    monkeypatch.delenv("MSSLAM_BOOK_BUILD", raising=False)
    assert spanels.start_twins(**makers) == makers  # in Jupyter nothing is made
    monkeypatch.setenv("MSSLAM_BOOK_BUILD", "1")

    def pooled():
        return Twin(spanels.fusion_frame, [select("fusion", ("sum", "product"), "fusion rule")], title="f", jobs=2)

    started = spanels.start_twins(pooled=pooled, here=lambda: Twin(spanels.fusion_frame, [select("fusion", ("sum", "mean"), "rule")], title="g", jobs=1))
    twin = started["pooled"]()
    assert isinstance(twin, Twin) and twin._frames is not None
    frames = twin.frames()
    assert [f.png for f in frames] == [spanels.fusion_frame(r).png for r in ("sum", "product")]
    here = started["here"]()
    assert len(here.frames()) == 2 and here.frames()[1].alt != here.frames()[0].alt


def test_twin_frames_share_one_error_scale(ir_run):
    spanels.slam_frame(particles=10, ir=False, joist=False, light=True)
    spanels.slam_frame(particles=10)
    view = spanels._view(sp.RunView, top=spanels.TWIN_ERROR_TOP, head_top=spanels.TWIN_HEADING_TOP)
    assert view.error.ax.get_ylim() == (0.0, spanels.TWIN_ERROR_TOP) and view.error.twin.get_ylim() == (0.0, spanels.TWIN_HEADING_TOP)
    # a run beyond the fixed top gets its own scale rather than a clipped curve
    small = sp.RunView(top=1.0).update(ir_run)
    assert small.error.ax.get_ylim()[1] == sp.nice_top(ir_run.errors.max() * 1.1) > 1.0
