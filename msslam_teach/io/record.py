"""The recorder's store (thesis §3.1.3): what the main loop and the filters report, kept by kind.

The main loop (:func:`msslam_teach.io.loop.run`) and the filters report with
``recorder.add(kind, data)`` and end each step with ``recorder.step()``.
:class:`Record` keeps every item in ``history[kind]`` (arrays copied, so a
filter that reuses its buffers cannot change what was kept) and counts the
steps. :class:`msslam_teach.viz.recorder.Recorder` is a ``Record`` that also
draws; a run that only needs the data (the FastSLAM chapters' runs) keeps a
plain one, below the plotting layer.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np


class Record:
    """``add(kind, data)`` appends to ``history[kind]``; ``step()`` counts a step; ``finish()`` ends the run."""

    def __init__(self):
        self.history = defaultdict(list)
        self.steps = 0

    def add(self, kind: str, data):
        """Keep one item of ``kind`` (an array is copied); returns the item kept."""
        if isinstance(data, np.ndarray):
            data = data.copy()
        self.history[kind].append(data)
        return data

    def latest(self, kind: str, default=None):
        """The last item of ``kind``, or ``default``."""
        items = self.history.get(kind)
        return items[-1] if items else default

    def step(self) -> None:
        """The end of a step."""
        self.steps += 1

    def finish(self):
        """The run is over (nothing to draw here)."""
        return None


__all__ = ["Record"]
