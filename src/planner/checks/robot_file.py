"""The check's own readers of the robot YAML and of ``robots/tools.yaml``.

The check takes its limits, joints, frames and tool geometry from these files, never
from the plan it checks (``docs/formats.md``, "Robot YAML" and "Tools"). It reads only the
keys it needs, with no code shared with the planner's robot package:

- a robot: a bundled name (``pr2``, ``panda``, ``ur5``: ``planner.robots/<name>.yaml``)
  or a YAML file path; its ``urdf`` / ``srdf`` (``example-robot-data:<path>`` or a file
  path relative to the YAML's folder), ``arm_joints``, ``tool_mount``, ``base_frame``,
  ``fixed_joints`` and ``limits`` (acceleration, jerk, optional velocity and
  velocity_scale, which may only tighten the URDF's, and soft_limits);
- a tool: its ``class``, ``width`` and ``offset`` (the contact frame C in the mounting
  point M) by name.
"""

from __future__ import annotations

import functools
import importlib.resources
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml

from extraction.io_yaml import load_yaml

from ..errors import InvalidConfig
from .replay import resolve_urdf

#: The package that ships the bundled robot files and tools.yaml.
ROBOTS_PACKAGE = "planner.robots"
#: The robot a plan is checked against when it names none (the planner's default).
DEFAULT_ROBOT = "pr2"


@dataclass(frozen=True)
class RobotFile:
    """What the check needs of one robot YAML.

    Attributes:
        name: the robot's ``name`` (the file stem when absent).
        source: the file, for messages (``planner.robots/pr2.yaml`` for a bundled one).
        urdf, srdf: the references as written in the YAML.
        urdf_path, srdf_path: the resolved files.
        arm_joints: the planning group's joints, in order (n).
        mount_frame: the flange frame F that carries the tool mount.
        mount: the mounting point M in F, [x, y, z, qx, qy, qz, qw], shape (7,).
        base_frame: the frame whose pose ``base_pose`` gives in the world.
        fixed_joints: the held joints and their default values [m or rad].
        acceleration, jerk: limits per arm joint, shape (n,) [rad/s^2, rad/s^3].
        velocity: optional per-joint velocity limits, shape (n,) [rad/s], or ``None``.
        velocity_scale: fraction of the URDF velocity limits allowed [-].
        soft_limits: ``limits.soft_limits`` (default true): the plan must hold the URDF's
            safety-controller soft limits (the ``soft_limits`` row is judged, not info).
    """

    name: str
    source: str
    urdf: str
    srdf: str
    urdf_path: Path
    srdf_path: Path
    arm_joints: tuple[str, ...]
    mount_frame: str
    mount: np.ndarray
    base_frame: str
    fixed_joints: dict[str, float]
    acceleration: np.ndarray
    jerk: np.ndarray
    velocity: np.ndarray | None
    velocity_scale: float
    soft_limits: bool


@dataclass(frozen=True)
class ToolFile:
    """One tool of ``robots/tools.yaml``.

    Attributes:
        name: the tool's key.
        tool_class: ``"unidirectional"`` or ``"omnidirectional"``.
        width: footprint across the working direction [m].
        offset: contact frame C in the mounting point M, [x, y, z, qx, qy, qz, qw], (7,).
    """

    name: str
    tool_class: str
    width: float
    offset: np.ndarray


#: Keys the check reads from every robot file (the planner's own list is in
#: planner.robot.description, which the checks do not import).
REQUIRED_KEYS = ("urdf", "srdf", "arm_joints", "tool_mount", "limits")


def _load_yaml(text: str, source: str) -> Any:
    try:
        return load_yaml(text)
    except yaml.YAMLError as exc:
        raise InvalidConfig(f"not YAML: {' '.join(str(exc).split())}", source=source) from None
    except RecursionError:
        raise InvalidConfig("not a robot file: YAML nested too deeply", source=source) from None
    except ValueError as exc:  # an integer of over 4300 digits (Python's conversion limit)
        raise InvalidConfig(f"unreadable number: {str(exc).split(';')[0]}", source=source) from None


def _numbers(value: Any, n: int | None, source: str, field: str) -> np.ndarray:
    ok = isinstance(value, list) and (n is None or len(value) == n)
    ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    if not ok:
        want = "a list of numbers" if n is None else f"a list of {n} numbers"
        raise InvalidConfig(f"expected {want}, got {value!r}", source=source, field=field)
    out = np.array(value, dtype=float)
    if not np.all(np.isfinite(out)):
        raise InvalidConfig(f"expected finite numbers, got {value!r}", source=source, field=field)
    return out


def _robot_text(spec: str) -> tuple[str, str, Path]:
    """(source name, YAML text, folder) of a bundled robot name or a robot YAML path."""
    bundled = importlib.resources.files(ROBOTS_PACKAGE)
    if "/" not in spec and "\\" not in spec and not spec.endswith((".yaml", ".yml")):
        res = bundled / f"{spec}.yaml"
        if spec == "tools" or not res.is_file():
            names = sorted(
                f.name[:-5]
                for f in bundled.iterdir()
                if f.name.endswith(".yaml") and f.name != "tools.yaml"
            )
            raise InvalidConfig(
                f"no bundled robot {spec!r} (bundled: {', '.join(names)}); name the robot "
                "file the plan was made with: cleanplan check --robot FILE",
                field="robot",
            )
        return (
            f"{ROBOTS_PACKAGE}/{spec}.yaml",
            res.read_text(encoding="utf-8"),
            Path(str(res)).parent,
        )
    path = Path(spec)
    try:
        return spec, path.read_text(encoding="utf-8"), path.resolve().parent
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidConfig(f"cannot read the robot file: {exc}", source=spec) from None


def read_robot_file(spec: str = DEFAULT_ROBOT) -> RobotFile:
    """The robot file a name or path gives (parsed once per content).

    Raises:
        InvalidConfig: no such robot, unreadable, not YAML, or a key missing or malformed,
            naming the file and the key.
    """
    return _parse_robot(*_robot_text(spec))


@functools.lru_cache(maxsize=16)
def _parse_robot(source: str, text: str, folder: Path) -> RobotFile:
    data = _load_yaml(text, source)
    if not isinstance(data, dict):
        raise InvalidConfig("expected a mapping at the top level", source=source)
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:  # all of them at once: a surface or tools file given as a robot
        raise InvalidConfig(
            f"{'not a robot file: ' if len(missing) == len(REQUIRED_KEYS) else ''}"
            f"missing required key(s) {', '.join(missing)}",
            source=source,
            field=missing[0],
        )

    def need(mapping: Any, key: str, field: str, kind: type) -> Any:
        if not isinstance(mapping, dict) or key not in mapping:
            raise InvalidConfig("missing key", source=source, field=field)
        if not isinstance(mapping[key], kind):
            raise InvalidConfig(f"expected a {kind.__name__}", source=source, field=field)
        return mapping[key]

    urdf, srdf = need(data, "urdf", "urdf", str), need(data, "srdf", "srdf", str)
    joints = need(data, "arm_joints", "arm_joints", list)
    if not joints or not all(isinstance(j, str) for j in joints):
        raise InvalidConfig("expected a list of joint names", source=source, field="arm_joints")
    n = len(joints)
    mount = need(data, "tool_mount", "tool_mount", dict)
    limits = need(data, "limits", "limits", dict)
    fixed = data.get("fixed_joints") or {}
    if not isinstance(fixed, dict):
        raise InvalidConfig("expected a mapping", source=source, field="fixed_joints")
    velocity = limits.get("velocity")
    scale = limits.get("velocity_scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, int | float) or not 0 < scale <= 1:
        raise InvalidConfig(
            f"expected a number in (0, 1], got {scale!r}",
            source=source,
            field="limits.velocity_scale",
        )
    soft = limits.get("soft_limits", True)
    if not isinstance(soft, bool):
        raise InvalidConfig(
            f"expected true or false, got {soft!r}", source=source, field="limits.soft_limits"
        )
    return RobotFile(
        name=str(data.get("name", Path(source).stem)),
        source=source,
        urdf=urdf,
        srdf=srdf,
        urdf_path=resolve_urdf(urdf, folder, source, field="urdf"),
        srdf_path=resolve_urdf(srdf, folder, source, field="srdf"),
        arm_joints=tuple(joints),
        mount_frame=need(mount, "frame", "tool_mount.frame", str),
        mount=_numbers(mount.get("offset"), 7, source, "tool_mount.offset"),
        base_frame=str(data.get("base_frame", "base_link")),
        fixed_joints={
            str(k): float(_numbers([v], 1, source, f"fixed_joints.{k}")[0])
            for k, v in fixed.items()
        },
        acceleration=_numbers(limits.get("acceleration"), n, source, "limits.acceleration"),
        jerk=_numbers(limits.get("jerk"), n, source, "limits.jerk"),
        velocity=None if velocity is None else _numbers(velocity, n, source, "limits.velocity"),
        velocity_scale=float(scale),
        soft_limits=soft,
    )


@functools.lru_cache(maxsize=4)
def read_tools() -> dict[str, ToolFile]:
    """Every tool of the bundled ``robots/tools.yaml``, by name.

    Raises:
        InvalidConfig: the file is malformed, naming the tool and key.
    """
    source = f"{ROBOTS_PACKAGE}/tools.yaml"
    text = (importlib.resources.files(ROBOTS_PACKAGE) / "tools.yaml").read_text(encoding="utf-8")
    data = _load_yaml(text, source)
    tools = data.get("tools") if isinstance(data, dict) else None
    if not isinstance(tools, dict):
        raise InvalidConfig("missing key", source=source, field="tools")
    out = {}
    for name, spec in tools.items():
        if not isinstance(spec, dict):
            raise InvalidConfig("expected a mapping", source=source, field=f"tools.{name}")
        width = _numbers([spec.get("width")], 1, source, f"tools.{name}.width")[0]
        offset = _numbers(spec.get("offset"), 7, source, f"tools.{name}.offset")
        out[str(name)] = ToolFile(str(name), str(spec.get("class")), float(width), offset)
    return out


def tool_file(name: str, source: str | None = None, field: str = "tool.name") -> ToolFile:
    """The tool called ``name`` in ``robots/tools.yaml``.

    Raises:
        InvalidConfig: no such tool, naming ``field``.
    """
    tools = read_tools()
    if name not in tools:
        raise InvalidConfig(
            f"unknown tool {name!r} (robots/tools.yaml has {', '.join(sorted(tools))})",
            source=source,
            field=field,
        )
    return tools[name]


def flange_offset(robot: RobotFile, tool: ToolFile) -> np.ndarray:
    """The contact frame C in the flange frame F: F<-M (the mount) times M<-C (the tool),
    as [x, y, z, qx, qy, qz, qw], shape (7,)."""

    def se3(v: np.ndarray) -> pin.SE3:
        v = v.copy()
        v[3:] /= np.linalg.norm(v[3:])
        return pin.XYZQUATToSE3(v)

    out = np.asarray(pin.SE3ToXYZQUAT(se3(robot.mount) * se3(tool.offset)), dtype=float)
    return out if out[6] >= 0 else np.r_[out[:3], -out[3:]]


def quaternion_angle(a: np.ndarray, b: np.ndarray) -> float:
    """The rotation angle between two unit quaternions [qx, qy, qz, qw] [rad]."""
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    return 2.0 * math.acos(min(1.0, abs(float(a @ b))))
