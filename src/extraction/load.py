"""Load and validate a demonstration: a CSV file, a ROS 1 bag or a ROS 2 bag.

Every sample is a time ``t`` [s] and the contact-frame pose in the world frame:
position ``p = (x, y, z)`` [m] and unit quaternion ``q = (qx, qy, qz, qw)``.

Every defect raises :class:`~extraction.errors.InvalidInput` with one line that
names the file, the row and the field. Rows are 1-based file lines in a CSV
(the header is row 1); in a bag they are the 1-based message number on the
chosen topic. Accepted quaternions are rescaled to unit norm.
"""

from __future__ import annotations

import sqlite3
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from .demonstration import DEMO_COLUMNS, Demonstration
from .errors import InvalidInput

#: ROS message type of a bag topic that holds a demonstration.
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"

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

#: Time-unit names tried, with their size in seconds, to explain implausible timestamps.
_TIME_UNITS = (("milliseconds", 1e-3), ("microseconds", 1e-6), ("nanoseconds", 1e-9))


@dataclass(frozen=True)
class LoadParams:
    """Thresholds of the plausibility checks. All have a reason; none is tuned per file.

    Attributes:
        min_samples: fewest samples accepted [-]. Ten poses cannot show even one stroke
            and a lift; fewer means a truncated or wrong file.
        quaternion_norm_tolerance: largest accepted | |q| - 1 | [-]. Sensor and ROS
            quaternions are unit to ~1e-6, and a CSV with 6 decimals is unit to ~1e-5,
            so 1e-3 accepts both and catches real errors (w-only, degrees, typos).
        max_plausible_coordinate: largest |x|, |y| or |z| accepted [m]. The PR2 reaches
            about 1 m from its base; 10 m means millimetres or a wrong frame.
        max_plausible_extent: largest range of x, y or z over the demonstration [m].
            No arm demonstration spans 10 m; a larger span means millimetres.
        max_plausible_sample_interval: largest median time step accepted [s]. A
            demonstration sampled slower than 1 Hz cannot resolve a stroke, so a larger
            step means milliseconds or nanoseconds.
        max_plausible_duration: longest demonstration accepted [s]. A cleaning
            demonstration lasts seconds to minutes; over an hour means the wrong unit.
        bag_stamp: time source in a bag: ``"header"`` (``header.stamp``, the time of
            the measurement) or ``"log"`` (the time the recorder received it), for
            publishers that leave the header stamp empty.
    """

    min_samples: int = 10
    quaternion_norm_tolerance: float = 1e-3
    max_plausible_coordinate: float = 10.0
    max_plausible_extent: float = 10.0
    max_plausible_sample_interval: float = 1.0
    max_plausible_duration: float = 3600.0
    bag_stamp: Literal["header", "log"] = "header"


#: The defaults, shared (the dataclass is frozen).
DEFAULT_LOAD_PARAMS = LoadParams()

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
            omitted when the bag holds exactly one such topic. Ignored for CSV.
        params: plausibility thresholds.

    Returns:
        The demonstration: ``t`` shape (N,) [s], ``position`` (N, 3) [m],
        ``orientation`` (N, 4) unit quaternions (x, y, z, w), CSV extra columns in
        ``extras``. CSV times are kept as written; bag times are the stamps minus the
        first stamp, so they start at 0.

    Raises:
        InvalidInput: the path is missing or of an unknown kind, or its content is
            malformed or implausible (the message names file, row and field).
    """
    path = Path(path)
    source = str(path)
    if not path.exists():
        raise InvalidInput("no such file or folder", source=source)
    if path.is_file() and path.suffix.lower() == ".csv":
        return _load_csv(path, params)
    if path.is_file() and path.suffix.lower() == ".bag":
        return _load_bag(path, is_ros2=False, topic=topic, params=params)
    bag2 = _ros2_folder(path)
    if bag2 is not None:
        return _load_bag(bag2, is_ros2=True, topic=topic, params=params)
    raise InvalidInput(
        "not a demonstration: expected a .csv file, a ROS 1 .bag file or a ROS 2 bag folder "
        "(with metadata.yaml)",
        source=source,
    )


def _ros2_folder(path: Path) -> Path | None:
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


# --------------------------------------------------------------------------- CSV


def _read_text(path: Path) -> str:
    """The file as text, or InvalidInput naming why it is not a text file."""
    source = str(path)
    try:
        data = path.read_bytes()
    except OSError as err:
        raise InvalidInput(f"cannot read: {err.strerror or err}", source=source) from None
    nul = data.find(b"\x00")
    if nul >= 0:
        row = data.count(b"\n", 0, nul) + 1
        raise InvalidInput(
            f"binary data (NUL byte at offset {nul}); expected CSV text", source=source, row=row
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        row = data.count(b"\n", 0, err.start) + 1
        raise InvalidInput(
            f"not UTF-8 text (byte 0x{data[err.start]:02x} at offset {err.start}); "
            "expected CSV text",
            source=source,
            row=row,
        ) from None


def _parse_header(cells: list[str], source: str, row: int) -> dict[str, int]:
    """Column name -> column index, after checking names are present and unique."""
    expected = ",".join(DEMO_COLUMNS)
    if not any(c in DEMO_COLUMNS for c in cells) and all(_is_number(c) for c in cells):
        raise InvalidInput(
            f"the first row holds numbers, not column names; add the header '{expected}'",
            source=source,
            row=row,
        )
    index: dict[str, int] = {}
    for k, name in enumerate(cells):
        if not name:
            raise InvalidInput(
                f"column {k + 1} of the header has no name (stray comma?)", source=source, row=row
            )
        if name in index:
            raise InvalidInput(
                f"column '{name}' appears twice (columns {index[name] + 1} and {k + 1})",
                source=source,
                row=row,
                field=name,
            )
        index[name] = k
    missing = [c for c in DEMO_COLUMNS if c not in index]
    if missing:
        raise InvalidInput(
            f"missing column(s) {', '.join(missing)}; the header must name {expected} "
            f"(any order), got '{','.join(cells)}'",
            source=source,
            row=row,
            field=missing[0],
        )
    return index


def _plural(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _printable(text: str) -> str:
    """``text`` with control characters and line breaks escaped, for one-line messages."""
    return text if text.isprintable() else repr(text)[1:-1]


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _load_csv(path: Path, params: LoadParams) -> Demonstration:
    source = str(path)
    text = _read_text(path)
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    # (file row, line) of every non-blank line; file rows are 1-based.
    numbered = [(i + 1, line) for i, line in enumerate(lines) if line.strip()]
    if not numbered:
        raise InvalidInput(
            f"empty file; expected the header '{','.join(DEMO_COLUMNS)}' and at least "
            f"{params.min_samples} rows",
            source=source,
            row=1,
        )
    header_row, header_line = numbered[0]
    if "," not in header_line:
        other = next((sep for sep in (";", "\t", " ") if sep in header_line.strip()), None)
        if other is not None:
            raise InvalidInput(
                f"columns must be separated by commas, found {other!r}; "
                f"the header must be '{','.join(DEMO_COLUMNS)}'",
                source=source,
                row=header_row,
            )
    names = [_printable(c.strip()) for c in header_line.split(",")]
    index = _parse_header(names, source, header_row)
    body = numbered[1:]
    ncols = len(names)
    for row, line in body:
        count = line.count(",") + 1
        if count != ncols:
            field = names[count] if count < ncols else None
            raise InvalidInput(
                f"{count} values, but the header names {ncols} columns ({','.join(names)})",
                source=source,
                row=row,
                field=field,
            )
    rows = np.array([r for r, _ in body], dtype=int)
    if len(body) < params.min_samples:
        raise InvalidInput(
            f"{_plural(len(body), 'data row')}; a demonstration needs at least "
            f"{params.min_samples}",
            source=source,
            row=int(rows[-1]) if len(body) else header_row + 1,
        )
    cells = ",".join(line for _, line in body).split(",")
    try:
        table = np.array(cells, dtype=float).reshape(len(body), ncols)
    except ValueError:
        _raise_first_non_number(body, names, source)
        raise  # unreachable: the row-by-row pass finds the cell numpy refused
    return _checked_demonstration(
        table[:, [index[c] for c in DEMO_COLUMNS]],
        {n: table[:, k] for n, k in index.items() if n not in DEMO_COLUMNS},
        source=source,
        row_of=lambda i: int(rows[i]),
        fields=DEMO_COLUMNS,
        params=params,
    )


def _raise_first_non_number(body: list[tuple[int, str]], names: list[str], source: str) -> None:
    """Raise InvalidInput naming the first cell that is not a number."""
    for row, line in body:
        for name, cell in zip(names, line.split(","), strict=True):
            if not _is_number(cell):
                shown = cell.strip()
                what = "empty value" if not shown else f"'{_printable(shown[:40])}' is not a number"
                raise InvalidInput(what, source=source, row=row, field=name)


# ------------------------------------------------------------ shared validation


def _checked_demonstration(
    samples: np.ndarray,
    extras: dict[str, np.ndarray],
    *,
    source: str,
    row_of: Callable[[int], int],
    fields: Sequence[str],
    params: LoadParams,
    quaternion_field: str = "qx,qy,qz,qw",
) -> Demonstration:
    """Validate samples and build the Demonstration.

    Args:
        samples: rows ``t, x, y, z, qx, qy, qz, qw``, shape (N, 8) [s, m, -].
        extras: other columns, each shape (N,).
        source: the file, for messages.
        row_of: sample index -> row number reported to the user.
        fields: the user's names of the 8 columns, for messages.
        params: plausibility thresholds.
        quaternion_field: the user's name of the quaternion, for messages.
    """
    with np.errstate(over="ignore", invalid="ignore"):  # huge values are reported, not warned
        return _checked(samples, extras, source, row_of, fields, params, quaternion_field)


def _checked(
    samples: np.ndarray,
    extras: dict[str, np.ndarray],
    source: str,
    row_of: Callable[[int], int],
    fields: Sequence[str],
    params: LoadParams,
    quaternion_field: str,
) -> Demonstration:
    n = samples.shape[0]
    if n < params.min_samples:
        raise InvalidInput(
            f"{_plural(n, 'sample')}; a demonstration needs at least {params.min_samples}",
            source=source,
            row=row_of(n - 1) if n else None,
            field=fields[0],
        )

    def fail(message: str, i: int, field: str) -> InvalidInput:
        return InvalidInput(message, source=source, row=row_of(int(i)), field=field)

    for cols, names in ((samples, fields), *((v[:, None], (k,)) for k, v in extras.items())):
        bad = ~np.isfinite(cols)
        if bad.any():
            i, k = np.unravel_index(int(np.argmax(bad)), bad.shape)
            raise fail(f"{cols[i, k]} is not a finite number", i, names[k])

    t, p, q = samples[:, 0], samples[:, 1:4], samples[:, 4:8]
    dt = np.diff(t)
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0)) + 1
        how = "repeats" if dt[i - 1] == 0 else "is before"
        raise fail(
            f"time {t[i]:.9g} {how} the previous sample's {t[i - 1]:.9g}; "
            "timestamps must be strictly increasing",
            i,
            fields[0],
        )
    _check_time_units(t, dt, fail, fields[0], params)

    norm = np.linalg.norm(q, axis=1)
    off = np.abs(norm - 1.0)
    if (off > params.quaternion_norm_tolerance).any():
        i = int(np.argmax(off > params.quaternion_norm_tolerance))
        raise fail(
            f"quaternion norm {norm[i]:.6g} is not 1 (tolerance "
            f"{params.quaternion_norm_tolerance:g}); give unit quaternions (x, y, z, w)",
            i,
            quaternion_field,
        )

    a = np.abs(p)
    if a.max() > params.max_plausible_coordinate:
        i, k = np.unravel_index(int(np.argmax(a)), a.shape)
        raise fail(
            f"positions look like millimetres or a frame far from the robot "
            f"(max |{DEMO_COLUMNS[1 + k]}| = {a[i, k]:.6g}, over "
            f"{params.max_plausible_coordinate:g} m); give metres in the robot base frame",
            i,
            fields[1 + k],
        )
    extent = p.max(axis=0) - p.min(axis=0)
    if extent.max() > params.max_plausible_extent:
        k = int(np.argmax(extent))
        i = int(np.argmax(p[:, k]))
        raise fail(
            f"positions look like millimetres ({DEMO_COLUMNS[1 + k]} spans {extent[k]:.6g}, "
            f"over {params.max_plausible_extent:g} m); give metres",
            i,
            fields[1 + k],
        )

    frozen_extras = {}
    for name, column in extras.items():
        column = np.array(column, dtype=float)
        column.setflags(write=False)
        frozen_extras[name] = column
    return Demonstration(
        t=t.copy(),
        position=p.copy(),
        orientation=q / norm[:, None],
        source=source,
        extras=frozen_extras,
    )


def _check_time_units(
    t: np.ndarray,
    dt: np.ndarray,
    fail: Callable[[str, int, str], InvalidInput],
    field: str,
    params: LoadParams,
) -> None:
    """Raise when the timestamps are not plausibly seconds (median step, duration)."""
    step = float(np.median(dt))
    duration = float(t[-1] - t[0])
    if step > params.max_plausible_sample_interval:
        reason = f"median time step {step:.6g} is over {params.max_plausible_sample_interval:g} s"
    elif duration > params.max_plausible_duration:
        reason = f"duration {duration:.6g} is over {params.max_plausible_duration:g} s"
    else:
        return
    unit = next(
        (name for name, size in _TIME_UNITS if step * size <= params.max_plausible_sample_interval),
        "a unit smaller than nanoseconds",
    )
    raise fail(f"{reason}: timestamps look like {unit}; give seconds", len(t) - 1, field)


# -------------------------------------------------------------------- ROS bags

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


def _load_bag(path: Path, *, is_ros2: bool, topic: str | None, params: LoadParams) -> Demonstration:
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
            connections = _pose_connections(reader, topic, source)
            chosen = connections[0].topic
            for connection, log_ns, raw in reader.messages(connections=connections):
                msg = reader.deserialize(raw, connection.msgtype)
                stamp = msg.header.stamp
                stamps.append(log_ns if params.bag_stamp == "log" else _stamp_ns(stamp))
                pos, ori = msg.pose.position, msg.pose.orientation
                values.append((pos.x, pos.y, pos.z, ori.x, ori.y, ori.z, ori.w))
                frames.append(msg.header.frame_id)
    except errors as err:
        raise InvalidInput(
            f"cannot read the ROS bag (corrupt or truncated?): {type(err).__name__}: "
            + _printable(" ".join(str(err).split())[:_MAX_QUOTED_ERROR]),
            source=source,
        ) from None

    n = len(stamps)
    where = f"topic '{chosen}'"
    if n == 0:
        raise InvalidInput(f"{where} has no messages", source=source)
    if params.bag_stamp == "header" and not any(stamps):
        raise InvalidInput(
            f"{where}: header.stamp is 0 in every message (the publisher does not stamp "
            "them); load with LoadParams(bag_stamp='log') to use the recording time",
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
    return _checked_demonstration(
        samples,
        {},
        source=source,
        row_of=lambda i: i + 1,
        fields=BAG_FIELDS if params.bag_stamp == "header" else ("log time", *BAG_FIELDS[1:]),
        params=params,
        quaternion_field="pose.orientation",
    )


def _stamp_ns(stamp: object) -> int:
    """A ROS time (``sec``, ``nanosec``) as integer nanoseconds (exact)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)  # type: ignore[attr-defined]


def _pose_connections(reader: object, topic: str | None, source: str) -> list:
    """The connections of the chosen PoseStamped topic, or InvalidInput naming the choices."""
    topics = reader.topics  # type: ignore[attr-defined]
    poses = sorted(name for name, info in topics.items() if info.msgtype == POSE_STAMPED)
    listing = ", ".join(f"{name} [{info.msgtype}]" for name, info in sorted(topics.items()))
    choices = f"PoseStamped topics: {', '.join(poses) or 'none'}; all topics: {listing or 'none'}"
    if topic is None:
        if len(poses) != 1:
            what = "no" if not poses else f"{len(poses)}"
            raise InvalidInput(
                f"{what} {POSE_STAMPED} topics, need exactly one or a chosen topic; {choices}",
                source=source,
            )
        topic = poses[0]
    if topic not in topics:
        raise InvalidInput(f"no topic '{topic}' in the bag; {choices}", source=source)
    info = topics[topic]
    if info.msgtype != POSE_STAMPED:
        raise InvalidInput(
            f"topic '{topic}' has type {info.msgtype}, expected {POSE_STAMPED}; {choices}",
            source=source,
        )
    if not info.connections or info.msgcount == 0:
        raise InvalidInput(f"topic '{topic}' has no messages", source=source)
    return list(info.connections)
