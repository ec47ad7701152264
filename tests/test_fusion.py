"""The one fusion module of every filter (thesis Algs. 5, 6, §6.1.2), dynamic weights and the arg-max estimates."""

import numpy as np
import pytest

from msslam_teach.localization.fusion import (
    RULES,
    argmax_estimate,
    dynamic_weights,
    fuse,
    fuse_log,
    joist_quality,
    light_quality,
    map_sharpness,
    weighted_argmax_estimate,
)
from msslam_teach.sensing import GridSpec, JoistModel
from msslam_teach.world.builtin import builtin_map

A = np.array([[0.1, 0.9], [0.5, 0.0]])
B = np.array([[0.2, 0.3], [0.7, 0.4]])


def test_sum_weighted_product_mean_median():
    np.testing.assert_allclose(fuse({"a": A, "b": B}, "sum"), A + B)
    np.testing.assert_allclose(fuse({"a": A, "b": B}, "sum", {"a": 2.0}), A + B)  # the sum does not use the table
    np.testing.assert_allclose(fuse({"a": A, "b": B}, "weighted", {"a": 2.0, "b": 0.5}), 2 * A + 0.5 * B)
    prod = A * B
    np.testing.assert_allclose(fuse({"a": A, "b": B}, "product"), prod / prod.max())
    np.testing.assert_allclose(fuse({"a": A, "b": B}, "product", {"a": 2.0}), (A**2 * B) / (A**2 * B).max())
    np.testing.assert_allclose(fuse({"a": A, "b": B}, "mean"), (A + B) / 2)
    np.testing.assert_allclose(fuse({"a": A, "b": B}, "mean", {"a": 3.0}), (A + B) / 2)  # unweighted
    C = np.array([[1.0, 0.0], [0.0, 0.0]])
    np.testing.assert_allclose(fuse({"a": A, "b": B, "c": C}, "median"), np.median(np.stack([A, B, C]), axis=0))


def test_rules_by_hand_on_particles_with_abstentions():
    """Three particles: IR abstains on the first, every sensor on the last (the old FastSLAM table test)."""
    w = {"ir": np.array([0.2, 0.8, np.nan]), "joist": np.array([1.0, 0.5, np.nan]), "light": np.array([np.nan, 0.4, np.nan])}
    np.testing.assert_allclose(fuse(w, "sum")[:2], [1.2, 1.7])
    np.testing.assert_allclose(fuse(w, "mean")[:2], [0.6, 1.7 / 3])
    np.testing.assert_allclose(fuse(w, "median")[:2], [0.6, 0.5])
    np.testing.assert_allclose(fuse_log(w, "product")[:2], np.log([0.2, 0.16]))
    for rule in RULES:  # every sensor abstained on particle 3: no opinion, not zero
        assert np.isnan(fuse(w, rule)[2]) and np.isnan(fuse_log(w, rule)[2])
    # the central weight table scales a sensor (weighted) or tempers it (product)
    np.testing.assert_allclose(fuse(w, "weighted", {"ir": 2.0})[:2], [1.4, 2.5])
    np.testing.assert_allclose(fuse_log(w, "product", {"ir": 2.0})[:2], np.log([0.04, 0.128]))
    # a weight of 0 switches the sensor off: it abstains (particle 1 keeps only IR)
    np.testing.assert_allclose(fuse(w, "weighted", {"joist": 0.0})[:2], [0.2, 1.2])
    assert np.isnan(fuse({"ir": np.array([np.nan, 0.5]), "joist": np.array([0.3, 0.5])}, "weighted", {"joist": 0.0})[0])
    # normalising by each sensor's best particle (thesis: "resolved by normalizing")
    np.testing.assert_allclose(fuse(w, "sum", normalize="max")[:2], [0.25 + 1.0, 1.0 + 0.5 + 1.0])
    # log-likelihoods in (FastSLAM's sensors) give the same as likelihoods in
    logs = {k: np.log(v) for k, v in w.items()}
    for rule in RULES:
        for norm in ("none", "max"):
            np.testing.assert_allclose(fuse_log(logs, rule, {"ir": 2.0}, norm, log_input=True), fuse_log(w, rule, {"ir": 2.0}, norm), rtol=1e-12)


def test_sum_and_product_disagree_when_one_sensor_is_wrong():
    # two sensors put the robot at cell 1, a third (wrong, confident) at cell 3
    good = np.array([0.05, 1.0, 0.05, 0.05])
    wrong = np.array([0.0, 0.0, 0.0, 1.0])
    s = fuse({"a": good, "b": good, "c": wrong}, "sum")
    p = fuse({"a": good, "b": good, "c": wrong}, "product")
    assert np.argmax(s) == 1  # the sum keeps the majority
    assert np.argmax(p) == 3 and p[1] == 0.0  # the product lets one zero veto the truth
    # when all sensors agree both rules pick the same cell
    assert np.argmax(fuse({"a": good, "b": good}, "sum")) == np.argmax(fuse({"a": good, "b": good}, "product")) == 1


def test_product_in_log_space_does_not_underflow():
    tiny = np.full((3, 3), 1e-200)
    tiny[1, 1] = 1e-180
    m = fuse({f"s{i}": tiny for i in range(5)}, "product")  # 1e-1000 in plain floats
    assert m[1, 1] == 1.0 and np.all(np.isfinite(m)) and m[0, 0] == pytest.approx(1e-100)
    assert fuse_log({"a": tiny})[1, 1] == pytest.approx(np.log(1e-180))
    lw = {"ir": np.array([-2000.0, -2001.0]), "light": np.array([-3000.0, -2990.0])}
    out = fuse_log(lw, "product", log_input=True)
    assert np.all(np.isfinite(out)) and out[1] - out[0] == pytest.approx(9.0)


def test_nan_abstains():
    nan = np.full((2, 2), np.nan)
    np.testing.assert_allclose(fuse({"a": A, "b": nan}, "sum"), A)
    np.testing.assert_allclose(fuse({"a": A, "b": nan}, "product"), A / A.max())
    part = B.copy()
    part[0, 0] = np.nan
    out = fuse({"a": A, "b": part}, "sum")
    assert out[0, 0] == pytest.approx(0.1) and out[1, 1] == pytest.approx(0.4)
    assert fuse({"a": A, "b": part}, "mean")[0, 0] == pytest.approx(0.1)  # the mean over the one sensor that spoke
    for rule in RULES:
        assert np.isnan(fuse({"b": nan}, rule)).all()


def test_bad_fusion_inputs_raise_naming_them():
    with pytest.raises(ValueError, match="weight of sensor 'a' must be >= 0, got -0.5"):
        fuse({"a": A, "b": B}, "weighted", {"a": -0.5})
    with pytest.raises(ValueError, match="fusion rule 'max'"):
        fuse({"a": A}, "max")
    with pytest.raises(ValueError, match="fusion normalize 'mean'"):
        fuse({"a": A}, "sum", normalize="mean")
    with pytest.raises(ValueError, match="map of sensor 'b' has shape"):
        fuse({"a": A, "b": np.ones(3)}, "sum")
    with pytest.raises(ValueError, match="map of sensor 'a' has zero cells"):
        fuse({"a": np.zeros((0, 3))}, "sum")
    with pytest.raises(ValueError, match="map of sensor 'a' has negative likelihoods"):
        fuse({"a": -A}, "sum")
    with pytest.raises(ValueError, match="map of sensor 'ir' has infinite log-likelihoods"):
        fuse_log({"ir": np.array([np.inf, 0.0])}, "sum", log_input=True)
    with pytest.raises(ValueError, match="at least one sensor"):
        fuse_log({})


def test_sharpness_and_dynamic_weights():
    flat = np.ones((10, 10))
    peak = np.zeros((10, 10))
    peak[3, 4] = 1.0
    assert map_sharpness(flat) == pytest.approx(0.0, abs=1e-12)
    assert map_sharpness(peak) == pytest.approx(1.0)
    half = np.zeros((10, 10))
    half[:5] = 1.0
    assert map_sharpness(half) == pytest.approx(1 - np.log(50) / np.log(100))
    w = dynamic_weights({"ir": peak, "joist": half, "light": flat}, base={"ir": 1.0, "joist": 1.0, "light": 1.0}, quality={"ir": 0.5})
    assert w["ir"] == pytest.approx(0.5) and w["light"] == pytest.approx(0.0, abs=1e-12) and 0 < w["joist"] < 0.5
    with pytest.raises(ValueError, match="map quality of sensor 'ir' must be in"):
        dynamic_weights({"ir": peak}, quality={"ir": 2.0})


def test_map_quality():
    world = builtin_map("default")
    grid = GridSpec.for_world(world)
    assert light_quality(world, 100.0, grid) > 0.9 and light_quality(world, 20.0, grid) < 0.15
    assert joist_quality(JoistModel(world), grid) == 1.0

    class Shifted:  # a learned map off by 8 in
        def predict(self, xy):
            return np.where(world.joists.is_joist(xy[:, 0], xy[:, 1] + 8.0), 1.0, -1.0)

    q = joist_quality(JoistModel(world, learned=Shifted()), grid)
    assert 0.7 < q < 0.85  # 2 of every 18 in wrongly joist, 2 wrongly not


def test_estimates():
    grid = GridSpec(nx=5, ny=4, cell=2.0, x0=10.0, y0=0.0)
    m = np.zeros(grid.shape)
    m[2, 3] = 1.0
    m[2, 4] = 1.0
    m[0, 0] = 0.9  # an outlier far away
    np.testing.assert_allclose(argmax_estimate(m, grid), [10 + 3.5 * 2, 2.5 * 2])
    np.testing.assert_allclose(weighted_argmax_estimate(m, grid, radius=1), [10 + 4 * 2, 5.0])
    g3 = GridSpec(nx=5, ny=4, n_theta=4)
    m3 = np.zeros(g3.shape)
    m3[0, 1, 1] = 1.0  # heading -pi
    m3[3, 1, 1] = 1.0  # heading pi/2
    est = weighted_argmax_estimate(m3, g3, radius=1)
    assert est[2] == pytest.approx(3 * np.pi / 4)  # circular mean of -pi and pi/2
    with pytest.raises(ValueError, match="no cell with a positive value"):
        argmax_estimate(np.zeros(grid.shape), grid)


# -- the three filters fuse identically ---------------------------------------------------
class _Fixed:
    """A sensor model giving fixed likelihoods, one per particle or per cell of a 10 x 10 grid."""

    def __new__(cls, name, values):
        from msslam_teach.sensing import SensorModel

        class Fixed(SensorModel):
            sensor, needs_heading = name, False

            def __init__(self):
                self.values = np.asarray(values, dtype=float)

            def weight(self, reading, poses):
                assert len(poses) == self.values.size
                return self.values.copy()

            def likelihood_grid(self, reading, grid, heading=None):
                return self.values.reshape(grid.shape)

        return Fixed()


@pytest.fixture
def fixed_sensors():
    from msslam_teach.sensing import register_sensor, unregister_sensor

    rng = np.random.default_rng(7)
    a = rng.uniform(0.01, 1.0, 100)
    b = rng.uniform(0.01, 1.0, 100)
    b[:10] = np.nan  # b abstains on ten particles (cells) ...
    a[0] = np.nan  # ... and on the first, a too: no sensor has an opinion there
    values = {"fz_a": a, "fz_b": b}
    for name, v in values.items():
        register_sensor(name, model=lambda world, noise=None, _n=name, _v=v: _Fixed(_n, _v))
    yield values
    for name in values:
        unregister_sensor(name)


@pytest.mark.parametrize("rule", RULES)
def test_the_three_filters_fuse_identically(rule, fixed_sensors):
    """Same per-sensor likelihoods into the grid filter, the particle filter and FastSLAM: the same fused values out.

    Each filter runs one real step on a scan of two sensors whose likelihoods
    are fixed (100 particles; the grid has 100 cells of 10 in), with a
    non-unit weight table. The particle filter's and FastSLAM's fused
    log-likelihoods are the module's, bit for bit (FastSLAM gets
    log-likelihoods from its sensors, the particle filter likelihoods: the
    product is the same bits, the other rules agree to rounding); the grid's
    fused map is the module's with its NaN policy. From a flat start all
    three give the same normalized weights, "no opinion" counting as a
    likelihood of 1 everywhere.
    """
    from msslam_teach.io.types import Control, Reading, Scan
    from msslam_teach.localization.grid import GridConfig, GridLocalizer
    from msslam_teach.localization.particles import ResamplingPolicy
    from msslam_teach.localization.pf import ParticleFilter, PFConfig
    from msslam_teach.slam.fastslam import FastSLAM, FastSLAMConfig

    world = builtin_map("default")
    start = np.array([50.0, 50.0, 0.0])
    table = {"fz_a": 2.0, "fz_b": 0.5}
    per = dict(fixed_sensors)
    scan = Scan([Reading("fz_a", 0.0, None), Reading("fz_b", 0.0, None)])
    never = ResamplingPolicy(mode="interval", interval=10_000)
    lin = fuse(per, rule, table)
    log = fuse_log(per, rule, table)
    # grid filter (memoryless, so its belief is this step's fused map)
    models = {n: _Fixed(n, v) for n, v in per.items()}
    grid = GridLocalizer(world, start, tuple(per), GridConfig(cell=10.0, fusion=rule, weights=table, memory=False), models=models)
    grid.step(Control(0.0, 0.0), scan)
    if rule == "product":
        filled = np.where(np.isnan(log), 0.0, log)
        np.testing.assert_array_equal(grid.last_fused.ravel(), np.exp(filled - filled.max()))
    else:
        np.testing.assert_array_equal(grid.last_fused.ravel(), np.where(np.isnan(lin), 1.0, lin))
    # particle filter
    pf = ParticleFilter(
        world, models, start, PFConfig(particles=100, fusion=rule, sensor_weights=table, resampling=never, kidnap=None), np.random.default_rng(1)
    )
    pf.step(Control(0.0, 0.0), scan)
    np.testing.assert_array_equal(pf._log_likelihood(pf.last["likelihoods"]), log)
    # FastSLAM, its sensors giving log-likelihoods (a SensorModel is a FastSLAM algorithm as it is)
    slam = FastSLAM(
        world,
        start,
        FastSLAMConfig(particles=100, fusion=rule, sensor_weights=table, normalize="none", resampling=never),
        sensors=tuple(per),
        rng=2,
        algorithms={n: (lambda w, p, o, _m=m: _m) for n, m in models.items()},
    )
    slam.step(Control(0.0, 0.0), scan)
    slam_expected = fuse_log({n: np.log(v) for n, v in per.items()}, rule, table, log_input=True)
    np.testing.assert_array_equal(slam.last_fused, slam_expected)
    if rule == "product":
        np.testing.assert_array_equal(slam.last_fused, log)
    else:
        np.testing.assert_allclose(slam.last_fused, log, rtol=1e-13, equal_nan=True)
    assert np.isnan(log[0]) and np.isfinite(log[1:]).all()
    # the same normalized weights from a flat start
    w_grid = grid.belief.ravel()
    for w in (pf.particles.weights(), slam.particles.weights()):
        np.testing.assert_allclose(w / w.sum(), w_grid, rtol=1e-12)


def test_fastslam_normalizes_by_the_module():
    w = {"ir": np.log(np.array([0.2, 0.4, np.nan])), "joist": np.log(np.array([0.5, 1.0, 0.25]))}
    out = fuse_log(w, "sum", normalize="max", log_input=True)
    np.testing.assert_allclose(np.exp(out), [0.5 + 0.5, 1.0 + 1.0, 0.25])
    assert fuse_log(w, "product", normalize="max", log_input=True) == pytest.approx(fuse_log(w, "product", log_input=True))
