"""Read a bag written by ``cleanplan export`` back into the plan mapping of its JSON.

The plan header (``/cleanplan/plan_header``, the plan JSON without points) gives the
robot, tool, surface, limits and report; the k-th ``JointTrajectory`` message on the
trajectory topic and the k-th contact message give segment k's points. Times come back
as ``nanoseconds / 1e9`` (the float nearest to the exact value), so a plan whose times
have at most 9 decimals is restored to the same floats, and the check gives the same
verdict as on the JSON file.
"""

from __future__ import annotations

import json
import sqlite3
import struct
from pathlib import Path
from typing import Any

from ..checks.plan_file import MULTI_FORMAT
from ..errors import InvalidConfig
from .bags import CONTACT_TOPIC, HEADER_TOPIC, TRAJECTORY
from .messages import NS_PER_S

__all__ = ["read_plan_bag"]

#: Errors that rosbags and the storage libraries under it raise on a corrupt bag.
_READ_ERRORS: tuple[type[Exception], ...] = (
    OSError,
    ValueError,
    KeyError,
    IndexError,
    EOFError,
    AssertionError,
    struct.error,
    sqlite3.Error,
)

#: Longest quote of a rosbags error in a message [characters].
_MAX_QUOTED_ERROR = 200


def read_plan_bag(path: str | Path, topic: str | None = None) -> dict:
    """The plan mapping (as ``json.load`` of the plan file gives it) stored in a bag.

    Args:
        path: a ROS 1 ``.bag`` file or a ROS 2 bag folder written by ``cleanplan export``.
        topic: the ``trajectory_msgs/msg/JointTrajectory`` topic; optional when the bag
            has one such topic.

    Raises:
        InvalidConfig: not a readable bag, no plan header, no or several trajectory
            topics, or messages that do not match the header, naming the bag.
    """
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error

    path = Path(path)
    source = str(path)
    if not path.exists():
        raise InvalidConfig("no such bag file or folder", source=source)
    if path.is_file() and (
        path.name == "metadata.yaml" or path.suffix.lower() in (".db3", ".mcap")
    ):
        # a file of a ROS 2 bag folder (its metadata or storage file): the bag is the folder,
        # as `ros2 bag info` and `cleanplan extract` take it
        path = path.parent
    errors = (AnyReaderError, Reader1Error, Reader2Error, *_READ_ERRORS)
    try:
        with AnyReader([path]) as reader:
            chosen = _trajectory_topic(reader, topic, source)
            by_topic: dict[str, list[Any]] = {HEADER_TOPIC: [], CONTACT_TOPIC: [], chosen: []}
            wanted = [c for c in reader.connections if c.topic in by_topic]
            for connection, _, raw in reader.messages(connections=wanted):
                by_topic[connection.topic].append(reader.deserialize(raw, connection.msgtype))
    except errors as err:
        text = " ".join(str(err).split())[:_MAX_QUOTED_ERROR]
        raise InvalidConfig(
            f"cannot read the bag: {type(err).__name__}: {text}", source=source
        ) from None
    if len(by_topic[HEADER_TOPIC]) != 1:
        raise InvalidConfig(
            f"expected one message on {HEADER_TOPIC} (a bag of 'cleanplan export'), "
            f"found {len(by_topic[HEADER_TOPIC])}",
            source=source,
        )
    try:
        plan = json.loads(by_topic[HEADER_TOPIC][0].data)
    except json.JSONDecodeError as exc:
        raise InvalidConfig(f"{HEADER_TOPIC} is not JSON: {exc.msg}", source=source) from None
    if not isinstance(plan, dict):
        raise InvalidConfig(f"{HEADER_TOPIC} is not a JSON object", source=source)
    multi = plan.get("format") == MULTI_FORMAT
    segments = plan.get("segments") if multi else None
    targets = [s.get("trajectory") for s in segments] if isinstance(segments, list) else [plan]
    trajectories, contacts = by_topic[chosen], by_topic[CONTACT_TOPIC]
    if not all(isinstance(t, dict) for t in targets) or not (
        len(targets) == len(trajectories) == len(contacts)
    ):
        raise InvalidConfig(
            f"the header has {len(targets)} trajectories, {chosen} {len(trajectories)} "
            f"messages and {CONTACT_TOPIC} {len(contacts)}",
            source=source,
        )
    for k, (target, msg, contact) in enumerate(zip(targets, trajectories, contacts, strict=True)):
        where = f"{chosen} message {k + 1}"
        if list(msg.joint_names) != target.get("joint_names"):
            raise InvalidConfig(f"{where}: joint names differ from the header's", source=source)
        if len(contact.data) != len(msg.points):
            raise InvalidConfig(
                f"{where}: {len(msg.points)} points but {len(contact.data)} contact flags",
                source=source,
            )
        target["points"] = [
            _point(p, flag, len(msg.joint_names), f"{where}, point {i}", source)
            for i, (p, flag) in enumerate(zip(msg.points, contact.data, strict=True))
        ]
    return plan


def _point(point: Any, flag: int, joints: int, where: str, source: str) -> dict:
    """One point as the plan file has it; its arrays one number a joint (accelerations
    too) and its ``time_from_start`` a valid ``builtin_interfaces/Duration``."""
    d = point.time_from_start
    if not 0 <= int(d.nanosec) < NS_PER_S:
        raise InvalidConfig(
            f"{where}: time_from_start.nanosec {int(d.nanosec)} is not in [0, 1e9)",
            source=source,
        )
    for name in ("positions", "velocities", "accelerations"):
        if len(getattr(point, name)) != joints:
            raise InvalidConfig(
                f"{where}: {len(getattr(point, name))} {name} for {joints} joints",
                source=source,
            )
    return {
        "time_from_start": (int(d.sec) * NS_PER_S + int(d.nanosec)) / NS_PER_S,
        "positions": [float(v) for v in point.positions],
        "velocities": [float(v) for v in point.velocities],
        "accelerations": [float(v) for v in point.accelerations],
        "contact": bool(flag),
    }


def _trajectory_topic(reader: Any, topic: str | None, source: str) -> str:
    topics = sorted({c.topic for c in reader.connections if c.msgtype == TRAJECTORY})
    if topic is not None:
        if topic not in topics:
            raise InvalidConfig(
                f"no {TRAJECTORY} topic '{topic}'; the bag has: {', '.join(topics) or 'none'}",
                source=source,
                field="--topic",
            )
        return topic
    if len(topics) != 1:
        raise InvalidConfig(
            f"expected one {TRAJECTORY} topic, found {len(topics)} "
            f"({', '.join(topics) or 'none'}); choose one with --topic",
            source=source,
        )
    return topics[0]
