"""``cleanplan export`` as a function: one plan file to one ROS output."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from ..errors import InvalidConfig
from .bags import DEFAULT_TOPIC, STORAGES, _check_topic, write_ros1_bag, write_ros2_bag
from .goal import GoalParams, write_goal
from .outputs import check_new_output
from .plan_input import load_export_plan

__all__ = ["run_export"]


def run_export(
    plan: str | Path,
    *,
    ros2_bag: str | Path | None = None,
    ros1_bag: str | Path | None = None,
    goal: str | Path | None = None,
    topic: str | None = None,
    storage: str | None = None,
    goal_params: GoalParams | None = None,
) -> dict[str, Any]:
    """Write a plan file as exactly one of a ROS 2 bag folder, a ROS 1 bag or a goal YAML.

    Args:
        plan: a ``cleanplan.joint_trajectory/1`` or ``cleanplan.multi_plan/1`` file.
        ros2_bag: the ROS 2 bag folder to create (must not exist; its folder must).
        ros1_bag: the ROS 1 ``.bag`` file to create (must not exist).
        goal: the ``FollowJointTrajectory`` goal YAML to create (must not exist).
        topic: the trajectory topic of a bag (default :data:`.bags.DEFAULT_TOPIC`).
        storage: the ROS 2 storage, ``"sqlite3"`` (default) or ``"mcap"``.
        goal_params: the goal's tolerances (:class:`~.goal.GoalParams`; ``--goal`` only).

    Returns:
        A summary: the output, its kind, topic and storage, trajectories and points.

    Raises:
        InvalidConfig: none or several outputs, an option that does not apply to the
            output, a malformed plan, or an output that exists, is in a missing folder or
            cannot be written (the output is checked before the plan is read).
    """
    given = {
        name: value
        for name, value in (("--ros2-bag", ros2_bag), ("--ros1-bag", ros1_bag), ("--goal", goal))
        if value is not None
    }
    if len(given) != 1:
        raise InvalidConfig(
            "give exactly one output: --ros2-bag DIR, --ros1-bag FILE.bag or --goal FILE.yaml"
            + (f" (got {' and '.join(given)})" if given else "")
        )
    ((kind, output),) = given.items()
    for name, value in (("plan", plan), (kind, output)):
        if not isinstance(value, str | os.PathLike):
            raise InvalidConfig(f"{name} must be a path, got {type(value).__name__}")
    if topic is not None and not isinstance(topic, str):
        raise InvalidConfig(f"--topic must be a topic name, got {type(topic).__name__}")
    if storage is not None and kind != "--ros2-bag":
        raise InvalidConfig(f"--storage applies to --ros2-bag only, not to {kind}")
    if goal_params is not None and kind != "--goal":
        raise InvalidConfig(
            f"--path-tolerance, --goal-tolerance and --goal-time apply to --goal, not to {kind}"
        )
    if topic is not None and kind == "--goal":
        raise InvalidConfig("--topic names a bag's trajectory topic; --goal takes none")
    if storage is not None and storage not in STORAGES:
        raise InvalidConfig(f"--storage expects {' or '.join(STORAGES)}, got {storage!r}")
    if kind == "--ros1-bag" and Path(output).suffix != ".bag":
        raise InvalidConfig(f"--ros1-bag {output}: a ROS 1 bag file name ends in .bag", source=None)
    topic = topic or DEFAULT_TOPIC
    if kind != "--goal":
        _check_topic(topic)
    check_new_output(Path(output), kind)
    loaded = load_export_plan(plan)
    if kind == "--ros2-bag":
        write_ros2_bag(loaded, output, topic, storage or "sqlite3")
    elif kind == "--ros1-bag":
        write_ros1_bag(loaded, output, topic)
    else:
        write_goal(loaded, output, params=goal_params)
    summary: dict[str, Any] = {
        "export": str(output),
        "kind": kind.lstrip("-"),
        "trajectories": len(loaded.trajectories),
        "points": sum(len(p) for p in loaded.points),
    }
    if kind != "--goal":
        summary["topic"] = topic
    if kind == "--ros2-bag":
        summary["storage"] = storage or "sqlite3"
    return summary
