"""Joint position limits with margin: which bounds on the step keep every joint inside?"""

from __future__ import annotations

import numpy as np

from .base import Box, Step


class JointLimits:
    """``lower + margin <= theta + dq <= upper - margin`` for joints with limits.

    Args:
        lower, upper: position limits, shape (7,) [rad], -inf / +inf for continuous joints.
        margin: kept inside each limit [rad].
    """

    name = "joint_limits"

    def __init__(self, lower: np.ndarray, upper: np.ndarray, margin: float) -> None:
        self.lower = np.asarray(lower, dtype=float) + margin
        self.upper = np.asarray(upper, dtype=float) - margin
        #: [lower; upper] with margin, shape (2, 7) [rad] (the step solver's box in one go)
        self.bounds = np.array([self.lower, self.upper])

    def box(self, step: Step) -> Box:
        """Bounds on ``dq`` [rad], shape (7,) each."""
        return Box(self.lower - step.theta, self.upper - step.theta)

    def violation(self, theta: np.ndarray) -> np.ndarray:
        """How far each joint is outside its limits with margin [rad], shape (7,), >= 0."""
        return np.maximum(np.maximum(self.lower - theta, theta - self.upper), 0.0)
