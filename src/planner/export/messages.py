"""ROS messages of a plan, built with rosbags' typestores (ROS 1 Noetic or ROS 2 Humble).

Time: a plan's ``time_from_start`` [s] is a float; a ROS duration is whole seconds plus
nanoseconds. :func:`seconds_to_ns` takes the integer nearest to the float's exact binary
value times 10^9 (ties to even), so a plan time written with at most 9 decimals comes back
as the same float (``ns / 1e9``), and the conversion never drifts along a long plan.

Messages, per trajectory (one per segment of a multi-base plan):

- ``trajectory_msgs/msg/JointTrajectory``: ``joint_names`` and one point per plan sample
  with ``positions``, ``velocities``, ``accelerations`` (float64, exactly the plan's),
  empty ``effort``, ``time_from_start`` as sec/nanosec; ``header.stamp`` is 0 (a
  controller starts a trajectory stamped 0 when it receives it), ``header.frame_id`` the
  world frame.
- ``std_msgs/msg/UInt8MultiArray``: the contact flags, ``data[i]`` 1 while point i is in
  contact and 0 otherwise; one dimension labelled ``points`` of size N.
- ``geometry_msgs/msg/PolygonStamped``: the surface's four corners in the world frame,
  in the order (0, 0), (L, 0), (L, W), (0, W) of the surface frame (float32, as the
  message has it).
- ``geometry_msgs/msg/Pose2D``: the base pose [x, y, yaw] of the segment.

And once per plan, ``std_msgs/msg/String``: the plan JSON without its points
(:func:`planner.export.plan_input.header_without_points`).
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

from ..checks.contact import surface_rotation
from ..checks.plan_file import PlanData

__all__ = [
    "NS_PER_S",
    "base_pose_message",
    "contact_message",
    "header_message",
    "seconds_to_ns",
    "surface_corners",
    "surface_message",
    "trajectory_message",
]

#: Nanoseconds per second.
NS_PER_S = 1_000_000_000


def seconds_to_ns(t: float) -> int:
    """A time [s] as the nearest whole number of nanoseconds (exact; ties to even)."""
    return round(Fraction(t) * NS_PER_S)


def _duration(store: Any, ns: int) -> Any:
    return store.types["builtin_interfaces/msg/Duration"](sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def _header(store: Any, stamp_ns: int, frame_id: str) -> Any:
    header_type = store.types["std_msgs/msg/Header"]
    stamp = store.types["builtin_interfaces/msg/Time"](
        sec=stamp_ns // NS_PER_S, nanosec=stamp_ns % NS_PER_S
    )
    if "seq" in header_type.__dataclass_fields__:  # ROS 1
        return header_type(seq=0, stamp=stamp, frame_id=frame_id)
    return header_type(stamp=stamp, frame_id=frame_id)


def trajectory_message(store: Any, joint_names: Any, points: list[dict], frame_id: str) -> Any:
    """The ``trajectory_msgs/msg/JointTrajectory`` of one trajectory.

    Args:
        store: a rosbags typestore.
        joint_names: the n joint names.
        points: the plan's points (``time_from_start`` [s], ``positions`` [rad],
            ``velocities`` [rad/s], ``accelerations`` [rad/s^2]), as read from the file.
        frame_id: ``header.frame_id``.
    """
    point_type = store.types["trajectory_msgs/msg/JointTrajectoryPoint"]
    msg_points = [
        point_type(
            positions=np.array(p["positions"], dtype=np.float64),
            velocities=np.array(p["velocities"], dtype=np.float64),
            accelerations=np.array(p["accelerations"], dtype=np.float64),
            effort=np.zeros(0, dtype=np.float64),
            time_from_start=_duration(store, seconds_to_ns(p["time_from_start"])),
        )
        for p in points
    ]
    return store.types["trajectory_msgs/msg/JointTrajectory"](
        header=_header(store, 0, frame_id), joint_names=list(joint_names), points=msg_points
    )


def contact_message(store: Any, points: list[dict]) -> Any:
    """The contact flags as ``std_msgs/msg/UInt8MultiArray`` (1: in contact), shape (N,)."""
    n = len(points)
    dim = store.types["std_msgs/msg/MultiArrayDimension"](label="points", size=n, stride=n)
    layout = store.types["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)
    data = np.array([1 if p["contact"] else 0 for p in points], dtype=np.uint8)
    return store.types["std_msgs/msg/UInt8MultiArray"](layout=layout, data=data)


def surface_corners(plan: PlanData) -> np.ndarray:
    """World positions of the surface's corners (0,0), (L,0), (L,W), (0,W), shape (4, 3) [m]."""
    length, width = (float(v) for v in plan.surface_size)
    local = np.array([[0.0, 0.0, 0.0], [length, 0.0, 0.0], [length, width, 0.0], [0.0, width, 0.0]])
    return plan.surface_origin + local @ surface_rotation(plan).T


def in_base_frame(points: np.ndarray, base_pose: list[float]) -> np.ndarray:
    """World points (M, 3) [m] in the frame of a base at ``base_pose`` [x, y, yaw] [m, m,
    rad] of the world (z unchanged: the base stands on the floor)."""
    from ..robot import base_placement  # (Pinocchio: imported when a bag is written)

    world_from_base = base_placement(np.asarray(base_pose, dtype=float))
    return (points - world_from_base.translation) @ world_from_base.rotation


def surface_message(
    store: Any, plan: PlanData, stamp_ns: int, frame_id: str, base_pose: list[float]
) -> Any:
    """The surface rectangle as ``geometry_msgs/msg/PolygonStamped`` (float32 corners), in
    the frame of the base at ``base_pose`` (the trajectory's ``frame_id``): a segment of a
    multi-base plan draws the surface where it is seen from that segment's base."""
    point32 = store.types["geometry_msgs/msg/Point32"]
    local = in_base_frame(surface_corners(plan), base_pose)
    corners = [point32(x=float(x), y=float(y), z=float(z)) for x, y, z in local]
    polygon = store.types["geometry_msgs/msg/Polygon"](points=corners)
    return store.types["geometry_msgs/msg/PolygonStamped"](
        header=_header(store, stamp_ns, frame_id), polygon=polygon
    )


def base_pose_message(store: Any, base_pose: list[float]) -> Any:
    """The base pose [x, y, yaw] [m, m, rad] as ``geometry_msgs/msg/Pose2D``."""
    x, y, yaw = (float(v) for v in base_pose)
    return store.types["geometry_msgs/msg/Pose2D"](x=x, y=y, theta=yaw)


def header_message(store: Any, text: str) -> Any:
    """The plan header JSON as ``std_msgs/msg/String``."""
    return store.types["std_msgs/msg/String"](data=text)
