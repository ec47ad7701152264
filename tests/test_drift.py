"""The dead-reckoning drift figure and panel of the introduction chapter."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from msslam_teach.viz.drift import drift_panel, drift_runs, plot_drift


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def test_no_noise_means_no_drift():
    truth, est, err = drift_runs(encoder_sigma=0.0, gyro_sigma=0.0, runs=2)
    assert est.shape == (2,) + truth.shape
    assert np.allclose(err, 0.0, atol=1e-9)


def test_drift_grows_with_the_noise_and_the_seed_repeats():
    _, _, small = drift_runs(encoder_sigma=0.2, gyro_sigma=0.001, runs=4)
    _, _, large = drift_runs(encoder_sigma=2.0, gyro_sigma=0.02, runs=4)
    _, _, again = drift_runs(encoder_sigma=2.0, gyro_sigma=0.02, runs=4)
    assert large[:, -1].mean() > 3 * small[:, -1].mean()
    assert np.array_equal(large, again)
    # error accumulates: the second half of the route is worse than the first steps
    assert large[:, -10:].mean() > large[:, :10].mean()


def test_plot_draws_one_line_per_run():
    fig, (ax_map, ax_err), err = plot_drift(runs=3)
    assert err.shape[0] == 3
    # map: truth + 3 runs (+ wall lines); error axes: 3 runs + the mean
    assert len(ax_err.lines) == 4
    (mean,) = [line for line in ax_err.lines if line.get_label() == "mean of 3 runs"]
    assert np.allclose(mean.get_ydata(), err.mean(axis=0))
    fig, (_, ax_err5), err5 = plot_drift(runs=5)
    assert len(ax_err5.lines) == 6


def test_runs_are_the_simulated_dead_reckoning_runs():
    # drift_runs skips the scans; the runs must still be simulate_run's, bit for bit
    from msslam_teach.experiments.simulate import simulate_run
    from msslam_teach.simconfig import NoiseConfig

    truth, est, err = drift_runs(encoder_sigma=1.5, gyro_sigma=0.01, runs=2, seed=4)
    for k in range(2):
        r = simulate_run("default", sensors=(), seed=4 + k, method="deadreckoning", noise=NoiseConfig(encoder_sigma=1.5, gyro_sigma=0.01))
        assert np.array_equal(r.estimates, est[k])
        assert np.array_equal(r.truth, truth)


def test_bad_runs_and_noise_are_value_errors():
    with pytest.raises(ValueError, match="runs"):
        drift_runs(runs=0)
    with pytest.raises(ValueError, match="encoder_sigma"):
        plot_drift(encoder_sigma=-1.0)


def test_panel_redraws_on_change():
    panel = drift_panel(runs=2)
    assert panel.redraws == 1 and panel.errors.shape[0] == 2
    assert all(c.continuous_update is False for c in panel.controls.values())
    before = panel.errors.copy()
    panel.controls["encoder_sigma"].value = 2.5
    assert panel.redraws == 2
    assert not np.array_equal(before, panel.errors)
    panel.controls["runs"].value = 3
    assert panel.redraws == 3 and panel.errors.shape[0] == 3
    # one figure, redrawn in place: three path lines now, and the PNG shown follows
    fig = panel.figure
    assert len(fig.path_lines) == 3 and len(fig.ax_err.lines) == 4
    shown = panel.output.outputs[0]["data"]["image/png"]
    panel.controls["runs"].value = 1
    assert len(fig.path_lines) == 1 and panel.output.outputs[0]["data"]["image/png"] != shown
