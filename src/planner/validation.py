"""Shared checks of parameter dataclasses: one place for the "finite and positive" rule."""

from __future__ import annotations

import math
from collections.abc import Iterable

from extraction.plain import plain

from .errors import InvalidConfig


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
