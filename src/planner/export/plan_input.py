"""The plan a ``cleanplan export`` reads: validated, split into its trajectories.

A ``cleanplan.joint_trajectory/1`` file has one trajectory; a ``cleanplan.multi_plan/1``
file has one per segment, each planned with the robot at the segment's ``base_pose``.
The file is validated by the checker's own reader (:func:`planner.checks.plan_file.parse_plan`),
so a file that ``cleanplan check`` would refuse as malformed is refused here too; so are
the numbers no controller can execute, which the check reports as failures (``finite``,
``time_increasing``): non-finite numbers and times that do not increase strictly.
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..checks.plan_file import MULTI_FORMAT, PlanData, parse_plan, read_json
from ..errors import InvalidConfig

__all__ = [
    "MAX_TIME_FROM_START",
    "ExportPlan",
    "header_without_points",
    "load_export_plan",
    "require_executable",
]

#: Latest ``time_from_start`` a plan may hold [s]: ROS durations keep their seconds in a
#: signed 32-bit integer (``builtin_interfaces/Duration.sec``, ROS 1 ``duration``), 68
#: years; a later time cannot be written into a bag or a goal.
MAX_TIME_FROM_START = 2**31 - 1

#: ``frame_id`` of a plan that names no ``robot.base_frame``: ROS's base frame convention.
DEFAULT_FRAME_ID = "base_link"


@dataclass(frozen=True)
class ExportPlan:
    """A plan ready to export.

    Attributes:
        source: the plan file, for messages.
        data: the plan mapping as read from the file (not modified).
        trajectories: one validated trajectory per segment (one for a single plan).
        points: per trajectory, the raw ``points`` list of the file (the exact floats).
        base_poses: per trajectory, [x, y, yaw] of the robot's base in the world
            [m, m, rad].
        frame_id: the world frame that every pose and the surface are given in: the
            robot's base frame at base pose [0, 0, 0] (``robot.base_frame`` when the plan
            names one, else ``base_link``).
    """

    source: str
    data: dict
    trajectories: list[PlanData]
    points: list[list[dict]]
    base_poses: list[list[float]]
    frame_id: str

    @property
    def multi(self) -> bool:
        """Whether the plan is a multi-segment plan."""
        return self.data.get("format") == MULTI_FORMAT


def load_export_plan(path: str | Path) -> ExportPlan:
    """Read and validate a plan file for export.

    Beyond what the checker's reader refuses, a plan no controller can execute is refused:
    a number that is not finite (in a point or in the robot, tool, surface and limits)
    and a ``time_from_start`` that is negative or not after the point before it. The
    checks themselves (joint limits, collisions, coverage, ...) are ``cleanplan check``'s:
    they are not run here.

    Raises:
        InvalidConfig: the file is missing, not JSON, not a plan, or holds such a number
            or time, naming the file and the key (the first point and field).
    """
    data, _, folder = read_json(path)
    source = str(path)
    trajectories = parse_plan(data, source, folder)
    multi = data.get("format") == MULTI_FORMAT
    raws = [s["trajectory"] for s in data["segments"]] if multi else [data]
    for k, plan in enumerate(trajectories):
        require_executable(plan, source, f"segments[{k}].trajectory." if multi else "")
    robot = raws[0].get("robot")
    frame = robot.get("base_frame") if isinstance(robot, dict) else None
    return ExportPlan(
        source=source,
        data=data,
        trajectories=trajectories,
        points=[raw["points"] for raw in raws],
        base_poses=[[float(v) for v in t.base_pose] for t in trajectories],
        frame_id=str(frame) if isinstance(frame, str) and frame else DEFAULT_FRAME_ID,
    )


def require_executable(plan: PlanData, source: str, prefix: str) -> None:
    """Refuse a non-finite number or a time that is negative or does not increase.

    Raises:
        InvalidConfig: naming the first such field (header fields first, then the earliest
            point; within a point its time, then positions, velocities, accelerations).
    """
    for field, values in plan.header_numbers.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise InvalidConfig(
                f"{float(values[bad[0]])!r} is not a finite number",
                source=source,
                field=prefix + field,
            )
    time = plan.time
    arrays = {
        "positions": plan.positions,
        "velocities": plan.velocities,
        "accelerations": plan.accelerations,
    }
    bad_time = ~(np.isfinite(time) & (time >= 0.0) & (time < MAX_TIME_FROM_START))
    bad_rows = bad_time | np.any([~np.isfinite(a).all(axis=1) for a in arrays.values()], axis=0)
    if bad_rows.any():
        i = int(np.flatnonzero(bad_rows)[0])
        if bad_time[i]:
            raise InvalidConfig(
                f"time_from_start {float(time[i])!r} is not a finite, non-negative time [s] "
                f"before {MAX_TIME_FROM_START} s (a ROS duration's int32 seconds)",
                source=source,
                field=f"{prefix}points[{i}].time_from_start",
            )
        for key, values in arrays.items():
            cols = np.flatnonzero(~np.isfinite(values[i]))
            if cols.size:
                j = int(cols[0])
                raise InvalidConfig(
                    f"{float(values[i, j])!r} is not a finite number (joint {plan.joint_names[j]})",
                    source=source,
                    field=f"{prefix}points[{i}].{key}[{j}]",
                )
    steps = np.flatnonzero(np.diff(time) <= 0.0)
    if steps.size:
        i = int(steps[0]) + 1
        raise InvalidConfig(
            f"time_from_start {float(time[i])!r} is not after the previous point's "
            f"{float(time[i - 1])!r} [s]: times must increase strictly",
            source=source,
            field=f"{prefix}points[{i}].time_from_start",
        )


def header_without_points(data: dict) -> str:
    """The plan's JSON text with every trajectory's ``points`` left out (sorted keys).

    This is what the ``/cleanplan/plan_header`` topic carries: the robot, tool, surface,
    limits and report that the messages cannot hold, so that a bag can be checked alone.
    """
    header: Any = copy.deepcopy(data)
    if header.get("format") == MULTI_FORMAT:
        for segment in header["segments"]:
            segment["trajectory"].pop("points", None)
    else:
        header.pop("points", None)
    return json.dumps(header, sort_keys=True, allow_nan=True)
