"""Tool tilt: which rows keep the contact frame's z axis along the surface normal?

With the current z axis ``z`` and the goal's x and y axes ``t1, t2``, ``t_i . z`` is the
sine of the tilt towards ``t_i``. A rotation ``w = J_ang dq`` moves ``z`` by ``w x z``,
so ``t_i . z`` changes by ``(z x t_i) . J_ang dq``.
"""

from __future__ import annotations

import math

from .base import Rows, Step, skew


class ToolTilt:
    """``|t_i . z + (z x t_i) . J_ang dq| <= band * sin(tolerance) / sqrt(2)`` (two rows).

    Args:
        tilt_tolerance: allowed angle between z and the normal in contact [rad].
        lift_tilt_tolerance: allowed angle on lifts [rad].
        band_fraction: fraction of the tolerance used as the QP band (0, 1].
    """

    name = "tool_tilt"
    n_rows = 2

    def __init__(
        self, tilt_tolerance: float, lift_tilt_tolerance: float, band_fraction: float
    ) -> None:
        self.tilt_tolerance = tilt_tolerance
        self.lift_tilt_tolerance = lift_tilt_tolerance
        self.band = band_fraction / math.sqrt(2.0)

    def tolerance(self, contact: bool) -> float:
        """[rad]"""
        return self.tilt_tolerance if contact else self.lift_tilt_tolerance

    def rows(self, step: Step) -> Rows:
        """Two normalised rows."""
        s = math.sin(self.tolerance(step.contact))
        z = step.rotation[:, 2]
        t = step.goal_rotation[:, :2].T
        e = (t @ z) / s
        # (z x t_i) . w = -(t_i' skew(z)) w
        a = (t @ skew(z)) @ step.jacobian[3:] * (-1.0 / s)
        return Rows(a, -self.band - e, self.band - e, -e)

    def error(self, step: Step) -> float:
        """Angle between the contact-frame z axis and the normal [rad]."""
        c = float(step.rotation[:, 2] @ step.goal_rotation[:, 2])
        return math.acos(min(1.0, max(-1.0, c)))
