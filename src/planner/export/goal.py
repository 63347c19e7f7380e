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
loosen them (``tolerances`` argument) knowingly.

A multi-base plan gives one YAML document per segment (a ``---`` separated stream, in
order), each preceded by a comment with the segment's base pose: drive the base there,
then send that goal.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..checks.plan_file import PlanData
from ..checks.tolerances import CheckTolerances
from ..frames import frame_id
from .messages import NS_PER_S, seconds_to_ns
from .outputs import check_new_output, staged_output
from .plan_input import ExportPlan

#: Significant digits of a written tolerance: a bound, not a measurement; 6 digits keep the
#: file the same on every platform (the last bits of a Jacobian may differ between builds).
TOLERANCE_DIGITS = 6

#: Line width of the YAML [characters]: joint lists of 7 numbers stay on one or two lines.
YAML_WIDTH = 100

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
    """

    goal_time_tolerance: float = 0.0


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
    tol = joint_tolerances(plan, tolerances)
    joint_tol = [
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
        "path_tolerance": joint_tol,
        "goal_tolerance": [dict(t) for t in joint_tol],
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
