"""Figures and widget panels of the particle-filter chapter and appendix A1."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from msslam_teach.viz import pf_panels as pp


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def test_prediction_spread_figures():
    _, known = pp.plot_prediction_spread(steps=8, particles=400, heading_known=True)
    _, gyro = pp.plot_prediction_spread(steps=8, particles=400, gyro_sigma=0.05)
    assert np.allclose(known[-1].y, 50.0)  # Alg. 8: the cloud stays on the line
    assert gyro[-1].y.std() > 1.0  # Alg. 9: heading noise bends it
    assert abs(known[-1].x.mean() - 50.0) < 0.5  # 8 steps of 5 in from x = 10


def test_pf_panel_widgets_drive_the_run():
    panel = pp.pf_panel(particles=60)
    assert panel.redraws == 1 and panel.result.metrics["mse"] < 10
    for w in panel.controls.values():
        if hasattr(w, "continuous_update"):
            assert w.continuous_update is False
    panel.controls["ir"].value = False
    panel.controls["joist"].value = False
    panel.controls["light"].value = False
    panel.controls["compass"].value = False
    assert panel.redraws == 5
    assert panel.result.metrics["mse"] > 10  # no sensor: the cloud drifts like dead reckoning
    panel.controls["resampler"].value = "residual"
    panel.controls["interval"].value = 3
    assert panel.result.extras["algorithm"].config.resampler == "residual"
    assert panel.result.extras["algorithm"].config.resampling.interval == 3


def test_plot_pf_run_and_bad_values():
    fig, axes, result = pp.plot_pf_run(sensors=("ir",), particles=50, seed=2)
    assert len(axes) == 2 and result.estimates.shape == (64, 3)
    with pytest.raises(ValueError, match="gyro"):
        pp.plot_pf_run(sensors=("gyro",))
    with pytest.raises(ValueError, match="resampler"):
        pp.plot_pf_run(resampler="lottery")
    with pytest.raises(ValueError, match="particles"):
        pp.run_pf(particles=0)


def test_unknown_start_snapshots_and_movie():
    snaps = pp.snapshots((0, 20, None), seed=0, unknown_start=True)
    assert [s["step"] for s in snaps] == [0, 20, 63]
    err = snaps[0]["errors"]
    assert err[0] > 10 and err[20] < 5  # spread out at first, found by step 20
    axes = pp.plot_snapshots(snaps)
    assert len(axes) == 3
    rec = pp.convergence_movie(seed=1, steps=6)
    assert len(rec.frames) == 7  # the initial cloud and one frame per step
    first, last = rec.frames[0][0]["particles"][-1], rec.frames[-1][0]["particles"][-1]
    assert np.std(first[:, 0]) > 2 * np.std(last[:, 0])


def test_light_turn_figures_and_panel():
    before, after = pp.light_scan_pair(72.0)
    _, turn = pp.plot_cross_covariance(before, after)
    assert abs(turn - 72.0) < 5.0
    panel = pp.light_turn_panel()
    assert abs(panel.result["scan_turn_deg"] - 72.0) < 5.0
    panel.controls["turn_deg"].value = 120.0
    assert panel.redraws == 2 and abs(panel.result["scan_turn_deg"] - 120.0) < 5.0
    tracked = panel.result["tracked"]
    assert abs(np.degrees(tracked["true_turn"] - tracked["estimate"])) < 5.0
    with pytest.raises(ValueError, match="turn_deg"):
        pp.plot_light_turn(turn_deg=400.0)
