"""Symbolic (CasADi) forward kinematics of the reduced arm, built from its Pinocchio model.

The pip wheel of Pinocchio has no ``pinocchio.casadi``, so the chain is rebuilt here:
walking from the contact frame's parent joint to the root, each joint contributes its
placement in its parent (``model.jointPlacements[i]``, numeric SE3) followed by its motion
(a rotation about, or a translation along, the constant axis of its motion subspace).

Notation: ``theta`` are the arm's joint angles, shape (nv,) = (7,) [rad], one CasADi
variable per degree of freedom in tangent order (``joint.idx_v``). Continuous joints
(Pinocchio's RUBX/RUBY/RUBZ, nq = 2 storing cos and sin) take their ANGLE here, so
values past +-pi are valid and give the same pose as the wrapped angle. ``p`` is the
contact point in the world, shape (3,) [m]; ``R`` the contact frame's rotation, shape
(3, 3), columns = axes in the world. ``J`` is the contact frame's Jacobian in
LOCAL_WORLD_ALIGNED (as :mod:`.kinematics`), shape (6, 7): linear rows [m/rad] (the
derivative of ``p``) then angular rows [rad/rad] (the joints' world axes).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from ..errors import InvalidConfig
from ..robot import RobotModel

#: Shortnames of one-degree-of-freedom joints that rotate about a constant axis.
REVOLUTE = frozenset(
    {
        "JointModelRX",
        "JointModelRY",
        "JointModelRZ",
        "JointModelRevoluteUnaligned",
        "JointModelRUBX",
        "JointModelRUBY",
        "JointModelRUBZ",
        "JointModelRevoluteUnboundedUnaligned",
    }
)
#: Shortnames of one-degree-of-freedom joints that translate along a constant axis.
PRISMATIC = frozenset(
    {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
)


@dataclass(frozen=True, eq=False)
class SymbolicChain:
    """CasADi functions of the contact frame of one (robot, tool offset) pair.

    Attributes:
        fk: ``theta (nv,) [rad] -> (p (3,) [m], R (3, 3))``.
        jacobian: ``theta (nv,) [rad] -> J (6, nv)`` in LOCAL_WORLD_ALIGNED.
        nv: number of joint variables (7 on the PR2 arm).
    """

    fk: ca.Function
    jacobian: ca.Function
    nv: int

    def pose(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Numeric (p (3,) [m], R (3, 3)) at ``theta`` (nv,) [rad]."""
        p, r = self.fk(np.asarray(theta, dtype=float))
        return np.asarray(p).reshape(3), np.asarray(r)

    def frame_jacobian(self, theta: np.ndarray) -> np.ndarray:
        """Numeric J, shape (6, nv), at ``theta`` (nv,) [rad]."""
        return np.asarray(self.jacobian(np.asarray(theta, dtype=float)))


def joint_axis(joint: pin.JointModel) -> tuple[str, np.ndarray]:
    """("revolute" | "prismatic", unit axis in the joint frame, shape (3,)) of one joint.

    The axis is read from the joint's motion subspace (constant for these joint types),
    which also covers unaligned joints whose axis Python does not expose.

    Raises:
        InvalidConfig: a joint with more than one degree of freedom or of another type.
    """
    name = joint.shortname()
    if joint.nv != 1 or name not in REVOLUTE | PRISMATIC:
        raise InvalidConfig(
            f"joint type {name} (nv={joint.nv}) has no symbolic model; "
            "supported: 1-dof revolute, continuous or prismatic",
            field="model",
        )
    data = joint.createData()
    q = np.zeros(joint.nq)
    if joint.nq == 2:
        q[0] = 1.0  # (cos, sin) of angle 0
    joint.calc(data, q)
    s = np.asarray(data.S).reshape(6)
    kind = "revolute" if name in REVOLUTE else "prismatic"
    axis = s[3:] if kind == "revolute" else s[:3]
    return kind, axis / np.linalg.norm(axis)


def _rotation(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rodrigues' rotation about a numeric unit ``axis`` by a symbolic ``angle`` [rad]."""
    k = ca.DM(pin.skew(axis))
    return ca.DM.eye(3) + ca.sin(angle) * k + (1.0 - ca.cos(angle)) * (k @ k)


def chain_expressions(
    model: pin.Model, frame_id: int, local: pin.SE3, theta: ca.SX
) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Symbolic (p (3,), R (3, 3), J (6, nv)) of ``frame * local`` in the world.

    Args:
        model: a Pinocchio model whose joints are 1-dof (see :func:`joint_axis`).
        frame_id: the frame whose pose (times ``local``) is wanted.
        local: pose of the wanted frame in that frame.
        theta: symbolic joint variables, shape (nv,) [rad or m].
    """
    frame = model.frames[frame_id]
    support = []
    j = int(frame.parentJoint)
    while j > 0:
        support.append(j)
        j = int(model.parents[j])
    rot: ca.SX = ca.SX.eye(3)
    pos: ca.SX = ca.SX.zeros(3)
    angular = ca.SX.zeros(3, model.nv)
    for j in reversed(support):
        jm = model.joints[j]
        kind, axis = joint_axis(jm)
        placement = model.jointPlacements[j]
        pos = pos + rot @ ca.DM(placement.translation)
        rot = rot @ ca.DM(placement.rotation)
        x = theta[jm.idx_v]
        if kind == "revolute":
            angular[:, jm.idx_v] = rot @ ca.DM(axis)
            rot = rot @ _rotation(axis, x)
        else:
            pos = pos + rot @ ca.DM(axis) * x
    tip = frame.placement * local
    pos = pos + rot @ ca.DM(tip.translation)
    rot = rot @ ca.DM(tip.rotation)
    jac = ca.vertcat(ca.jacobian(pos, theta), angular)
    return pos, rot, jac


def build_chain(robot: RobotModel, offset: np.ndarray | None = None) -> SymbolicChain:
    """CasADi forward kinematics and Jacobian of the robot's contact frame.

    Args:
        robot: the robot model (its reduced, world-placed Pinocchio model).
        offset: contact-frame pose in the gripper frame [x, y, z, qx, qy, qz, qw],
            shape (7,) [m]; ``None`` for the gripper frame itself.

    Returns:
        The functions, evaluating what ``robot.fk(theta, offset)`` and Pinocchio's
        LOCAL_WORLD_ALIGNED frame Jacobian evaluate.
    """
    model, frame_id = robot.contact_model(offset)
    return chain_from_model(model, frame_id, pin.SE3.Identity())


def chain_from_model(model: pin.Model, frame_id: int, local: pin.SE3) -> SymbolicChain:
    """:func:`build_chain` on any model of 1-dof joints (frame ``frame_id`` times ``local``)."""
    theta = ca.SX.sym("theta", model.nv)
    p, r, jac = chain_expressions(model, frame_id, local, theta)
    fk = ca.Function("fk", [theta], [p, r], ["theta"], ["p", "R"])
    jf = ca.Function("jacobian", [theta], [jac], ["theta"], ["J"])
    return SymbolicChain(fk, jf, int(model.nv))
