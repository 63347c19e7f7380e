"""The robot model: a reduced Pinocchio model of one arm, with its limits and kinematics.

Notation: ``angles`` are the arm's joint angles as the files carry them, shape (n,)
[rad], unwrapped (continuous joints may exceed +-pi); n = 7 on the PR2 and the Panda,
6 on the UR5. ``q`` is Pinocchio's configuration of the reduced model, shape (nq,)
(nq = 9 on the PR2 arm: each continuous joint takes two entries, cos and sin). Tangent
vectors (velocities, steps) have shape (nv,) = (n,) and are in joint order.

Frames: ``F`` the flange (the URDF frame ``tool_mount.frame`` of the robot YAML), ``M``
the tool's mounting point (``tool_mount.offset``: M in F), ``C`` a tool's contact frame
(its ``offset`` in ``robots/tools.yaml``: C in M). Every ``offset`` argument below is
C in M; :meth:`RobotModel.flange_offset` gives C in F, as plan files carry it.

The world frame is the robot base frame moved by ``base_pose`` = [x, y, yaw]
(m, m, rad); the reduced model is built with that placement, so every Pinocchio
quantity (``oMf``, frame Jacobians) is already in the world frame.
:func:`planner.robot_yaml.load_robot` builds a :class:`RobotModel` from a robot YAML.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from extraction.plain import plain

from ..errors import InvalidConfig

#: Name of the frame added for a tool's contact point.
CONTACT_FRAME = "cleanplan_contact"


def _pose_se3(offset: np.ndarray) -> pin.SE3:
    """[x, y, z, qx, qy, qz, qw] -> SE3 (the quaternion is normalised)."""
    o = np.asarray(offset, dtype=float).reshape(-1)
    if o.shape != (7,) or not np.all(np.isfinite(o)) or np.linalg.norm(o[3:]) < 0.5:
        raise InvalidConfig(
            f"tool offset must be [x, y, z, qx, qy, qz, qw], got {plain(o)}", field="offset"
        )
    quat = pin.Quaternion(o[6], o[3], o[4], o[5])  # Eigen order: w, x, y, z
    quat.normalize()
    return pin.SE3(quat.matrix(), o[:3].copy())


@dataclass(frozen=True, eq=False)
class RobotModel:
    """One arm of a robot, reduced to its joints, with limits in joint order.

    Attributes:
        name: robot name from the YAML.
        urdf, srdf: the URDF and SRDF as named in the YAML (``"example-robot-data:..."``
            or a path); urdf_path, srdf_path: the files they resolve to.
        source: the robot YAML (a bundled name's resource, or the file), for messages.
        joint_names: the n arm joints.
        flange_frame: the URDF frame the tool mount is given in.
        mount: the tool's mounting point M in the flange frame, [x, y, z, qx, qy, qz, qw],
            shape (7,) [m].
        base_frame: the URDF frame that ``base_pose`` places in the world.
        footprint: the base's footprint [length along base x, width along base y],
            centred on the base frame, shape (2,) [m].
        workspace: world corner [x, y, z] [m] of a level work surface the arm reaches
            well from base_pose [0, 0, 0] (the demo's training-surface placement), shape
            (3,), or ``None``.
        lower, upper: position limits, shape (n,) [rad]: the URDF's ``<limit>``, narrowed to
            ``soft_limits``; -inf / +inf for continuous joints.
        continuous: True for joints without position limits, shape (n,).
        velocity: velocity limits, shape (n,) [rad/s] (URDF, tightened by the YAML).
        acceleration: shape (n,) [rad/s^2]; jerk: shape (n,) [rad/s^3] (from the YAML).
        position_margin: margin kept inside the position limits [rad].
        rest: rest configuration, unwrapped angles, shape (n,) [rad].
        base_pose: [x, y, yaw] of the base in the world (m, m, rad), shape (3,).
        torso_joint: the held joint ``--torso`` sets, or ``None``; torso: its value [m]
            (0 without one); fixed_joints: every held joint's value [m or rad].
        soft_limits: the URDF safety-controller soft limits the planner holds, by joint
            name, (lower, upper) [rad or m] (``limits.soft_limits``; empty when false or
            when the URDF gives none): ``lower`` and ``upper`` lie inside them, and so do
            the held joints. holds_soft_limits: the YAML's ``limits.soft_limits``.
        model: the reduced Pinocchio model (world-placed); flange_frame_id: its frame id.
    """

    name: str
    urdf: str
    srdf: str
    urdf_path: Path
    srdf_path: Path
    source: str
    joint_names: tuple[str, ...]
    flange_frame: str
    mount: np.ndarray
    base_frame: str
    footprint: np.ndarray
    workspace: np.ndarray | None
    lower: np.ndarray
    upper: np.ndarray
    continuous: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    position_margin: float
    rest: np.ndarray
    base_pose: np.ndarray
    torso_joint: str | None
    torso: float
    fixed_joints: Mapping[str, float]
    soft_limits: Mapping[str, tuple[float, float]]
    holds_soft_limits: bool
    model: pin.Model = field(repr=False)
    flange_frame_id: int = field(repr=False)
    _neutral: np.ndarray = field(repr=False)
    _mount_se3: pin.SE3 = field(repr=False)

    def __post_init__(self) -> None:
        for name in (
            "lower",
            "upper",
            "continuous",
            "velocity",
            "acceleration",
            "jerk",
            "rest",
            "base_pose",
            "mount",
            "footprint",
            "_neutral",
        ):
            arr = np.array(getattr(self, name))
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "fixed_joints", MappingProxyType(dict(self.fixed_joints)))
        object.__setattr__(self, "soft_limits", MappingProxyType(dict(self.soft_limits)))

    @property
    def spec(self) -> str:
        """What ``load_robot`` takes to load this robot again: the bundled robot's name,
        or the robot YAML's path."""
        bundled = "planner.robots/"
        return (
            self.source[len(bundled) : -len(".yaml")]
            if self.source.startswith(bundled)
            else self.source
        )

    def file_reference(self, which: str) -> str:
        """The ``urdf`` or ``srdf`` as a plan file names it: the package reference, or the
        resolved absolute path of a file the YAML named by path."""
        spec = self.urdf if which == "urdf" else self.srdf
        path = self.urdf_path if which == "urdf" else self.srdf_path
        return spec if ":" in spec and not Path(spec).is_absolute() else str(path)

    def flange_offset(self, offset: np.ndarray | None) -> np.ndarray:
        """A contact frame C given in the mounting point M, as C in the flange frame F.

        Args:
            offset: C in M, [x, y, z, qx, qy, qz, qw], shape (7,) [m]; ``None``: M itself.

        Returns:
            C in F, [x, y, z, qx, qy, qz, qw], shape (7,) [m, unit quaternion, qw >= 0].
        """
        pose = self._local(offset)
        quat = pin.Quaternion(pose.rotation)
        quat.normalize()
        xyzw = np.array([quat.x, quat.y, quat.z, quat.w])
        if xyzw[3] < 0.0:
            xyzw = -xyzw
        return np.concatenate([pose.translation, xyzw])

    def _local(self, offset: np.ndarray | None) -> pin.SE3:
        """C in F as an SE3 (``offset``: C in M, or ``None`` for M)."""
        return self._mount_se3 if offset is None else self._mount_se3 * _pose_se3(offset)

    @property
    def nq(self) -> int:
        """Size of Pinocchio's configuration vector of the reduced model."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of arm joints (tangent-space size)."""
        return int(self.model.nv)

    def to_config(self, angles: np.ndarray) -> np.ndarray:
        """Unwrapped angles, shape (n,) [rad] -> Pinocchio configuration, shape (nq,)."""
        a = np.asarray(angles, dtype=float)
        if a.shape != (self.nv,):
            raise ValueError(f"angles must have shape ({self.nv},), got {a.shape}")
        return pin.integrate(self.model, self._neutral, a)

    def to_angles(self, q: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
        """Pinocchio configuration, shape (nq,) -> unwrapped angles, shape (n,) [rad].

        Continuous joints come out within pi of ``reference`` (unwrapped angles, shape
        (n,) [rad]; default all zeros), so a sequence converted with the previous sample as
        reference never jumps by 2 pi.
        """
        ref = np.zeros(self.nv) if reference is None else np.asarray(reference, dtype=float)
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,) or ref.shape != (self.nv,):
            raise ValueError(f"q must have shape ({self.nq},), reference ({self.nv},)")
        return ref + pin.difference(self.model, self.to_config(ref), q)

    def contact_model(self, offset: np.ndarray | None) -> tuple[pin.Model, int]:
        """A copy of the reduced model with a frame at the tool's contact point.

        Args:
            offset: contact-frame pose in the mounting point [x, y, z, qx, qy, qz, qw],
                shape (7,) [m]; ``None`` for the mounting point itself.

        Returns:
            (model, frame id of the contact frame).
        """
        model = pin.Model(self.model)
        grip = model.frames[self.flange_frame_id]
        frame = pin.Frame(
            CONTACT_FRAME,
            grip.parentJoint,
            self.flange_frame_id,
            grip.placement * self._local(offset),
            pin.FrameType.OP_FRAME,
        )
        return model, int(model.addFrame(frame))

    def fk(
        self, angles: np.ndarray, offset: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Contact-frame pose in the world frame.

        Args:
            angles: joint angles, shape (n,) [rad].
            offset: contact-frame pose in the mounting point, shape (7,); ``None``: the
                mounting point.

        Returns:
            (position, shape (3,) [m]; rotation, shape (3, 3), columns = frame axes).
        """
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self.to_config(angles))
        pose = data.oMf[self.flange_frame_id] * self._local(offset)
        return pose.translation.copy(), pose.rotation.copy()

    def fk_many(
        self, angles: np.ndarray, offset: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Contact-frame poses of many configurations in the world frame.

        Args:
            angles: joint angles, shape (K, n) [rad].
            offset: contact-frame pose in the mounting point, shape (7,); ``None``: the
                mounting point.

        Returns:
            (positions, shape (K, 3) [m]; rotations, shape (K, 3, 3)).
        """
        shape = np.shape(angles)
        rot = np.empty((shape[0] if len(shape) == 2 else 0, 3, 3))  # else _flange_many raises

        def pose_of(flange: pin.SE3, local: pin.SE3, k: int) -> np.ndarray:
            pose = flange * local
            rot[k] = pose.rotation
            return pose.translation

        return self._flange_many(angles, offset, pose_of), rot

    def fk_positions(self, angles: np.ndarray, offset: np.ndarray | None = None) -> np.ndarray:
        """Contact-frame positions of many configurations, shape (K, 3) [m]: the positions
        of :meth:`fk_many`, bit for bit, without composing the rotations.

        Args:
            angles: joint angles, shape (K, n) [rad].
            offset: contact-frame pose in the mounting point, shape (7,); ``None``: the
                mounting point.
        """
        return self._flange_many(
            angles, offset, lambda flange, local, _: flange.act(local.translation)
        )

    def _flange_many(self, angles: np.ndarray, offset: np.ndarray | None, position) -> np.ndarray:
        """Forward kinematics of each configuration (K, n) [rad] up to the flange frame,
        then ``position(flange pose, contact offset pose, k)`` -> contact position (3,)
        [m]; returns the positions (K, 3)."""
        a = np.asarray(angles, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.nv:
            raise ValueError(f"angles must have shape (K, {self.nv}), got {a.shape}")
        data = self.model.createData()
        local = self._local(offset)
        pos = np.empty((a.shape[0], 3))
        model, fid, neutral = self.model, self.flange_frame_id, self._neutral
        for k in range(a.shape[0]):
            # the joints' placements, then only the one frame read (not all the model's)
            pin.forwardKinematics(model, data, pin.integrate(model, neutral, a[k]))
            pos[k] = position(pin.updateFramePlacement(model, data, fid), local, k)
        return pos

    def within_limits(self, angles: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Mask, shape (n,): joint inside [lower + margin, upper - margin] (continuous: True)."""
        a = np.asarray(angles, dtype=float)
        return (a >= self.lower + margin) & (a <= self.upper - margin)
