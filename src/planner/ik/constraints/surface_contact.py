"""Surface contact: which row keeps the contact point on the surface plane?

The signed distance of the contact point from the waypoint along the surface normal
``n`` (the goal's z axis) is ``d = n . (p - p*)``; to first order it changes by
``n . J_lin dq``. While in contact the tolerance is the contact tolerance; on lifts the
same row holds the lift height to the lift tolerance.
"""

from __future__ import annotations

import numpy as np

from .base import Rows, Step


class SurfaceContact:
    """``|n . (p + J_lin dq - p*)| <= band * tolerance`` (one row).

    Args:
        contact_tolerance: allowed distance from the plane in contact [m].
        lift_tolerance: allowed error along the normal on lifts [m].
        band_fraction: fraction of the tolerance used as the QP band (0, 1].
    """

    name = "surface_contact"
    n_rows = 1

    def __init__(
        self, contact_tolerance: float, lift_tolerance: float, band_fraction: float
    ) -> None:
        self.contact_tolerance = contact_tolerance
        self.lift_tolerance = lift_tolerance
        self.band = band_fraction

    def tolerance(self, contact: bool) -> float:
        """[m]"""
        return self.contact_tolerance if contact else self.lift_tolerance

    def rows(self, step: Step) -> Rows:
        """One normalised row."""
        tol = self.tolerance(step.contact)
        n = step.goal_rotation[:, 2]
        e = float(n @ (step.position - step.goal_position)) / tol
        a = (n @ step.jacobian[:3]) / tol
        return Rows(
            a[None, :], np.array([-self.band - e]), np.array([self.band - e]), np.array([-e])
        )

    def error(self, step: Step) -> float:
        """Distance from the plane through the waypoint [m]."""
        return abs(float(step.goal_rotation[:, 2] @ (step.position - step.goal_position)))
