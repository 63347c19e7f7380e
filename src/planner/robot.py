"""The robot model: a reduced Pinocchio model of one arm, with its limits.

Notation: ``angles`` are the arm's joint angles as the files carry them, shape (7,)
[rad], unwrapped (continuous joints may exceed +-pi). ``q`` is Pinocchio's
configuration of the reduced model, shape (nq,) with nq = 9 on the PR2 arm: each
continuous joint takes two entries (cos, sin). Tangent vectors (velocities, steps)
have shape (nv,) = (7,) and are in joint order.

The world frame is the robot base frame moved by ``base_pose`` = [x, y, yaw]
(m, m, rad); the reduced model is built with that placement, so every Pinocchio
quantity (``oMf``, frame Jacobians) is already in the world frame.
"""

from __future__ import annotations

import importlib.metadata
import importlib.resources
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from .errors import InvalidConfig

#: Distribution that ships the URDF of ``urdf: example-robot-data:<path>`` entries.
URDF_DISTRIBUTION = "example-robot-data"
#: Prefix of a ``urdf`` value naming a file inside that distribution.
URDF_PREFIX = "example-robot-data:"
#: The held joint that ``load_robot(torso=...)`` sets [m].
TORSO_JOINT = "torso_lift_joint"
#: The world frame at base_pose [0, 0, 0] when the YAML names no ``base_frame`` (DESIGN.md).
DEFAULT_BASE_FRAME = "base_link"
#: Name of the frame added for a tool's contact point.
CONTACT_FRAME = "cleanplan_contact"
#: Keys allowed at the top level of a robot YAML file.
ROBOT_KEYS = frozenset(
    {
        "name",
        "urdf",
        "base_frame",
        "arm_joints",
        "gripper_frame",
        "fixed_joints",
        "base_pose",
        "rest",
        "limits",
    }
)
#: Keys allowed under ``limits``.
LIMIT_KEYS = frozenset({"acceleration", "jerk", "velocity", "velocity_scale", "position_margin"})


def _pose_se3(offset: np.ndarray) -> pin.SE3:
    """[x, y, z, qx, qy, qz, qw] -> SE3 (the quaternion is normalised)."""
    o = np.asarray(offset, dtype=float).reshape(-1)
    if o.shape != (7,) or not np.all(np.isfinite(o)) or np.linalg.norm(o[3:]) < 0.5:
        raise InvalidConfig(
            f"tool offset must be [x, y, z, qx, qy, qz, qw], got {o}", field="offset"
        )
    quat = pin.Quaternion(o[6], o[3], o[4], o[5])  # Eigen order: w, x, y, z
    quat.normalize()
    return pin.SE3(quat.matrix(), o[:3].copy())


def base_placement(base_pose: np.ndarray) -> pin.SE3:
    """World-from-base transform of a base pose [x, y, yaw] (m, m, rad)."""
    x, y, yaw = (float(v) for v in base_pose)
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return pin.SE3(rot, np.array([x, y, 0.0]))


def find_urdf(spec: str) -> Path:
    """The file named by ``example-robot-data:<path>``, found through the package metadata.

    Raises:
        InvalidConfig: unknown prefix, package not installed, or no such file in it.
    """
    if not spec.startswith(URDF_PREFIX):
        raise InvalidConfig(f"urdf must start with '{URDF_PREFIX}', got {spec!r}", field="urdf")
    rel = spec[len(URDF_PREFIX) :].strip("/")
    try:
        dist = importlib.metadata.distribution(URDF_DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        raise InvalidConfig(f"package {URDF_DISTRIBUTION} is not installed", field="urdf") from None
    for f in dist.files or ():
        if str(f).endswith("/" + rel):
            path = Path(str(dist.locate_file(f)))
            if path.is_file():
                return path
    raise InvalidConfig(f"{URDF_DISTRIBUTION} has no file ending in {rel}", field="urdf")


@dataclass(frozen=True, eq=False)
class RobotModel:
    """One arm of a robot, reduced to its joints, with limits in joint order.

    Attributes:
        name: robot name from the YAML.
        urdf: the URDF as named in the YAML ("example-robot-data:...").
        joint_names: the arm joints, length 7.
        gripper_frame: frame the tool offsets are given in.
        lower, upper: position limits, shape (7,) [rad]; -inf / +inf for continuous joints.
        continuous: True for joints without position limits, shape (7,).
        velocity: velocity limits, shape (7,) [rad/s] (URDF, tightened by the YAML).
        acceleration: shape (7,) [rad/s^2]; jerk: shape (7,) [rad/s^3] (from the YAML).
        position_margin: margin kept inside the position limits [rad].
        rest: rest configuration, unwrapped angles, shape (7,) [rad].
        base_pose: [x, y, yaw] of the base in the world (m, m, rad), shape (3,).
        torso: held torso height [m]; fixed_joints: every held joint's value [m or rad].
        model: the reduced Pinocchio model (world-placed); gripper_frame_id: its frame id.
    """

    name: str
    urdf: str
    joint_names: tuple[str, ...]
    gripper_frame: str
    lower: np.ndarray
    upper: np.ndarray
    continuous: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    position_margin: float
    rest: np.ndarray
    base_pose: np.ndarray
    torso: float
    fixed_joints: Mapping[str, float]
    model: pin.Model = field(repr=False)
    gripper_frame_id: int = field(repr=False)
    _neutral: np.ndarray = field(repr=False)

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
            "_neutral",
        ):
            arr = np.array(getattr(self, name))
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "fixed_joints", MappingProxyType(dict(self.fixed_joints)))

    @property
    def nq(self) -> int:
        """Size of Pinocchio's configuration vector of the reduced model."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of arm joints (tangent-space size), 7."""
        return int(self.model.nv)

    def to_config(self, angles: np.ndarray) -> np.ndarray:
        """Unwrapped angles, shape (7,) [rad] -> Pinocchio configuration, shape (nq,)."""
        a = np.asarray(angles, dtype=float)
        if a.shape != (self.nv,):
            raise ValueError(f"angles must have shape ({self.nv},), got {a.shape}")
        return pin.integrate(self.model, self._neutral, a)

    def to_angles(self, q: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
        """Pinocchio configuration, shape (nq,) -> unwrapped angles, shape (7,) [rad].

        Continuous joints come out within pi of ``reference`` (unwrapped angles, shape
        (7,) [rad]; default all zeros), so a sequence converted with the previous sample as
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
            offset: contact-frame pose in the gripper frame [x, y, z, qx, qy, qz, qw],
                shape (7,) [m]; ``None`` for the gripper frame itself.

        Returns:
            (model, frame id of the contact frame).
        """
        model = pin.Model(self.model)
        grip = model.frames[self.gripper_frame_id]
        local = pin.SE3.Identity() if offset is None else _pose_se3(offset)
        frame = pin.Frame(
            CONTACT_FRAME,
            grip.parentJoint,
            self.gripper_frame_id,
            grip.placement * local,
            pin.FrameType.OP_FRAME,
        )
        return model, int(model.addFrame(frame))

    def fk(
        self, angles: np.ndarray, offset: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Contact-frame pose in the world frame.

        Args:
            angles: joint angles, shape (7,) [rad].
            offset: contact-frame pose in the gripper frame, shape (7,); ``None``: gripper.

        Returns:
            (position, shape (3,) [m]; rotation, shape (3, 3), columns = frame axes).
        """
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self.to_config(angles))
        pose = data.oMf[self.gripper_frame_id]
        if offset is not None:
            pose = pose * _pose_se3(offset)
        return pose.translation.copy(), pose.rotation.copy()

    def fk_many(
        self, angles: np.ndarray, offset: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Contact-frame poses of many configurations in the world frame.

        Args:
            angles: joint angles, shape (K, 7) [rad].
            offset: contact-frame pose in the gripper frame, shape (7,); ``None``: gripper.

        Returns:
            (positions, shape (K, 3) [m]; rotations, shape (K, 3, 3)).
        """
        a = np.asarray(angles, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.nv:
            raise ValueError(f"angles must have shape (K, {self.nv}), got {a.shape}")
        data = self.model.createData()
        local = None if offset is None else _pose_se3(offset)
        pos = np.empty((a.shape[0], 3))
        rot = np.empty((a.shape[0], 3, 3))
        model, fid, neutral = self.model, self.gripper_frame_id, self._neutral
        for k in range(a.shape[0]):
            pin.framesForwardKinematics(model, data, pin.integrate(model, neutral, a[k]))
            pose = data.oMf[fid] if local is None else data.oMf[fid] * local
            pos[k] = pose.translation
            rot[k] = pose.rotation
        return pos, rot

    def within_limits(self, angles: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Mask, shape (7,): joint inside [lower + margin, upper - margin] (continuous: True)."""
        a = np.asarray(angles, dtype=float)
        return (a >= self.lower + margin) & (a <= self.upper - margin)


def _vector(
    data: dict,
    key: str,
    n: int,
    joints: tuple[str, ...],
    source: str | None,
    *,
    positive: bool,
    prefix: str = "",
) -> np.ndarray:
    """A per-joint list under ``key`` as shape (n,); InvalidConfig names field and joint."""
    value = data.get(key)
    key = prefix + key
    if not isinstance(value, list | tuple) or len(value) != n:
        got = len(value) if isinstance(value, list | tuple) else repr(value)
        raise InvalidConfig(
            f"expected a list of {n} numbers (one per arm joint), got {got}",
            source=source,
            field=key,
        )
    out = np.empty(n)
    for i, v in enumerate(value):
        try:
            out[i] = float(v)
        except (TypeError, ValueError):
            raise InvalidConfig(
                f"joint '{joints[i]}': not a number: {v!r}", source=source, field=key
            ) from None
        if not math.isfinite(out[i]) or (positive and out[i] <= 0.0):
            raise InvalidConfig(
                f"joint '{joints[i]}': must be {'positive and ' if positive else ''}"
                f"finite, got {out[i]}",
                source=source,
                field=key,
            )
    return out


def _read_yaml(path: str | Path | None) -> tuple[dict, str]:
    """(mapping, source name) of a robot YAML; InvalidConfig on I/O or syntax errors."""
    if path is None:
        res = importlib.resources.files("planner.robots") / "pr2.yaml"
        source, text = "planner.robots/pr2.yaml", res.read_text()
    else:
        source = str(path)
        try:
            text = Path(path).read_text()
        except FileNotFoundError:
            raise InvalidConfig("file not found", source=source) from None
        except (OSError, UnicodeDecodeError) as exc:
            raise InvalidConfig(f"cannot read: {exc}", source=source) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        raise InvalidConfig("malformed YAML", source=source) from None
    if not isinstance(data, dict):
        raise InvalidConfig("expected a mapping", source=source)
    unknown = set(data) - ROBOT_KEYS
    if unknown:
        first = sorted(unknown)[0]
        raise InvalidConfig(f"unknown key(s) {sorted(unknown)}", source=source, field=first)
    for key in ("urdf", "arm_joints", "gripper_frame", "limits"):
        if key not in data:
            raise InvalidConfig("missing key", source=source, field=key)
    return data, source


def _reduced_model(
    full: pin.Model, data: dict, torso: float | None, source: str
) -> tuple[pin.Model, tuple[str, ...], dict[str, float]]:
    """(reduced model, arm joints, held joint values): every non-arm joint locked."""
    joints = data["arm_joints"]
    if not isinstance(joints, list) or not joints or not all(isinstance(j, str) for j in joints):
        raise InvalidConfig("expected a list of joint names", source=source, field="arm_joints")
    names = tuple(joints)
    for j in names:
        if not full.existJointName(j):
            raise InvalidConfig(
                f"joint '{j}' is not in the URDF", source=source, field="arm_joints"
            )
    fixed_in = data.get("fixed_joints") or {}
    if not isinstance(fixed_in, dict):
        raise InvalidConfig(
            "expected a mapping joint -> value", source=source, field="fixed_joints"
        )
    fixed_raw = {str(k): v for k, v in fixed_in.items()}
    if torso is not None:
        fixed_raw[TORSO_JOINT] = torso
    q_ref = pin.neutral(full)
    fixed: dict[str, float] = {}
    for j, v in fixed_raw.items():
        field_name = "torso" if (j == TORSO_JOINT and torso is not None) else "fixed_joints"
        if not full.existJointName(j) or j in names:
            raise InvalidConfig(
                f"joint '{j}' is not a lockable URDF joint", source=source, field=field_name
            )
        jm = full.joints[full.getJointId(j)]
        try:
            value = float(v)
        except (TypeError, ValueError):
            raise InvalidConfig(
                f"joint '{j}': not a number: {v!r}", source=source, field=field_name
            ) from None
        lo, hi = full.lowerPositionLimit[jm.idx_q], full.upperPositionLimit[jm.idx_q]
        if jm.nq != 1 or not (lo <= value <= hi):
            raise InvalidConfig(
                f"joint '{j}': {value} outside its URDF range [{lo}, {hi}]",
                source=source,
                field=field_name,
            )
        fixed[j] = value
        q_ref[jm.idx_q] = value
    keep = {full.getJointId(j) for j in names}
    lock = [i for i in range(1, full.njoints) if i not in keep]
    reduced = pin.buildReducedModel(full, lock, q_ref)
    if tuple(reduced.names[1:]) != names:
        raise InvalidConfig(
            f"arm_joints must be in kinematic order; model order is {list(reduced.names[1:])}",
            source=source,
            field="arm_joints",
        )
    if reduced.nv != len(names):
        raise InvalidConfig(
            "every arm joint must have one degree of freedom", source=source, field="arm_joints"
        )
    return reduced, names, fixed


def _place_in_world(model: pin.Model, base_pose: Any, base_frame: str, source: str) -> np.ndarray:
    """Premultiply the root's children by world-from-root; returns base_pose, shape (3,)."""
    if not isinstance(base_pose, list | tuple | np.ndarray) or len(base_pose) != 3:
        raise InvalidConfig(
            f"expected [x, y, yaw], got {base_pose!r}", source=source, field="base_pose"
        )
    try:
        pose = np.array([float(v) for v in base_pose])
    except (TypeError, ValueError):
        raise InvalidConfig(
            f"expected numbers, got {base_pose!r}", source=source, field="base_pose"
        ) from None
    if not np.all(np.isfinite(pose)):
        raise InvalidConfig("must be finite", source=source, field="base_pose")
    if not model.existFrame(base_frame):
        raise InvalidConfig(
            f"frame '{base_frame}' is not in the URDF", source=source, field="base_frame"
        )
    frame = model.frames[model.getFrameId(base_frame)]
    if frame.parentJoint != 0:
        raise InvalidConfig(
            f"frame '{base_frame}' must be fixed to the robot's root",
            source=source,
            field="base_frame",
        )
    world_root = base_placement(pose) * frame.placement.inverse()
    for i in range(1, model.njoints):
        if model.parents[i] == 0:
            model.jointPlacements[i] = world_root * model.jointPlacements[i]
    for f in model.frames:
        if f.parentJoint == 0 and f.name != "universe":
            f.placement = world_root * f.placement
    return pose


def _urdf_limits(model: pin.Model) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(lower, upper, velocity, continuous) of the reduced model's joints, shape (nv,) each."""
    n = model.nv
    continuous = np.array([model.joints[i + 1].nq == 2 for i in range(n)])
    lower, upper, velocity = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        jm = model.joints[i + 1]
        velocity[i] = model.velocityLimit[jm.idx_v]
        if continuous[i]:
            lower[i], upper[i] = -np.inf, np.inf
        else:
            lower[i] = model.lowerPositionLimit[jm.idx_q]
            upper[i] = model.upperPositionLimit[jm.idx_q]
    return lower, upper, velocity, continuous


def _yaml_limits(
    limits: Any,
    names: tuple[str, ...],
    urdf_velocity: np.ndarray,
    ranges: np.ndarray,
    source: str,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(velocity, acceleration, jerk, position margin) from ``limits``; may only tighten."""
    n = len(names)
    if not isinstance(limits, dict):
        raise InvalidConfig("expected a mapping", source=source, field="limits")
    unknown = set(limits) - LIMIT_KEYS
    if unknown:
        raise InvalidConfig(
            f"unknown key(s) {sorted(unknown)}", source=source, field=f"limits.{sorted(unknown)[0]}"
        )
    acc = _vector(limits, "acceleration", n, names, source, positive=True, prefix="limits.")
    jerk = _vector(limits, "jerk", n, names, source, positive=True, prefix="limits.")
    velocity = urdf_velocity.copy()
    if "velocity" in limits:
        velocity = _vector(limits, "velocity", n, names, source, positive=True, prefix="limits.")
        for i in np.flatnonzero(velocity > urdf_velocity):
            raise InvalidConfig(
                f"joint '{names[i]}': {velocity[i]} rad/s is looser than the "
                f"URDF limit {urdf_velocity[i]} rad/s",
                source=source,
                field="limits.velocity",
            )
    scale = limits.get("velocity_scale", 1.0)
    if not isinstance(scale, int | float) or not (0.0 < float(scale) <= 1.0):
        raise InvalidConfig(
            f"must be in (0, 1] (it may only tighten the URDF), got {scale!r}",
            source=source,
            field="limits.velocity_scale",
        )
    margin = limits.get("position_margin", 0.0)
    if not isinstance(margin, int | float) or not (0.0 <= float(margin)):
        raise InvalidConfig(
            f"must be a non-negative angle [rad], got {margin!r}",
            source=source,
            field="limits.position_margin",
        )
    for i in np.flatnonzero(2.0 * float(margin) >= ranges):
        raise InvalidConfig(
            f"joint '{names[i]}': margin {margin} leaves no range",
            source=source,
            field="limits.position_margin",
        )
    return velocity * float(scale), acc, jerk, float(margin)


def load_robot(
    path: str | Path | None = None, *, torso: float | None = None, base_pose: Any = None
) -> RobotModel:
    """Read a robot YAML (default: the packaged ``robots/pr2.yaml``) and build its model.

    Args:
        path: the YAML file, or ``None`` for ``planner.robots/pr2.yaml``.
        torso: held torso height [m], overriding ``fixed_joints.torso_lift_joint``.
        base_pose: [x, y, yaw] (m, m, rad), overriding the YAML's ``base_pose``.

    Raises:
        InvalidConfig: naming the file, the field and, for per-joint values, the joint.
    """
    data, source = _read_yaml(path)
    try:
        urdf_path = find_urdf(str(data["urdf"]))
    except InvalidConfig as exc:
        raise InvalidConfig(str(exc).split(": ", 1)[-1], source=source, field="urdf") from None
    reduced, names, fixed = _reduced_model(
        pin.buildModelFromUrdf(str(urdf_path)), data, torso, source
    )
    pose = _place_in_world(
        reduced,
        data.get("base_pose", [0.0, 0.0, 0.0]) if base_pose is None else base_pose,
        str(data.get("base_frame", DEFAULT_BASE_FRAME)),
        source,
    )
    grip = str(data["gripper_frame"])
    if not reduced.existFrame(grip):
        raise InvalidConfig(
            f"frame '{grip}' is not in the URDF", source=source, field="gripper_frame"
        )
    lower, upper, urdf_velocity, continuous = _urdf_limits(reduced)
    velocity, acc, jerk, margin = _yaml_limits(
        data["limits"], names, urdf_velocity, upper - lower, source
    )
    if "rest" in data:
        rest = _vector(data, "rest", len(names), names, source, positive=False)
    else:
        rest = np.where(continuous, 0.0, 0.5 * (np.nan_to_num(lower) + np.nan_to_num(upper)))
    for i in np.flatnonzero(~continuous & ((rest < lower) | (rest > upper))):
        raise InvalidConfig(
            f"joint '{names[i]}': {rest[i]} outside [{lower[i]}, {upper[i]}]",
            source=source,
            field="rest",
        )
    return RobotModel(
        name=str(data.get("name", "robot")),
        urdf=str(data["urdf"]),
        joint_names=names,
        gripper_frame=grip,
        lower=lower,
        upper=upper,
        continuous=continuous,
        velocity=velocity,
        acceleration=acc,
        jerk=jerk,
        position_margin=margin,
        rest=rest,
        base_pose=pose,
        torso=float(fixed.get(TORSO_JOINT, 0.0)),
        fixed_joints=fixed,
        model=reduced,
        gripper_frame_id=int(reduced.getFrameId(grip)),
        _neutral=pin.neutral(reduced),
    )
