"""Write a plan as a ROS 1 bag file or a ROS 2 bag folder (sqlite3 or mcap storage).

Topics (``trajectory_topic`` is ``--topic``, default :data:`DEFAULT_TOPIC`):

==========================  ==================================  ==========================
topic                       type                                messages
==========================  ==================================  ==========================
``/cleanplan/plan_header``  ``std_msgs/msg/String``             1: the plan without points
``trajectory_topic``        ``trajectory_msgs/msg/JointTrajectory``  1 per trajectory
``/cleanplan/contact``      ``std_msgs/msg/UInt8MultiArray``    1 per trajectory
``/cleanplan/surface``      ``geometry_msgs/msg/PolygonStamped``  1 per trajectory
``/cleanplan/base_pose``    ``geometry_msgs/msg/Pose2D``        1 per trajectory
==========================  ==================================  ==========================

The k-th message of each per-trajectory topic belongs to segment k of a multi-base plan
(one trajectory for a single plan). Segment k's messages are logged at the sum of the
durations of the segments before it (the first at bag time 0), so that playing the bag
sends each segment when the one before has ended; the header comes first, at time 0.
Messages are built by :mod:`.messages`. The same plan gives the same bytes.

Nothing is left half-written (:func:`.outputs.staged_output`): the bag is built in a
temporary folder beside the output and renamed into place.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..errors import InvalidConfig
from .messages import (
    base_pose_message,
    contact_message,
    header_message,
    seconds_to_ns,
    surface_message,
    trajectory_message,
)
from .outputs import staged_output
from .plan_input import ExportPlan, header_without_points

__all__ = [
    "BASE_POSE_TOPIC",
    "CONTACT_TOPIC",
    "DEFAULT_TOPIC",
    "HEADER_TOPIC",
    "ROS2_BAG_VERSION",
    "STORAGES",
    "SURFACE_TOPIC",
    "write_ros1_bag",
    "write_ros2_bag",
]

#: The trajectory topic by default: the ROS convention for a joint trajectory controller
#: named ``arm_controller`` (``ros2_controllers``' joint_trajectory_controller subscribes
#: to ``~/joint_trajectory``).
DEFAULT_TOPIC = "/arm_controller/joint_trajectory"
HEADER_TOPIC = "/cleanplan/plan_header"
CONTACT_TOPIC = "/cleanplan/contact"
SURFACE_TOPIC = "/cleanplan/surface"
BASE_POSE_TOPIC = "/cleanplan/base_pose"

#: ROS 2 storage plugins: rosbag2's default (sqlite3) and mcap.
STORAGES = ("sqlite3", "mcap")

#: The rosbag2 metadata version written: 8, the newest whose ``metadata.yaml`` ROS 2
#: Humble (rosbag2 0.15) reads (version 9 turned each topic's ``offered_qos_profiles``
#: from a YAML string into a list, which Humble's parser refuses).
ROS2_BAG_VERSION = 8

TRAJECTORY = "trajectory_msgs/msg/JointTrajectory"
CONTACT = "std_msgs/msg/UInt8MultiArray"
SURFACE = "geometry_msgs/msg/PolygonStamped"
BASE_POSE = "geometry_msgs/msg/Pose2D"
HEADER = "std_msgs/msg/String"


def _messages(plan: ExportPlan, store: Any, topic: str) -> Iterator[tuple[str, str, int, Any]]:
    """(topic, type, log time [ns], message) of every message, in log-time order."""
    yield HEADER_TOPIC, HEADER, 0, header_message(store, header_without_points(plan.data))
    start = 0
    for data, points, pose in zip(plan.trajectories, plan.points, plan.base_poses, strict=True):
        names = data.joint_names
        yield topic, TRAJECTORY, start, trajectory_message(store, names, points, plan.frame_id)
        yield CONTACT_TOPIC, CONTACT, start, contact_message(store, points)
        surface = surface_message(store, data, start, plan.frame_id, pose)
        yield SURFACE_TOPIC, SURFACE, start, surface
        yield BASE_POSE_TOPIC, BASE_POSE, start, base_pose_message(store, pose)
        start += seconds_to_ns(points[-1]["time_from_start"])


#: Longest fully qualified topic name ROS 2 accepts (rmw's ``RMW_TOPIC_MAX_NAME_LENGTH``,
#: 255 less 8 characters that DDS prefixes take).
MAX_TOPIC_LENGTH = 255 - 8


def topic_name_problem(topic: str) -> str | None:
    """Why ``topic`` is not a fully qualified ROS 2 topic name, or ``None``.

    The rules of rmw's ``validate_full_topic_name``: not empty, starts with ``/``, does
    not end with ``/``, no ``//``, only ASCII letters, digits, ``_`` and ``/``, no token
    (the text between slashes) starting with a digit, at most :data:`MAX_TOPIC_LENGTH`
    characters. ROS 1 names written this way are valid too.
    """
    if not topic:
        return "it is empty"
    if not topic.startswith("/"):
        return "it does not start with '/' (an absolute name is needed)"
    if topic.endswith("/"):
        return "it ends with '/'"
    if "//" in topic:
        return "it repeats '/'"
    for i, c in enumerate(topic):
        if not (c.isascii() and (c.isalnum() or c in "_/")):
            return f"character {i} ({c!r}) is none of A-Z, a-z, 0-9, '_' and '/'"
    for token in topic[1:].split("/"):
        if token[0].isdigit():
            return f"its token {token!r} starts with a digit"
    if len(topic) > MAX_TOPIC_LENGTH:
        return f"it has {len(topic)} characters, over ROS 2's {MAX_TOPIC_LENGTH}"
    return None


def _check_topic(topic: str) -> None:
    """Refuse a trajectory topic that is not a fully qualified ROS 2 topic name
    (:func:`topic_name_problem`) or is one of the side topics.

    Raises:
        InvalidConfig: naming ``--topic``, the topic and the rule it breaks.
    """
    reserved = (HEADER_TOPIC, CONTACT_TOPIC, SURFACE_TOPIC, BASE_POSE_TOPIC)
    problem = topic_name_problem(topic)
    if problem is not None:
        raise InvalidConfig(
            f"{topic!r} is not a fully qualified ROS topic name: {problem}", field="--topic"
        )
    if topic in reserved:
        raise InvalidConfig(
            f"{topic!r} is a side topic of the bag; expected another than {', '.join(reserved)}",
            field="--topic",
        )


def write_ros1_bag(plan: ExportPlan, path: str | Path, topic: str = DEFAULT_TOPIC) -> Path:
    """Write ``plan`` as a ROS 1 bag file (Noetic message definitions); returns the path.

    Raises:
        InvalidConfig: ``path`` exists, or its folder cannot be written, or the topic is
            not a valid name.
    """
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    _check_topic(topic)
    store = get_typestore(Stores.ROS1_NOETIC)
    with staged_output(Path(path), "--ros1-bag") as staged:
        with Writer(staged) as writer:
            _write_all(plan, writer, store, store.serialize_ros1, topic)
    return Path(path)


def write_ros2_bag(
    plan: ExportPlan, path: str | Path, topic: str = DEFAULT_TOPIC, storage: str = "sqlite3"
) -> Path:
    """Write ``plan`` as a ROS 2 bag folder (Humble message definitions, bag version 8, ``ROS2_BAG_VERSION``).

    Args:
        storage: ``"sqlite3"`` (rosbag2's default) or ``"mcap"``.

    Raises:
        InvalidConfig: ``path`` exists, or its folder cannot be written, an unknown
            storage, or the topic is not a valid name.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    if storage not in STORAGES:
        raise InvalidConfig(
            f"expected one of {', '.join(STORAGES)}, got {storage!r}", field="--storage"
        )
    _check_topic(topic)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    store = get_typestore(Stores.ROS2_HUMBLE)
    with staged_output(Path(path), "--ros2-bag") as staged:
        # version 8: its metadata gives each topic's QoS profiles as a YAML string, as
        # Humble's rosbag2 reads them (version 9 writes a list, which Humble refuses)
        with Writer(staged, version=ROS2_BAG_VERSION, storage_plugin=plugin) as writer:
            _write_all(plan, writer, store, store.serialize_cdr, topic)
    return Path(path)


def _write_all(plan: ExportPlan, writer: Any, store: Any, serialize: Any, topic: str) -> None:
    connections: dict[str, Any] = {}
    for name, msgtype, time_ns, message in _messages(plan, store, topic):
        if name not in connections:
            connections[name] = writer.add_connection(name, msgtype, typestore=store)
        writer.write(connections[name], time_ns, serialize(message, msgtype))
