"""Joint velocity limits per step: which bounds keep |theta - theta_prev| <= v * dt?"""

from __future__ import annotations

import numpy as np

from .base import Box, Step


class VelocityLimits:
    """``|theta + dq - theta_prev| <= velocity * dt`` for every joint.

    The bound is on the whole change since the previous waypoint, so several QP
    iterations at one waypoint cannot add up past it. At the first waypoint
    (``theta_prev is None``) there is no bound.

    Args:
        velocity: joint velocity limits, shape (7,) [rad/s].
    """

    name = "velocity_limits"

    def __init__(self, velocity: np.ndarray) -> None:
        self.velocity = np.asarray(velocity, dtype=float)
        #: [-velocity; velocity], shape (2, 7) [rad/s] (the step solver's box in one go)
        self.signed = np.array([-self.velocity, self.velocity])
        self._free = Box(
            np.full(self.velocity.shape, -np.inf), np.full(self.velocity.shape, np.inf)
        )

    def box(self, step: Step) -> Box:
        """Bounds on ``dq`` [rad], shape (7,) each."""
        if step.theta_prev is None:
            return self._free
        reach = self.velocity * step.dt
        moved = step.theta - step.theta_prev
        return Box(-reach - moved, reach - moved)
