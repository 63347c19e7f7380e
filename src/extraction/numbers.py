"""Type checks of numbers given through the Python API: a real number is an ``int``,
``float`` or numpy scalar, never a ``bool`` or a string (``float("12")`` would pass)."""

from __future__ import annotations

import math
from numbers import Real
from typing import Any

__all__ = ["finite_real", "finite_reals"]


def finite_real(value: Any) -> float | None:
    """``value`` as a float when it is a finite real number, else ``None``."""
    if isinstance(value, bool) or not isinstance(value, Real):
        return None
    number = float(value)
    return number if math.isfinite(number) else None


def finite_reals(value: Any, count: int) -> tuple[float, ...] | None:
    """``value`` as ``count`` floats when it is a sequence (list, tuple or 1-D array) of
    ``count`` finite real numbers, else ``None``."""
    if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
        return None
    try:
        items = list(value)
    except TypeError:  # a 0-d array
        return None
    numbers = [finite_real(v) for v in items]
    if len(numbers) != count or any(v is None for v in numbers):
        return None
    return tuple(numbers)  # type: ignore[arg-type]
