"""The robot YAML (``robots/pr2.yaml``): reading, validating, and building its model.

:func:`load_robot` reads the file (default: the packaged ``planner.robots/pr2.yaml``),
checks every key, builds the reduced world-placed model (:mod:`planner.urdf`) and
returns a :class:`~planner.robot_model.RobotModel`. Limits come from the URDF; the
YAML may only tighten them. Every :class:`~planner.errors.InvalidConfig` names the
file, the field and, for per-joint values, the joint.
"""

from __future__ import annotations

import importlib.resources
import math
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from .errors import InvalidConfig
from .robot_model import RobotModel
from .urdf import TORSO_JOINT, _place_in_world, _reduced_model, _urdf_limits, find_urdf

#: The world frame at base_pose [0, 0, 0] when the YAML names no ``base_frame`` (DESIGN.md).
DEFAULT_BASE_FRAME = "base_link"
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
