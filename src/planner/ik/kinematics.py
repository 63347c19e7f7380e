"""Contact-frame kinematics on the reduced model: pose and frame Jacobian at q.

Notation: ``q`` Pinocchio configuration, shape (nq,); ``theta`` unwrapped angles,
shape (7,) [rad]; ``J`` the contact frame's Jacobian in LOCAL_WORLD_ALIGNED (origin at
the contact point, axes of the world), shape (6, 7): linear rows [m/rad] then angular
rows [rad/rad].
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

from ..robot import RobotModel

#: The reference frame of every Jacobian this package uses.
JACOBIAN_FRAME = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Kinematics:
    """The robot's reduced model with the tool's contact frame, and a work buffer.

    Args:
        robot: the robot model.
        offset: contact-frame pose in the gripper frame [x, y, z, qx, qy, qz, qw], shape (7,).
    """

    def __init__(self, robot: RobotModel, offset: np.ndarray) -> None:
        self.robot = robot
        self.model, self.frame_id = robot.contact_model(np.asarray(offset, dtype=float))
        self.data = self.model.createData()
        self._omf = self.data.oMf  # the frame poses' container (one proxy, kept)

    def evaluate(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position (3,) [m], rotation (3, 3), Jacobian (6, 7)) of the contact frame at q."""
        jac = pin.computeFrameJacobian(self.model, self.data, q, self.frame_id, JACOBIAN_FRAME)
        # one new 4 x 4 array (Pinocchio's copy of the pose), read through two views
        h = self._omf[self.frame_id].homogeneous
        return h[:3, 3], h[:3, :3], jac

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,) [m], rotation (3, 3)) of the contact frame at q."""
        pin.framesForwardKinematics(self.model, self.data, q)
        pose = self._omf[self.frame_id]
        return pose.translation.copy(), pose.rotation.copy()

    def integrate(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """q (+) dq with Pinocchio's integrate; dq shape (7,) [rad]."""
        return pin.integrate(self.model, q, dq)


def quaternions_to_rotations(quat: np.ndarray) -> np.ndarray:
    """Unit quaternions (x, y, z, w), shape (N, 4) -> rotation matrices, shape (N, 3, 3)."""
    return Rotation.from_quat(np.asarray(quat, dtype=float)).as_matrix()
