"""Checks of the values a caller gives, with one message shape everywhere.

Every check takes the value's name (as the caller knows it: ``"kidnap
threshold"``, ``"particles"``) and the value, returns the value in its
plain Python type, and raises ``ValueError`` saying
``"<name> must be <what is allowed>, got <value>"``. Booleans are never
numbers here (``True`` is not a particle count). A command that checks
what its user typed wraps the call in :func:`msslam_teach.errors.user_input`
so the error also names the option. A ``unit`` names what is counted or
measured: ``whole("grid nx", 0, low=1, unit="cells")`` says "grid nx must
be a whole number of cells >= 1, got 0"; ``positive("grid cell", 0,
unit="in")`` says "grid cell must be a finite number > 0 in, got 0" (a unit
reads well after a bound; with no bound, name the unit in the name:
``number("known heading (rad)", value)``).
"""

from __future__ import annotations

import math
from numbers import Integral, Real


def _fail(name: str, what: str, value) -> ValueError:
    return ValueError(f"{name} must be {what}, got {value!r}")


def _is_number(value) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def _interval(low, high, low_open: bool, high_open: bool) -> str:
    return f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"


def number(
    name: str, value, low: float | None = None, high: float | None = None, low_open: bool = False, high_open: bool = False, unit: str | None = None
) -> float:
    """``value`` as a float if it is a finite number within the given bounds (closed unless ``*_open``)."""
    what = "a finite number" + ("" if low is None and high is None else _bounds(low, high, low_open, high_open)) + (f" {unit}" if unit else "")
    if not _is_number(value) or not math.isfinite(value):
        raise _fail(name, what, value)
    v = float(value)
    if (low is not None and (v < low or (low_open and v == low))) or (high is not None and (v > high or (high_open and v == high))):
        raise _fail(name, what, value)
    return v


def _bounds(low, high, low_open, high_open) -> str:
    if low is not None and high is not None:
        return f" in {_interval(low, high, low_open, high_open)}"
    if low is not None:
        return f" {'>' if low_open else '>='} {low:g}"
    return f" {'<' if high_open else '<='} {high:g}"


def positive(name: str, value, unit: str | None = None) -> float:
    """A finite number > 0."""
    return number(name, value, low=0.0, low_open=True, unit=unit)


def non_negative(name: str, value, unit: str | None = None) -> float:
    """A finite number >= 0."""
    return number(name, value, low=0.0, unit=unit)


def fraction(name: str, value, low_open: bool = True, high_open: bool = True) -> float:
    """A number between 0 and 1; both ends excluded unless told otherwise."""
    return number(name, value, 0.0, 1.0, low_open, high_open)


def whole(name: str, value, low: int | None = None, high: int | None = None, unit: str | None = None) -> int:
    """``value`` as an int if it is a whole number (not a bool, not a float) in ``low .. high``."""
    what = "a whole number" + (f" of {unit}" if unit else "") + _whole_range(low, high)
    if not isinstance(value, Integral) or isinstance(value, bool):
        raise _fail(name, what, value)
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        raise _fail(name, what, value)
    return v


def _whole_range(low, high) -> str:
    if low is not None and high is not None:
        return f" from {low} to {high}"
    if low is not None:
        return f" >= {low}"
    if high is not None:
        return f" <= {high}"
    return ""


def one_of(name: str, value, choices):
    """``value`` if it is one of ``choices`` (the message lists them)."""
    choices = tuple(choices)
    if value not in choices:
        raise _fail(name, "one of " + ", ".join(str(c) for c in choices), value)
    return value


__all__ = ["number", "positive", "non_negative", "fraction", "whole", "one_of"]
