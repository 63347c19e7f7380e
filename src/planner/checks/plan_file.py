"""Read a plan file (``docs/formats.md``, "Plan JSON") into arrays, validating its shape.

A malformed plan (not JSON, a missing key, a wrong length, a value of the wrong type)
raises :class:`planner.errors.InvalidConfig` naming the file and the key. Non-finite
numbers (JSON ``NaN``, ``Infinity``) are *not* malformed: they are kept, so that the
``finite`` check can fail on them and name them.

Notation: N samples, n joints (the robot's arm joints: 7 for the PR2 and the Panda, 6 for
the UR5).
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidConfig

TRAJECTORY_FORMAT = "cleanplan.joint_trajectory/1"
MULTI_FORMAT = "cleanplan.multi_plan/1"

#: Largest deviation of the tool-offset quaternion's norm from 1 accepted [-]; files
#: write quaternions to 7 digits (tools.yaml), so 1e-3 is loose enough and still
#: catches a wrong component order or a missing component.
QUATERNION_NORM_TOLERANCE = 1e-3
#: Largest deviation of ``surface.normal``'s norm from 1 accepted [-]: plans write it to 9
#: decimals; a normal that needs normalizing was not written by the planner.
NORMAL_NORM_TOLERANCE = 1e-6
#: Smallest length of the yaw heading's component in the surface plane [-]: below it the
#: normal is (nearly) horizontal along the heading and yaw cannot define the surface x axis.
MIN_HEADING_IN_PLANE = 1e-6


@dataclass(frozen=True)
class PlanData:
    """One joint trajectory with its robot, tool, surface and limits.

    Attributes:
        source: the plan file (or ``None`` for an in-memory dict); for error messages.
        folder: folder against which relative URDF paths resolve.
        robot_name: ``robot.name``: the robot file the plan was made with.
        joint_names: the n trajectory joints, in column order.
        time: time_from_start per sample, shape (N,) [s].
        positions: unwrapped joint angles, shape (N, n) [rad].
        velocities: shape (N, n) [rad/s].
        accelerations: shape (N, n) [rad/s^2].
        contact: True where the tool must touch the surface, shape (N,).
        urdf: the URDF reference of ``robot.urdf`` (``"<distribution>:<path>"`` or a path).
        srdf: the SRDF reference of ``robot.srdf``.
        base_frame: ``robot.base_frame``, the frame that ``base_pose`` places.
        base_pose: [x, y, yaw] of ``base_frame`` in the world, shape (3,) [m, m, rad].
        fixed_joints: joint name -> held value [m or rad].
        tool_name: ``tool.name`` (a key of ``robots/tools.yaml``).
        tool_class: ``tool.class`` as the plan states it, or ``None``.
        tool_frame: the model frame that carries the tool.
        tool_offset: contact frame in ``tool_frame``, [x, y, z, qx, qy, qz, qw], shape (7,).
        tool_width: footprint width across the stroke [m].
        surface_size: (L, W), shape (2,) [m].
        surface_origin: world position of the corner, shape (3,) [m].
        surface_yaw: rotation of the surface x axis about world z [rad].
        surface_normal: outward unit normal, shape (3,); (0, 0, 1) when absent.
        velocity_limit / acceleration_limit / jerk_limit: the plan's limits, shape (n,)
            [rad/s, rad/s^2, rad/s^3].
        reported_coverage: ``report.coverage`` as the planner claims it, or ``None``.
        reported_duration: ``report.duration`` as the planner claims it [s], or ``None``.
        jerk_limited: ``report.timings.jerk_limited``: whether the plan claims that its
            strokes hold the jerk limits (absent: false).
        soft_limits: ``robot.soft_limits``: whether the plan was made holding the URDF's
            safety-controller soft limits (``None`` when the plan does not say).
    """

    source: str | None
    folder: Path
    robot_name: str
    joint_names: tuple[str, ...]
    time: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    contact: np.ndarray
    urdf: str
    srdf: str
    base_frame: str
    base_pose: np.ndarray
    fixed_joints: dict[str, float]
    tool_name: str
    tool_class: str | None
    tool_frame: str
    tool_offset: np.ndarray
    tool_width: float
    surface_size: np.ndarray
    surface_origin: np.ndarray
    surface_yaw: float
    surface_normal: np.ndarray
    velocity_limit: np.ndarray
    acceleration_limit: np.ndarray
    jerk_limit: np.ndarray
    reported_coverage: float | None
    reported_duration: float | None
    jerk_limited: bool
    soft_limits: bool | None = None

    @property
    def header_numbers(self) -> dict[str, np.ndarray]:
        """Every number outside the samples, by field name (for the ``finite`` check)."""
        return {
            "robot.base_pose": self.base_pose,
            "robot.fixed_joints": np.array(list(self.fixed_joints.values()), dtype=float),
            "tool.offset": self.tool_offset,
            "tool.width": np.array([self.tool_width]),
            "surface.size": self.surface_size,
            "surface.origin": self.surface_origin,
            "surface.yaw": np.array([self.surface_yaw]),
            "surface.normal": self.surface_normal,
            "limits.velocity": self.velocity_limit,
            "limits.acceleration": self.acceleration_limit,
            "limits.jerk": self.jerk_limit,
        }


def read_json(plan: dict | str | Path) -> tuple[dict, str | None, Path]:
    """The plan mapping, its source name and its folder, from a dict or a file path.

    Raises:
        InvalidConfig: the file is missing, unreadable, not JSON or not a JSON object.
    """
    if isinstance(plan, dict):
        return plan, None, Path.cwd()
    path = Path(plan)
    source = str(path)
    if path.is_dir():
        raise InvalidConfig(
            "is a folder, not a plan file (a ROS 2 bag folder of 'cleanplan export' is "
            "checked with --bag)",
            source=source,
        )
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InvalidConfig(f"cannot read the plan: {exc.strerror or exc}", source=source) from exc
    except UnicodeDecodeError as exc:
        raise InvalidConfig(
            f"not a UTF-8 text file (byte {exc.start}: {exc.reason})", source=source
        ) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InvalidConfig(
            f"not JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}", source=source
        ) from exc
    except RecursionError:
        raise InvalidConfig("JSON nested too deeply to be a plan", source=source) from None
    except ValueError as exc:  # an integer of over 4300 digits (Python's conversion limit)
        raise InvalidConfig(f"unreadable number: {str(exc).split(';')[0]}", source=source) from None
    if not isinstance(data, dict):
        raise InvalidConfig("expected a JSON object at the top level", source=source)
    return data, source, path.resolve().parent


class _Reader:
    """Typed access to nested keys, raising :class:`InvalidConfig` with the key path."""

    def __init__(self, source: str | None) -> None:
        self.source = source

    def fail(self, message: str, field: str) -> InvalidConfig:
        return InvalidConfig(message, source=self.source, field=field)

    def get(self, mapping: Any, key: str, field: str, kind: type | tuple[type, ...]) -> Any:
        if not isinstance(mapping, dict):
            raise self.fail("expected a JSON object", field.rpartition(".")[0] or field)
        if key not in mapping:
            raise self.fail("missing key", field)
        value = mapping[key]
        if not isinstance(value, kind) or isinstance(value, bool) and bool not in _kinds(kind):
            raise self.fail(f"expected {_kind_name(kind)}, got {type(value).__name__}", field)
        return value

    def number(self, value: Any, field: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(f"expected a number, got {type(value).__name__}", field)
        try:
            return float(value)
        except OverflowError:  # an integer beyond the floats' range
            raise self.fail("a number beyond the floats' range", field) from None

    def numbers(self, value: Any, field: str, length: int | None) -> np.ndarray:
        if not isinstance(value, list):
            raise self.fail(f"expected a list of numbers, got {type(value).__name__}", field)
        if length is not None and len(value) != length:
            raise self.fail(f"expected {length} numbers, got {len(value)}", field)
        if all(type(v) is float or type(v) is int for v in value):  # the common case, fast
            try:
                return np.array(value, float)
            except OverflowError:  # an integer beyond the floats' range: named below
                pass
        return np.array([self.number(v, f"{field}[{i}]") for i, v in enumerate(value)], float)


def _kinds(kind: type | tuple[type, ...]) -> tuple[type, ...]:
    return kind if isinstance(kind, tuple) else (kind,)


def _kind_name(kind: type | tuple[type, ...]) -> str:
    names = {dict: "an object", list: "a list", str: "a string", bool: "true/false"}
    return " or ".join(names.get(k, k.__name__) for k in _kinds(kind))


_POINT_ARRAYS = ("positions", "velocities", "accelerations")


def _is_number(v: Any) -> bool:
    return type(v) is float or type(v) is int


def _points_fast(points: list, n: int) -> tuple | None:
    """The points' arrays when every point is well formed (a dict whose time is a number,
    whose arrays are lists of ``n`` numbers and whose contact is a bool), else ``None``:
    whole-array reading, the same numbers as :func:`_points_slow`."""
    if not all(type(p) is dict for p in points):
        return None
    time = [p.get("time_from_start") for p in points]
    contact = [p.get("contact") for p in points]
    if not (all(map(_is_number, time)) and all(type(c) is bool for c in contact)):
        return None
    rows = {key: [p.get(key) for p in points] for key in _POINT_ARRAYS}
    for values in rows.values():
        if not all(type(v) is list and len(v) == n for v in values):
            return None
        if not set(map(type, itertools.chain.from_iterable(values))) <= {float, int}:
            return None
    try:
        arrays = {k: np.array(v, dtype=float).reshape(len(points), n) for k, v in rows.items()}
        return np.array(time, dtype=float), arrays, np.array(contact, dtype=bool)
    except OverflowError:  # an integer beyond the floats' range: the slow reading names it
        return None


def _points_slow(r: _Reader, points: list, n: int, prefix: str) -> tuple:
    """The points' arrays read point by point, raising on the first malformed one."""
    time = np.empty(len(points))
    arrays = {key: np.empty((len(points), n)) for key in _POINT_ARRAYS}
    contact = np.empty(len(points), dtype=bool)
    for i, point in enumerate(points):
        field = f"{prefix}points[{i}]"
        time[i] = r.number(
            r.get(point, "time_from_start", field + ".time_from_start", (int, float)),
            field + ".time_from_start",
        )
        for key, out in arrays.items():
            out[i] = r.numbers(r.get(point, key, f"{field}.{key}", list), f"{field}.{key}", n)
        contact[i] = r.get(point, "contact", field + ".contact", bool)
    return time, arrays, contact


def parse_trajectory(data: dict, source: str | None, folder: Path, *, prefix: str = "") -> PlanData:
    """Validate one ``cleanplan.joint_trajectory/1`` mapping and return its arrays.

    Args:
        data: the parsed JSON object.
        source: the file name for error messages, or ``None``.
        folder: folder against which a relative URDF path resolves.
        prefix: key prefix for error messages (``"segments[2].trajectory."``).

    Raises:
        InvalidConfig: naming ``source`` and the offending key.
    """
    r = _Reader(source)
    fmt = r.get(data, "format", prefix + "format", str)
    if fmt != TRAJECTORY_FORMAT:
        raise r.fail(f"expected '{TRAJECTORY_FORMAT}', got '{fmt}'", prefix + "format")
    names = r.get(data, "joint_names", prefix + "joint_names", list)
    if not names or not all(isinstance(n, str) for n in names):
        raise r.fail("expected a non-empty list of joint names", prefix + "joint_names")
    if len(set(names)) != len(names):
        raise r.fail("joint names repeat", prefix + "joint_names")
    n = len(names)
    points = r.get(data, "points", prefix + "points", list)
    if not points:
        raise r.fail("expected at least one point", prefix + "points")
    fast = _points_fast(points, n)
    if fast is not None:
        time, arrays, contact = fast
    else:  # something is off: the point-by-point reading names it
        time, arrays, contact = _points_slow(r, points, n, prefix)
    negative = np.flatnonzero(time < 0.0)
    if negative.size:  # a JointTrajectory's times from start are never negative
        i = int(negative[0])
        raise r.fail(
            f"time_from_start {float(time[i])} s is negative",
            f"{prefix}points[{i}].time_from_start",
        )

    robot = r.get(data, "robot", prefix + "robot", dict)
    robot_name = r.get(robot, "name", prefix + "robot.name", str)
    urdf = r.get(robot, "urdf", prefix + "robot.urdf", str)
    srdf = r.get(robot, "srdf", prefix + "robot.srdf", str)
    base_frame = r.get(robot, "base_frame", prefix + "robot.base_frame", str)
    base_pose = r.numbers(
        r.get(robot, "base_pose", prefix + "robot.base_pose", list), prefix + "robot.base_pose", 3
    )
    fixed_raw = robot.get("fixed_joints", {})
    if not isinstance(fixed_raw, dict):
        raise r.fail("expected an object joint -> value", prefix + "robot.fixed_joints")
    fixed = {str(k): r.number(v, f"{prefix}robot.fixed_joints.{k}") for k, v in fixed_raw.items()}
    soft = robot.get("soft_limits")
    if soft is not None and not isinstance(soft, bool):
        raise r.fail(f"expected true or false, got {soft!r}", prefix + "robot.soft_limits")
    if set(fixed) & set(names):
        raise r.fail(
            f"joints both held and moved: {sorted(set(fixed) & set(names))}",
            prefix + "robot.fixed_joints",
        )

    tool = r.get(data, "tool", prefix + "tool", dict)
    tool_name = r.get(tool, "name", prefix + "tool.name", str)
    tool_class = r.get(tool, "class", prefix + "tool.class", str) if "class" in tool else None
    frame = r.get(tool, "frame", prefix + "tool.frame", str)
    offset = r.numbers(
        r.get(tool, "offset", prefix + "tool.offset", list), prefix + "tool.offset", 7
    )
    quat_norm = float(np.linalg.norm(offset[3:]))
    if math.isfinite(quat_norm) and abs(quat_norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise r.fail(
            f"quaternion (qx, qy, qz, qw) has norm {quat_norm:.6f}, expected 1",
            prefix + "tool.offset",
        )
    width = r.number(
        r.get(tool, "width", prefix + "tool.width", (int, float)), prefix + "tool.width"
    )
    if width <= 0:
        raise r.fail(f"expected a positive width [m], got {width}", prefix + "tool.width")

    surface = r.get(data, "surface", prefix + "surface", dict)
    size = r.numbers(
        r.get(surface, "size", prefix + "surface.size", list), prefix + "surface.size", 2
    )
    if np.any(size <= 0):
        raise r.fail(
            f"expected two positive lengths [m], got {size.tolist()}", prefix + "surface.size"
        )
    origin = r.numbers(
        r.get(surface, "origin", prefix + "surface.origin", list), prefix + "surface.origin", 3
    )
    yaw = r.number(surface.get("yaw", 0.0), prefix + "surface.yaw")
    normal = r.numbers(surface.get("normal", [0.0, 0.0, 1.0]), prefix + "surface.normal", 3)
    _check_normal(r, normal, yaw, prefix + "surface.normal")

    limits = r.get(data, "limits", prefix + "limits", dict)
    lim = {}
    for key in ("velocity", "acceleration", "jerk"):
        lim[key] = r.numbers(
            r.get(limits, key, f"{prefix}limits.{key}", list), f"{prefix}limits.{key}", n
        )
        if np.any(lim[key] <= 0):
            raise r.fail(
                f"limits must be positive, got {lim[key].tolist()}", f"{prefix}limits.{key}"
            )

    report = data.get("report", {})
    reported = _reported(r, report, "coverage", prefix)
    reported_duration = _reported(r, report, "duration", prefix)
    timings = report.get("timings") if isinstance(report, dict) else None
    claim = timings.get("jerk_limited", False) if isinstance(timings, dict) else False
    if not isinstance(claim, bool):
        raise r.fail("expected true/false", prefix + "report.timings.jerk_limited")

    return PlanData(
        source=source,
        folder=folder,
        robot_name=robot_name,
        joint_names=tuple(names),
        time=time,
        positions=arrays["positions"],
        velocities=arrays["velocities"],
        accelerations=arrays["accelerations"],
        contact=contact,
        urdf=urdf,
        srdf=srdf,
        base_frame=base_frame,
        base_pose=base_pose,
        fixed_joints=fixed,
        soft_limits=soft,
        tool_name=tool_name,
        tool_class=tool_class,
        tool_frame=frame,
        tool_offset=offset,
        tool_width=width,
        surface_size=size,
        surface_origin=origin,
        surface_yaw=yaw,
        surface_normal=normal,
        velocity_limit=lim["velocity"],
        acceleration_limit=lim["acceleration"],
        jerk_limit=lim["jerk"],
        reported_coverage=reported,
        reported_duration=reported_duration,
        jerk_limited=claim,
    )


def _check_normal(r: _Reader, normal: np.ndarray, yaw: float, field: str) -> None:
    """A finite ``surface.normal`` must be a unit vector that, with ``yaw``, defines the
    surface frame (non-finite numbers are left to the ``finite`` check)."""
    if not (np.all(np.isfinite(normal)) and math.isfinite(yaw)):
        return
    norm = float(np.sqrt(np.sum(normal**2)))
    if not abs(norm - 1.0) <= NORMAL_NORM_TOLERANCE:
        raise r.fail(f"expected a unit vector, got {normal.tolist()} (norm {norm:.6g})", field)
    heading = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    in_plane = heading - normal * float(heading @ normal)
    if not float(np.linalg.norm(in_plane)) >= MIN_HEADING_IN_PLANE:
        raise r.fail(
            f"normal {normal.tolist()} is along the yaw heading: yaw cannot define the "
            "surface x axis",
            field,
        )


def _reported(r: _Reader, report: Any, key: str, prefix: str) -> float | None:
    """``report.<key>`` as a finite number, or ``None`` when the plan gives no number
    there; a NaN, infinite or overflowing one is malformed (``r.fail``)."""
    value = report.get(key) if isinstance(report, dict) else None
    if not isinstance(value, int | float) or isinstance(value, bool):
        return None
    number = r.number(value, f"{prefix}report.{key}")
    if not math.isfinite(number):
        raise r.fail(f"expected a finite {key}, got {number}", f"{prefix}report.{key}")
    return number


def parse_plan(data: dict, source: str | None, folder: Path) -> list[PlanData]:
    """All trajectories of a plan: one for a joint trajectory, one per segment of a multi-plan.

    A ``cleanplan.multi_plan/1`` segment's ``base_pose`` is the pose its trajectory runs
    from; a trajectory that names a different ``robot.base_pose`` contradicts it.

    Raises:
        InvalidConfig: naming ``source`` and the offending key.
    """
    r = _Reader(source)
    fmt = r.get(data, "format", "format", str)
    if fmt == TRAJECTORY_FORMAT:
        return [parse_trajectory(data, source, folder)]
    if fmt != MULTI_FORMAT:
        raise r.fail(f"expected '{TRAJECTORY_FORMAT}' or '{MULTI_FORMAT}', got '{fmt}'", "format")
    segments = r.get(data, "segments", "segments", list)
    if not segments:
        raise r.fail("expected at least one segment", "segments")
    out = []
    for k, segment in enumerate(segments):
        prefix = f"segments[{k}]."
        base_pose = r.numbers(
            r.get(segment, "base_pose", prefix + "base_pose", list), prefix + "base_pose", 3
        )
        trajectory = r.get(segment, "trajectory", prefix + "trajectory", dict)
        robot = trajectory.get("robot")
        if isinstance(robot, dict) and "base_pose" in robot:
            inner = r.numbers(robot["base_pose"], prefix + "trajectory.robot.base_pose", 3)
            if not np.array_equal(inner, base_pose, equal_nan=True):
                raise r.fail(
                    f"segment base_pose {base_pose.tolist()} differs from its "
                    f"trajectory's robot.base_pose {inner.tolist()}",
                    prefix + "base_pose",
                )
        else:
            robot = dict(robot) if isinstance(robot, dict) else robot
            if isinstance(robot, dict):
                robot["base_pose"] = base_pose.tolist()
                trajectory = {**trajectory, "robot": robot}
        out.append(parse_trajectory(trajectory, source, folder, prefix=prefix + "trajectory."))
    return out
