"""The arm's Pinocchio model from the URDF: found, reduced to the arm, placed in the world.

The URDF is named ``example-robot-data:<path>`` and found through that distribution's
package metadata (no vendored files). Every joint but the arm's is locked at its held
value (``fixed_joints``, the torso), and the root's children are premultiplied by
world-from-root, so the reduced model lives in the world frame at ``base_pose`` =
[x, y, yaw] (m, m, rad). The functions take the robot YAML's mapping and its source
name so that their :class:`~planner.errors.InvalidConfig` names the file and the field.
"""

from __future__ import annotations

import functools
import importlib.metadata
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from extraction.plain import plain
from extraction.surface import yaw_refusal

from ..errors import InvalidConfig
from ..frames import frame_id
from ..urdf_file import build_urdf_model

#: Distribution that ships the URDF of ``urdf: example-robot-data:<path>`` entries.
URDF_DISTRIBUTION = "example-robot-data"
#: Prefix of a ``urdf`` value naming a file inside that distribution.
URDF_PREFIX = "example-robot-data:"


@functools.lru_cache(maxsize=8)
def full_model(urdf: Path) -> pin.Model:
    """The full (unreduced) Pinocchio model of a URDF file, built once per process; never
    mutate it."""
    return build_urdf_model(urdf, source=str(urdf))


def base_placement(base_pose: np.ndarray) -> pin.SE3:
    """World-from-base transform of a base pose [x, y, yaw] (m, m, rad)."""
    x, y, yaw = (float(v) for v in base_pose)
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return pin.SE3(rot, np.array([x, y, 0.0]))


def find_urdf(spec: str, folder: Path | None = None, field: str = "urdf") -> Path:
    """The file a robot YAML names: ``example-robot-data:<path>`` or a file path.

    Args:
        spec: ``"example-robot-data:<path inside its robots folder>"``, found through the
            installed package's metadata, or a file path (a relative one resolves against
            ``folder``).
        folder: folder of the robot YAML, for relative paths; ``None``: paths must be
            absolute.
        field: the YAML field named in errors (``urdf`` or ``srdf``).

    Raises:
        InvalidConfig: package not installed, no such file in it, or no such file.
    """
    if not spec.startswith(URDF_PREFIX):
        path = Path(spec)
        if not path.is_absolute():
            if folder is None:
                raise InvalidConfig(
                    f"{field} must start with '{URDF_PREFIX}' or be a file path, got {spec!r}",
                    field=field,
                )
            path = folder / path
        if not path.is_file():
            raise InvalidConfig(f"no such file: {path}", field=field)
        return path
    rel = spec[len(URDF_PREFIX) :].strip("/")
    try:
        dist = importlib.metadata.distribution(URDF_DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        raise InvalidConfig(f"package {URDF_DISTRIBUTION} is not installed", field=field) from None
    for f in dist.files or ():
        if str(f).endswith("/" + rel):
            path = Path(str(dist.locate_file(f)))
            if path.is_file():
                return path
    raise InvalidConfig(f"{URDF_DISTRIBUTION} has no file ending in {rel}", field=field)


def _reduced_model(
    full: pin.Model, data: dict, torso: float | None, source: str
) -> tuple[pin.Model, tuple[str, ...], dict[str, float]]:
    """(reduced model, arm joints, held joint values): every non-arm joint locked.

    ``torso`` overrides the held value of the YAML's ``torso_joint`` [m or rad]. A held
    value must lie in the joint's URDF range (the soft limits held are judged by
    ``description._require_locked_inside``)."""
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
    torso_joint = data.get("torso_joint")
    if torso is not None:
        if torso_joint is None:
            raise InvalidConfig(
                "this robot names no torso_joint, so no torso height can be set",
                source=source,
                field="torso",
            )
        fixed_raw[str(torso_joint)] = torso
    q_ref = pin.neutral(full)
    fixed: dict[str, float] = {}
    for j, v in fixed_raw.items():
        field_name = "torso" if (j == torso_joint and torso is not None) else "fixed_joints"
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
        if jm.nv != 1 or not math.isfinite(value):
            raise InvalidConfig(
                f"joint '{j}': only finite values of one-degree-of-freedom joints can be held",
                source=source,
                field=field_name,
            )
        if jm.nq == 2:  # continuous: (cos, sin) in q, any angle
            q_ref[jm.idx_q : jm.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            lo, hi = full.lowerPositionLimit[jm.idx_q], full.upperPositionLimit[jm.idx_q]
            if not (lo <= value <= hi):
                raise InvalidConfig(
                    f"joint '{j}': {value} outside its URDF range [{lo}, {hi}]",
                    source=source,
                    field=field_name,
                )
            q_ref[jm.idx_q] = value
        fixed[j] = value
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
            f"expected [x, y, yaw], got {plain(base_pose)}", source=source, field="base_pose"
        )
    try:
        pose = np.array([float(v) for v in base_pose])
    except (TypeError, ValueError):
        raise InvalidConfig(
            f"expected numbers, got {plain(base_pose)}", source=source, field="base_pose"
        ) from None
    if not np.all(np.isfinite(pose)):
        raise InvalidConfig("must be finite", source=source, field="base_pose")
    refusal = yaw_refusal(float(pose[2]))
    if refusal:
        raise InvalidConfig(f"yaw {refusal}", source=source, field="base_pose")
    if not model.existFrame(base_frame):
        raise InvalidConfig(
            f"frame '{base_frame}' is not in the URDF", source=source, field="base_frame"
        )
    frame = model.frames[frame_id(model, base_frame)]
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


def _urdf_limits(
    model: pin.Model, names: tuple[str, ...], soft: Mapping[str, tuple[float, float]]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(lower, upper, velocity, continuous) of the reduced model's joints ``names``, shape
    (nv,) each: the URDF's ``<limit>``, narrowed to ``soft`` (the safety-controller soft
    limits honoured, by joint name) where that names a joint with position limits."""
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
            if names[i] in soft:
                lower[i] = max(lower[i], soft[names[i]][0])
                upper[i] = min(upper[i], soft[names[i]][1])
    return lower, upper, velocity, continuous
