"""Learning the floor-joist map with a neural network (thesis Ch. 4).

``data`` draws joist readings (§4.1), ``encodings`` turns positions into
network inputs (§4.2, §4.3.4), ``network`` trains the 50-unit tanh network
with early stopping, ``learned_map`` wraps a trained network as a joist map
for the sensor models, and ``experiments`` names one configuration per
thesis figure (Figs. 4.5–4.23).
"""

from msslam_teach.learning.data import JoistSamples, lawnmower_path, make_samples, path_samples, split_indices, uniform_samples
from msslam_teach.learning.encodings import (
    ENCODINGS,
    Bin1DEncoding,
    BinaryEncoding,
    BinEncoding,
    ContinuousEncoding,
    Encoding,
    estimate_joist_angle,
    make_encoding,
)
from msslam_teach.learning.experiments import EXPERIMENTS, JoistExperiment, JoistRun, run_joist
from msslam_teach.learning.learned_map import LearnedJoistMap, fit_joist_map, grid_centres
from msslam_teach.learning.network import JoistNet, TrainConfig, TrainResult, train_network

__all__ = [
    "ENCODINGS",
    "EXPERIMENTS",
    "Bin1DEncoding",
    "BinEncoding",
    "BinaryEncoding",
    "ContinuousEncoding",
    "Encoding",
    "JoistExperiment",
    "JoistNet",
    "JoistRun",
    "JoistSamples",
    "LearnedJoistMap",
    "TrainConfig",
    "TrainResult",
    "estimate_joist_angle",
    "make_encoding",
    "fit_joist_map",
    "grid_centres",
    "lawnmower_path",
    "make_samples",
    "path_samples",
    "run_joist",
    "split_indices",
    "train_network",
    "uniform_samples",
]
