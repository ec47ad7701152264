"""The FastSLAM chapters' figures and widget panels (``msslam_teach.experiments.book_runs``, ``msslam_teach.slam.book_runs``, ``msslam_teach.viz.slam_plots``, ``msslam_teach.viz.slam_panels``).

Each plotting function is called with values and its drawing checked
against the numbers it was given; each panel is driven by setting widget
values, and must redraw with those values. The runs are short on purpose
(few particles) so the file stays quick; speed itself is benchmarked
elsewhere.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from msslam_teach.experiments import book_runs as br
from msslam_teach.experiments import run_experiment
from msslam_teach.metrics import position_errors, trajectory_metrics
from msslam_teach.slam import book_runs as sbr
from msslam_teach.slam.experiments import KIDNAP, TABLES, THESIS
from msslam_teach.viz import slam_panels as spanels
from msslam_teach.viz import slam_plots as sp
from msslam_teach.world import builtin_map


def _span(patch):
    """(x0, x1) of an axvspan (a Rectangle in current matplotlib)."""
    return patch.get_x(), patch.get_x() + patch.get_width()


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def ir_run():
    return br.run_slam(("ir",), seed=2, particles=30)


@pytest.fixture(scope="module")
def kidnap_run():
    return br.run_slam(("ir", "joist", "light", "compass"), seed=0, particles=60, kidnap=KIDNAP, name="kidnap")


# -- running ------------------------------------------------------------------------
def test_run_slam_is_the_library_run(ir_run):
    """The book's run is the library's run: same seed, same estimates and metrics."""
    exp = next(e for e in TABLES["6.1"] if e.name == "distance")
    lib = run_experiment(exp, seed=2, particles=30)
    assert np.array_equal(ir_run.estimates, lib.estimates)
    assert ir_run.metrics["mse"] == pytest.approx(lib.metrics["mse"])
    assert ir_run.metrics["mse"] == pytest.approx(trajectory_metrics(ir_run.estimates, ir_run.truth)["mse"])
    assert np.allclose(ir_run.errors, position_errors(ir_run.estimates, ir_run.truth))


def test_history_keeps_every_step(ir_run):
    T = ir_run.estimates.shape[0]
    assert len(ir_run.particles) == T == len(ir_run.landmarks) == len(ir_run.scans)
    assert all(p.shape == (30, 3) for p in ir_run.particles)
    # the clouds are copies: they differ over time, and the last one is the filter's final cloud
    assert not np.array_equal(ir_run.particles[0], ir_run.particles[-1])
    assert np.array_equal(ir_run.particles[-1], ir_run.slam.particles.poses)
    last = ir_run.slam.sensors["ir"].maps.landmarks(int(np.argmax(ir_run.slam.particles.log_w)))
    assert np.array_equal(ir_run.landmarks[-1], last)
    assert len(ir_run.landmarks[-1]) >= 3


def test_history_passes_everything_to_a_movie_recorder():
    from msslam_teach.viz import MapView, Recorder

    movie = Recorder(mode="movie", every=10)
    view = movie.subscribe(MapView(builtin_map("default")))
    run = br.run_slam(("joist",), seed=1, particles=20, recorder=movie)
    assert len(movie.frames) == int(np.ceil(run.estimates.shape[0] / 10))
    assert np.array_equal(view.data["particles"][-1], run.particles[-1])
    assert len(view.data["estimate"]) == run.estimates.shape[0]
    # one store: the run's clouds are the recorder's history, not a second copy
    T = run.estimates.shape[0]
    assert len(movie.history["particles"]) == T and all(a is b for a, b in zip(run.particles, movie.history["particles"]))
    assert len(movie.history["log_weights"]) == T and movie.history["landmarks"][0].shape == (0, 2)
    # a recorder used again keeps both runs; each run gets only its own steps
    again = br.run_slam(("joist",), seed=2, particles=20, recorder=movie)
    assert len(movie.history["particles"]) == 2 * T and len(again.particles) == T
    assert all(a is b for a, b in zip(again.particles, movie.history["particles"][T:]))
    assert not np.array_equal(again.particles[-1], run.particles[-1])


def test_run_slam_knobs_reach_the_filter():
    run = br.run_slam("ir,light", seed=0, particles=25, fusion="sum", sensor_weights={"light": 2.5}, encoder_sigma=2.0, ir_sigma=2.0)
    cfg = run.slam.config
    assert cfg.particles == 25 and cfg.fusion == "sum"
    assert cfg.sensor_weights["light"] == 2.5
    assert cfg.motion.encoder_sigma == 2.0
    assert cfg.landmarks.range_sigma == pytest.approx(3.0)
    assert set(run.slam.sensors) == {"ir", "light"}
    assert run.name == "ir+light"


def test_run_slam_rejects_bad_input():
    with pytest.raises(ValueError, match="sonar"):
        br.run_slam(("ir", "sonar"))
    with pytest.raises(ValueError, match="twice"):
        br.run_slam(("ir", "ir"))
    with pytest.raises(ValueError, match="particles"):
        br.run_slam(("ir",), particles=0)
    assert sbr.config_name(()) == "none" and sbr.config_name("none") == "none"


def test_plot_architecture_names_real_library_code():
    import msslam_teach.slam.fastslam as fastslam_module
    from msslam_teach.localization import fusion
    from msslam_teach.slam.sensors import SlamSensor

    fig = sp.plot_architecture()
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    for _who, what, code in sbr.FLOW:
        assert what in texts and code in texts
    # every method the flow names exists in the library
    assert callable(fastslam_module.FastSLAM.predict) and callable(fastslam_module.FastSLAM.resample)
    assert callable(SlamSensor.log_weight) and callable(SlamSensor.update) and callable(fusion.fuse_log)
    assert [w for w, _, _ in sbr.FLOW].count("sensor") == 2


# -- paths, errors, tables ---------------------------------------------------------------
def test_plot_error_draws_the_errors(ir_run):
    ax = sp.plot_error(ir_run, shade=(10, 20))
    line = ax.get_lines()[0]
    assert np.allclose(line.get_ydata(), ir_run.errors)
    assert f"{ir_run.metrics['mse']:.2f}" in ax.get_title()
    spans = [p for p in ax.patches]
    assert len(spans) == 1
    x0, x1 = _span(spans[0])
    assert x0 == pytest.approx(9.5) and x1 == pytest.approx(20.5)


def test_plot_path_up_to_a_step(ir_run):
    ax = sp.plot_path(ir_run, step=20)
    lines = {l.get_label(): l for l in ax.get_lines()}
    assert len(lines["truth"].get_xdata()) == 21
    assert np.allclose(lines["estimate"].get_xdata(), ir_run.estimates[:21, 0])
    assert np.allclose(lines["particles"].get_xdata(), ir_run.particles[20][:, 0])
    assert len(lines["landmarks"].get_xdata()) == len(ir_run.landmarks[20])
    with pytest.raises(ValueError, match="step"):
        sp.plot_path(ir_run, step=500)


def test_plot_configurations_titles_quote_both_figures(ir_run):
    none = br.run_slam((), seed=2, particles=10, name="none")
    fig = sp.plot_configurations({"distance": ir_run, "none": none}, THESIS["6.1"])
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert any(f"{ir_run.metrics['mse']:.2f}" in t and "thesis 10.50" in t for t in titles)
    assert any("thesis 64.84" in t for t in titles)
    assert sum(1 for ax in fig.axes if ax.axison) == 4
    with pytest.raises(ValueError):
        sp.plot_configurations({})


def _fake_table():
    return {
        "rows": {
            "a": {
                "label": "Config A",
                "sensors": ["ir"],
                "thesis": {"mse": 10.5},
                "summary": {
                    "mse": {"n": 3, "mean": 2.0, "median": 2.0, "ci_low": 1.0, "ci_high": 3.0},
                    "max_error": {"n": 3, "mean": 4.0, "median": 4.0, "ci_low": 3.0, "ci_high": 5.0},
                },
                "values": {"mse": [1.0, 2.0, 3.0], "max_error": [3.0, 4.0, 5.0]},
            },
            "b": {
                "label": "Config B",
                "sensors": [],
                "thesis": {},
                "summary": {
                    "mse": {"n": 3, "mean": 20.0, "median": 19.0, "ci_low": 15.0, "ci_high": 25.0},
                    "max_error": {"n": 3, "mean": 9.0, "median": 9.0, "ci_low": 8.0, "ci_high": 10.0},
                },
                "values": {"mse": [16.0, 19.0, 25.0], "max_error": [8.0, 9.0, 10.0]},
            },
        },
        "comparisons": [{"a": "a", "b": "b", "metric": "mse", "mean": -18.0, "ci_low": -22.0, "ci_high": -14.0, "p_value": 0.01, "ratio": 10.0}],
    }


def test_table_frame_and_plot_table():
    res = _fake_table()
    frame = sp.table_frame(res)
    assert list(frame.index) == ["Config A", "Config B"]
    assert frame.loc["Config A", "mse mean"] == 2.0
    assert frame.loc["Config A", "mse 95% CI"] == "[1.00, 3.00]"
    assert frame.loc["Config A", "mse thesis"] == 10.5
    assert np.isnan(frame.loc["Config B", "mse thesis"])
    assert frame.loc["Config B", "sensors"] == "none"
    comp = sp.comparison_frame(res)
    assert comp.loc[0, "mean a - b"] == -18.0 and comp.loc[0, "95% CI"] == "[-22.00, -14.00]"
    ax = sp.plot_table(res, "mse")
    # the first row is drawn on top (y = 1): its seeds, its mean, the thesis' diamond
    pts = [l for l in ax.get_lines() if l.get_marker() == "o"]
    assert np.allclose(sorted(pts[0].get_xdata()), [1.0, 2.0, 3.0])
    diamonds = [l for l in ax.get_lines() if l.get_marker() == "D"]
    assert len(diamonds) == 1 and diamonds[0].get_xdata()[0] == 10.5 and diamonds[0].get_ydata()[0] == 1
    assert [t.get_text() for t in ax.get_yticklabels()] == ["Config B", "Config A"]
    with pytest.raises(ValueError, match="mse_after"):
        sp.plot_table(res, "mse_after")


# -- landmarks and association ------------------------------------------------------------
def test_plot_landmarks_ellipses_match_covariances(ir_run):
    from matplotlib.collections import EllipseCollection

    slam = ir_run.slam
    maps = slam.sensors["ir"].maps
    p = int(np.argmax(slam.particles.log_w))
    ax = sp.plot_landmarks(slam, particle=p, sigma=2.0)
    coll = [c for c in ax.collections if isinstance(c, EllipseCollection)][0]
    valid = maps.valid[p]
    assert len(coll.get_offsets()) == valid.sum()
    # width = 2 * 2σ along the major axis
    big = np.sqrt(np.linalg.eigvalsh(maps.cov[p][valid])[:, 1])
    assert np.allclose(np.sort(coll._widths * 2), np.sort(4 * big))
    assert f"{valid.sum()} landmarks" in ax.get_title()
    with pytest.raises(ValueError, match="particle"):
        sp.plot_landmarks(slam, particle=999)
    joist_only = br.run_slam(("joist",), seed=0, particles=10)
    with pytest.raises(ValueError, match="IR"):
        sp.plot_landmarks(joist_only.slam)


def test_plot_association_follows_the_two_thresholds():
    from msslam_teach.slam.landmarks import LandmarkConfig, LandmarkMaps, points_to_observations

    pose = np.array([0.0, 0.0, 0.0])
    maps = LandmarkMaps(2, LandmarkConfig(match_distance=5.0, new_distance=8.0))
    maps.observe(np.zeros((2, 3)), points_to_observations([[30.0, 0.0], [0.0, 40.0]]))
    # 2 in from the first landmark (match), 6.5 in from the second (ignored), far from both (new)
    z = points_to_observations([[32.0, 0.0], [0.0, 46.5], [40.0, 40.0]])
    ax, decision = sp.plot_association(maps, pose, z)
    assert decision["match"].tolist() == [0, -1, -1]
    assert decision["new"].tolist() == [False, False, True]
    labels = ax.get_legend_handles_labels()[1]
    assert {"match", "ignored", "new landmark", "landmarks", "robot"} <= set(labels)


def test_plot_landmark_counts(ir_run):
    ax = sp.plot_landmark_counts(ir_run)
    assert np.array_equal(ax.get_lines()[0].get_ydata(), [len(m) for m in ir_run.landmarks])


# -- fusion ----------------------------------------------------------------------------------
def test_plot_fusion_shares_are_the_library_fusion():
    from msslam_teach.localization.fusion import fuse

    w = sp.example_weights()
    assert np.isnan(w["ir"][:2]).all() and np.isnan(w["light"][-1])
    for rule in ("sum", "product", "mean", "median"):
        ax, share = sp.plot_fusion(w, rule, {"light": 2.0})
        ref = fuse(w, rule, {"light": 2.0}, "max")
        assert np.allclose(share, ref / np.nansum(ref))
        assert share.sum() == pytest.approx(1.0)
        plt.close(ax.figure)
    ax, _ = sp.plot_fusion(w, "sum")
    assert sum(t.get_text() == "NaN" for t in ax.texts) == 3


def test_fusion_panel_redraws_with_widget_values():
    panel = spanels.fusion_panel(fusion="sum")
    assert panel.redraws == 1
    for widget in panel.controls.values():
        if hasattr(widget, "continuous_update"):
            assert widget.continuous_update is False
    panel.controls["fusion"].value = "product"
    panel.controls["light_weight"].value = 0.0
    assert panel.redraws == 3
    assert panel.parameters()["fusion"] == "product" and panel.parameters()["light_weight"] == 0.0
    assert "product" in panel.figure.axes[0].get_title()
    # the panel's output holds exactly the latest figure, as a PNG
    assert len(panel.output.outputs) == 1 and "image/png" in panel.output.outputs[0]["data"]
    assert "'light': 0.0" in panel.figure.axes[0].get_title()


def test_slam_panel_reruns_the_filter():
    panel = spanels.slam_panel(particles=20, seed=3)
    assert panel.redraws == 1 and panel.run.slam.config.particles == 20
    assert all(w.continuous_update is False for w in panel.controls.values() if hasattr(w, "continuous_update"))
    panel.controls["light"].value = False
    assert panel.run.sensors == ("ir", "joist")
    panel.controls["fusion"].value = "sum"
    panel.controls["particles"].value = 40
    panel.controls["joist_weight"].value = 2.0
    assert panel.redraws == 5
    run = panel.run
    assert run.slam.config.fusion == "sum" and run.slam.config.particles == 40
    assert run.slam.config.sensor_weights["joist"] == 2.0
    # the panel draws what plot_slam would draw with the same values
    fig, again = spanels.plot_slam(**panel.parameters())
    assert np.array_equal(again.estimates, run.estimates)
    with pytest.raises(ValueError, match="fusion"):
        spanels.slam_panel(fusion="max")


# -- robustness ---------------------------------------------------------------------------------
def test_plot_failure_shades_each_runs_window():
    fail = br.run_slam(("ir", "joist"), seed=0, particles=20, failures={"ir": (30, 40)})
    plain = br.run_slam(("ir", "joist"), seed=0, particles=20)
    fig = sp.plot_failure({"fails": fail, "plain": plain})
    err_fail, err_plain = fig.axes[2], fig.axes[3]
    x0, x1 = _span(err_fail.patches[0])
    assert x0 == pytest.approx(29.5) and x1 == pytest.approx(40.5)
    assert not err_plain.patches
    assert f"{fail.metrics['mse_after']:.2f}" in err_fail.get_title()
    crosses = [l for l in fig.axes[0].get_lines() if l.get_label() == "sensor fails"]
    assert np.allclose([crosses[0].get_xdata()[0], crosses[0].get_ydata()[0]], fail.truth[30, :2])
    # the failed sensor sent nothing in its window, and came back after it
    assert all(s.get("ir") is None for s in fail.scans[30:41])
    assert fail.scans[41].get("ir") is not None


def test_plot_failure_run_and_panel():
    fig, runs = spanels.plot_failure_run(("ir",), fail_step=20, recover_step=30, seed=1, particles=15)
    assert len(runs) == 3
    labels = list(runs)
    assert runs[labels[0]].failures == {} and runs[labels[1]].failures == {"ir": (20, None)} and runs[labels[2]].failures == {"ir": (20, 30)}
    with pytest.raises(ValueError, match="recover_step"):
        spanels.plot_failure_run(("ir",), fail_step=20, recover_step=10)
    panel = spanels.failure_panel(sensors=("ir",), fail_step=20, recover_step=-1, seed=1)
    assert panel.redraws == 1 and len(panel.runs) == 2
    panel.controls["recover_step"].value = 35
    assert panel.redraws == 2 and len(panel.runs) == 3
    panel.controls["joist"].value = True
    assert all(r.sensors == ("ir", "joist") for r in panel.runs.values())
    # a return step before the failure means "never"
    panel.controls["recover_step"].value = 5
    assert panel.parameters()["recover_step"] is None and len(panel.runs) == 2


def test_feature_ratio_and_kidnap_figures(kidnap_run):
    mon = kidnap_run.monitor
    assert kidnap_run.metrics["detected"]
    ax = sp.plot_feature_ratio(mon.ratios, mon.config.threshold, mon.detections, KIDNAP[0])
    assert np.allclose(ax.get_lines()[0].get_ydata(), mon.ratios, equal_nan=True)
    fig = sp.plot_kidnap(kidnap_run)
    first = [d for d in mon.detections if d >= KIDNAP[0]][0]
    assert f"step {first}" in fig.axes[0].get_title()
    cloud = [l for l in fig.axes[0].get_lines() if l.get_label() == "particles"][0]
    assert np.allclose(cloud.get_xdata(), kidnap_run.particles[first][:, 0])
    with pytest.raises(ValueError, match="kidnap"):
        sp.plot_kidnap(br.run_slam(("joist",), seed=0, particles=10))


def test_recovery_map_is_the_library_map(kidnap_run):
    from msslam_teach.sensing.base import GridSpec
    from msslam_teach.slam.robustness import recovery_map

    first = [d for d in kidnap_run.monitor.detections if d >= KIDNAP[0]][0]
    ax, prob = sp.plot_recovery_map(kidnap_run)
    cfg = kidnap_run.monitor.config
    ref = recovery_map(kidnap_run.slam, kidnap_run.scans[first], GridSpec.for_world(kidnap_run.world), cfg.rule, sensors=cfg.map_sensors)
    assert np.allclose(prob, ref / ref.sum())
    # the true position after the kidnapping is a likely cell of the map
    x, y = kidnap_run.truth[first, :2].astype(int)
    assert prob[y, x] > np.median(prob)
    with pytest.raises(ValueError, match="step"):
        sp.plot_recovery_map(kidnap_run, step=10_000)


def test_kidnap_panel_uses_the_detector_settings():
    panel = spanels.kidnap_panel(threshold=0.6, consecutive=2)
    assert panel.run.monitor.config.threshold == 0.6
    panel.controls["consecutive"].value = 4
    panel.controls["rule"].value = "sum"
    cfg = panel.run.monitor.config
    assert cfg.patience == 4 and cfg.rule == "sum" and panel.redraws == 3
    # a stricter detector never fires earlier
    strict = spanels.plot_kidnap_run(threshold=0.6, consecutive=4)[1].monitor.detections
    loose = spanels.plot_kidnap_run(threshold=0.6, consecutive=1)[1].monitor.detections
    assert loose and (not strict or strict[0] >= loose[0])


# -- following a joist ---------------------------------------------------------------------
def test_joist_leg_is_the_bottom_leg():
    run = br.run_slam((), seed=0, particles=5)
    on = sbr.joist_leg(run.world, run.truth)
    steps = np.flatnonzero(on)
    # the default route's last leg, (90, 10) -> (10, 10), runs on the joist at y = 9..11
    assert steps.size >= 14
    assert np.all(np.abs(run.truth[steps, 1] - 10.0) < 1.0)
    assert np.all(np.abs(np.cos(run.truth[steps, 2]) + 1.0) < 1e-2)
    shifted = sbr.shifted_joists("default", 8.0)
    assert shifted.joists.offset == builtin_map("default").joists.offset + 8.0
    assert not sbr.joist_leg(shifted, run.truth).any()
    # the geometry is the joist layout's own: shifted moves the pattern across the joists, near widens is_joist, parallel reads the angle
    from msslam_teach.world.joists import JoistLayout

    j = JoistLayout(spacing=16.0, width=2.0, offset=1.0, angle=np.pi / 2)  # joists along y: the test coordinate is x
    x, y = np.linspace(-40.0, 40.0, 801), np.full(801, 7.0)
    assert np.array_equal(j.shifted(3.0).is_joist(x, y), j.is_joist(x + 3.0, y)) and j.shifted(3.0).offset == 4.0
    assert np.array_equal(j.near(x, y, 0.0), j.is_joist(x, y))
    # the joist at x in [-1, 1): 0.4 in beyond either edge is near within 0.5 in, not within 0.3 in; 5 in away is not near
    px, py = np.array([1.4, -1.4, 5.0]), np.zeros(3)
    assert j.near(px, py, 0.5).tolist() == [True, True, False] and j.near(px, py, 0.3).tolist() == [False, False, False]
    assert j.parallel(np.array([np.pi / 2, -np.pi / 2, 0.0, np.pi / 2 + 0.2])).tolist() == [True, True, False, False]


def test_track_errors_split_the_error(ir_run):
    te = sbr.track_errors(ir_run)
    assert np.allclose(np.hypot(te[:, 0], te[:, 1]), ir_run.errors)
    fake = sbr.BookRun("f", (), 0, {}, np.array([[1.0, 2.0, 0.0]]), np.array([[0.0, 0.0, np.pi / 2]]), None)
    # heading +y: the 2 in along y is along-track, the 1 in along +x is to the right (negative)
    assert np.allclose(sbr.track_errors(fake), [[2.0, -1.0]])


def test_joist_following_on_a_joist_beats_shifted_joists():
    frame = br.joist_following(seeds=[0, 1], sensors_list=(("joist",),))
    assert list(frame.columns) == ["sensors", "seed", "on_joist", "shifted", "difference"]
    assert len(frame) == 2
    assert np.allclose(frame["difference"], frame["on_joist"] - frame["shifted"])
    # with the joist under the leg the joist-only filter holds the cross-track error far tighter
    assert frame["on_joist"].mean() < 0.5 * frame["shifted"].mean()
    ax = sp.plot_joist_following({"a": br.run_slam(("joist",), seed=0, particles=20)})
    assert len(ax.patches) >= 14


# -- §6.3 and EKF-SLAM --------------------------------------------------------------------------
def test_ekf_comparison_and_two_hypotheses(ir_run):
    from msslam_teach.slam.ekf_slam import two_hypothesis_case

    ekf = br.run_ekf_slam(seed=2)
    assert ekf.metrics["mse"] == pytest.approx(trajectory_metrics(ekf.estimates, ekf.truth)["mse"])
    fig = sp.plot_ekf_comparison(ekf, ir_run)
    assert f"{ekf.metrics['mse']:.2f}" in fig.axes[0].get_title()
    assert np.allclose(fig.axes[2].get_lines()[0].get_ydata(), ekf.errors)
    marks = [l for l in fig.axes[0].get_lines() if l.get_label().startswith("landmarks")][0]
    assert len(marks.get_xdata()) == len(ekf.slam.landmarks)
    with pytest.raises(ValueError, match="EKF"):
        sp.plot_ekf_comparison(ir_run, ir_run)
    case = two_hypothesis_case(rng=0)
    ax = sp.plot_two_hypotheses(case)
    # the histogram holds all the particle weight, and the Gaussians sit between the joists
    heights = np.array([p.get_height() for p in ax.patches if p.get_height() > 0 and p.get_width() == 0.5])
    assert heights.sum() * 0.5 == pytest.approx(1.0)
    lo, hi = sorted(case["modes"])
    assert lo + 2 < case["gaussian_mean"] < hi - 2


def test_plot_training_panels():
    from types import SimpleNamespace

    from msslam_teach.learning import Bin1DEncoding, TrainConfig, fit_joist_map, uniform_samples

    world = builtin_map("default")
    data = uniform_samples(world, 300, np.random.default_rng(0))
    joist_map, train, _ = fit_joist_map(data, Bin1DEncoding(world.size, angle=0.0), TrainConfig(seed=0, max_epochs=5))
    a = run_experiment(TABLES["6.1"][1], seed=0, particles=10).result
    b = run_experiment(TABLES["6.1"][3], seed=0, particles=10).result
    result = SimpleNamespace(ir_only=a, with_map=b, samples=data, joist_map=joist_map, train=train, metrics={"map_accuracy": 0.5})
    fig = sp.plot_training(result)
    assert len([ax for ax in fig.axes if ax.get_title()]) == 4
    d = fig.axes[3]
    assert np.allclose(d.get_lines()[0].get_ydata(), position_errors(a.estimates, a.truth))
    drawn = [l for l in fig.axes[0].get_lines() if l.get_label().startswith("drawn")]
    assert sum(len(l.get_xdata()) for l in drawn) == 300
    assert "50%" in fig.axes[1].get_title()
