"""A trained joist network used as the joist map (thesis §4.2, §6.3).

The network's output is the likelihood of a joist on the thesis' scale: +1
joist, -1 none, 0 complete uncertainty (§4.2). :class:`LearnedJoistMap`
wraps an encoding and a trained :class:`~msslam_teach.learning.network.JoistNet`
so that the joist sensor model (:class:`~msslam_teach.sensing.joist.JoistModel`,
which takes any object with ``predict``) and FastSLAM can use a learned map
in place of the true layout, as thesis §6.3 does with the 1-D bin network.
"""

from __future__ import annotations

import numpy as np
import torch

from msslam_teach.learning.data import JoistSamples, split_indices
from msslam_teach.learning.encodings import Encoding
from msslam_teach.learning.network import JoistNet, TrainConfig, TrainResult, train_network


def grid_centres(size, cell: float = 1.0) -> tuple[np.ndarray, tuple[int, int]]:
    """Centres of the ``cell``-inch grid over a room: ``(ny * nx, 2)`` points and ``(ny, nx)``.

    Row ``i`` of the reshaped grid is ``y = (i + 0.5) * cell``, column ``j``
    is ``x = (j + 0.5) * cell`` (image order for ``imshow(origin="lower")``).
    """
    w, h = float(size[0]), float(size[1])
    nx, ny = int(round(w / cell)), int(round(h / cell))
    xs = (np.arange(nx) + 0.5) * cell
    ys = (np.arange(ny) + 0.5) * cell
    gx, gy = np.meshgrid(xs, ys)
    return np.column_stack([gx.ravel(), gy.ravel()]), (ny, nx)


class LearnedJoistMap:
    """The joist map a network has learned.

    Parameters
    ----------
    encoding : Encoding
        How positions were encoded for training.
    model : JoistNet
        The trained network.
    """

    def __init__(self, encoding: Encoding, model: JoistNet):
        if not isinstance(encoding, Encoding):
            raise ValueError(f"encoding must be an Encoding, got {type(encoding).__name__}")
        if model.hidden.in_features != encoding.width:
            raise ValueError(f"the network takes {model.hidden.in_features} inputs but the {encoding.name} encoding gives {encoding.width}")
        self.encoding = encoding
        self.model = model
        self.size = encoding.size

    def predict(self, xy) -> np.ndarray:
        """The learned map at positions ``xy`` (N, 2) (in): (N,) values in [-1, 1], +1 = joist.

        Raises ``ValueError`` for positions outside the map.
        """
        X = self.encoding.encode(xy)
        with torch.no_grad():
            out = self.model(X).numpy().astype(float)
        return np.clip(out, -1.0, 1.0)

    def joist_probability(self, xy) -> np.ndarray:
        """``(predict(xy) + 1) / 2``: the learned chance of a joist, (N,) in [0, 1]."""
        return (self.predict(xy) + 1.0) / 2.0

    def likelihood(self, reading, xy, sigma: float = 0.25, floor: float = 0.05) -> np.ndarray:
        """Plausibility of a joist ``reading`` at positions ``xy`` (thesis eq. 5.3 with a learned map).

        The expected reading is ``h = (predict(xy) + 1) / 2`` (1 over a
        joist, 0 not), and ``floor + (1 - floor) exp(-((z - h) / sigma)^2 / 2)``
        scores the reading ``z`` against it — the same form as
        :class:`~msslam_teach.sensing.joist.JoistModel`, so both agree.

        Parameters
        ----------
        reading : float or Reading
            The sensor value (1 joist, 0 none, plus noise), or a ``Reading``
            whose ``data`` is that value.
        xy : (N, 2) array
            Positions (in), e.g. particle positions.
        sigma : float
            Spread of a reading around its expected value.
        floor : float
            Likelihood kept everywhere, in [0, 1).

        Returns
        -------
        (N,) array of likelihoods in [floor, 1].
        """
        z = getattr(reading, "data", reading)
        if isinstance(z, bool) or not isinstance(z, (int, float, np.floating, np.integer)) or not np.isfinite(z):
            raise ValueError(f"joist reading must be a finite number, got {z!r}")
        if not (np.isfinite(sigma) and sigma > 0):
            raise ValueError(f"sigma must be > 0, got {sigma!r}")
        if not 0 <= floor < 1:
            raise ValueError(f"floor must be in [0, 1), got {floor!r}")
        h = self.joist_probability(xy)
        return floor + (1.0 - floor) * np.exp(-0.5 * ((float(z) - h) / sigma) ** 2)

    def grid(self, cell: float = 1.0) -> np.ndarray:
        """The learned map on the cell centres of the room, ``(ny, nx)`` in [-1, 1] (like thesis Fig. 4.5a)."""
        pts, shape = grid_centres(self.size, cell)
        return self.predict(pts).reshape(shape)


def fit_joist_map(
    samples: JoistSamples, encoding: Encoding, config: TrainConfig | None = None, split_seed=None, progress: bool = False
) -> tuple[LearnedJoistMap, TrainResult, object]:
    """Split ``samples``, encode them, train a network and wrap it as a map.

    Parameters
    ----------
    samples : JoistSamples
    encoding : Encoding
        Must be built for the samples' room size.
    config : TrainConfig
    split_seed : int or Generator
        Seeds the train/validation/test shuffle (default: ``config.seed``).
    progress : bool

    Returns
    -------
    (LearnedJoistMap, TrainResult, Split)
    """
    if not isinstance(samples, JoistSamples):
        raise ValueError(f"samples must be JoistSamples, got {type(samples).__name__}")
    if tuple(encoding.size) != tuple(samples.size):
        raise ValueError(
            f"the {encoding.name} encoding was built for a {encoding.size[0]:g} x {encoding.size[1]:g} in map, but the samples come from a {samples.size[0]:g} x {samples.size[1]:g} in map"
        )
    config = config or TrainConfig()
    split = split_indices(len(samples), rng=config.seed if split_seed is None else split_seed)
    X = encoding.encode(samples.xy)
    t = samples.targets
    result = train_network((X[split.train], t[split.train]), (X[split.val], t[split.val]), (X[split.test], t[split.test]), config, progress=progress)
    return LearnedJoistMap(encoding, result.model), result, split
