"""Joist-map learning (thesis Ch. 4): data, encodings, network, learned map, errors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from msslam_teach.learning import (
    Bin1DEncoding,
    BinaryEncoding,
    BinEncoding,
    ContinuousEncoding,
    JoistSamples,
    LearnedJoistMap,
    TrainConfig,
    estimate_joist_angle,
    fit_joist_map,
    lawnmower_path,
    make_encoding,
    path_samples,
    split_indices,
    train_network,
    uniform_samples,
)
from msslam_teach.learning.data import path_waypoints
from msslam_teach.learning.experiments import EXPERIMENTS, balanced_accuracy, constant_map_accuracy, get_experiment, joist_crossings, near_mask, sign_accuracy
from msslam_teach.world.builtin import builtin_map

SIZE = (100.0, 100.0)


# --- encodings -------------------------------------------------------------------------


def test_encoding_widths_match_the_thesis():
    assert ContinuousEncoding(SIZE).width == 2
    assert BinaryEncoding(SIZE).width == 14  # 7 bits per axis for 100 in
    assert BinEncoding(SIZE).width == 200
    assert Bin1DEncoding(SIZE, angle=0.0).width == 100
    assert Bin1DEncoding(SIZE, angle=np.pi / 4).width == 142  # the diagonal spans 141.4 in
    for enc in (ContinuousEncoding(SIZE), BinaryEncoding(SIZE), BinEncoding(SIZE), Bin1DEncoding(SIZE)):
        out = enc.encode(np.array([[3.2, 4.7], [99.9, 0.0]]))
        assert isinstance(out, torch.Tensor) and out.dtype == torch.float32 and out.shape == (2, enc.width)


def test_continuous_scales_to_unit_square():
    out = ContinuousEncoding((100, 50)).encode([[25.0, 50.0], [0.0, 10.0]]).numpy()
    np.testing.assert_allclose(out, [[0.25, 1.0], [0.0, 0.2]])


def test_binary_writes_cell_index_msb_first():
    out = BinaryEncoding(SIZE).encode([[5.5, 100.0], [127 / 2, 64.0]]).numpy()
    # x cell 5 = 0000101, y = 100 folds into the last cell 99 = 1100011
    assert out[0].tolist() == [0, 0, 0, 0, 1, 0, 1, 1, 1, 0, 0, 0, 1, 1]
    # x cell 63 = 0111111, y cell 64 = 1000000
    assert out[1].tolist() == [0, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0]


def test_bin_is_two_one_hots():
    xy = np.array([[0.0, 0.0], [12.3, 45.9], [100.0, 100.0]])
    out = BinEncoding(SIZE).encode(xy).numpy()
    assert out.sum(axis=1).tolist() == [2, 2, 2]
    assert np.flatnonzero(out[1]).tolist() == [12, 100 + 45]
    assert np.flatnonzero(out[2]).tolist() == [99, 199]


def test_bin1d_bins_the_coordinate_across_the_joists():
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 100, (500, 2))
    bin2d = BinEncoding(SIZE).encode(xy).numpy()
    np.testing.assert_array_equal(Bin1DEncoding(SIZE, angle=0.0).encode(xy).numpy(), bin2d[:, 100:])  # y part
    np.testing.assert_array_equal(Bin1DEncoding(SIZE, angle=np.pi / 2).encode(xy).numpy(), bin2d[:, :100])  # x part
    # along a rotated joist line the across coordinate is constant, so the bin is too
    th = np.pi / 4
    t = np.linspace(-20, 20, 9)
    line = np.column_stack([50 + t * np.cos(th), 50 - t * np.sin(th)])  # direction (cos θ, -sin θ)
    bins = Bin1DEncoding(SIZE, angle=th).encode(line).numpy().argmax(axis=1)
    assert len(set(bins.tolist())) == 1


def test_points_outside_the_map_are_rejected():
    for enc in (ContinuousEncoding(SIZE), BinaryEncoding(SIZE), BinEncoding(SIZE), Bin1DEncoding(SIZE)):
        with pytest.raises(ValueError, match="outside the 100 x 100"):
            enc.encode([[50.0, 50.0], [100.5, 3.0]])
        with pytest.raises(ValueError, match="not finite"):
            enc.encode([[np.nan, 3.0]])
        with pytest.raises(ValueError, match="empty"):
            enc.encode(np.zeros((0, 2)))


def test_an_encoding_that_does_not_fit_the_map_size_is_an_error():
    with pytest.raises(ValueError, match="bits=7 .* 200 cells"):
        BinaryEncoding((200, 100), bits=7)
    assert BinaryEncoding((200, 100)).bits == 8
    with pytest.raises(ValueError, match="built for a 120 x 100 in map, but the samples come from a 100 x 100"):
        fit_joist_map(uniform_samples(builtin_map("default"), 50, rng=0), BinEncoding((120, 100)), TrainConfig(max_epochs=1))
    with pytest.raises(ValueError, match="unknown encoding"):
        make_encoding("gray", SIZE)
    with pytest.raises(ValueError, match="joist angle"):
        make_encoding("bin1d", SIZE)


# --- data ------------------------------------------------------------------------------


def test_uniform_samples_follow_alg3_and_the_noise_asked_for():
    world = builtin_map("default")
    clean = uniform_samples(world, 3000, rng=1)
    truth = world.joists.is_joist(clean.xy[:, 0], clean.xy[:, 1])
    np.testing.assert_array_equal(clean.readings, truth.astype(float))
    assert set(np.unique(clean.targets)) == {-1.0, 1.0}
    assert 0.08 < truth.mean() < 0.14  # 2 in of every 18 in is joist
    noisy = uniform_samples(world, 20000, rng=2, pos_noise=1.0, sensor_noise=0.5)
    resid = noisy.readings - world.joists.is_joist(noisy.true_xy[:, 0], noisy.true_xy[:, 1])
    assert abs(resid.std() - 0.5) < 0.02
    inner = (noisy.true_xy > 5).all(axis=1) & (noisy.true_xy < 95).all(axis=1)
    assert abs((noisy.xy - noisy.true_xy)[inner].std() - 1.0) < 0.03
    assert noisy.xy.min() >= 0 and noisy.xy.max() <= 100  # clamped into the room
    again = uniform_samples(world, 20000, rng=2, pos_noise=1.0, sensor_noise=0.5)
    np.testing.assert_array_equal(noisy.xy, again.xy)
    np.testing.assert_array_equal(noisy.readings, again.readings)


def test_path_samples_lie_on_the_route_in_order():
    world = builtin_map("default")
    s = path_samples(world, 2000, rng=0)
    assert s.ordered and len(s) == 2000
    steps = np.hypot(*np.diff(s.true_xy, axis=0).T)
    # the route is 320 in long, sampled evenly by arc length (a step around a corner is a shorter chord)
    assert np.median(steps) == pytest.approx(320 / 1999, abs=1e-9) and steps.max() <= 320 / 1999 + 1e-9
    waypoints = path_waypoints(world, "route")
    np.testing.assert_allclose(s.true_xy[0], waypoints[0])
    np.testing.assert_allclose(s.true_xy[-1], waypoints[-1])
    lanes = lawnmower_path(world, lane_spacing=10, margin=5)
    assert np.allclose(lanes[:2], [[5, 5], [5, 95]]) and np.allclose(lanes[2:4], [[15, 95], [15, 5]])
    with pytest.raises(ValueError, match="outside"):
        path_waypoints(world, [[5, 5], [105, 5]])
    with pytest.raises(ValueError, match="unknown path"):
        path_samples(world, 10, path="spiral")


def test_split_is_a_disjoint_cover():
    sp = split_indices(2000, rng=3)
    assert (len(sp.train), len(sp.val), len(sp.test)) == (1400, 300, 300)
    allidx = np.concatenate([sp.train, sp.val, sp.test])
    assert sorted(allidx.tolist()) == list(range(2000))
    with pytest.raises(ValueError, match="at least 3"):
        split_indices(2)


def test_empty_and_nan_data_are_errors():
    world = builtin_map("default")
    with pytest.raises(ValueError, match="empty data set"):
        uniform_samples(world, 0)
    with pytest.raises(ValueError, match="readings\\[1\\] is not finite"):
        JoistSamples(np.ones((3, 2)), np.ones((3, 2)), np.array([1.0, np.nan, 0.0]), SIZE)
    X = torch.zeros((10, 4))
    t = torch.ones(10)
    t_bad = t.clone()
    t_bad[4] = float("nan")
    with pytest.raises(ValueError, match="training target 4 is nan"):
        train_network((X, t_bad), (X, t))
    with pytest.raises(ValueError, match="validation inputs must be a non-empty"):
        train_network((X, t), (torch.zeros((0, 4)), torch.zeros(0)))
    with pytest.raises(ValueError, match="optimizer"):
        TrainConfig(optimizer="lbfgs")


# --- angle estimate ------------------------------------------------------------------


def test_line_tracking_finds_the_joist_angle_along_the_route():
    world = builtin_map("default")
    s = path_samples(world, 2000, rng=4, pos_noise=0.5, sensor_noise=0.2)
    angle, info = estimate_joist_angle(s.xy, s.readings)
    err = min(angle % np.pi, np.pi - angle % np.pi)
    assert err < np.radians(1.0)  # joists of the default map run along x: θ = 0
    assert info["length"] > 70  # the bottom leg follows the joist at y = 10 for 80 in


def test_line_tracking_on_a_rotated_joist_and_without_one():
    world = builtin_map("rotated")  # 45 degrees
    d = np.array([np.cos(np.pi / 4), -np.sin(np.pi / 4)])
    # drive to a joist, follow it for 30 in, leave
    start = np.array([40.0, 60.0])
    on = start + 0.0
    across = world.joists.across(on[0], on[1]) % world.joists.period
    on = on - (across - 1.0) * np.array([np.sin(np.pi / 4), np.cos(np.pi / 4)])  # centre of a joist
    path = np.array([on - 10 * np.array([1, 1]) / np.sqrt(2), on, on + 30 * d, on + 30 * d + [10, 10]])
    s = path_samples(world, 1500, rng=0, path=path)
    angle, info = estimate_joist_angle(s.xy, s.readings)
    assert abs(angle - np.pi / 4) < np.radians(1.0)
    route = path_samples(world, 2000, rng=0)  # the route only crosses the rotated joists
    with pytest.raises(ValueError, match="never follows a joist"):
        estimate_joist_angle(route.xy, route.readings)


# --- network ---------------------------------------------------------------------------


def _small_problem(seed=0, n=400):
    world = builtin_map("default")
    s = uniform_samples(world, n, rng=seed)
    enc = BinEncoding(world.size)
    X = enc.encode(s.xy)
    sp = split_indices(n, rng=seed)
    return (X[sp.train], s.targets[sp.train]), (X[sp.val], s.targets[sp.val]), (X[sp.test], s.targets[sp.test])


def test_training_is_deterministic_for_a_seed():
    tr, va, te = _small_problem()
    a = train_network(tr, va, te, TrainConfig(max_epochs=6, seed=3))
    b = train_network(tr, va, te, TrainConfig(max_epochs=6, seed=3))
    c = train_network(tr, va, te, TrainConfig(max_epochs=6, seed=4))
    np.testing.assert_array_equal(a.curve, b.curve)
    assert not np.array_equal(a.curve, c.curve)
    assert a.curve.shape == (7, 3) and a.epochs == 6
    assert a.curve[-1, 0] < 0.5 * a.curve[0, 0]  # it learns


def test_backprop_gives_the_autograd_gradients():
    from msslam_teach.learning.network import JoistNet, backprop

    gen = torch.Generator().manual_seed(7)
    for X in (BinEncoding(SIZE).encode(np.random.default_rng(1).uniform(0, 100, (64, 2))), torch.randn(17, 5, generator=gen)):
        net = JoistNet(X.shape[1], 50, generator=gen)
        t = torch.sign(torch.randn(len(X), generator=gen))
        torch.mean((net(X) - t) ** 2).backward()
        mine = backprop(net, X, t)
        for p, g in zip(net.parameters(), mine):
            assert g.shape == p.shape
            torch.testing.assert_close(g, p.grad, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("optimizer", ["sgd", "adam"])
def test_training_follows_torch_optimizers_driven_by_autograd(optimizer):
    # the hand-written backward pass and update must walk the same path as torch.optim with autograd
    from msslam_teach.learning.network import JoistNet

    tr, va, te = _small_problem(n=300)
    cfg = TrainConfig(max_epochs=5, seed=2, batch_size=32, patience=100, optimizer=optimizer)
    ours = train_network(tr, va, te, cfg)
    gen = torch.Generator().manual_seed(2)
    net = JoistNet(tr[0].shape[1], 50, generator=gen)
    if optimizer == "sgd":
        opt = torch.optim.SGD(net.parameters(), lr=cfg.lr, momentum=cfg.momentum)
    else:
        opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    X, t = tr[0], torch.as_tensor(tr[1], dtype=torch.float32)
    for _ in range(5):
        perm = torch.randperm(len(X), generator=gen)
        for start in range(0, len(X), 32):
            idx = perm[start : start + 32]
            opt.zero_grad()
            torch.mean((net(X[idx]) - t[idx]) ** 2).backward()
            opt.step()
    with torch.no_grad():
        ref = float(torch.mean((net(X) - t) ** 2))
    assert ours.curve[5, 0] == pytest.approx(ref, rel=1e-4)
    assert ours.curve[5, 0] < 0.7 * ours.curve[0, 0]


def test_early_stopping_keeps_the_best_weights():
    tr, va, te = _small_problem(n=300)
    rng = np.random.default_rng(0)
    # validation targets that are pure noise: the validation error cannot keep improving
    noise_val = (va[0], torch.as_tensor(rng.choice([-1.0, 1.0], len(va[1])), dtype=torch.float32))
    r = train_network(tr, noise_val, te, TrainConfig(max_epochs=300, patience=5, seed=0, optimizer="adam"))
    assert r.stopped_early and r.epochs < 300
    assert r.epochs - r.best_epoch == 5
    assert r.best_epoch == int(np.argmin(r.curve[: r.epochs + 1, 1]))
    with torch.no_grad():
        val_now = float(torch.mean((r.model(noise_val[0]) - noise_val[1]) ** 2))
    assert val_now == pytest.approx(r.curve[r.best_epoch, 1], rel=1e-5)


def test_tqdm_bar_can_be_shown(capsys):
    tr, va, te = _small_problem(n=100)
    train_network(tr, va, te, TrainConfig(max_epochs=2), progress=True)
    assert "training" in capsys.readouterr().err


# --- learned map ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def learned():
    world = builtin_map("default")
    s = uniform_samples(world, 2000, rng=0)
    lm, result, _ = fit_joist_map(s, BinEncoding(world.size), TrainConfig(max_epochs=40, patience=10, seed=0))
    return world, lm, result


def test_learned_map_predicts_the_default_map(learned):
    world, lm, _ = learned
    g = lm.grid()
    assert g.shape == (100, 100) and g.min() >= -1 and g.max() <= 1
    ys = np.arange(100) + 0.5
    truth = world.joists.is_joist(50.0, ys)
    assert np.mean((g[:, 50] > 0) == truth) >= 0.97
    with pytest.raises(ValueError, match="outside"):
        lm.predict([[101.0, 5.0]])


def test_learned_map_likelihood_agrees_with_the_joist_sensor_model(learned):
    from msslam_teach.io.types import Reading
    from msslam_teach.sensing.joist import JoistModel

    world, lm, _ = learned
    xy = np.array([[30.0, 10.0], [30.0, 20.0], [70.0, 28.0]])  # joist, gap, joist
    lik1 = lm.likelihood(1.0, xy)
    assert lik1[0] > 0.8 and lik1[1] < 0.2 and lik1[2] > 0.8
    lik0 = lm.likelihood(Reading("joist", 0.0, 0.0), xy)
    assert lik0[1] > 0.8 and lik0[0] < 0.2
    model = JoistModel(world, learned=lm)
    poses = np.column_stack([xy, np.zeros(3)])
    np.testing.assert_allclose(model.weight(Reading("joist", 0.0, 1.0), poses), lik1, rtol=1e-6)
    with pytest.raises(ValueError, match="finite"):
        lm.likelihood(float("nan"), xy)
    with pytest.raises(ValueError, match="inputs"):
        LearnedJoistMap(BinaryEncoding(SIZE), lm.model)


# --- experiments bookkeeping -------------------------------------------------------------


def test_every_thesis_figure_has_a_config():
    for fig in ("4.5", "4.6", "4.7", "4.9", "4.10", "4.12", "4.13", "4.14", "4.16", "4.17", "4.19", "4.21", "4.23"):
        assert fig in EXPERIMENTS
    assert get_experiment("4.23").encoding == "bin1d" and get_experiment("4.23").pos_noise == 0.5
    assert get_experiment("4.19").pos_noise == 1.0 and get_experiment("4.21").sensor_noise == 0.5
    assert get_experiment("4.14").map == "rotated" and get_experiment("4.9").map == "tight"
    with pytest.raises(ValueError, match="unknown joist experiment"):
        get_experiment("4.99")
    with pytest.raises(ValueError, match="experiment.encoding"):
        get_experiment("4.7", encoding="onehot")


def test_path_data_train_the_whole_budget_random_data_stop_after_200_epochs():
    for fig in ("4.16", "4.17", "4.19", "4.21", "4.23", "4.23-rotated"):
        exp = get_experiment(fig)
        assert exp.data == "path" and exp.stop_patience == exp.max_epochs == 1000
        assert exp.train_config(seed=3).patience == 1000 and exp.to_dict()["patience"] == 1000
    assert get_experiment("4.23", max_epochs=300).train_config().patience == 300  # follows the budget
    for fig in ("4.5", "4.6", "4.7", "4.9", "4.10", "4.12", "4.13", "4.14"):
        assert get_experiment(fig).stop_patience == 200 == TrainConfig().patience
    assert get_experiment("4.23", patience=40).train_config().patience == 40  # a given patience wins
    assert get_experiment("4.7", data="path").stop_patience == 1000
    with pytest.raises(ValueError, match="train.patience"):
        get_experiment("4.23", patience=0)


def test_accuracy_and_masks():
    truth = np.zeros((4, 4), dtype=bool)
    truth[1] = True
    pred = np.where(truth, 0.5, -0.5)
    pred[0, 0] = 0.2  # one wrong cell
    assert sign_accuracy(pred, truth) == pytest.approx(15 / 16)
    assert balanced_accuracy(pred, truth) == pytest.approx(0.5 * (1 + 11 / 12))
    m = near_mask([[0.5, 0.5]], (4, 4), radius=1.0)
    assert m.sum() == 3  # the cell itself and its two neighbours 1 in away
    world = builtin_map("default")
    s = path_samples(world, 2000, rng=0)
    pts = joist_crossings(s, world.joists)
    # the bottom leg follows the joist at y = 10 and is not a crossing; the vertical legs cross
    assert not ((pts[:, 1] > 9) & (pts[:, 1] < 11) & (pts[:, 0] > 20) & (pts[:, 0] < 80)).any()
    assert ((np.abs(pts[:, 0] - 10) < 1e-6) & (pts[:, 1] > 27) & (pts[:, 1] < 29)).any()


def test_a_constant_map_scores_its_majority_share_plain_and_half_balanced():
    world = builtin_map("default")
    ys, xs = np.mgrid[0:100, 0:100] + 0.5
    truth = world.joists.is_joist(xs, ys)
    # Alg. 3: 2 in of joist in every 18-in period; on the 100-in grid rows 9-10, 27-28, ..., 81-82 and 99
    assert truth.mean() == pytest.approx(0.11)
    nothing = -np.ones(truth.shape)
    assert constant_map_accuracy(truth) == pytest.approx(0.89)
    assert sign_accuracy(nothing, truth) == pytest.approx(constant_map_accuracy(truth))
    assert balanced_accuracy(nothing, truth) == 0.5 and balanced_accuracy(-nothing, truth) == 0.5
    assert constant_map_accuracy(~truth) == pytest.approx(0.89)
    assert constant_map_accuracy(np.zeros((3, 3), bool)) == 1.0


def test_learning_bench_quick_reports_the_three_runs():
    from msslam_teach.bench import bench_learning

    out = bench_learning.run(quick=True)
    assert out["early_stopped_epochs"] < 1000 and out["early_stopped_balanced_accuracy"] >= 0.97
    assert out["forced_epochs"] == 100 and out["forced_100_epochs_seconds"] > 0
    assert out["path_1d_epochs"] == 100 and 0 <= out["path_1d_best_epoch"] <= 100
    assert 0.5 < out["path_1d_crossings_accuracy"] <= 1.0
