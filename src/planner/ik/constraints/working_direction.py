"""Working direction (uni-directional tools): which row keeps contact x along path x?

The yaw about the normal is free for omni-directional tools (this constraint is then
not added). For uni-directional tools the contact frame's x axis ``x`` must follow the
goal's x axis: ``y* . x`` is the sine of the yaw error; a rotation ``w = J_ang dq``
changes it by ``(x x y*) . J_ang dq``.
"""

from __future__ import annotations

import math

import numpy as np

from .base import Rows, Step, skew


class WorkingDirection:
    """``|y* . x + (x x y*) . J_ang dq| <= band * sin(tolerance)`` (one row).

    Args:
        yaw_tolerance: allowed yaw between the tool's and the path's x axes [rad].
        lift_tilt_tolerance: allowed yaw on lifts [rad].
        band_fraction: fraction of the tolerance used as the QP band (0, 1].
    """

    name = "working_direction"
    n_rows = 1

    def __init__(
        self, yaw_tolerance: float, lift_tilt_tolerance: float, band_fraction: float
    ) -> None:
        self.yaw_tolerance = yaw_tolerance
        self.lift_tilt_tolerance = lift_tilt_tolerance
        self.band = band_fraction

    def tolerance(self, contact: bool) -> float:
        """[rad]"""
        return self.yaw_tolerance if contact else self.lift_tilt_tolerance

    def rows(self, step: Step) -> Rows:
        """One normalised row."""
        s = math.sin(self.tolerance(step.contact))
        x = step.rotation[:, 0]
        y_goal = step.goal_rotation[:, 1]
        e = float(y_goal @ x) / s
        # (x x y*) . w = -(y*' skew(x)) w
        a = (y_goal @ skew(x)) @ step.jacobian[3:] * (-1.0 / s)
        return Rows(
            a[None, :], np.array([-self.band - e]), np.array([self.band - e]), np.array([-e])
        )

    def error(self, step: Step) -> float:
        """Yaw of the contact x axis from the goal's x axis about the normal [rad]."""
        x = step.rotation[:, 0]
        return abs(
            math.atan2(float(step.goal_rotation[:, 1] @ x), float(step.goal_rotation[:, 0] @ x))
        )
