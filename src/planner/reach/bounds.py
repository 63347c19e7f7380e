"""Proofs that a surface point is out of the arm's reach, before any point IK.

Notation: the *shoulder* is the origin of the first joint of the chain that carries the
contact frame (its parent is the world, so it never moves); the *end joint* is the joint
the contact frame is attached to (the arm's last joint), whose origin sits at a fixed
offset ``w`` in the contact frame.

:func:`reach_bound` proves an upper bound ``r`` of the shoulder-to-end-joint distance: the
sum of the joint-to-joint offsets of the chain (triangle inequality; every joint before
the end joint is revolute, so its motion keeps the next joint's origin at a fixed
distance). With the contact frame on the point ``p`` and its z axis along the normal ``n``,
the end joint's origin lies on the circle of centre ``p + n w_z`` and radius ``|w_xy|``
(any yaw); a converged point IK may be off by the position tolerance and tilted by the
tilt tolerance, which moves that origin by at most ``position_tolerance + |w|
tilt_tolerance`` (``tolerance``). A point whose circle stays further than ``r`` plus that
tolerance from the shoulder is reached by no configuration, with or without the joint
limits: every start of the point IK fails there, so the map's verdict is ``out_of_reach``
whether or not the IK runs (:meth:`ReachBound.far`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .solver import PointSolver

#: Pinocchio joint types whose origin stays put as they move (revolute, any axis); the
#: chain bound of :func:`reach_bound` needs only these.
REVOLUTE_PREFIX = "JointModelR"
#: Float slack added to the chain bound [m] (sums of a few 0.1 m lengths).
BOUND_SLACK = 1.0e-9


@dataclass(frozen=True)
class ReachBound:
    """A proved reach bound (see the module doc).

    Attributes:
        shoulder: the shoulder in the world, shape (3,) [m].
        radius: largest possible shoulder-to-end-joint distance [m] (slack included).
        offset: the end joint's origin in the contact frame, shape (3,) [m].
        tolerance: how far a converged point IK may move that origin [m].
    """

    shoulder: np.ndarray
    radius: float
    offset: np.ndarray
    tolerance: float

    def far(self, points: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """Mask of world points, shape (N, 3) [m], that no configuration reaches with the
        contact z axis along ``normal`` (3,) (unit), shape (N,)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        centre = pts + np.asarray(normal, dtype=float) * float(self.offset[2])
        slack = float(np.linalg.norm(self.offset[:2]))
        gap = np.linalg.norm(centre - self.shoulder, axis=1) - slack - self.tolerance
        return gap > self.radius


def reach_bound(solver: PointSolver) -> ReachBound | None:
    """The proved bound of ``solver``'s contact frame; ``None`` when a joint before the end
    joint is not revolute."""
    model, fid = solver.model, solver.fid
    chain = []
    j = int(model.frames[fid].parentJoint)
    while j > 0:
        chain.append(j)
        j = int(model.parents[j])
    chain.reverse()
    if not chain:
        return None
    if not all(model.joints[j].shortname().startswith(REVOLUTE_PREFIX) for j in chain[:-1]):
        return None
    data = model.createData()
    pin.framesForwardKinematics(model, data, solver.neutral)
    shoulder = data.oMi[chain[0]].translation.copy()
    offset = (data.oMf[fid].inverse() * data.oMi[chain[-1]]).translation.copy()
    radius = sum(float(np.linalg.norm(model.jointPlacements[j].translation)) for j in chain[1:])
    p = solver.params
    tolerance = p.position_tolerance + float(np.linalg.norm(offset)) * p.tilt_tolerance
    return ReachBound(shoulder, radius + BOUND_SLACK, offset, tolerance)
