"""``cleanplan export``: a plan as a ROS 1 or ROS 2 bag, or a FollowJointTrajectory goal.

Heavy modules are imported inside the command, so that ``cleanplan --help`` stays fast.
"""

from __future__ import annotations

import argparse

from .errors import EXIT_OK
from .output import write_json_stdout


def cmd_export(args: argparse.Namespace) -> int:
    from ..errors import InvalidConfig
    from ..export import run_export
    from ..export.goal import GoalParams

    options = {
        "path_tolerance": ("--path-tolerance", args.path_tolerance),
        "goal_tolerance": ("--goal-tolerance", args.goal_tolerance),
        "goal_time_tolerance": ("--goal-time", args.goal_time),
    }
    given = {name: value for name, (_, value) in options.items() if value is not None}
    try:
        goal_params = GoalParams(**given) if given else None
    except InvalidConfig as exc:  # named as the user gave it: the option
        raise InvalidConfig(exc.message, field=options[exc.field][0]) from None
    summary = run_export(
        args.plan,
        ros2_bag=args.ros2_bag,
        ros1_bag=args.ros1_bag,
        goal=args.goal,
        topic=args.topic,
        storage=args.storage,
        goal_params=goal_params,
    )
    write_json_stdout(summary)
    return EXIT_OK
