"""Argument checks of the core and the loop logic: each names the parameter, value and range."""

from __future__ import annotations

import math

from fracpd_ros.core.errors import CoreError


def finite(name: str, value: float) -> float:
    """Return ``value`` as float, or raise if it is not a finite real number."""
    try:
        number = float(value)
    except (TypeError, ValueError) as exc:
        msg = f"{name}={value!r}: must be a finite real number"
        raise CoreError(msg) from exc
    if not math.isfinite(number):
        msg = f"{name}={value!r}: must be a finite real number"
        raise CoreError(msg)
    return number


def in_range(  # noqa: PLR0913 - the bounds and their openness are the point
    name: str,
    value: float,
    low: float,
    high: float,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return ``value`` if it lies in the interval, else raise naming the interval."""
    number = finite(name, value)
    below = number <= low if low_open else number < low
    above = number >= high if high_open else number > high
    if below or above:
        left = "(" if low_open else "["
        right = ")" if high_open else "]"
        msg = f"{name}={value!r}: must be in {left}{low:g}, {high:g}{right}"
        raise CoreError(msg)
    return number


def positive(name: str, value: float) -> float:
    """Return ``value`` if finite and > 0."""
    return in_range(name, value, 0.0, math.inf, low_open=True, high_open=True)


def non_negative(name: str, value: float) -> float:
    """Return ``value`` if finite and >= 0."""
    return in_range(name, value, 0.0, math.inf, high_open=True)


def count(name: str, value: object, low: int = 1) -> int:
    """Return ``value`` if it is an integer >= ``low``."""
    if not isinstance(value, int) or isinstance(value, bool) or value < low:
        msg = f"{name}={value!r}: must be an integer >= {low}"
        raise CoreError(msg)
    return value
