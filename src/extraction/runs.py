"""Runs of a boolean array: the one helper segmentation, touch-downs, lifts, the part's
shape and the pause clock use to walk contact, steepness and slowness masks."""

from __future__ import annotations

import numpy as np


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open (start, stop) ranges of the True runs of a boolean array, in order."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(mask).astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))
