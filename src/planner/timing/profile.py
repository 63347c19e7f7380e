"""A TOPP-RA path-velocity profile made jerk-bounded by a moving average (box filter).

TOPP-RA's constant-acceleration parametrization (toppra's ``ParametrizeConstAccel``)
moves the path parameter ``s`` [rad of joint-space chord] with a piecewise-constant
path acceleration: on grid interval i (``s_i .. s_{i+1}``, path velocities
``sd_i, sd_{i+1}``) it lasts ``h_i = 2 (s_{i+1} - s_i) / (sd_i + sd_{i+1})`` with
``sdd_i = (sd_{i+1} - sd_i) / h_i``. Its joint accelerations jump at every grid
point, from rest to full acceleration in no time at the ends.

The filtered profile averages that motion over a sliding window of width ``W`` [s]
(the original is extended with rest before 0 and after its end ``D``)::

    s_f(t) = (1 / W) * integral_{t-W}^{t} s(x) dx,      t in [0, D + W]

so, with ``S`` the antiderivative of ``s``::

    s_f = (S(t) - S(t-W)) / W      sd_f   = (s(t) - s(t-W)) / W
    sdd_f = (sd(t) - sd(t-W)) / W  sddd_f = (sdd(t) - sdd(t-W)) / W

Properties, all exact: the path length is kept (``s_f(D + W) = s(D)``); ``s_f`` is
non-decreasing (an average of a non-decreasing function); the profile starts and
ends at rest with zero path acceleration; ``sdd_f`` is continuous (``sd`` is) and the
path jerk is bounded by ``max |sdd(t) - sdd(t-W)| / W``; ``sd_f`` and ``sdd_f`` are
averages of ``sd`` and ``sdd``, so they never exceed the original's extremes. The
duration grows by exactly ``W``. Convolving a trapezoidal velocity profile with a box
of width ``a / J`` gives the classical jerk-limited "double S" profile with jerk
``J``, which is why ``W = max_j(a_j / J_j)`` is the natural width (see
:func:`planner.timing.strokes.time_stroke`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import TimingInfeasible


@dataclass(frozen=True)
class BoxFilteredProfile:
    """The box-filtered path profile of one rest-to-rest TOPP-RA solution.

    Attributes:
        knots: times of the original grid points, shape (m + 1,) [s]; knots[-1] is the
            TOPP-RA duration D.
        s: path positions at the knots (toppra's grid), shape (m + 1,).
        sd: path velocities at the knots, shape (m + 1,) [1/s].
        sdd: constant path acceleration of each interval, shape (m,) [1/s^2].
        area: integral of the original s(t) from 0 to each knot, shape (m + 1,) [s].
        width: the window W [s].
    """

    knots: np.ndarray
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    area: np.ndarray
    width: float

    @classmethod
    def from_grid(
        cls, gridpoints: np.ndarray, sd: np.ndarray, width: float, segment: int = -1
    ) -> BoxFilteredProfile:
        """Build from toppra's grid (m + 1,) and path velocities (m + 1,), window ``width`` [s].

        Raises:
            TimingInfeasible: an interior interval has zero speed at both ends (the path
                would never be traversed) or ``width`` is not positive.
        """
        s = np.asarray(gridpoints, dtype=float)
        v = np.maximum(np.asarray(sd, dtype=float), 0.0)  # toppra's sd^2 may round below 0
        ds = np.diff(s)
        vsum = v[:-1] + v[1:]
        if np.any(vsum <= 0.0) or not width > 0.0:
            raise TimingInfeasible(
                segment, "toppra returned zero path speed inside the path (a zero limit?)"
            )
        h = 2.0 * ds / vsum
        acc = (v[1:] - v[:-1]) / h
        knots = np.concatenate([[0.0], np.cumsum(h)])
        area = np.concatenate(
            [[0.0], np.cumsum(s[:-1] * h + v[:-1] * h**2 / 2.0 + acc * h**3 / 6.0)]
        )
        return cls(knots, s, v, acc, area, float(width))

    @property
    def optimum(self) -> float:
        """Duration D of the unfiltered profile [s]."""
        return float(self.knots[-1])

    @property
    def duration(self) -> float:
        """Duration D + W of the filtered profile [s]."""
        return self.optimum + self.width

    def kinks(self) -> np.ndarray:
        """Times where the filtered path jerk may jump (knots and knots + W), shape (2m + 2,)."""
        return np.concatenate([self.knots, self.knots + self.width])

    def _original(self, t: np.ndarray) -> np.ndarray:
        """[S, s, sd, sdd] of the unfiltered motion, extended at rest, shape (4, K)."""
        d = self.optimum
        i = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, self.sdd.size - 1)
        tau = np.clip(t, 0.0, d) - self.knots[i]
        s0, v0, a = self.s[i], self.sd[i], self.sdd[i]
        inside = (t >= 0.0) & (t < d)
        out = np.empty((4, t.size))
        out[0] = self.area[i] + s0 * tau + v0 * tau**2 / 2.0 + a * tau**3 / 6.0
        out[1] = s0 + v0 * tau + a * tau**2 / 2.0
        out[2] = np.where(inside, v0 + a * tau, 0.0)
        out[3] = np.where(inside, a, 0.0)
        before, after = t < 0.0, t >= d
        out[0] = np.where(
            before, self.s[0] * t, np.where(after, self.area[-1] + self.s[-1] * (t - d), out[0])
        )
        out[1] = np.where(before, self.s[0], np.where(after, self.s[-1], out[1]))
        return out

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Filtered path position, velocity, acceleration, jerk at times t (K,) [s].

        The path jerk is piecewise constant; at a jump the right-hand value is returned.
        """
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        f = (self._original(t) - self._original(t - self.width)) / self.width
        s = np.clip(f[0], self.s[0], self.s[-1])
        return s, f[1], f[2], f[3]
