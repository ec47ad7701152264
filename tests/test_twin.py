"""The twin machinery (msslam_teach.viz.twin): grids, frames, alt text, the page block."""

from __future__ import annotations

import json
import re

import matplotlib.pyplot as plt
import numpy as np
import pytest

from msslam_teach.viz import twin as tw


def draw_line(slope=1.0, dashed=False, colour="C0"):
    """A figure whose pixels depend on every argument."""
    fig, ax = plt.subplots(figsize=(3, 2))
    x = np.linspace(0, 1, 20)
    ax.plot(x, slope * x, "--" if dashed else "-", color=colour)
    ax.set_ylim(-3, 3)
    return fig, float(slope)


def draw_movie(slope=1.0):
    figs = []
    for k in range(3):
        fig, _ = draw_line(slope * (k + 1))
        figs.append((fig, f"slope {slope * (k + 1):g}"))
    return figs


def _twin(**kw):
    return tw.Twin(
        draw_line,
        [
            tw.slider("slope", (-2.0, 0.5, 2.0), "slope", default=0.5),
            tw.toggle("dashed", "dashed line", default=False),
            tw.select("colour", ("C0", "C3"), "colour", texts=("blue", "red")),
        ],
        describe=lambda v, r: f"a line of slope {r[1]:g}",
        title="a line",
        jobs=1,
        **kw,
    )


def test_grid_is_the_full_product_in_frame_order():
    t = _twin()
    combos = t.combinations()
    assert len(combos) == 3 * 2 * 2
    assert combos[0] == {"slope": -2.0, "dashed": False, "colour": "C0"}
    assert combos[1] == {"slope": -2.0, "dashed": False, "colour": "C3"}  # last control fastest
    for k, c in enumerate(combos):
        assert t.index(**c) == k
    assert t.default_index == t.index(slope=0.5, dashed=False, colour="C0") == 4


def test_every_control_changes_the_frame_and_alt_text_is_specific():
    t = _twin()
    frames = t.frames()
    assert len(frames) == 12
    assert len({f.png for f in frames}) == 12
    assert frames[t.index(slope=2.0, dashed=True, colour="C3")].alt == "a line of slope 2"
    assert all(f.png[:8] == b"\x89PNG\r\n\x1a\n" and f.width == 240 and f.height == 160 for f in frames)


def test_parallel_frames_equal_serial_frames():
    serial = _twin().frames()
    parallel = tw.Twin(
        draw_line, [tw.slider("slope", (-2.0, 0.5, 2.0)), tw.toggle("dashed", default=False), tw.select("colour", ("C0", "C3"))], jobs=2
    ).frames()
    assert [f.png for f in serial] == [f.png for f in parallel]


def test_page_block_offers_only_built_values_and_degrades_without_script():
    t = _twin()
    html = t.html()
    data = json.loads(re.search(r'<script type="application/json" class="msslam-twin-data">(.*?)</script>', html).group(1))
    assert data["sizes"] == [3, 2, 2]
    assert data["frames"][t.default_index] is None  # the default frame is the <img> itself
    assert sum(f is not None for f in data["frames"]) == 11
    assert re.search(r'<input type="range" id="([^"]+)" data-control="0" min="0" max="2" step="1" value="1"', html)
    # every control has a label bound to it
    for cid in re.findall(r'id="(twin-[0-9a-f]+-c\d+)"', html):
        assert f'<label for="{cid}">' in html
    assert 'class="msslam-twin-controls"' in html and "hidden>" in html  # shown by the script only
    assert "need JavaScript" in html
    assert "slope ∈ {-2, 0.5, 2}" in t.caption() and "(12 runs)" in t.caption()
    assert 'alt="a line of slope 0.5"' in html


def test_player_frames_and_caption():
    t = tw.Twin(draw_movie, [tw.slider("slope", (1.0, -1.0)), tw.player("step", 3)], title="lines", jobs=1)
    frames = t.frames()
    assert len(frames) == 6
    assert [f.alt for f in frames[:3]] == ["slope 1", "slope 2", "slope 3"]
    assert t.index(slope=-1.0, step=2) == 5
    html = t.html()
    assert 'data-action="play"' in html and 'data-action="next"' in html and 'data-action="prev"' in html
    assert "3 frames each" in t.caption()
    bad = tw.Twin(draw_movie, [tw.slider("slope", (1.0,)), tw.player("step", 4)], jobs=1)
    with pytest.raises(ValueError, match="3 frames, the player expects 4"):
        bad.frames()


def test_bad_definitions_are_refused():
    with pytest.raises(ValueError, match="default 3 is not among"):
        tw.slider("x", (1, 2), default=3)
    with pytest.raises(ValueError, match="at most one player control, and it comes last"):
        tw.Twin(draw_line, [tw.player("step", 2), tw.slider("slope", (1.0,))])
    with pytest.raises(ValueError, match="also controls"):
        tw.Twin(draw_line, [tw.slider("slope", (1.0,))], fixed={"slope": 2.0})
    with pytest.raises(ValueError, match="unique"):
        tw.Twin(draw_line, [tw.slider("slope", (1.0,)), tw.slider("slope", (2.0,))])
    with pytest.raises(TypeError, match="must return a matplotlib Figure"):
        tw.Twin(lambda slope: 3, [tw.slider("slope", (1.0,))], jobs=1).frames()


def test_panel_is_live_outside_the_build_and_the_twin_inside(monkeypatch):
    monkeypatch.delenv(tw.BUILD_ENV, raising=False)
    made = []
    assert tw.panel(lambda: made.append("live") or "LIVE", lambda: made.append("twin") or "TWIN") == "LIVE"
    monkeypatch.setenv(tw.BUILD_ENV, "1")
    assert tw.panel(lambda: made.append("live") or "LIVE", lambda: made.append("twin") or "TWIN") == "TWIN"
    assert made == ["live", "twin"]  # neither side is built when it is not shown


def test_palette_png_is_smaller_than_plain():
    fig, _ = draw_line(1.0)
    import io

    plain = io.BytesIO()
    fig.savefig(plain, format="png", dpi=80)
    small, w, h = tw.png_bytes(fig, dpi=80)
    plt.close(fig)
    assert len(small) < 0.8 * len(plain.getvalue())
