"""The floor-joist model of thesis Alg. 3 (and eq. 5.3).

Floor joists are parallel boards of width ``Jw`` separated by gaps of
``Js``. A point ``(x, y)`` is over a joist when its coordinate across the
joists, shifted by the offset ``Jd``, falls in the first ``Jw`` inches of a
period of ``Js + Jw``. With ``angle = 0`` the joists run along x (the test
coordinate is y); ``angle = pi/2`` makes them run along y.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from msslam_teach import checks


@dataclass(frozen=True)
class JoistLayout:
    """Regular joists under the floor (thesis Alg. 3, §4.1).

    Parameters
    ----------
    spacing : float
        Gap between neighbouring joists, ``Js`` (in). Default map: 16.
    width : float
        Joist width, ``Jw`` (in). Default map: 2.
    offset : float
        Shift of the pattern across the joists, ``Jd`` (in).
    angle : float
        Joist angle ``Jθ`` (rad). 0 means joists parallel to the x axis.
    """

    spacing: float = 16.0
    width: float = 2.0
    offset: float = 0.0
    angle: float = 0.0

    def __post_init__(self):
        for name in ("spacing", "width"):
            checks.positive(f"joists.{name}", getattr(self, name), unit="in")
        checks.number("joists.offset (in)", self.offset)
        checks.number("joists.angle (rad)", self.angle)

    @property
    def period(self) -> float:
        """Distance from one joist's edge to the next one's, ``Js + Jw``."""
        return self.spacing + self.width

    def across(self, x, y):
        """The coordinate across the joists, ``x sin Jθ + y cos Jθ + Jd``."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        return x * np.sin(self.angle) + y * np.cos(self.angle) + self.offset

    def is_joist(self, x, y):
        """Whether each point lies over a joist (thesis Alg. 3).

        Parameters
        ----------
        x, y : float or array
            Positions in inches; broadcast against each other.

        Returns
        -------
        bool or ndarray of bool
        """
        return np.mod(self.across(x, y), self.period) < self.width

    def near(self, x, y, tol: float = 0.0):
        """Whether each point lies over a joist widened by ``tol`` in on either side (``tol = 0`` is :meth:`is_joist`)."""
        u = np.mod(self.across(x, y), self.period)
        return (u < self.width + tol) | (u > self.period - tol)

    def parallel(self, heading, tol: float = 0.1):
        """Whether each heading (rad) runs along the joists, within ``tol`` rad either way.

        The joists run along ``(cos Jθ, -sin Jθ)`` (across them is ``(sin Jθ, cos Jθ)``).
        """
        return np.abs(np.sin(np.asarray(heading, dtype=float) + self.angle)) < tol

    def shifted(self, shift: float) -> JoistLayout:
        """The same joists moved ``shift`` in across their direction (offset ``Jd + shift``)."""
        return replace(self, offset=float(self.offset) + float(shift))

    def to_dict(self) -> dict:
        return {"spacing": self.spacing, "width": self.width, "offset": self.offset, "angle": self.angle}
