"""Twins and live panels of the chapter *Gaussian filters* (msslam_teach.viz.kalman_panels)."""

from __future__ import annotations

import itertools

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from msslam_teach.viz import kalman_panels as kp
from msslam_teach.viz.twin import Twin, select, slider

PAGE_BUDGET = 4_000_000


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def kf1d():
    twin = kp.kf1d_twin()
    twin.frames()
    return twin


@pytest.fixture(scope="module")
def ekf_small():
    """The EKF twin's drawing function over the extremes of each control (8 of its 24 frames)."""
    twin = Twin(
        kp.draw_ekf_frame,
        [
            slider("landmarks", (1, 11), "landmarks", default=11),
            slider("noise_scale", (0.5, 2.0), "noise", default=0.5),
            select("r_factor", (1.0, 0.1), "filter assumes", default=1.0),
        ],
        fixed={"runs": 20, "seed": 0},
        title="EKF localization",
        jobs=1,
    )
    twin.frames()
    return twin


def test_twin_grids_are_what_they_claim():
    kf = kp.kf1d_twin()
    assert [c.name for c in kf.controls] == ["encoder_sigma", "reading_sigma"]
    assert kf.combinations() == [{"encoder_sigma": e, "reading_sigma": r} for e, r in itertools.product(kp.KF1D_ENCODER, kp.KF1D_READING)]
    assert kf.combinations()[kf.default_index] == {"encoder_sigma": 1.0, "reading_sigma": 1.0}  # the thesis' §3.3 noise
    ekf = kp.ekf_twin()
    assert [c.name for c in ekf.controls] == ["landmarks", "noise_scale", "r_factor"]
    assert len(ekf.combinations()) == 4 * 3 * 2
    assert ekf.controls[2].values == (1.0, 0.1) and "over-confident" in ekf.controls[2].texts[1]
    assert ekf.combinations()[ekf.default_index] == {"landmarks": 11, "noise_scale": 1.0, "r_factor": 1.0}
    for twin in (kf, ekf):
        caption = twin.caption()
        assert "Precomputed" in caption and "Held fixed" in caption


def _frames_by(twin):
    return {tuple(sorted(p.items())): f for p, f in zip(twin.combinations(), twin.frames())}


@pytest.mark.parametrize("which", ["kf1d", "ekf_small"])
def test_every_control_changes_the_frame(which, request):
    twin = request.getfixturevalue(which)
    frames = _frames_by(twin)
    for c in twin.controls:
        for combo in twin.combinations():
            if combo[c.name] != c.values[0]:
                continue
            other = dict(combo, **{c.name: c.values[-1]})
            a, b = frames[tuple(sorted(combo.items()))], frames[tuple(sorted(other.items()))]
            assert a.png != b.png, f"{c.name} does not change the frame at {combo}"
            assert a.alt != b.alt


def test_alt_texts_are_specific(kf1d, ekf_small):
    for p, f in zip(kf1d.combinations(), kf1d.frames()):
        assert f"encoder σ {p['encoder_sigma']:g} in" in f.alt and f"reading σ {p['reading_sigma']:g} in" in f.alt
        assert "K∞ = " in f.alt and "±2σ band" in f.alt
    for p, f in zip(ekf_small.combinations(), ekf_small.frames()):
        assert ("one corner landmark" if p["landmarks"] == 1 else f"{p['landmarks']} corner landmarks") in f.alt
        assert ("R ÷ 10" in f.alt) == (p["r_factor"] == 0.1)
        assert "NEES" in f.alt and "band" in f.alt


def test_over_confident_frames_say_so(ekf_small):
    for p, f in zip(ekf_small.combinations(), ekf_small.frames()):
        if p["r_factor"] == 0.1 and p["landmarks"] == 11:
            assert "over-confident" in f.alt and "above the band" in f.alt
        if p["r_factor"] == 1.0 and p["landmarks"] == 11:
            assert "inside the band" in f.alt


def test_twins_fit_the_page_budget(kf1d, ekf_small):
    # the EKF twin's 24 frames, estimated from 8 of them (base64 adds a third)
    per_frame = np.mean([len(f.png) for f in ekf_small.frames()]) * 4 / 3
    ekf_estimate = 24 * per_frame + 8 * 2000  # plus the alt texts and markup
    assert kf1d.size + ekf_estimate < PAGE_BUDGET
    assert kf1d.size < 1_000_000


def test_kf1d_panel_redraws_in_place():
    panel = kp.kf1d_panel()
    assert panel.redraws == 1 and all(c.continuous_update is False for c in panel.controls.values())
    shown = panel.output.outputs[0]["data"]["image/png"]
    gain = panel.result["gain_inf"]
    panel.controls["reading_sigma"].value = 4.0
    assert panel.redraws == 2 and panel.output.outputs[0]["data"]["image/png"] != shown
    assert panel.result["gain_inf"] < gain  # a noisier reading earns a smaller gain
    assert panel.figure.canvas.full_renders == 1  # redrawn over the kept background


def test_ekf_panel_redraws_and_shows_over_confidence():
    panel = kp.ekf_panel(runs=10)
    good = panel.result["check"].overall
    panel.controls["r_factor"].value = 0.1
    assert panel.redraws == 2
    assert panel.result["check"].overall > 3 * good
    panel.controls["landmarks"].value = 2
    assert panel.result["sim"].landmarks.shape == (2, 2)
    assert len(panel.figure.marks.get_xdata()) == 2


def test_static_figures_and_bad_input():
    fig, res = kp.plot_kf1d(encoder_sigma=0.5, reading_sigma=2.0)
    assert res["rms_filter"] < res["rms_reading"]
    fig, res = kp.plot_ekf(landmarks=4, runs=5)
    assert res["sim"].runs == 5 and res["check"].average.shape == (res["sim"].steps + 1,)
    with pytest.raises(ValueError, match="noise_scale"):
        kp.ekf_runs(noise_scale=0.0)
    with pytest.raises(ValueError, match="count"):
        kp.ekf_runs(landmarks=0)


def test_ellipse_outline_is_the_two_sigma_contour():
    cov = np.array([[4.0, 1.0], [1.0, 2.0]])
    seg = kp.ellipse_segments([[1.0, 2.0]], [cov])[0]
    d = seg - [1.0, 2.0]
    m = np.einsum("ni,ij,nj->n", d, np.linalg.inv(cov), d)
    assert np.allclose(m, 4.0)
