"""The robot: one arm's reduced Pinocchio model, its limits, and the YAML that names them.

This module is the public entry point; the pieces live in modules named after them:

- :mod:`planner.robot_model`: :class:`RobotModel` (limits, ``to_config`` /
  ``to_angles``, ``fk`` / ``fk_many``, ``contact_model``) and the notation
  (``angles``, shape (7,) [rad], unwrapped; ``q``, shape (nq,); world frame).
- :mod:`planner.urdf`: :func:`find_urdf` (the URDF through example-robot-data),
  :func:`base_placement`, and the reduced, world-placed model.
- :mod:`planner.robot_yaml`: :func:`load_robot`, reading and validating the robot
  YAML (default: the packaged ``robots/pr2.yaml``).
"""

from __future__ import annotations

from .robot_model import CONTACT_FRAME, RobotModel
from .robot_model import _pose_se3 as _pose_se3  # private, kept for planner.reach.solver
from .robot_yaml import DEFAULT_BASE_FRAME, LIMIT_KEYS, ROBOT_KEYS, load_robot
from .urdf import TORSO_JOINT, URDF_DISTRIBUTION, URDF_PREFIX, base_placement, find_urdf

__all__ = [
    "CONTACT_FRAME",
    "DEFAULT_BASE_FRAME",
    "LIMIT_KEYS",
    "ROBOT_KEYS",
    "TORSO_JOINT",
    "URDF_DISTRIBUTION",
    "URDF_PREFIX",
    "RobotModel",
    "base_placement",
    "find_urdf",
    "load_robot",
]
