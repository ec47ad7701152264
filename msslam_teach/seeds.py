"""Named random streams and the one default generator.

A run is reproduced from one seed. The simulator spawns one stream per
sensor from it (:class:`msslam_teach.sim.robot.Simulator`); everything else
a run draws comes from a *named* stream here, so two places that need "the
method's stream of seed 7" get the same numbers by asking for it by name,
and a new consumer gets a stream of its own instead of sharing one by
accident.

Each name is a spawn key below the seed's :class:`numpy.random.SeedSequence`
(``SeedSequence(seed, spawn_key=key)`` is the child that ``spawn`` would
hand out at that position), so the streams are independent of each other
and of the simulator's sensor streams (keys ``(0,)``, ``(1,)``, ...).

:func:`generator` is the one default: a ``Generator`` is used as it is,
an int or a ``SeedSequence`` seeds a new one, and ``None`` means seed
:data:`DEFAULT_SEED`, so a function called without a generator is still
reproducible.
"""

from __future__ import annotations

import numpy as np

DEFAULT_SEED = 0
"""The seed a random function uses when it is given no generator."""

STREAMS: dict[str, tuple] = {
    "method": (0, 0),
    "slam_training_draws": (2,),
}
"""Stream name → spawn key. ``method``: the localization or SLAM method's own
draws in a simulated run (its particles, resampling, estimates);
``slam_training_draws``: the positions drawn from a FastSLAM run to train
the joist map (Figs. 6.10–6.13)."""


def stream(seed, name: str) -> np.random.Generator:
    """The generator of stream ``name`` of run ``seed`` (an int >= 0 or a SeedSequence)."""
    if name not in STREAMS:
        raise ValueError(f"unknown random stream {name!r}; expected one of {', '.join(STREAMS)}")
    key = STREAMS[name]
    if isinstance(seed, np.random.SeedSequence):
        return np.random.default_rng(np.random.SeedSequence(seed.entropy, spawn_key=tuple(seed.spawn_key) + key, pool_size=seed.pool_size))
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=key))


def generator(rng=None) -> np.random.Generator:
    """``rng`` as a Generator: itself, one seeded by it, or one seeded by :data:`DEFAULT_SEED` for None."""
    if isinstance(rng, np.random.Generator):
        return rng
    return np.random.default_rng(DEFAULT_SEED if rng is None else rng)


__all__ = ["DEFAULT_SEED", "STREAMS", "stream", "generator"]
