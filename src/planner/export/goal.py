"""A ``control_msgs/action/FollowJointTrajectory`` goal as YAML, with tolerances from the check.

The YAML has the goal's own field names, in the form ``ros2 action send_goal`` (and
``rosidl_runtime_py.set_message_fields``) accepts::

    trajectory: {header: {stamp: {sec, nanosec}, frame_id}, joint_names: [...],
                 points: [{positions, velocities, accelerations, effort, time_from_start: {sec, nanosec}}]}
    path_tolerance: [{name, position, velocity, acceleration}]   # control_msgs/JointTolerance
    goal_tolerance: [{name, position, velocity, acceleration}]
    goal_time_tolerance: {sec, nanosec}

Fields that are not written (``multi_dof_trajectory``, ``component_path_tolerance``,
``component_goal_tolerance`` of ROS 2 Humble and later) keep their defaults (empty).

**Tolerances.** The check (:class:`planner.checks.tolerances.CheckTolerances`) accepts a
contact sample within ``contact_distance`` of the surface plane, at most
``inside_tolerance`` outside the rectangle, and within ``tilt`` of the normal. Joint j's
position tolerance is the error that, shared equally by all n joints, keeps the contact
frame within those bounds to first order, over the trajectory's contact samples: with
``J_v,j`` and ``J_w,j`` the linear and angular columns of the contact frame's Jacobian
(Pinocchio's ``computeFrameJacobian``) and ``d = min(contact_distance, inside_tolerance)``,

    tol_j = min(d / (n max ||J_v,j||),  tilt / (n max ||J_w,j||))   [rad]

so the errors of all joints at their tolerances move the contact point by at most d and
turn the contact frame by at most ``tilt`` (the whole rotation, not only the tilt: a turn
about the normal turns the tool's footprint). The same values are the goal tolerances.
Velocity and acceleration tolerances are 0, the message's "unspecified: use the
controller's default", since the check bounds velocities and accelerations by limits,
not by tracking errors. A trajectory without contact samples gets 0 everywhere. These are
the plan's accuracy bounds; a controller that tracks less precisely aborts on them, so
set tolerances the arm meets (:class:`GoalParams`; ``export --path-tolerance``,
``--goal-tolerance``, ``--goal-time``) knowingly: the contact is then held only as well
as the arm tracks.

A multi-base plan gives one YAML document per segment (a ``---`` separated stream, in
order), each preceded by a comment with the segment's base pose: drive the base there,
then send that goal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..checks.plan_file import PlanData
from ..checks.tolerances import CheckTolerances
from ..errors import InvalidConfig
from ..frames import frame_id
from .messages import NS_PER_S, seconds_to_ns
from .outputs import check_new_output, staged_output
from .plan_input import ExportPlan

#: Significant digits of a written tolerance: a bound, not a measurement; 6 digits keep the
#: file the same on every platform (the last bits of a Jacobian may differ between builds).
TOLERANCE_DIGITS = 6

#: Line width of the YAML [characters]: joint lists of 7 numbers stay on one or two lines.
YAML_WIDTH = 100

#: Largest tolerances accepted [rad, rad, s]: a joint off by more than a radian tracks
#: nothing, and a controller given an hour to settle has failed.
MAX_TOLERANCE = {
    "path_tolerance": math.pi,
    "goal_tolerance": math.pi,
    "goal_time_tolerance": 3600.0,
}

#: libyaml's emitter when PyYAML has it (4x faster on a 1500-point plan; the same text).
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)

__all__ = [
    "TOLERANCE_DIGITS",
    "GoalParams",
    "goal_document",
    "goal_yaml",
    "joint_tolerances",
    "write_goal",
]


@dataclass(frozen=True)
class GoalParams:
    """Settings of the ``FollowJointTrajectory`` goal.

    Attributes:
        goal_time_tolerance: time after the trajectory's end the controller may take to
            reach the goal tolerance [s]; 0 is the message's "use the controller's
            default" (joint_trajectory_controller's ``constraints.goal_time``), since the
            plan does not know the controller's tracking lag.
        path_tolerance: every joint's position tolerance along the trajectory [rad], in
            place of the plan's accuracy bounds (None, the default: the bounds that keep the
            contact within the check's contact_distance and tilt, docs/formats.md): a
            real arm tracks to 1e-3-1e-2 rad, so a controller aborts on those bounds;
            0 is the message's "use the controller's default".
        goal_tolerance: the same at the trajectory's end [rad].
    """

    goal_time_tolerance: float = 0.0
    path_tolerance: float | None = None
    goal_tolerance: float | None = None

    def __post_init__(self) -> None:
        for name in ("goal_time_tolerance", "path_tolerance", "goal_tolerance"):
            value = getattr(self, name)
            if value is None and name != "goal_time_tolerance":
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InvalidConfig(f"must be a number, got {value!r}", field=name)
            if not (math.isfinite(value) and 0.0 <= value <= MAX_TOLERANCE[name]):
                raise InvalidConfig(
                    f"must be in [0, {MAX_TOLERANCE[name]:g}], got {value!r}", field=name
                )


def joint_tolerances(plan: PlanData, tolerances: CheckTolerances) -> np.ndarray:
    """Per-joint position tolerance [rad] from the check's contact tolerances, shape (n,).

    See the module docstring; 0 for every joint when the trajectory has no contact sample.
    """
    import pinocchio as pin

    from ..checks.replay import Replay

    n = len(plan.joint_names)
    rows = np.flatnonzero(plan.contact & np.all(np.isfinite(plan.positions), axis=1))
    if rows.size == 0:
        return np.zeros(n)
    replay = Replay.from_plan(plan)
    model = replay.model
    data = model.createData()
    frame = frame_id(model, plan.tool_frame)
    offset = np.asarray(plan.tool_offset, dtype=float).copy()
    offset[3:] /= np.linalg.norm(offset[3:])
    to_contact = pin.XYZQUATToSE3(offset).inverse().toActionMatrix()
    columns = [model.joints[model.getJointId(name)].idx_v for name in plan.joint_names]
    reach = np.zeros(n)
    turn = np.zeros(n)
    for i in rows:
        q = replay.configuration(plan.positions[i])
        jac = pin.computeFrameJacobian(model, data, q, frame, pin.ReferenceFrame.LOCAL)
        jc = to_contact @ jac[:, columns]
        reach = np.maximum(reach, np.linalg.norm(jc[:3], axis=0))
        turn = np.maximum(turn, np.linalg.norm(jc[3:], axis=0))
    distance = min(tolerances.contact_distance, tolerances.inside_tolerance)
    with np.errstate(divide="ignore"):
        out = np.minimum(distance / (n * reach), tolerances.tilt / (n * turn))
    return np.where(np.isfinite(out), out, 0.0)


def _duration(ns: int) -> dict[str, int]:
    return {"sec": ns // NS_PER_S, "nanosec": ns % NS_PER_S}


def goal_document(
    plan: PlanData,
    points: list[dict],
    frame_id: str,
    tolerances: CheckTolerances,
    params: GoalParams,
) -> dict[str, Any]:
    """The goal of one trajectory as a mapping with the message's field names."""
    given = (params.path_tolerance, params.goal_tolerance)
    # the accuracy bounds replay the contact samples: only when one of them is wanted
    bounds = joint_tolerances(plan, tolerances) if None in given else None

    def joint_tol(given: float | None) -> list[dict[str, Any]]:
        tol = bounds if given is None else np.full(len(plan.joint_names), given + 0.0)  # no -0
        return [
            {
                "name": name,
                "position": float(f"{t:.{TOLERANCE_DIGITS}g}"),
                "velocity": 0.0,
                "acceleration": 0.0,
            }
            for name, t in zip(plan.joint_names, tol, strict=True)
        ]

    trajectory = {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": frame_id},
        "joint_names": list(plan.joint_names),
        "points": [
            {
                "positions": [float(v) for v in p["positions"]],
                "velocities": [float(v) for v in p["velocities"]],
                "accelerations": [float(v) for v in p["accelerations"]],
                "effort": [],
                "time_from_start": _duration(seconds_to_ns(p["time_from_start"])),
            }
            for p in points
        ],
    }
    return {
        "trajectory": trajectory,
        "path_tolerance": joint_tol(params.path_tolerance),
        "goal_tolerance": joint_tol(params.goal_tolerance),
        "goal_time_tolerance": _duration(seconds_to_ns(params.goal_time_tolerance)),
    }


def goal_yaml(
    plan: ExportPlan,
    tolerances: CheckTolerances | None = None,
    params: GoalParams | None = None,
) -> str:
    """The YAML text of the goal (one document per segment of a multi-base plan)."""
    tolerances = tolerances or CheckTolerances()
    params = params or GoalParams()
    parts = []
    for k, (data, points, pose) in enumerate(
        zip(plan.trajectories, plan.points, plan.base_poses, strict=True)
    ):
        doc = goal_document(data, points, plan.frame_id, tolerances, params)
        text = yaml.dump(
            doc, Dumper=_DUMPER, sort_keys=False, default_flow_style=None, width=YAML_WIDTH
        )
        where = ", ".join(repr(float(v)) for v in pose)  # plain floats, never np.float64(...)
        note = f"# control_msgs/action/FollowJointTrajectory goal, from {Path(plan.source).name}"
        if plan.multi:
            parts.append(f"{note}\n# segment {k}: base pose x, y, yaw = {where} [m, m, rad]\n")
            parts.append("---\n" + text)
        else:
            parts.append(f"{note}\n{text}")
    return "".join(parts)


def write_goal(
    plan: ExportPlan,
    path: str | Path,
    tolerances: CheckTolerances | None = None,
    params: GoalParams | None = None,
) -> Path:
    """Write :func:`goal_yaml` to ``path``, whole or not at all; refuses an existing file.

    Raises:
        InvalidConfig: ``path`` exists or its folder cannot be written.
    """
    path = Path(path)
    check_new_output(path)
    text = goal_yaml(plan, tolerances, params)
    with staged_output(path, "--goal") as staged:
        staged.write_text(text, encoding="utf-8")
    return path
