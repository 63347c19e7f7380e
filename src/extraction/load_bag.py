"""Read a demonstration from a ``geometry_msgs/msg/PoseStamped`` topic of a ROS bag.

When the bag also has a ``geometry_msgs/msg/WrenchStamped`` topic (its only one, or
``LoadParams.wrench_topic``), its force is interpolated at the pose times and kept as
extras: ``fx, fy, fz`` when it is in the poses' frame, else ``force``, its component
along the sensor axis on which it varies most (contact from force, see
:mod:`extraction.force_contact`).

ROS 1 ``.bag`` files and ROS 2 bag folders (``metadata.yaml`` with ``.db3`` or
``.mcap`` storage) are read with rosbags' ``AnyReader``. Rows in messages are the
1-based message number on the chosen topic. Times are the header stamps (or the
log times) minus the first; the samples are then validated by
:func:`extraction.load_validation.checked_demonstration`.
"""

from __future__ import annotations

import sqlite3
import struct
from pathlib import Path

import numpy as np

from .demonstration import Demonstration
from .errors import InvalidInput
from .load_validation import checked_demonstration, printable
from .params import LoadParams
from .plain import plain

__all__ = [
    "BAG_FIELDS",
    "POSE_STAMPED",
    "WRENCH_STAMPED",
    "read_bag",
    "ros2_bag_folder",
    "type_name",
]

#: ROS message type of a bag topic that holds a demonstration.
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
#: ROS message type of a force/torque topic read beside it (contact from force).
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"

#: Bag field that feeds each column of :data:`DEMO_COLUMNS`, for messages.
BAG_FIELDS = (
    "header.stamp",
    "pose.position.x",
    "pose.position.y",
    "pose.position.z",
    "pose.orientation.x",
    "pose.orientation.y",
    "pose.orientation.z",
    "pose.orientation.w",
)


def ros2_bag_folder(path: Path) -> Path | None:
    """The ROS 2 bag folder that ``path`` is, or is a storage file of; else None."""
    if path.is_file() and path.suffix.lower() in (".db3", ".mcap"):
        if not (path.parent / "metadata.yaml").is_file():
            raise InvalidInput(
                "ROS 2 storage file without metadata.yaml in its folder; "
                "recreate it with 'ros2 bag reindex'",
                source=str(path),
            )
        path = path.parent
    if not path.is_dir():
        return None
    if (path / "metadata.yaml").is_file():
        return path
    if any(path.glob("*.db3")) or any(path.glob("*.mcap")):
        raise InvalidInput(
            "ROS 2 bag folder without metadata.yaml; recreate it with 'ros2 bag reindex'",
            source=str(path),
        )
    return None


#: Longest quote of a rosbags error in a message [characters]; keeps the message one short line.
_MAX_QUOTED_ERROR = 300

#: Errors that rosbags and the storage libraries under it raise on a corrupt bag
#: (found by flipping and truncating bytes of valid bags; rosbags asserts on some).
_BAG_READ_ERRORS: tuple[type[Exception], ...] = (
    OSError,
    ValueError,
    KeyError,
    IndexError,
    EOFError,
    ArithmeticError,
    AssertionError,
    struct.error,
    sqlite3.Error,
)


def type_name(msgtype: str, *, is_ros2: bool) -> str:
    """A message type as the bag's ROS spells it: rosbags names every type the ROS 2 way
    (``geometry_msgs/msg/PoseStamped``), ROS 1 as ``geometry_msgs/PoseStamped``."""
    return msgtype if is_ros2 else msgtype.replace("/msg/", "/", 1)


def read_bag(path: Path, *, is_ros2: bool, topic: str | None, params: LoadParams) -> Demonstration:
    """Read a PoseStamped topic of a ROS 1 bag file or a ROS 2 bag folder (rosbags AnyReader)."""
    import apsw  # rosbags' SQLite binding for ROS 2 .db3 storage
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.typesys import Stores, get_typestore

    source = str(path)
    # Used only when the bag embeds no message definitions (old ROS 2 bags);
    # PoseStamped is the same in every ROS 2 distribution.
    store = get_typestore(Stores.ROS2_HUMBLE if is_ros2 else Stores.ROS1_NOETIC)
    errors = (AnyReaderError, Reader1Error, Reader2Error, apsw.Error, *_BAG_READ_ERRORS)
    stamps: list[int] = []
    values: list[tuple[float, ...]] = []
    frames: list[str] = []
    try:
        with AnyReader([path], default_typestore=store) as reader:
            connections = _pose_connections(reader, topic, source, is_ros2)
            chosen = connections[0].topic
            for connection, log_ns, raw in reader.messages(connections=connections):
                msg = reader.deserialize(raw, connection.msgtype)
                stamp = msg.header.stamp
                stamps.append(log_ns if params.bag_stamp == "log" else _stamp_ns(stamp))
                pos, ori = msg.pose.position, msg.pose.orientation
                values.append((pos.x, pos.y, pos.z, ori.x, ori.y, ori.z, ori.w))
                frames.append(msg.header.frame_id)
            wrench = _read_wrench(reader, params, source, is_ros2)
    except errors as err:
        raise InvalidInput(
            f"cannot read the ROS bag (corrupt or truncated?): {type(err).__name__}: "
            + printable(" ".join(str(err).split())[:_MAX_QUOTED_ERROR]),
            source=source,
        ) from None

    n = len(stamps)
    where = f"topic '{chosen}'"
    if n == 0:
        raise InvalidInput(f"{where} has no messages", source=source)
    if params.bag_stamp == "header" and n > 1 and not any(stamps):  # one: too few anyway
        raise InvalidInput(
            f"{where}: header.stamp is 0 in every message (the publisher does not stamp "
            "them); use the recording time with --set load.bag_stamp=log (in Python: "
            "LoadParams(bag_stamp='log'))",
            source=source,
            row=1,
            field="header.stamp",
        )
    odd = next((i for i, f in enumerate(frames) if f != frames[0]), None)
    if odd is not None:
        raise InvalidInput(
            f"{where}: frame_id '{frames[odd]}' differs from the first message's "
            f"'{frames[0]}'; record every pose in one world frame",
            source=source,
            row=odd + 1,
            field="header.frame_id",
        )
    ns = np.array(stamps, dtype=np.int64)
    samples = np.empty((n, 8))
    samples[:, 0] = (ns - ns[0]) * 1e-9
    samples[:, 1:] = np.array(values, dtype=float)
    extras = _wrench_extras(wrench, ns[0], samples[:, 0], frames[0], params, source)
    return checked_demonstration(
        samples,
        extras,
        source=source,
        row_of=lambda i: i + 1,
        fields=BAG_FIELDS if params.bag_stamp == "header" else ("log time", *BAG_FIELDS[1:]),
        params=params,
        quaternion_field="pose.orientation",
    )


def _read_wrench(reader: object, params: LoadParams, source: str, is_ros2: bool) -> tuple | None:
    """(topic, stamps [ns], forces (M, 3) [N], frame) of the bag's WrenchStamped topic
    (``params.wrench_topic``, or the only one), or None when there is none to read."""
    topics = reader.topics  # type: ignore[attr-defined]
    wrench_type = type_name(WRENCH_STAMPED, is_ros2=is_ros2)
    names = sorted(n for n, info in topics.items() if info.msgtype == WRENCH_STAMPED)
    chosen = params.wrench_topic
    if chosen == "none":
        return None
    if chosen:
        if chosen not in names:
            raise InvalidInput(
                f"no {wrench_type} topic '{chosen}' in the bag; "
                f"{wrench_type} topics: {', '.join(names) or 'none'}",
                source=source,
                field="load.wrench_topic",
            )
    elif len(names) > 1:
        raise InvalidInput(
            f"{len(names)} {wrench_type} topics ({', '.join(names)}): choose the tool's "
            "force sensor with --set load.wrench_topic=NAME, or read no force with "
            "--set load.wrench_topic=none",
            source=source,
            field="load.wrench_topic",
        )
    elif not names:
        return None
    else:
        chosen = names[0]
    if not topics[chosen].msgcount:
        if params.wrench_topic:
            raise InvalidInput(f"topic '{chosen}' has no messages", source=source)
        return None
    stamps, forces, frame = [], [], ""
    for connection, log_ns, raw in reader.messages(connections=topics[chosen].connections):  # type: ignore[attr-defined]
        msg = reader.deserialize(raw, connection.msgtype)  # type: ignore[attr-defined]
        stamps.append(log_ns if params.bag_stamp == "log" else _stamp_ns(msg.header.stamp))
        f = msg.wrench.force
        forces.append((f.x, f.y, f.z))
        frame = msg.header.frame_id
    return chosen, stamps, np.asarray(forces, dtype=float), frame


def _wrench_extras(
    wrench, t0_ns: int, t: np.ndarray, pose_frame: str, params: LoadParams, source: str
) -> dict[str, np.ndarray]:
    """The force at the pose times ``t`` [s] (linear interpolation), empty without a
    wrench topic: ``fx, fy, fz`` when the wrench is in the poses' frame; else ``force``,
    its component along the sensor-frame axis on which it varies most (the first
    principal axis of the samples: the pressing direction of a sensor on the tool; the
    sensor frame's axes are not the world's, and contact reads the distance from the
    force's level in the air, so the axis' sign does not matter)."""
    if wrench is None:
        return {}
    topic, stamps, forces, frame = wrench
    where = f"topic '{topic}'"
    bad = np.flatnonzero(~np.isfinite(forces).all(axis=1))
    if bad.size:
        i = int(bad[0])
        j = int(np.flatnonzero(~np.isfinite(forces[i]))[0])
        raise InvalidInput(
            f"{where}: the force is not finite ({plain(float(forces[i, j]))})",
            source=source,
            row=i + 1,
            field=f"wrench.force.{'xyz'[j]}",
        )
    ns = np.asarray(stamps, dtype=np.int64)
    if params.bag_stamp == "header" and len(ns) > 1 and not ns.any():
        raise InvalidInput(
            f"{where}: header.stamp is 0 in every message (the publisher does not stamp "
            "them); use the recording time with --set load.bag_stamp=log",
            source=source,
            row=1,
            field="header.stamp",
        )
    order = np.argsort(ns, kind="stable")
    tw = (ns[order] - t0_ns) * 1e-9
    gap = params.max_wrench_gap
    if tw[0] > t[0] + gap or tw[-1] < t[-1] - gap:
        raise InvalidInput(
            f"{where}: its stamps cover {tw[0]:.3f} to {tw[-1]:.3f} s of the poses' "
            f"{t[0]:.3f} to {t[-1]:.3f} s (more than max_wrench_gap, {plain(gap)} s, "
            "uncovered at an end: another clock, or a partial recording); read no force "
            "with --set load.wrench_topic=none",
            source=source,
            field="header.stamp",
        )
    f = forces[order]
    at = np.column_stack([np.interp(t, tw, f[:, k]) for k in range(3)])
    if frame == pose_frame:
        return {"fx": at[:, 0], "fy": at[:, 1], "fz": at[:, 2]}
    centred = at - at.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    axis = vt[0] * (1.0 if vt[0][np.argmax(np.abs(vt[0]))] > 0.0 else -1.0)  # one sign
    return {"force": at @ axis}


def _stamp_ns(stamp: object) -> int:
    """A ROS time (``sec``, ``nanosec``) as integer nanoseconds (exact)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)  # type: ignore[attr-defined]


def _pose_connections(reader: object, topic: str | None, source: str, is_ros2: bool) -> list:
    """The connections of the chosen PoseStamped topic, or InvalidInput naming the choices
    (types as the bag's ROS spells them, :func:`type_name`)."""
    topics = reader.topics  # type: ignore[attr-defined]
    poses = sorted(name for name, info in topics.items() if info.msgtype == POSE_STAMPED)
    pose_type = type_name(POSE_STAMPED, is_ros2=is_ros2)
    listing = ", ".join(
        f"{name} [{type_name(info.msgtype, is_ros2=is_ros2)}]"
        for name, info in sorted(topics.items())
    )
    choices = f"PoseStamped topics: {', '.join(poses) or 'none'}; all topics: {listing or 'none'}"
    if topic is None:
        if len(poses) != 1:
            what = "no" if not poses else f"{len(poses)}"
            raise InvalidInput(
                f"{what} {pose_type} topics, need exactly one or a chosen topic; {choices}",
                source=source,
            )
        topic = poses[0]
    if topic not in topics:
        raise InvalidInput(f"no topic '{topic}' in the bag; {choices}", source=source)
    info = topics[topic]
    if info.msgtype != POSE_STAMPED:
        raise InvalidInput(
            f"topic '{topic}' has type {type_name(info.msgtype, is_ros2=is_ros2)}, "
            f"expected {pose_type}; {choices}",
            source=source,
        )
    if not info.connections or info.msgcount == 0:
        raise InvalidInput(f"topic '{topic}' has no messages", source=source)
    return list(info.connections)
