"""A reach map (``cleanplan.reach/1``) in 3D: its grid on the table, the robot at its base.

Each grid point is a square on the surface: reachable points green (darker with a
smaller joint-limit margin), the others by their reason (``out_of_reach`` grey,
``joint_limit`` orange, ``collision`` red). With chosen base poses (``--plan-bases``) the robot stands at
every pose (the poses' assignment is over a coarser planning grid than the map's
points, so the points keep the colours above). The robot (the map's ``parameters.robot`` URDF, the arm joints,
rest configuration and gripper frame of the robot YAML) holds its rest configuration at
the map's torso height.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..checks.contact import surface_rotation
from ..checks.plan_file import parse_trajectory
from ..checks.replay import Replay
from ..errors import InvalidConfig
from .drawing import draw_surface, draw_table
from .robot_meshes import RobotMeshes
from .scene import ViewParams

#: Colours of the unreachable points by reason (RGB 0-255).
REASON_COLOURS = {
    "out_of_reach": (150, 150, 150),
    "joint_limit": (240, 150, 30),
    "collision": (215, 40, 40),
}
#: Colours of the base poses' points (cycled).
BASE_COLOURS = ((40, 160, 70), (40, 110, 220), (150, 70, 200), (20, 170, 170), (200, 170, 20))
#: At most this many robots are drawn (one per chosen base pose).
MAX_ROBOTS = 6


def _robot_plan(data: dict, source: str | None, robot_yaml, pose) -> tuple:
    """A one-sample trajectory of the robot at rest at ``pose``, as the check reads it."""
    from ..robot import load_robot

    params = data.get("parameters", {})
    torso = params.get("torso")
    spec = params.get("robot_name") if robot_yaml is None else robot_yaml
    robot = load_robot(spec)
    # a robot without a torso joint writes its torso as 0.0 (RobotModel.torso): none to set
    if torso is not None and robot.torso_joint is not None and float(torso) != robot.torso:
        try:
            robot = load_robot(spec, torso=float(torso))
        except InvalidConfig as exc:
            if robot_yaml is not None:
                raise
            # the reach JSON names its robot, not its robot file: a map made with a robot
            # YAML of the same name (its own limits) needs that file again
            raise InvalidConfig(
                f"{exc.message} (the map's torso {float(torso):g}; give the robot file the "
                "map was made with: --robot)",
                source=exc.source,
                field=exc.field,
            ) from None
    urdf = params.get("robot") if robot_yaml is None else robot.file_reference("urdf")
    n = len(robot.joint_names)
    plan = {
        "format": "cleanplan.joint_trajectory/1",
        "joint_names": list(robot.joint_names),
        "points": [
            {
                "time_from_start": 0.0,
                "positions": [float(v) for v in robot.rest],
                "velocities": [0.0] * n,
                "accelerations": [0.0] * n,
                "contact": False,
            }
        ],
        "robot": {
            "name": robot.name,
            "urdf": str(urdf or robot.file_reference("urdf")),
            "srdf": robot.file_reference("srdf"),
            "base_frame": robot.base_frame,
            "base_pose": [float(v) for v in pose],
            "fixed_joints": {k: float(v) for k, v in robot.fixed_joints.items()},
        },
        "tool": {
            "name": str(params.get("tool", "sponge")),
            "frame": robot.flange_frame,
            "offset": [0, 0, 0, 0, 0, 0, 1],
            "width": 0.1,
        },
        "surface": data["surface"],
        "limits": {
            "velocity": [float(v) for v in robot.velocity],
            "acceleration": [float(v) for v in robot.acceleration],
            "jerk": [float(v) for v in robot.jerk],
        },
    }
    folder = Path(source).resolve().parent if source else Path.cwd()
    return parse_trajectory(plan, source, folder), robot


def draw_reach(
    server,
    data: dict,
    source: str | None,
    *,
    robot: str | Path | None = None,
    params: ViewParams | None = None,
    progress: Callable[[str], None] | None = None,
) -> np.ndarray:
    """Draw a reach map; returns the point the camera looks at, shape (3,) [m]."""
    params = params or ViewParams()
    try:
        points = data["points"]
        grid = data["grid"]
        xy = np.array([[float(p["x"]), float(p["y"])] for p in points]).reshape(-1, 2)
        reachable = np.array([bool(p["reachable"]) for p in points])
        reasons = [p.get("reason") for p in points]
        margin = np.array([np.nan if p.get("margin") is None else p["margin"] for p in points])
        spacing = min(float(grid["dx"]), float(grid["dy"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise InvalidConfig(f"malformed reach map: {exc!r}", source=source) from exc
    bases = data.get("bases") or {}
    poses = bases.get("poses") or [data.get("parameters", {}).get("base_pose", [0.0, 0.0, 0.0])]
    first, _ = _robot_plan(data, source, robot, poses[0])
    draw_table(server, first, params.table_depth)
    draw_surface(server, first, None, params.path_lift)

    colours = np.zeros((len(points), 3), dtype=np.uint8)
    assignment = bases.get("assignment")
    if assignment is not None and len(assignment) != len(points):
        assignment = None  # over the coarser planning grid, not the map's points
    for i, ok in enumerate(reachable):
        if ok and assignment is not None and assignment[i] is not None and assignment[i] >= 0:
            colours[i] = BASE_COLOURS[int(assignment[i]) % len(BASE_COLOURS)]
        elif ok:
            shade = 0.5 + 0.5 * min(1.0, np.nan_to_num(margin[i]) / 0.3)
            colours[i] = (np.array((40, 160, 70)) * shade).astype(np.uint8)
        else:
            colours[i] = REASON_COLOURS.get(str(reasons[i]), (90, 90, 90))
    rotation = surface_rotation(first)
    world = first.surface_origin + np.c_[xy, np.full(len(xy), 2 * params.path_lift)] @ rotation.T
    server.scene.add_point_cloud(
        "/reach/points",
        world.astype(np.float32),
        colours,
        point_size=0.8 * spacing,
        point_shape="square",
        precision="float32",
    )
    for k, pose in enumerate(poses[:MAX_ROBOTS]):
        plan, _ = _robot_plan(data, source, robot, pose) if k else (first, None)
        meshes = RobotMeshes(
            server, Replay.from_plan(plan), root=f"/robot{k}", progress=progress if k == 0 else None
        )
        meshes.show(plan.positions[0])
    if progress and len(poses) > MAX_ROBOTS:
        progress(f"view: drew the robot at the first {MAX_ROBOTS} of {len(poses)} base poses")
    server.scene.add_label(
        "/reach/legend",
        f"reachable from the map's base {float(data.get('reachable_fraction', np.mean(reachable))):.0%}"
        + (
            f"; the robot drawn at the {len(poses)} chosen base pose{'' if len(poses) == 1 else 's'}"
            f", covering {float(bases.get('covered_fraction', 0.0)):.0%}"
            if bases
            else ""
        ),
        position=tuple(float(v) for v in world.max(axis=0) + np.array([0.0, 0.0, 0.1])),
    )
    centre = first.surface_origin + rotation @ np.r_[0.5 * first.surface_size, 0.0]
    x, y, _ = (float(v) for v in poses[0])
    return 0.6 * centre + 0.4 * np.array([x, y, 0.8])
