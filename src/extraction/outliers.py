"""Tracking outliers: samples no hand could have moved to, replaced before extraction.

A motion-capture marker swap or a lost frame puts one to a few samples 10-30 cm off the
motion, and a tracker jumps back on the next frame. Taken as motion, one such frame in z
is a lift-off that splits a stroke, and one in the plane widens the estimated surface.

A run of at most ``outlier_max_samples`` samples is an outlier when

1. the step into it is at least ``outlier_jump`` long and faster than ``outlier_speed``;
2. the step out of it is too (the tracker jumps back);
3. the sample after it is within reach of the one before it: at most ``outlier_speed``
   times the time between them away (the hand did not move there itself).

Its positions are replaced by the straight line in time between the samples around it,
and its orientations by the orientation before it; force and other columns are kept. The
first or last sample alone off the motion (its one step wild, the next one not) is held
at its neighbour.
Samples keep their indices, so every range in the diagnostics is still the file's.

Notation: t [s], positions [m] in the world frame, shape (N, 3).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .demonstration import Demonstration
from .params import ExtractionParams


@dataclass(frozen=True)
class Outliers:
    """The outlier runs replaced, as half-open (start, stop) sample ranges."""

    runs: tuple[tuple[int, int], ...] = ()

    def to_dict(self, t: np.ndarray) -> dict[str, Any]:
        """JSON-able evidence: each run's sample range and its time [s]."""
        return {
            "replaced": [{"range": [a, b], "time": round(float(t[a]), 6)} for a, b in self.runs],
        }


def find_outliers(t: np.ndarray, p: np.ndarray, params: ExtractionParams) -> Outliers:
    """Runs of samples that jump away from the motion and back (see the module doc).

    Args:
        t: sample times, shape (N,), strictly increasing [s].
        p: positions, shape (N, 3) [m].
        params: outlier_speed [m/s], outlier_jump [m], outlier_max_samples.
    """
    t = np.asarray(t, dtype=float)
    p = np.asarray(p, dtype=float)
    n = len(t)
    if params.outlier_max_samples == 0 or n < 3:
        return Outliers()
    step = np.linalg.norm(np.diff(p, axis=0), axis=1)
    wild = (step >= params.outlier_jump) & (step > params.outlier_speed * np.diff(t))
    runs: list[tuple[int, int]] = []
    # the first or last sample alone off the motion (a tracker that starts or ends wrong)
    if wild[0] and not wild[1]:
        runs.append((0, 1))
    after = 1  # the first sample a run may start at
    for i in np.flatnonzero(wild[:-1]) + 1:  # samples entered by a wild step, up to n - 2
        if i < after:
            continue
        for j in range(i + 1, min(i + params.outlier_max_samples, n - 1) + 1):
            back = float(np.linalg.norm(p[j] - p[i - 1]))
            if wild[j - 1] and back <= params.outlier_speed * (t[j] - t[i - 1]):
                runs.append((int(i), j))
                after = j + 1  # sample j is back on the motion: the next jump starts after it
                break
    if wild[-1] and not wild[-2] and not (runs and runs[-1][1] == n - 1):
        runs.append((n - 1, n))
    return Outliers(tuple(runs))


def replace_outliers(
    demo: Demonstration, params: ExtractionParams
) -> tuple[Demonstration, Outliers]:
    """The demonstration with its outlier runs replaced, and the runs.

    The demonstration itself is returned when it has none.
    """
    found = find_outliers(demo.t, demo.position, params)
    if not found.runs:
        return demo, found
    t = demo.t
    p = np.array(demo.position)
    q = np.array(demo.orientation)
    for a, b in found.runs:
        if a == 0 or b == len(t):  # at an end: held at its neighbour
            k = b if a == 0 else a - 1
            p[a:b], q[a:b] = p[k], q[k]
            continue
        w = ((t[a:b] - t[a - 1]) / (t[b] - t[a - 1]))[:, None]
        p[a:b] = (1.0 - w) * p[a - 1] + w * p[b]
        q[a:b] = q[a - 1]
    return replace(demo, position=p, orientation=q), found
