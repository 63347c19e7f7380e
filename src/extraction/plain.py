"""Numbers in messages as Python writes them: ``[0.5, -0.3, 0.0]``, never
``[np.float64(0.5), ...]`` (numpy 2's repr of its scalars) or ``array([...])``."""

from __future__ import annotations

from typing import Any

import numpy as np


def plain(value: Any) -> str:
    """``value`` for a message: numpy scalars and arrays, lists and tuples of them (at any
    depth) as plain Python numbers in brackets; anything else as its ``repr``."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, list | tuple):
        return "[" + ", ".join(plain(v) for v in value) + "]"
    return repr(value)
