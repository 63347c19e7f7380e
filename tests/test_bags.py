"""Tests of extraction.load on ROS 1 and ROS 2 bags, written here with rosbags' writers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from extraction.demonstration import Demonstration, save_demonstration_csv
from extraction.errors import InvalidInput
from extraction.load import LoadParams, load_demonstration

#: Absolute stamp of the first sample [ns]: a realistic epoch time, so t must be made relative.
T0_NS = 1_700_000_000_123_456_789

KINDS = ["ros1", "ros2-sqlite3", "ros2-mcap"]


def sample_demo(n: int = 40) -> Demonstration:
    """Stamps on a 10 ms grid with microsecond jitter, a wiggling pose on a table."""
    rng = np.random.default_rng(7)
    t = np.arange(n) * 0.01 + rng.uniform(0, 1e-3, n)
    t -= t[0]
    position = np.c_[0.5 + 0.1 * np.sin(t), -0.3 + 0.1 * np.cos(t), np.full(n, 0.72)]
    angle = 0.3 * np.sin(3 * t)
    orientation = np.c_[np.zeros(n), np.zeros(n), np.sin(angle / 2), np.cos(angle / 2)]
    return Demonstration(np.round(t, 6), position, orientation)  # exact in the CSV


def pose_message(store, stamp_ns: int, p, q, frame: str = "base_link"):
    types = store.types
    stamp = types["builtin_interfaces/msg/Time"](
        sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000
    )
    header_type = types["std_msgs/msg/Header"]
    if "seq" in header_type.__dataclass_fields__:
        header = header_type(seq=0, stamp=stamp, frame_id=frame)
    else:
        header = header_type(stamp=stamp, frame_id=frame)
    x, y, z = (float(v) for v in p)
    qx, qy, qz, qw = (float(v) for v in q)
    return types["geometry_msgs/msg/PoseStamped"](
        header=header,
        pose=types["geometry_msgs/msg/Pose"](
            position=types["geometry_msgs/msg/Point"](x=x, y=y, z=z),
            orientation=types["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        ),
    )


def write_bag(
    tmp_path: Path,
    kind: str,
    topics: dict[str, Demonstration | None],
    *,
    distractor: bool = True,
    stamps: dict[str, list[int]] | None = None,
    frames: dict[str, list[str]] | None = None,
) -> Path:
    """A bag of ``kind`` with a PoseStamped topic per entry (None: no messages) and a String.

    ``stamps`` overrides header stamps [ns] and ``frames`` the frame ids, per topic.
    """
    ros1 = kind == "ros1"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    if ros1:
        path, writer = tmp_path / "demo.bag", Writer1(tmp_path / "demo.bag")
        serialize = store.serialize_ros1
    else:
        plugin = StoragePlugin.MCAP if kind.endswith("mcap") else StoragePlugin.SQLITE3
        path = tmp_path / "demo_bag"
        writer = Writer2(path, version=9, storage_plugin=plugin)
        serialize = store.serialize_cdr
    pose_type = "geometry_msgs/msg/PoseStamped"
    string_type = "std_msgs/msg/String"
    with writer:
        if distractor:
            chatter = writer.add_connection("/chatter", string_type, typestore=store)
            for k in range(5):
                msg = store.types[string_type](data=f"hello {k}")
                writer.write(chatter, T0_NS + k * 1000, serialize(msg, string_type))
        for name, demo in topics.items():
            connection = writer.add_connection(name, pose_type, typestore=store)
            if demo is None:
                continue
            header_ns = (stamps or {}).get(name) or [T0_NS + round(t * 1e9) for t in demo.t]
            frame_ids = (frames or {}).get(name) or ["base_link"] * len(demo)
            for i in range(len(demo)):
                msg = pose_message(
                    store, header_ns[i], demo.position[i], demo.orientation[i], frame_ids[i]
                )
                # Log (receive) time 2 ms after the header stamp, as a recorder would see it.
                writer.write(
                    connection, T0_NS + 2_000_000 + i * 10_000_000, serialize(msg, pose_type)
                )
    return path


def assert_same(a: Demonstration, b: Demonstration, atol_t: float = 1e-9) -> None:
    np.testing.assert_allclose(a.t, b.t, rtol=0, atol=atol_t)
    np.testing.assert_allclose(a.position, b.position, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.orientation, b.orientation, rtol=0, atol=1e-8)


def refused(path: Path, *needles: str, **kw) -> InvalidInput:
    with pytest.raises(InvalidInput) as info:
        load_demonstration(path, **kw)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    for needle in needles:
        assert needle in message
    return info.value


@pytest.mark.parametrize("kind", KINDS)
def test_bag_loads_like_the_csv(tmp_path, kind):
    demo = sample_demo()
    csv = tmp_path / "demo.csv"
    save_demonstration_csv(demo, csv)
    from_csv = load_demonstration(csv)
    from_bag = load_demonstration(write_bag(tmp_path, kind, {"/tool_pose": demo}))
    assert from_bag.t[0] == 0.0
    assert_same(from_bag, from_csv)
    assert_same(from_bag, demo, atol_t=1e-12)
    assert from_bag.extras == {}


def test_ros2_storage_file_path_is_its_folder(tmp_path):
    demo = sample_demo()
    folder = write_bag(tmp_path, "ros2-sqlite3", {"/tool_pose": demo})
    (db3,) = folder.glob("*.db3")
    assert_same(load_demonstration(db3), load_demonstration(folder))


@pytest.mark.parametrize("kind", KINDS)
def test_two_pose_topics_need_a_choice(tmp_path, kind):
    demo = sample_demo()
    other = Demonstration(demo.t, demo.position + [0.0, 0.0, 0.1], demo.orientation)
    path = write_bag(tmp_path, kind, {"/tool_pose": demo, "/target_pose": other})
    pose_type = "geometry_msgs/PoseStamped" if kind == "ros1" else "geometry_msgs/msg/PoseStamped"
    refused(path, f"2 {pose_type} topics", "/target_pose, /tool_pose")
    chosen = load_demonstration(path, topic="/target_pose")
    np.testing.assert_allclose(chosen.position[:, 2], 0.82, atol=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_topic_errors(tmp_path, kind):
    path = write_bag(tmp_path, kind, {"/tool_pose": sample_demo(), "/empty_pose": None})
    refused(path, "no topic '/nope'", "PoseStamped topics: /empty_pose, /tool_pose", topic="/nope")
    # types as the bag's ROS spells them (rosbags names them all the ROS 2 way)
    string, pose = ("std_msgs/String", "geometry_msgs/PoseStamped")
    if kind != "ros1":
        string, pose = ("std_msgs/msg/String", "geometry_msgs/msg/PoseStamped")
    refused(path, f"topic '/chatter' has type {string}, expected {pose};", topic="/chatter")
    refused(path, "topic '/empty_pose' has no messages", topic="/empty_pose")


def test_no_pose_topic(tmp_path):
    path = write_bag(tmp_path, "ros2-sqlite3", {})
    refused(path, "no geometry_msgs/msg/PoseStamped topics", "/chatter [std_msgs/msg/String]")
    (tmp_path / "ros1").mkdir()
    ros1 = write_bag(tmp_path / "ros1", "ros1", {})  # ROS 1's own type names
    refused(ros1, "no geometry_msgs/PoseStamped topics", "/chatter [std_msgs/String]")


@pytest.mark.parametrize("kind", ["ros1", "ros2-sqlite3"])
def test_unstamped_messages(tmp_path, kind):
    demo = sample_demo()
    path = write_bag(tmp_path, kind, {"/p": demo}, stamps={"/p": [0] * len(demo)})
    err = refused(path, "header.stamp is 0 in every message", "bag_stamp='log'")
    assert (err.row, err.field) == (1, "header.stamp")
    logged = load_demonstration(path, params=LoadParams(bag_stamp="log"))
    np.testing.assert_allclose(logged.t, np.arange(len(demo)) * 0.01, atol=1e-12)


def test_one_unstamped_message_is_too_few_samples(tmp_path):
    """One message stamped 0 is not 'header.stamp is 0 in every message': too few."""
    path = write_bag(tmp_path, "ros2-sqlite3", {"/p": sample_demo(1)}, stamps={"/p": [0]})
    err = refused(path)
    assert "0 in every message" not in str(err) and "at least 10" in str(err)


def test_unstamped_bag_from_the_command_line(tmp_path, capsys):
    """The refusal's advice works as given: ``--set load.bag_stamp=log``."""
    from extraction.load import load_demonstration as load
    from planner.cli import main

    samples = Path(__file__).resolve().parents[1] / "src" / "extraction" / "samples"
    demo = load(samples / "sweeper.csv")
    path = write_bag(tmp_path, "ros2-sqlite3", {"/p": demo}, stamps={"/p": [0] * len(demo)})
    out = tmp_path / "p.json"
    assert main(["extract", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--set load.bag_stamp=log" in err and not out.exists()
    assert main(["extract", str(path), "-o", str(out), "--set", "load.bag_stamp=log"]) == 0
    assert out.exists()
    assert main(["extract", str(path), "-o", str(out), "--set", "load.bag_stamp=x"]) == 2
    assert "load.bag_stamp" in capsys.readouterr().err
    # the same advice from score (before: 'unrecognized arguments: --set')
    surface = str(samples / "training.yaml")
    score = ["score", str(path), "--surface", surface, "--tool", "sweeper"]
    assert main(score) == 2 and "--set load.bag_stamp=log" in capsys.readouterr().err
    assert main([*score, "--set", "load.bag_stamp=log"]) == 0
    capsys.readouterr()
    assert main([*score, "--set", "use_force=false"]) == 2
    assert "score's --set takes the loader's checks as load.NAME=VALUE" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["ros1", "ros2-mcap"])
def test_validation_names_message_and_field(tmp_path, kind):
    demo = sample_demo()
    bad_q = demo.orientation.copy()
    bad_q[6] *= 0.9
    bad = Demonstration(demo.t, demo.position, bad_q)
    err = refused(write_bag(tmp_path, kind, {"/p": bad}), "quaternion norm 0.9")
    assert (err.row, err.field) == (7, "pose.orientation")
    assert "row 7, field 'pose.orientation'" in str(err)


def test_nan_in_a_message(tmp_path):
    demo = sample_demo()
    position = demo.position.copy()
    position[4, 1] = np.nan
    bad = Demonstration(demo.t, position, demo.orientation)
    err = refused(write_bag(tmp_path, "ros1", {"/p": bad}), "not a finite number")
    assert (err.row, err.field) == (5, "pose.position.y")


def test_repeated_stamp(tmp_path):
    demo = sample_demo()
    stamps = [T0_NS + round(t * 1e9) for t in demo.t]
    stamps[9] = stamps[8]
    err = refused(write_bag(tmp_path, "ros2-sqlite3", {"/p": demo}, stamps={"/p": stamps}))
    assert (err.row, err.field) == (10, "header.stamp")
    assert "strictly increasing" in str(err)


def test_mixed_frames(tmp_path):
    demo = sample_demo()
    frames = ["base_link"] * len(demo)
    frames[3] = "odom_combined"
    path = write_bag(tmp_path, "ros1", {"/p": demo}, frames={"/p": frames})
    err = refused(path, "frame_id 'odom_combined' differs from the first message's 'base_link'")
    assert (err.row, err.field) == (4, "header.frame_id")


def test_corrupt_ros1_bag(tmp_path):
    path = tmp_path / "demo.bag"
    path.write_bytes(b"#ROSBAG V2.0\n" + bytes(range(256)) * 4)
    refused(path, "cannot read the ROS bag")


def test_truncated_ros1_bag(tmp_path):
    path = write_bag(tmp_path, "ros1", {"/p": sample_demo()})
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    refused(path, "cannot read the ROS bag")


def test_ros2_folder_without_metadata(tmp_path):
    folder = write_bag(tmp_path, "ros2-sqlite3", {"/p": sample_demo()})
    (folder / "metadata.yaml").unlink()
    refused(folder, "without metadata.yaml", "ros2 bag reindex")
    (db3,) = folder.glob("*.db3")
    refused(db3, "without metadata.yaml")


def test_ros2_garbage_metadata(tmp_path):
    folder = write_bag(tmp_path, "ros2-sqlite3", {"/p": sample_demo()})
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: [1, 2\n")
    refused(folder, "cannot read the ROS bag")


@pytest.mark.parametrize("kind", KINDS)
def test_damaged_bags_give_invalid_input(tmp_path, kind):
    """Flipped or cut bytes: a valid demonstration or InvalidInput, never another exception.

    Regression: rosbags raised AssertionError, OverflowError and apsw.CorruptError on some.
    """
    rng = np.random.default_rng(0)
    bag = write_bag(tmp_path, kind, {"/p": sample_demo()})
    files = [bag] if bag.is_file() else [f for f in bag.iterdir() if f.suffix != ".yaml"]
    original = {f: f.read_bytes() for f in files}
    outcomes = set()
    for trial in range(40):
        for f, data in original.items():
            damaged = bytearray(data)
            if trial % 3 == 0:
                damaged = damaged[: rng.integers(0, len(damaged))]
            else:
                for _ in range(rng.integers(1, 20)):
                    damaged[rng.integers(0, len(damaged))] = rng.integers(0, 256)
            f.write_bytes(bytes(damaged))
        try:
            demo = load_demonstration(bag)
        except InvalidInput as err:
            assert len(str(err).splitlines()) == 1
            outcomes.add("refused")
        else:
            assert len(demo) >= LoadParams().min_samples
            outcomes.add("loaded")
    assert "refused" in outcomes
