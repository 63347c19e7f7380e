"""Load and validate a demonstration: a CSV file, a ROS 1 bag or a ROS 2 bag.

Every sample is a time ``t`` [s] and the contact-frame pose in the world frame:
position ``p = (x, y, z)`` [m] and unit quaternion ``q = (qx, qy, qz, qw)``.

Every defect raises :class:`~extraction.errors.InvalidInput` with one line that
names the file, the row and the field. Rows are 1-based file lines in a CSV
(the header is row 1); in a bag they are the 1-based message number on the
chosen topic. Accepted quaternions are rescaled to unit norm.

Modules:
    :mod:`extraction.load_csv`: reading a CSV file (text, header, cells);
    :mod:`extraction.load_bag`: reading a PoseStamped topic of a ROS 1 or ROS 2 bag;
    :mod:`extraction.load_validation`: the checks shared by both (count, finite
    values, increasing time in seconds, unit quaternions, positions in metres).
"""

from __future__ import annotations

from pathlib import Path

from .demonstration import Demonstration
from .errors import InvalidInput
from .load_bag import BAG_FIELDS, POSE_STAMPED, read_bag, ros2_bag_folder
from .load_csv import read_csv
from .params import DEFAULT_LOAD_PARAMS, LoadParams

__all__ = ["BAG_FIELDS", "DEFAULT_LOAD_PARAMS", "POSE_STAMPED", "LoadParams", "load_demonstration"]


def load_demonstration(
    path: str | Path,
    *,
    topic: str | None = None,
    params: LoadParams = DEFAULT_LOAD_PARAMS,
) -> Demonstration:
    """Read and validate one demonstration.

    Args:
        path: a ``.csv`` file (header ``t,x,y,z,qx,qy,qz,qw`` in any order, plus
            optional numeric extra columns), a ROS 1 ``.bag`` file, or a ROS 2 bag
            folder (holding ``metadata.yaml``; a ``.db3``/``.mcap`` file inside it
            works too).
        topic: for bags, the ``geometry_msgs/msg/PoseStamped`` topic to read; may be
            omitted when the bag holds exactly one such topic. A CSV has none: a topic
            with a CSV is refused.
        params: plausibility thresholds.

    Returns:
        The demonstration: ``t`` shape (N,) [s], ``position`` (N, 3) [m],
        ``orientation`` (N, 4) unit quaternions (x, y, z, w), CSV extra columns in
        ``extras``. CSV times are kept as written; bag times are the stamps minus the
        first stamp, so they start at 0.

    Raises:
        InvalidInput: the path is missing or of an unknown kind, a CSV is given a
            ``topic``, or its content is malformed or implausible (the message names
            file, row and field).
    """
    path = Path(path)
    source = str(path)
    if not path.exists():
        raise InvalidInput("no such file or folder", source=source)
    if path.is_file() and path.suffix.lower() == ".csv":
        if topic is not None:
            raise InvalidInput(
                "a topic applies to bags only, not to a CSV", source=source, field="topic"
            )
        return read_csv(path, params)
    if path.is_file() and path.suffix.lower() == ".bag":
        return read_bag(path, is_ros2=False, topic=topic, params=params)
    bag2 = ros2_bag_folder(path)
    if bag2 is not None:
        return read_bag(bag2, is_ros2=True, topic=topic, params=params)
    raise InvalidInput(
        "not a demonstration: expected a .csv file, a ROS 1 .bag file or a ROS 2 bag folder "
        "(with metadata.yaml)",
        source=source,
    )
