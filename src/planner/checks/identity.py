"""Was the plan made for this robot, this tool and this surface? And its declared limits.

The plan's header says which robot, tool and surface it was made for; these checks hold
it against the robot file (``--robot``, by default the bundled robot ``robot.name``
names), ``robots/tools.yaml`` (``--tool``, by default ``tool.name``) and, when given, the
surface file (``--surface``), so that a plan cannot pass by agreeing with itself:

- ``robot_match``: the plan's robot is the robot file's: the same name, arm joints in
  the same order, URDF and SRDF with the same bytes, base frame, held joints and tool
  frame (the flange of ``tool_mount``), and the base pose ``--base`` gives, if given;
- ``tool_match``: the plan's tool is the tools.yaml entry: same name and class, width,
  and the contact frame in the flange = the robot's ``tool_mount`` times the tool's
  ``offset``;
- ``surface_match``: the plan's surface is the surface file's (size, origin, frame);
  info when no surface file is given;
- ``plan_limits``: the limits the plan declares do not exceed the robot file's.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np

from extraction.plain import plain

from .item import CheckItem, judge
from .plan_file import PlanData
from .replay import load_model, resolve_urdf
from .robot_file import RobotFile, ToolFile, flange_offset, quaternion_angle
from .tolerances import CheckTolerances


@functools.lru_cache(maxsize=32)
def _bytes(path: Path) -> bytes:
    return path.read_bytes()


def _same_file(plan: PlanData, reference: str, expected: Path, field: str) -> bool:
    """Whether the plan's reference names a file with the bytes of ``expected``; a URDF
    that differs must still be a URDF (else :class:`InvalidConfig`, exit 2)."""
    path = resolve_urdf(reference, plan.folder, plan.source, field=field)
    if path == expected or _bytes(path) == _bytes(expected):
        return True
    if field == "robot.urdf":
        load_model(path, plan.source, field)  # a malformed URDF is malformed input
    return False


def check_robot_match(
    plan: PlanData,
    robot: RobotFile,
    base: tuple[float, float, float] | None = None,
    tol: CheckTolerances | None = None,
) -> CheckItem:
    """``robot_match``: the number of header facts that differ from the robot file (and
    from ``base`` [x, y, yaw] [m, m, rad], the base pose the plan must be for, if given)."""
    wrong: list[str] = []
    if base is not None and tol is not None:
        shift = math.hypot(plan.base_pose[0] - base[0], plan.base_pose[1] - base[1])
        turn = abs(math.remainder(float(plan.base_pose[2]) - base[2], 2 * math.pi))
        if not (shift <= tol.match_distance and turn <= tol.match_angle):
            wrong.append(f"robot.base_pose {plan.base_pose.tolist()}, expected {plain(base)}")
    if plan.robot_name != robot.name:
        wrong.append(f"robot.name {plan.robot_name!r}, robot file {robot.name!r}")
    if plan.joint_names != robot.arm_joints:
        wrong.append(f"joint_names {list(plan.joint_names)}, arm_joints {list(robot.arm_joints)}")
    for field, reference, expected in (
        ("robot.urdf", plan.urdf, robot.urdf_path),
        ("robot.srdf", plan.srdf, robot.srdf_path),
    ):
        if not _same_file(plan, reference, expected, field):
            wrong.append(f"{field} {reference!r} differs from the robot file's {expected}")
    if plan.base_frame != robot.base_frame:
        wrong.append(f"robot.base_frame {plan.base_frame!r}, robot file {robot.base_frame!r}")
    if set(plan.fixed_joints) != set(robot.fixed_joints):
        wrong.append(
            f"robot.fixed_joints {sorted(plan.fixed_joints)}, robot file "
            f"{sorted(robot.fixed_joints)}"
        )
    if plan.soft_limits is not None and plan.soft_limits != robot.soft_limits:
        wrong.append(
            f"robot.soft_limits {str(plan.soft_limits).lower()}, robot file "
            f"{str(robot.soft_limits).lower()} (check it with the robot file it was planned "
            "with: --robot)"
        )
    if plan.tool_frame != robot.mount_frame:
        wrong.append(f"tool.frame {plan.tool_frame!r}, tool_mount.frame {robot.mount_frame!r}")
    detail = "; ".join(wrong) if wrong else f"robot {robot.name} ({robot.source})"
    return judge("robot_match", len(wrong), 0, unit="mismatches", detail=detail)


def check_tool_match(
    plan: PlanData, robot: RobotFile, tool: ToolFile, tol: CheckTolerances
) -> CheckItem:
    """``tool_match``: the number of tool facts that differ from tools.yaml and the mount."""
    wrong: list[str] = []
    if plan.tool_name != tool.name:
        wrong.append(f"tool.name {plan.tool_name!r}, expected {tool.name!r}")
    if plan.tool_class is not None and plan.tool_class != tool.tool_class:
        wrong.append(f"tool.class {plan.tool_class!r}, tools.yaml {tool.tool_class!r}")
    if not abs(plan.tool_width - tool.width) <= tol.match_distance:
        wrong.append(f"tool.width {plan.tool_width:.6g} m, tools.yaml {tool.width:.6g} m")
    expected = flange_offset(robot, tool)
    shift = float(np.linalg.norm(plan.tool_offset[:3] - expected[:3]))
    turn = quaternion_angle(plan.tool_offset[3:], expected[3:])
    if not (shift <= tol.match_distance and turn <= tol.match_angle):
        wrong.append(
            f"tool.offset {np.round(plan.tool_offset, 6).tolist()} is {shift * 1e3:.3f} mm "
            f"and {math.degrees(turn):.3f} deg from tool_mount x offset "
            f"{np.round(expected, 6).tolist()}"
        )
    detail = "; ".join(wrong) if wrong else f"tool {tool.name} ({tool.tool_class})"
    return judge("tool_match", len(wrong), 0, unit="mismatches", detail=detail)


def surface_frame(size, origin, yaw: float, normal) -> tuple[np.ndarray, np.ndarray]:
    """(origin (3,), world-from-surface rotation (3, 3)) of a surface (``docs/formats.md``)."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    heading = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    x = heading - n * float(heading @ n)
    x /= np.linalg.norm(x)
    return np.asarray(origin, float), np.column_stack([x, np.cross(n, x), n])


def check_surface_match(plan: PlanData, expected: dict | None, tol: CheckTolerances) -> CheckItem:
    """``surface_match``: the largest length difference [m] of size and origin, when the
    frames agree within ``match_angle``; info without a surface file."""
    if expected is None:
        return judge(
            "surface_match", 0.0, None, unit="m", detail="no --surface: the plan's own surface"
        )
    size = np.asarray(expected["size"], float)
    o1, r1 = surface_frame(size, expected["origin"], expected["yaw"], expected["normal"])
    o2, r2 = surface_frame(
        plan.surface_size, plan.surface_origin, plan.surface_yaw, plan.surface_normal
    )
    cos = (np.trace(r1.T @ r2) - 1.0) / 2.0
    turn = math.acos(min(1.0, max(-1.0, float(cos))))
    gap = float(max(np.abs(size - plan.surface_size).max(), np.linalg.norm(o1 - o2)))
    detail = (
        f"size {plan.surface_size.tolist()} vs {size.tolist()}, origin "
        f"{plan.surface_origin.tolist()} vs {o1.tolist()}, frames {math.degrees(turn):.4f} deg apart"
    )
    value = gap if turn <= tol.match_angle else math.inf
    return judge("surface_match", value, tol.match_distance, unit="m", detail=detail)


def check_declared_limits(
    plan: PlanData, limits: dict[str, np.ndarray], tol: CheckTolerances
) -> CheckItem:
    """``plan_limits``: largest ratio of a limit the plan declares to the robot file's."""
    best = (-math.inf, "", 0)
    declared = {
        "velocity": plan.velocity_limit,
        "acceleration": plan.acceleration_limit,
        "jerk": plan.jerk_limit,
    }
    for key, mine in declared.items():
        with np.errstate(invalid="ignore", over="ignore"):
            ratio = mine / limits[key]
        j = int(np.argmax(np.where(np.isnan(ratio), np.inf, ratio)))
        if not ratio[j] <= best[0]:
            best = (float(ratio[j]), key, j)
    value, key, j = best
    return judge(
        "plan_limits",
        value,
        tol.declared_limit_factor,
        unit="x robot",
        detail=f"limits.{key} of {plan.joint_names[j]}: plan {declared[key][j]:.6g}, "
        f"robot file {limits[key][j]:.6g}",
    )
