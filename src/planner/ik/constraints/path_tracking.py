"""The in-plane path: which rows keep the contact point on its waypoint within the plane?

With the goal's x and y axes ``t1, t2`` (in the surface plane), the in-plane error is
``e_i = t_i . (p - p*)``; to first order it changes by ``t_i . J_lin dq``.
"""

from __future__ import annotations

import math

from .base import Rows, Step


class PathTracking:
    """``|t_i . (p + J_lin dq - p*)| <= band * tolerance / sqrt(2)`` (two rows).

    Each component gets ``1/sqrt(2)`` of the band so the in-plane norm stays inside it.

    Args:
        path_tolerance: allowed in-plane distance in contact [m].
        lift_tolerance: allowed in-plane distance on lifts [m].
        band_fraction: fraction of the tolerance used as the QP band (0, 1].
    """

    name = "path_tracking"
    n_rows = 2

    def __init__(self, path_tolerance: float, lift_tolerance: float, band_fraction: float) -> None:
        self.path_tolerance = path_tolerance
        self.lift_tolerance = lift_tolerance
        self.band = band_fraction / math.sqrt(2.0)

    def tolerance(self, contact: bool) -> float:
        """[m]"""
        return self.path_tolerance if contact else self.lift_tolerance

    def rows(self, step: Step) -> Rows:
        """Two normalised rows."""
        tol = self.tolerance(step.contact)
        t = step.goal_rotation[:, :2].T
        e = (t @ (step.position - step.goal_position)) / tol
        a = (t @ step.jacobian[:3]) / tol
        return Rows(a, -self.band - e, self.band - e, -e)

    def error(self, step: Step) -> float:
        """In-plane distance from the waypoint [m]."""
        e = (step.position - step.goal_position) @ step.goal_rotation[:, :2]
        return math.hypot(float(e[0]), float(e[1]))
