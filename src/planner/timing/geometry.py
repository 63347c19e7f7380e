"""A stroke piece's geometric path for the timing: derivatives in one pass, shared toppra
constraints.

- :func:`derivatives` (:class:`SplineDerivatives`): position and first to third
  derivatives of a cubic spline at many points with one interval search (the dense proof
  evaluates all four at every sample; four separate scipy calls would search four times).
- :func:`box_constraints`: toppra's constant joint velocity and acceleration constraints,
  built once per set of limits (toppra formats a description string of the limits in
  every constructor, about a millisecond each, for every solve of every piece).
"""

from __future__ import annotations

from dataclasses import dataclass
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
    ``P(s)`` (returned as None): the dense proof needs only the derivatives. A path
    evaluated many times builds its :class:`SplineDerivatives` once instead.
    """
    return SplineDerivatives.of(spline)(s, position)


@dataclass(frozen=True)
class SplineDerivatives:
    """:func:`derivatives` of one cubic spline, with its scaled coefficients formed once.

    Attributes:
        x: the spline's knots (m + 1,).
        c: its coefficients (4, m, d), highest power first (scipy's ``CubicSpline.c``).
        scaled: ``c1, 2 c2, 3 c3, 6 c3`` (4, m, d) (c3 the cubic coefficient): the
            derivatives' Horner coefficients, the products the evaluation would otherwise
            form at every sample (the same values).
    """

    x: np.ndarray
    c: np.ndarray
    scaled: np.ndarray

    @classmethod
    def of(cls, spline: CubicSpline) -> SplineDerivatives:
        """From a scipy cubic spline."""
        c = spline.c
        return cls(spline.x, c, np.stack([c[2], 2.0 * c[1], 3.0 * c[0], 6.0 * c[0]]))

    def __call__(
        self, s: np.ndarray, position: bool = True
    ) -> tuple[np.ndarray | None, np.ndarray, np.ndarray, np.ndarray]:
        """The position (None unless ``position``) and first to third derivatives at
        ``s`` (K,), each (K, d), as :func:`derivatives`."""
        x = self.x
        s = np.asarray(s, dtype=float)
        i = np.clip(np.searchsorted(x, s, side="right") - 1, 0, x.size - 2)
        h = (s - x[i])[:, None]
        c1, c2x2, c3x3, c3x6 = self.scaled.take(i, axis=1)  # one gather of the four rows
        p0 = None
        if position:
            c3, c2, _, c0 = self.c.take(i, axis=1)
            p0 = ((c3 * h + c2) * h + c1) * h + c0
        p1 = (c3x3 * h + c2x2) * h + c1
        p2 = c3x6 * h + c2x2
        return p0, p1, p2, c3x6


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
