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


def child(seed, key) -> np.random.SeedSequence:
    """The child ``key`` (a tuple of ints) below run ``seed``'s SeedSequence, without spawning.

    ``child(s, (i,))`` is ``SeedSequence(s).spawn(i + 1)[i]`` and
    ``child(s, (i, j))`` is that child's ``spawn(j + 1)[j]``; a SeedSequence
    ``seed`` is extended below its own spawn key and left unchanged.
    """
    key = tuple(int(k) for k in key)
    if isinstance(seed, np.random.SeedSequence):
        return np.random.SeedSequence(seed.entropy, spawn_key=tuple(seed.spawn_key) + key, pool_size=seed.pool_size)
    return np.random.SeedSequence(seed, spawn_key=key)


def stream(seed, name: str) -> np.random.Generator:
    """The generator of stream ``name`` of run ``seed`` (an int >= 0 or a SeedSequence)."""
    if name not in STREAMS:
        raise ValueError(f"unknown random stream {name!r}; expected one of {', '.join(STREAMS)}")
    return np.random.default_rng(child(seed, STREAMS[name]))


def generator(rng=None) -> np.random.Generator:
    """``rng`` as a Generator: itself, one seeded by it, or one seeded by :data:`DEFAULT_SEED` for None.

    A seed is an int >= 0, a sequence of them, or a SeedSequence; anything
    else (a bool, a float, a string) raises ValueError naming what was given.
    """
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None:
        return np.random.default_rng(DEFAULT_SEED)
    if isinstance(rng, (np.random.SeedSequence, np.random.BitGenerator)) or _is_seed(rng):
        return np.random.default_rng(rng)
    raise ValueError(f"rng must be a numpy.random.Generator, a seed (an int >= 0, a sequence of them or a SeedSequence) or None, got {rng!r}")


def _is_seed(value) -> bool:
    def whole(v):
        return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) and v >= 0

    if whole(value):
        return True
    if isinstance(value, (list, tuple, np.ndarray)):
        items = np.asarray(value, dtype=object).ravel()
        return items.size > 0 and all(whole(v) for v in items)
    return False


__all__ = ["DEFAULT_SEED", "STREAMS", "child", "stream", "generator"]
