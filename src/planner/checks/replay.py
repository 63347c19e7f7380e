"""Rebuild the robot from its robot file's URDF and replay a plan's samples with forward
kinematics.

A URDF (or SRDF) reference is ``"<distribution>:<relative path>"`` (e.g.
``"example-robot-data:pr2_description/urdf/pr2.urdf"``), resolved through the installed
distribution's own file list, or a file path (relative paths against the plan's or the
robot file's folder). The model is built with Pinocchio from the robot file's URDF alone
(its joint limits are the URDF's); Pinocchio's own parser messages are kept off stderr.

Frames: ``W`` world, ``B`` the plan's ``robot.base_frame`` (placed in W by its
``base_pose`` [x, y, yaw]), ``O`` the model's root, ``G`` the tool frame, ``C`` the tool's
contact frame (``tool.offset`` in G).
"""

from __future__ import annotations

import contextlib
import functools
import importlib.metadata
import math
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from extraction.io_read import file_stamp

from ..errors import InvalidConfig
from .plan_file import PlanData


@functools.lru_cache(maxsize=64)
def resolve_urdf(
    reference: str, folder: Path, source: str | None = None, field: str = "robot.urdf"
) -> Path:
    """The URDF (or SRDF) file a plan's ``robot.urdf`` or a robot file's ``urdf`` names.

    Args:
        reference: ``"<distribution>:<relative path>"`` or a file path.
        folder: folder against which a relative file path resolves.
        source: the plan or robot file, for error messages.
        field: the key named in error messages.

    Raises:
        InvalidConfig: the distribution is not installed, holds no such file, or the
            file does not exist.
    """
    dist_name, sep, relative = reference.partition(":")
    if sep and len(dist_name) > 1:  # "C:\..." is a path, not a distribution
        try:
            dist = importlib.metadata.distribution(dist_name)
        except importlib.metadata.PackageNotFoundError as exc:
            raise InvalidConfig(
                f"distribution '{dist_name}' is not installed", source=source, field=field
            ) from exc
        suffix = "/" + relative.strip("/")
        for file in dist.files or ():
            if ("/" + file.as_posix()).endswith(suffix):
                path = Path(str(dist.locate_file(file)))
                if path.is_file():
                    return path
        raise InvalidConfig(
            f"distribution '{dist_name}' has no file '{relative}'",
            source=source,
            field=field,
        )
    path = Path(reference)
    path = path if path.is_absolute() else folder / path
    if not path.is_file():
        raise InvalidConfig(f"file '{path}' does not exist", source=source, field=field)
    return path


@contextlib.contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """Redirect the process's file descriptor 2 (where Pinocchio's C++ parsers print their
    XML errors) into a list of lines, filled when the block ends."""
    lines: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines += sink.read().decode("utf-8", "replace").splitlines()


@functools.lru_cache(maxsize=8)
def load_model(urdf: Path, source: str | None = None, field: str = "robot.urdf") -> pin.Model:
    """The Pinocchio model of a URDF file, built once per process (never mutated).

    Raises:
        InvalidConfig: the file is not a URDF Pinocchio can read (empty, malformed XML, no
            robot): one line naming the file, Pinocchio's own messages kept off stderr.
    """
    with captured_stderr() as noise:
        try:
            model = pin.buildModelFromUrdf(str(urdf))
        except (RuntimeError, ValueError, IndexError) as exc:
            error: Exception | None = exc
        else:
            error = None
    if error is not None:
        first = (str(error).strip() or (noise[0] if noise else "")).splitlines()
        raise InvalidConfig(
            f"Pinocchio cannot read the URDF {urdf}: {first[0] if first else 'no robot'}",
            source=source,
            field=field,
        ) from None
    return model


def _urdf_joints(urdf: Path) -> tuple[ET.Element, ...]:
    """The ``<joint>`` elements of a URDF file, read as XML once per version of the file
    (none when it cannot be read: Pinocchio read it already, so nothing more is to be
    learned from it)."""
    return _joints_of(Path(urdf), file_stamp(urdf))


@functools.lru_cache(maxsize=64)
def _joints_of(urdf: Path, stamp: tuple | None) -> tuple[ET.Element, ...]:
    try:
        return tuple(ET.parse(urdf).getroot().iter("joint"))
    except (ET.ParseError, OSError):
        return ()


def mimic_joints(urdf: Path) -> tuple[tuple[str, str], ...]:
    """(follower, leader) of every ``<mimic>`` joint of a URDF file (read as XML; Pinocchio
    builds a follower as a joint of its own, which a replay would hold still). The
    planner's robot package has its own reader (``planner.urdf_file.mimic_joints``): the
    checks import nothing of the planner but its errors."""
    pairs = []
    for joint in _urdf_joints(urdf):
        mimic = joint.find("mimic")
        if mimic is not None and joint.get("name") and mimic.get("joint"):
            pairs.append((str(joint.get("name")), str(mimic.get("joint"))))
    return tuple(pairs)


def soft_limits(urdf: Path) -> dict[str, tuple[float, float]]:
    """(soft_lower_limit, soft_upper_limit) [rad or m] of every joint with position limits
    whose URDF ``<safety_controller>`` gives them (read as XML: Pinocchio does not read
    them). A controller with neither attribute gives no soft range; a continuous joint's
    are not read (ROS's controllers bound only joints with position limits). The same
    rules as the planner's reader (``planner.urdf_file.soft_limits``), written again: the
    checks share no code with the planner but its errors.

    Raises:
        InvalidConfig: a controller gives one of the two (urdfdom reads the other as 0),
            or a lower limit not under the upper one, naming the URDF and the joint.
    """
    out = {}
    for joint in _urdf_joints(urdf):
        safety = joint.find("safety_controller")
        name = joint.get("name")
        if safety is None or not name or joint.get("type") == "continuous":
            continue
        given = [a for a in ("soft_lower_limit", "soft_upper_limit") if a in safety.attrib]
        if not given:
            continue
        if len(given) == 1:
            raise InvalidConfig(
                f"{urdf}: joint '{name}': <safety_controller> gives only {given[0]} (ROS "
                "reads the other as 0)",
            )
        try:
            lo = float(safety.get("soft_lower_limit", ""))
            hi = float(safety.get("soft_upper_limit", ""))
        except ValueError:
            raise InvalidConfig(
                f"{urdf}: joint '{name}': <safety_controller> soft limits are not numbers"
            ) from None
        if not lo < hi:
            raise InvalidConfig(
                f"{urdf}: joint '{name}': <safety_controller> soft_lower_limit {lo:g} is not "
                f"under soft_upper_limit {hi:g}"
            )
        out[str(name)] = (lo, hi)
    return out


@dataclass(frozen=True)
class JointInfo:
    """The URDF's view of the trajectory joints.

    Attributes:
        lower, upper: position limits, shape (n,) [rad or m]; NaN for continuous joints.
        velocity: URDF velocity limits, shape (n,) [rad/s]; inf where the URDF gives none.
        continuous: True for unbounded (continuous) joints, shape (n,).
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    continuous: np.ndarray


def _set_angle(q: np.ndarray, joint, value: float) -> None:
    """Write one joint's value into q: (cos, sin) for a continuous joint, else the value."""
    if joint.nq == 2:
        q[joint.idx_q], q[joint.idx_q + 1] = math.cos(value), math.sin(value)
    else:
        q[joint.idx_q] = value


class Replay:
    """Forward kinematics of one plan on its robot's URDF, with the plan's tool, held joints
    and base pose (read-only after init).

    The model is the robot file's URDF (``urdf``), never the one the plan names: the check
    compares the two separately (:mod:`planner.checks.identity`).
    """

    @classmethod
    def from_plan(cls, plan: PlanData) -> Replay:
        """A replay on the URDF the plan itself names (``robot.urdf``), for tools that show
        or export what the plan says (the viewer, the goal's tolerances); the check
        replays on the robot file's URDF instead."""
        return cls(plan, resolve_urdf(plan.urdf, plan.folder, plan.source))

    def __init__(self, plan: PlanData, urdf: Path) -> None:
        self.plan = plan
        self.urdf = urdf
        self.model = load_model(urdf)
        model = self.model
        for field, names in (
            ("joint_names", plan.joint_names),
            ("robot.fixed_joints", tuple(plan.fixed_joints)),
        ):
            for name in names:
                if not model.existJointName(name):
                    raise InvalidConfig(
                        f"joint '{name}' is not in the URDF", source=plan.source, field=field
                    )
                if model.joints[model.getJointId(name)].nv != 1:
                    raise InvalidConfig(
                        f"joint '{name}' is not a one-degree-of-freedom joint",
                        source=plan.source,
                        field=field,
                    )
        moving = set(plan.joint_names)
        for follower, leader in mimic_joints(urdf):
            if follower in moving or leader in moving:
                raise InvalidConfig(
                    f"joint '{follower}' mimics '{leader}' in the URDF {urdf.name}: a plan "
                    "moving a mimic joint or its leader cannot be replayed (the follower "
                    "would be held still)",
                    source=plan.source,
                    field="joint_names",
                )
        if not model.existFrame(plan.tool_frame):
            raise InvalidConfig(
                f"frame '{plan.tool_frame}' is not in the URDF",
                source=plan.source,
                field="tool.frame",
            )
        self._joints = [model.joints[model.getJointId(n)] for n in plan.joint_names]
        self._fixed = [(model.joints[model.getJointId(n)], v) for n, v in plan.fixed_joints.items()]
        self._tool_frame = _frame_id(model, plan.tool_frame)

    def joint_info(self) -> JointInfo:
        """Position and velocity limits of the trajectory joints, from the URDF."""
        m = self.model
        continuous = np.array([j.nq != j.nv for j in self._joints])
        lower = np.array(
            [
                np.nan if c else m.lowerPositionLimit[j.idx_q]
                for j, c in zip(self._joints, continuous, strict=True)
            ]
        )
        upper = np.array(
            [
                np.nan if c else m.upperPositionLimit[j.idx_q]
                for j, c in zip(self._joints, continuous, strict=True)
            ]
        )
        vel = np.array([m.velocityLimit[j.idx_v] for j in self._joints], dtype=float)
        vel[~(vel > 0)] = np.inf  # a URDF without a velocity limit states 0
        return JointInfo(lower, upper, vel, continuous)

    def soft_limits(self) -> dict[str, tuple[float, float]]:
        """The URDF's safety-controller soft limits by name (see :func:`soft_limits`), but
        for mimic followers': a soft-limited joint is a one-degree-of-freedom one, so it
        moves, is held, or is left at its neutral (:meth:`neutral_values`) unless it
        follows a leader."""
        followers = {follower for follower, _ in mimic_joints(self.urdf)}
        return {n: v for n, v in soft_limits(self.urdf).items() if n not in followers}

    def neutral_values(self) -> list[tuple[str, float]]:
        """(name, value) [rad or m] of each one-degree-of-freedom joint that neither moves
        nor is held, which the replay leaves at Pinocchio's neutral (0); mimic followers,
        which follow their leaders on the robot, are left out."""
        m = self.model
        skip = {*self.plan.joint_names, *self.plan.fixed_joints}
        skip |= {follower for follower, _ in mimic_joints(self.urdf)}
        neutral = pin.neutral(m)
        return [
            (str(name), float(neutral[m.joints[i].idx_q]))
            for i, name in enumerate(m.names)
            if i > 0 and name not in skip and m.joints[i].nq == 1
        ]

    def fixed_joint_limits(self) -> list[tuple[str, float, float, float]]:
        """(name, value, lower, upper) of each held joint with position limits [rad or m]
        (held continuous joints have none)."""
        m = self.model
        return [
            (name, value, m.lowerPositionLimit[j.idx_q], m.upperPositionLimit[j.idx_q])
            for (j, value), name in zip(self._fixed, self.plan.fixed_joints, strict=True)
            if j.nq == 1
        ]

    def configuration(self, angles: np.ndarray) -> np.ndarray:
        """Full Pinocchio configuration from the trajectory angles, shape (n,) [rad]."""
        q = pin.neutral(self.model)
        for joint, value in self._fixed:
            _set_angle(q, joint, value)
        for joint, angle in zip(self._joints, angles, strict=True):
            _set_angle(q, joint, angle)
        return q

    def configurations(self, positions: np.ndarray) -> np.ndarray:
        """Full configurations of every row of ``positions`` (N, n) [rad], shape (N, nq)."""
        q = np.tile(self.configuration(np.zeros(len(self._joints))), (positions.shape[0], 1))
        for k, joint in enumerate(self._joints):
            if joint.nq == 2:
                q[:, joint.idx_q] = np.cos(positions[:, k])
                q[:, joint.idx_q + 1] = np.sin(positions[:, k])
            else:
                q[:, joint.idx_q] = positions[:, k]
        return q

    def moving_joints(self) -> frozenset[int]:
        """Model joint indices that move with the plan: the trajectory joints' subtrees."""
        model = self.model
        return frozenset(int(k) for j in self._joints for k in model.subtrees[j.id])

    def joint_placements(self, positions: np.ndarray, joints: list[int]) -> np.ndarray:
        """Root-from-joint poses of ``joints`` (model joint indices) at every row of
        ``positions`` (finite), shape (N, len(joints), 4, 4).

        One forward-kinematics pass per distinct array of positions reads every moving
        joint (:meth:`moving_joints`) at every sample, shared by every caller (the table
        and self checks, the contact frames); a held joint stands where the first sample
        puts it.
        """
        moved = self.moving_joints()
        result = np.empty((positions.shape[0], len(joints), 4, 4))
        held = [c for c, j in enumerate(joints) if j not in moved]
        if held and positions.shape[0]:
            data = self.model.createData()
            pin.forwardKinematics(self.model, data, self.configurations(positions[:1])[0])
            for c in held:
                result[:, c] = data.oMi[joints[c]].homogeneous
        if len(held) == len(joints):
            return result
        key = (positions.shape, positions.tobytes())
        if getattr(self, "_placements_key", None) != key:
            model, data = self.model, self.model.createData()
            order = sorted(moved)
            out = np.empty((positions.shape[0], len(order), 4, 4))
            q = self.configurations(positions)
            oMi = data.oMi  # the same vector after every pass (read once: much faster)
            for i in range(positions.shape[0]):
                pin.forwardKinematics(model, data, q[i])
                out[i] = [oMi[j].np for j in order]  # .np: the homogeneous matrix
            self._placements_key, self._placements = key, (order, out)
        order, out = self._placements
        for c, j in enumerate(joints):
            if j in moved:
                result[:, c] = out[:, order.index(j)]
        return result

    def world_from_root(self) -> pin.SE3:
        """Pose of the model root O in the world W: W<-B (base_pose) times B<-O, B the plan's
        ``robot.base_frame``."""
        x, y, yaw = (float(v) for v in self.plan.base_pose)
        world_base = pin.SE3(pin.utils.rpyToMatrix(0.0, 0.0, yaw), np.array([x, y, 0.0]))
        frame = self.plan.base_frame
        if not self.model.existFrame(frame):
            raise InvalidConfig(
                f"frame '{frame}' is not in the URDF",
                source=self.plan.source,
                field="robot.base_frame",
            )
        data = self.model.createData()
        pin.framesForwardKinematics(
            self.model, data, self.configuration(np.zeros(len(self._joints)))
        )
        return world_base * data.oMf[_frame_id(self.model, frame)].inverse()

    def contact_frames(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Contact-frame poses in the world for every sample.

        Args:
            positions: unwrapped joint angles, shape (N, n) [rad]; rows with a non-finite
                entry are skipped.

        Returns:
            origin: contact points in the world, shape (N, 3) [m] (NaN on skipped rows).
            rotation: world-from-contact rotations, shape (N, 3, 3) (NaN on skipped rows).
        """
        model = self.model
        offset = np.asarray(self.plan.tool_offset, dtype=float).copy()
        offset[3:] /= np.linalg.norm(offset[3:])
        frame = model.frames[self._tool_frame]
        # world <- root <- joint (per sample) <- tool frame <- contact frame
        joint_contact = (frame.placement * pin.XYZQUATToSE3(offset)).homogeneous
        n = positions.shape[0]
        origin = np.full((n, 3), np.nan)
        rotation = np.full((n, 3, 3), np.nan)
        rows = np.flatnonzero(np.all(np.isfinite(positions), axis=1))
        if rows.size:
            joint = self.joint_placements(positions[rows], [int(frame.parentJoint)])[:, 0]
            pose = self.world_from_root().homogeneous @ joint @ joint_contact
            origin[rows] = pose[:, :3, 3]
            rotation[rows] = pose[:, :3, :3]
        return origin, rotation


def _frame_id(model: pin.Model, name: str) -> int:
    """The frame ``name``: the link's (``BODY``) when there is one, as a URDF may give a
    joint the same name (``Model.getFrameId(name)`` then raises); else the only one."""
    body = pin.FrameType.BODY
    return int(
        model.getFrameId(name, body) if model.existFrame(name, body) else model.getFrameId(name)
    )
