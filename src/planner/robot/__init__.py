"""The robot: one arm's reduced Pinocchio model, its limits, its geometry, and its YAML.

Public surface (everything else in this package is internal):

- :func:`load_robot` reads a robot YAML (a bundled robot by name: ``pr2``, the default,
  ``panda``, ``ur5``; or a file) into a :class:`RobotModel`: limits, ``to_config`` /
  ``to_angles``, ``fk`` / ``fk_many`` / ``fk_positions``, ``contact_model``,
  ``flange_offset``.
- :class:`RobotGeometry` (``robot_geometry(robot)``): the URDF's collision meshes on the
  reduced model and the self-collision pairs the SRDF leaves enabled.
- :func:`find_urdf` resolves ``example-robot-data:<path>`` or a file path;
  :func:`base_placement` is the world-from-base transform of a base pose.

Modules: :mod:`.model` (RobotModel, notation and frames), :mod:`.description` (the
YAML), :mod:`.urdf` (finding, reducing and placing the URDF model), :mod:`.geometry`.
"""

from __future__ import annotations

from .description import (
    DEFAULT_BASE_FRAME,
    DEFAULT_ROBOT,
    LIMIT_KEYS,
    ROBOT_KEYS,
    bundled_robots,
    load_robot,
    robot_source,
)
from .geometry import RobotGeometry, robot_full_model, robot_geometry
from .model import CONTACT_FRAME, RobotModel
from .model import _pose_se3 as _pose_se3  # private, kept for planner.reach.solver
from .urdf import URDF_DISTRIBUTION, URDF_PREFIX, base_placement, find_urdf

__all__ = [
    "CONTACT_FRAME",
    "DEFAULT_BASE_FRAME",
    "DEFAULT_ROBOT",
    "LIMIT_KEYS",
    "ROBOT_KEYS",
    "URDF_DISTRIBUTION",
    "URDF_PREFIX",
    "RobotGeometry",
    "RobotModel",
    "base_placement",
    "bundled_robots",
    "find_urdf",
    "load_robot",
    "robot_full_model",
    "robot_geometry",
    "robot_source",
]
