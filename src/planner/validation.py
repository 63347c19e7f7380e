"""Shared checks of parameter dataclasses: one place for the "finite and positive" rule and
for the tables of accepted ranges."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

from extraction.numbers import finite_real
from extraction.plain import plain

from .errors import InvalidConfig

#: Sample rates a plan may be written at [Hz] (``--rate``, a jobs file's ``rate``), ends
#: included: 1 Hz is a waypoint a second, 10 kHz ten times a typical controller's rate.
RATE_RANGE = (1.0, 10000.0)


def require_rate(rate: float, field: str = "rate") -> float:
    """``rate`` [Hz] when it is a finite number in :data:`RATE_RANGE`, else
    :class:`InvalidConfig` naming ``field``."""
    low, high = RATE_RANGE
    value = finite_real(rate)  # numpy numbers too
    if value is None or not low <= value <= high:
        raise InvalidConfig(
            f"rate must be in [{low:g}, {high:g}] Hz, got {plain(rate)}", field=field
        )
    return value


def require_positive(
    params: object,
    names: Iterable[str],
    *,
    field_prefix: str = "",
    message: str = "must be a positive number, got {v}",
    allow_zero: bool = False,
) -> None:
    """Raise :class:`InvalidConfig` naming the first field of ``params`` that is not a
    finite number > 0 (>= 0 with ``allow_zero``); ``message`` is formatted with ``v``
    written plainly (:func:`extraction.plain.plain`: never ``np.float64(...)``)."""
    for name in names:
        v = getattr(params, name)
        ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        if not (ok and (v >= 0 if allow_zero else v > 0)):
            raise InvalidConfig(message.format(v=plain(v)), field=f"{field_prefix}{name}")


def require_in_ranges(
    params: object, ranges: Mapping[str, tuple[float, float]], *, field_prefix: str = ""
) -> None:
    """Raise :class:`InvalidConfig` naming the first field of ``params`` outside its
    ``(low, high)`` in ``ranges`` (both ends included): the tables that bound how much
    work or memory a ``--set`` may ask for (``IK_RANGES``, ``TIMING_RANGES``, ...)."""
    for name, (low, high) in ranges.items():
        v = getattr(params, name)
        if not low <= v <= high:
            raise InvalidConfig(
                f"must be in [{low:g}, {high:g}], got {plain(v)}", field=f"{field_prefix}{name}"
            )
