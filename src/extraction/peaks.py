"""Peak finding for lift detection: ``scipy.signal.find_peaks``, imported on first use.

Importing ``scipy.signal`` costs about 0.9 s, which every ``cleanplan`` command (even
``--help``, or ``check`` that never extracts) would pay at start-up.
"""

from __future__ import annotations

import numpy as np


def find_peaks(x: np.ndarray, **kwargs) -> tuple[np.ndarray, dict]:
    """``scipy.signal.find_peaks(x, **kwargs)``: peak indices of the 1-D ``x`` and their
    properties."""
    from scipy.signal import find_peaks as scipy_find_peaks

    return scipy_find_peaks(x, **kwargs)
