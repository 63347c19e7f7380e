"""A stroke piece's geometric path for the timing: derivatives in one pass, shared toppra
constraints.

- :func:`derivatives`: position and first to third derivatives of a cubic spline at many
  points with one interval search (the dense proof evaluates all four at every sample;
  four separate scipy calls would search four times).
- :func:`box_constraints`: toppra's constant joint velocity and acceleration constraints,
  built once per set of limits (toppra formats a description string of the limits in
  every constructor, about a millisecond each, for every solve of every piece).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import toppra.constraint
from scipy.interpolate import CubicSpline


def derivatives(
    spline: CubicSpline, s: np.ndarray, position: bool = True
) -> tuple[np.ndarray | None, np.ndarray, np.ndarray, np.ndarray]:
    """``P(s), P'(s), P''(s), P'''(s)`` of a cubic spline at ``s`` (K,), each (K, d).

    The same values as ``spline(s, k)`` for k = 0..3 (the piece containing ``s``, the end
    pieces extrapolated), with one interval search and Horner's rule on the piece's
    coefficients ``c`` (4, m, d) in powers of ``s - x_i``. ``position=False`` skips
    ``P(s)`` (returned as None): the dense proof needs only the derivatives.
    """
    x, c = spline.x, spline.c
    s = np.asarray(s, dtype=float)
    i = np.clip(np.searchsorted(x, s, side="right") - 1, 0, x.size - 2)
    h = (s - x[i])[:, None]
    c3, c2, c1, c0 = c.take(i, axis=1)  # one gather of the four coefficient rows
    p0 = ((c3 * h + c2) * h + c1) * h + c0 if position else None
    p1 = (3.0 * c3 * h + 2.0 * c2) * h + c1
    p2 = 6.0 * c3 * h + 2.0 * c2
    p3 = 6.0 * c3
    return p0, p1, p2, p3


@lru_cache(maxsize=32)
def _cached(vlim: tuple[float, ...], alim: tuple[float, ...]):
    velocity = toppra.constraint.JointVelocityConstraint(np.array(vlim))
    acceleration = toppra.constraint.JointAccelerationConstraint(np.array(alim))
    return velocity, acceleration


def box_constraints(vlim: np.ndarray, alim: np.ndarray):
    """toppra's ``JointVelocityConstraint(vlim)`` and ``JointAccelerationConstraint(alim)``
    (interpolation discretization) for limits (d,), shared between solves.

    toppra's constraints hold only their limits (the path and grid are passed to each
    solve), so one object serves every piece with the same limits. Raises toppra's
    ``ValueError`` on invalid limits, as the constructors do.
    """
    return _cached(tuple(float(v) for v in vlim), tuple(float(a) for a in alim))
