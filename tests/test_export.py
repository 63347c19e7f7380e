"""``cleanplan export`` on the real sponge plan: every bag read back with rosbags and compared
field by field with the plan JSON (times to the nanosecond), the bag -> check round trip,
and the goal YAML against control_msgs/FollowJointTrajectory's goal."""

from __future__ import annotations

import json
import math
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader

from planner.check import CheckTolerances, check_plan
from planner.checks.plan_file import parse_trajectory
from planner.checks.replay import Replay
from planner.cli import main
from planner.export import (
    DEFAULT_TOPIC,
    joint_tolerances,
    read_plan_bag,
    run_export,
    seconds_to_ns,
)

KINDS = ["ros1", "ros2-sqlite3", "ros2-mcap"]
#: PyYAML's libyaml loader when it has one (the pure-Python one takes 2 s on the goal).
LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
#: The side topics of an exported bag and their message types.
SIDE_TOPICS = {
    "/cleanplan/plan_header": "std_msgs/msg/String",
    "/cleanplan/contact": "std_msgs/msg/UInt8MultiArray",
    "/cleanplan/surface": "geometry_msgs/msg/PolygonStamped",
    "/cleanplan/base_pose": "geometry_msgs/msg/Pose2D",
}
#: Fields of control_msgs/action/FollowJointTrajectory's goal (ROS 2 Humble, control_msgs
#: 4.x), and of control_msgs/msg/JointTolerance.
GOAL_FIELDS = [
    "trajectory",
    "multi_dof_trajectory",
    "path_tolerance",
    "component_path_tolerance",
    "goal_tolerance",
    "component_goal_tolerance",
    "goal_time_tolerance",
]
JOINT_TOLERANCE_FIELDS = ["name", "position", "velocity", "acceleration"]


def export(plan: Path, kind: str, out: Path, **kw) -> Path:
    if kind == "ros1":
        run_export(plan, ros1_bag=out.with_suffix(".bag"), **kw)
        return out.with_suffix(".bag")
    run_export(plan, ros2_bag=out, storage=kind.removeprefix("ros2-"), **kw)
    return out


def read_all(bag: Path) -> dict[str, list[tuple[str, int, object]]]:
    """Every message of a bag by topic: (type, log time [ns], message)."""
    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for conn, log_ns, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            out.setdefault(conn.topic, []).append((conn.msgtype, log_ns, msg))
    return out


def exact_ns(t: float) -> int:
    """The plan time's decimal text (JSON, at most 9 decimals) in nanoseconds, exactly."""
    ns = Decimal(repr(t)) * 10**9
    assert ns == ns.to_integral_value(), t
    return int(ns)


@pytest.fixture
def plan_file(tmp_path, real_plan) -> Path:
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(real_plan))
    return path


def assert_trajectory_matches(msg, trajectory: dict) -> None:
    assert list(msg.joint_names) == trajectory["joint_names"]
    assert msg.header.stamp.sec == 0 and msg.header.stamp.nanosec == 0
    assert msg.header.frame_id == "base_link"
    assert len(msg.points) == len(trajectory["points"])
    for point, expected in zip(msg.points, trajectory["points"], strict=True):
        for key in ("positions", "velocities", "accelerations"):
            got = getattr(point, key)
            assert got.dtype == np.float64 and got.tolist() == expected[key], key
        assert len(point.effort) == 0
        d = point.time_from_start
        assert 0 <= d.nanosec < 10**9
        assert d.sec * 10**9 + d.nanosec == exact_ns(expected["time_from_start"])


@pytest.mark.parametrize("kind", KINDS)
def test_bag_holds_every_field_of_the_plan(tmp_path, plan_file, real_plan, kind):
    bag = export(plan_file, kind, tmp_path / "plan_bag")
    topics = read_all(bag)
    assert {t: v[0][0] for t, v in topics.items()} == {
        DEFAULT_TOPIC: "trajectory_msgs/msg/JointTrajectory",
        **SIDE_TOPICS,
    }
    assert all(len(v) == 1 for v in topics.values())
    ((_, log_ns, trajectory),) = topics[DEFAULT_TOPIC]
    assert log_ns == 0
    assert_trajectory_matches(trajectory, real_plan)

    (_, _, contact) = topics["/cleanplan/contact"][0]
    assert contact.data.tolist() == [int(p["contact"]) for p in real_plan["points"]]
    assert [(d.label, d.size) for d in contact.layout.dim] == [("points", len(real_plan["points"]))]

    (_, _, surface) = topics["/cleanplan/surface"][0]
    s = real_plan["surface"]
    (x0, y0, z0), (length, width) = s["origin"], s["size"]
    assert s["yaw"] == 0.0
    corners = [(x0, y0), (x0 + length, y0), (x0 + length, y0 + width), (x0, y0 + width)]
    got = [(p.x, p.y, p.z) for p in surface.polygon.points]
    assert got == [tuple(float(np.float32(v)) for v in (x, y, z0)) for x, y in corners]
    assert surface.header.frame_id == "base_link"

    (_, _, pose) = topics["/cleanplan/base_pose"][0]
    assert [pose.x, pose.y, pose.theta] == real_plan["robot"]["base_pose"]

    (_, _, header) = topics["/cleanplan/plan_header"][0]
    assert json.loads(header.data) == {k: v for k, v in real_plan.items() if k != "points"}


@pytest.mark.parametrize("kind", KINDS)
def test_bag_reads_back_to_the_same_plan(tmp_path, plan_file, real_plan, kind):
    assert read_plan_bag(export(plan_file, kind, tmp_path / "b")) == real_plan


def test_times_round_to_the_nearest_nanosecond():
    assert seconds_to_ns(0.01) == 10_000_000  # 0.01 is 0.01000000000000000021 in binary
    assert seconds_to_ns(12.345678901) == 12_345_678_901
    assert seconds_to_ns(1e-10) == 0 and seconds_to_ns(6e-10) == 1
    rng = np.random.default_rng(5)
    for t in rng.uniform(0.0, 1000.0, 200):  # the nearest integer to the float's exact value
        assert abs(Decimal(seconds_to_ns(t)) - Decimal(t) * 10**9) <= Decimal("0.5")
    for k in range(0, 200_001, 997):  # a long plan does not drift
        t = round(k * 0.01, 9)
        assert seconds_to_ns(t) == k * 10_000_000
        assert seconds_to_ns(t) / 1e9 == t


def test_continuous_joints_stay_unwrapped(tmp_path, plan_file, real_plan):
    """The forearm and wrist roll (continuous) shifted by whole turns reach the bag as they
    are: no wrap to [-pi, pi)."""
    for point in real_plan["points"]:
        point["positions"][4] += 2 * math.pi
        point["positions"][6] -= 4 * math.pi
    plan_file.write_text(json.dumps(real_plan))
    bag = export(plan_file, "ros2-mcap", tmp_path / "b")
    ((_, _, msg),) = read_all(bag)[DEFAULT_TOPIC]
    assert_trajectory_matches(msg, real_plan)
    assert min(p.positions[4] for p in msg.points) > math.pi
    assert max(p.positions[6] for p in msg.points) < -3 * math.pi


def test_same_plan_same_bytes(tmp_path, plan_file):
    (tmp_path / "a").mkdir()  # export creates no missing folder
    (tmp_path / "b").mkdir()
    for kind in KINDS:
        a = export(plan_file, kind, tmp_path / "a" / "bag")
        b = export(plan_file, kind, tmp_path / "b" / "bag")
        files_a = sorted(p.relative_to(a) for p in a.rglob("*")) if a.is_dir() else [Path()]
        for rel in files_a:
            assert (a / rel).read_bytes() == (b / rel).read_bytes(), (kind, rel)
        for p in (a, b):
            (p.unlink() if p.is_file() else [f.unlink() for f in p.iterdir()] and p.rmdir())


def _verdict(report) -> list[tuple[str, bool, float]]:
    return [(it.name, it.passed, it.value) for it in report.items]


@pytest.mark.parametrize("kind", KINDS)
def test_bag_check_gives_the_json_verdict(tmp_path, plan_file, kind, capsys):
    bag = export(plan_file, kind, tmp_path / "b")
    from_json = check_plan(plan_file)
    assert from_json.passed
    assert _verdict(check_plan(read_plan_bag(bag))) == _verdict(from_json)
    assert main(["check", "--bag", str(bag)]) == 0
    assert "PASSED" in capsys.readouterr().out


def test_bag_check_fails_where_the_json_fails(tmp_path, plan_file, real_plan, capsys):
    """A plan with one sample 1 cm off: both checks fail on the same items, with the same
    values."""
    real_plan["points"][700]["positions"][1] += 0.01
    plan_file.write_text(json.dumps(real_plan))
    bag = export(plan_file, "ros1", tmp_path / "b", topic="/r_arm_controller/command")
    from_json = check_plan(plan_file)
    assert not from_json.passed and from_json.failed
    assert _verdict(check_plan(read_plan_bag(bag))) == _verdict(from_json)
    assert main(["check", "--bag", str(bag), "--topic", "/r_arm_controller/command"]) == 4
    assert "FAILED" in capsys.readouterr().out


def test_goal_yaml_is_a_follow_joint_trajectory_goal(tmp_path, plan_file, real_plan):
    from rosbags.typesys import Stores, get_typestore

    goal = tmp_path / "goal.yaml"
    assert main(["export", str(plan_file), "--goal", str(goal)]) == 0
    doc = yaml.load(goal.read_text(), Loader=LOADER)
    assert list(doc) == ["trajectory", "path_tolerance", "goal_tolerance", "goal_time_tolerance"]
    assert set(doc) <= set(GOAL_FIELDS)
    assert doc["goal_time_tolerance"] == {"sec": 0, "nanosec": 0}
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = store.types

    def fields(name: str) -> list[str]:
        return [f for f in types[name].__dataclass_fields__ if f != "__msgtype__"]

    traj = doc["trajectory"]
    assert list(traj) == fields("trajectory_msgs/msg/JointTrajectory")
    assert list(traj["header"]) == fields("std_msgs/msg/Header")
    for point in traj["points"]:
        assert list(point) == fields("trajectory_msgs/msg/JointTrajectoryPoint")
        assert list(point["time_from_start"]) == fields("builtin_interfaces/msg/Duration")
    # The trajectory part builds the real message, and it serializes.
    msg = types["trajectory_msgs/msg/JointTrajectory"](
        header=types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](**traj["header"]["stamp"]),
            frame_id=traj["header"]["frame_id"],
        ),
        joint_names=traj["joint_names"],
        points=[
            types["trajectory_msgs/msg/JointTrajectoryPoint"](
                **{k: np.array(p[k], dtype=float) for k in list(p)[:4]},
                time_from_start=types["builtin_interfaces/msg/Duration"](**p["time_from_start"]),
            )
            for p in traj["points"]
        ],
    )
    store.serialize_cdr(msg, "trajectory_msgs/msg/JointTrajectory")
    assert_trajectory_matches(msg, real_plan)
    for key in ("path_tolerance", "goal_tolerance"):
        assert [list(t) for t in doc[key]] == [JOINT_TOLERANCE_FIELDS] * 7
        assert [t["name"] for t in doc[key]] == real_plan["joint_names"]
        assert all(t["velocity"] == 0 and t["acceleration"] == 0 for t in doc[key])


def test_goal_tolerances_keep_the_contact_within_the_check(real_plan):
    """All joints off by their tolerance at once, with the worst signs, move the contact
    point by about the check's 0.5 mm at most and turn it by about its 1 degree at most."""
    tol = CheckTolerances()
    plan = parse_trajectory(real_plan, None, Path.cwd())
    per_joint = joint_tolerances(plan, tol)
    assert np.all(per_joint > 0) and np.all(per_joint <= tol.tilt / 7 + 1e-15)
    replay = Replay.from_plan(plan)
    rows = np.flatnonzero(plan.contact)[::25]
    origin, rotation = replay.contact_frames(plan.positions[rows])
    worst_move = worst_turn = 0.0
    rng = np.random.default_rng(3)
    for _ in range(20):
        signs = rng.choice([-1.0, 1.0], size=7)
        moved, turned = replay.contact_frames(plan.positions[rows] + signs * per_joint)
        worst_move = max(worst_move, float(np.max(np.linalg.norm(moved - origin, axis=1))))
        cos = (np.einsum("nij,nij->n", rotation, turned) - 1) / 2
        worst_turn = max(worst_turn, float(np.max(np.arccos(np.clip(cos, -1, 1)))))
    assert 0.2 * tol.contact_distance < worst_move <= 1.05 * tol.contact_distance
    assert worst_turn <= 1.05 * tol.tilt


def _listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        ([], "exactly one output"),
        (["--goal", "g.yaml", "--ros1-bag", "a.bag"], "--ros1-bag and --goal"),
        (["--ros2-bag", "r2", "--storage", "zip"], "--storage"),
        (["--goal", "g.yaml", "--storage", "mcap"], "--storage"),
        (["--goal", "g.yaml", "--topic", "/t"], "--topic"),
        (["--ros1-bag", "a.db3"], "a.db3"),
        (["--ros1-bag", "exists.bag"], "exists.bag"),
        (["--ros2-bag", "exists.bag"], "exists.bag"),
        (["--goal", "exists.bag"], "exists.bag"),
        (["--ros1-bag", "plan.json/a.bag"], "not a folder"),
        (["--goal", "plan.json/sub/g.yaml"], "not a folder"),
        (["--ros2-bag", "r2", "--topic", "/cleanplan/contact"], "--topic"),
        (["--ros2-bag", "r2", "--topic", "no_slash"], "--topic"),
    ],
)
def test_bad_export_exits_2_and_writes_nothing(
    tmp_path, plan_file, capsys, monkeypatch, args, needle
):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "exists.bag").write_bytes(b"keep")
    before = _listing(tmp_path)
    assert main(["export", "plan.json", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err
    assert _listing(tmp_path) == before
    assert (tmp_path / "exists.bag").read_bytes() == b"keep"


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (None, "cannot read the plan"),
        ("not json", "not JSON"),
        ('{"format": "cleanplan.pattern/1"}', "format"),
    ],
)
def test_not_a_plan_exits_2(tmp_path, capsys, content, needle):
    src = tmp_path / "in.json"
    if content is not None:
        src.write_text(content)
    assert main(["export", str(src), "--ros1-bag", str(tmp_path / "a.bag")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and str(src) in err
    assert not (tmp_path / "a.bag").exists()


@pytest.mark.parametrize(
    ("index", "time", "option"),
    [(0, -0.01, "--goal"), (-1, 2.0**31, "--ros2-bag"), (-1, 3e9, "--goal")],
)
def test_a_time_no_ros_duration_holds_is_refused(
    tmp_path, plan_file, real_plan, capsys, index, time, option
):
    """Negative, or past MAX_TIME_FROM_START (int32 seconds: before, the bag writers failed
    with an internal error, exit 1, and the goal wrote sec: 3000000000)."""
    n = len(real_plan["points"])
    real_plan["points"][index]["time_from_start"] = time
    plan_file.write_text(json.dumps(real_plan))
    out = tmp_path / "out"
    assert main(["export", str(plan_file), option, str(out)]) == 2
    err = capsys.readouterr().err
    assert f"points[{index % n}].time_from_start" in err and err.count("\n") == 1
    assert not out.exists()


def test_bad_check_bag_exits_2(tmp_path, plan_file, capsys):
    bag = export(plan_file, "ros2-sqlite3", tmp_path / "b")
    cases = [
        (["check", "--bag", str(bag), "--topic", "/nope"], "/nope"),
        (["check", "--bag", str(tmp_path / "missing")], "missing"),
        (["check", "--bag", str(plan_file)], "plan.json"),
        (["check", str(bag)], "checked with --bag"),
        (["check", str(plan_file), "--bag", str(bag)], "exactly one"),
        (["check"], "exactly one"),
        (["check", str(plan_file), "--topic", "/t"], "--topic"),
    ]
    for argv, needle in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and needle in err, (argv, err)


@pytest.mark.parametrize("kind", KINDS)
def test_a_failure_while_writing_leaves_nothing(tmp_path, plan_file, capsys, monkeypatch, kind):
    """The writer fails after the header is written: no bag, no temporary folder."""
    import planner.export.bags as bags

    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(bags, "contact_message", fail)
    out = tmp_path / "out"
    out.mkdir()
    argv = ["--ros1-bag", str(out / "a.bag")] if kind == "ros1" else ["--ros2-bag", str(out / "b")]
    argv += [] if kind == "ros1" else ["--storage", kind.removeprefix("ros2-")]
    assert main(["export", str(plan_file), *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "No space left on device" in err and str(out) in err
    assert _listing(out) == []


def test_check_bag_without_a_plan_refuses(tmp_path, capsys):
    """A demonstration bag (PoseStamped only) is not a plan bag."""
    from test_bags import sample_demo, write_bag

    bag = write_bag(tmp_path, "ros2-mcap", {"/tool_pose": sample_demo()})
    assert main(["check", "--bag", str(bag)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "JointTrajectory" in err and str(bag) in err


@pytest.mark.parametrize("kind", ["ros2-sqlite3", "ros2-mcap"])
def test_a_ros2_bag_is_one_humble_reads(tmp_path, plan_file, kind):
    """rosbag2 metadata version 8: each topic's offered_qos_profiles is a YAML string, as
    Humble's rosbag2 parses it (version 9, written before, gives a list, which Humble
    refuses with 'yaml-cpp: bad conversion')."""
    bag = export(plan_file, kind, tmp_path / "b")
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 8
    topics = meta["topics_with_message_count"]
    assert topics and all(
        isinstance(t["topic_metadata"]["offered_qos_profiles"], str) for t in topics
    )


@pytest.mark.parametrize("kind", ["ros2-sqlite3", "ros2-mcap"])
def test_check_bag_takes_a_file_of_the_bag_folder(tmp_path, plan_file, capsys, kind):
    """`check --bag DIR/metadata.yaml` (or its storage file) checks the bag folder DIR
    (before: 'cannot read the bag: AnyReaderError: Unrecognized storage format')."""
    bag = export(plan_file, kind, tmp_path / "b")
    storage = next(p for p in bag.iterdir() if p.suffix in (".db3", ".mcap"))
    for file in (bag / "metadata.yaml", storage):
        assert main(["check", "--bag", str(file)]) == 0, capsys.readouterr().err
    capsys.readouterr()


def test_bag_points_are_checked_naming_the_bag(tmp_path):
    """A point with a short array or a Duration whose nanosec is 1e9 or more (which
    builtin_interfaces/Duration forbids) is refused naming the bag, message and point."""
    from types import SimpleNamespace

    from planner.errors import InvalidConfig
    from planner.export.bag_plan import _point

    def point(nanosec=0, velocities=7):
        return SimpleNamespace(
            time_from_start=SimpleNamespace(sec=1, nanosec=nanosec),
            positions=[0.0] * 7,
            velocities=[0.0] * velocities,
            accelerations=[0.0] * 7,
        )

    assert _point(point(nanosec=999_999_999), 1, 7, "m, point 3", "b")["time_from_start"] == (
        pytest.approx(2.0)
    )
    with pytest.raises(InvalidConfig, match=r"m, point 3: time_from_start.nanosec 1000000000") as e:
        _point(point(nanosec=1_000_000_000), 1, 7, "m, point 3", "plan_bag")
    assert "plan_bag" in str(e.value)
    with pytest.raises(InvalidConfig, match="m, point 3: 6 velocities for 7 joints"):
        _point(point(velocities=6), 1, 7, "m, point 3", "plan_bag")


def test_goal_tolerances_a_real_arm_meets_can_be_given(tmp_path, plan_file, capsys):
    """--path-tolerance, --goal-tolerance and --goal-time replace the plan's accuracy
    bounds (1e-4-2.5e-3 rad on the PR2, which a real arm's tracking breaks) for every joint;
    they apply to --goal only, and must be finite and within [0, pi] rad / [0, 3600] s."""
    goal = tmp_path / "goal.yaml"
    argv = ["export", str(plan_file), "--goal", str(goal), "--path-tolerance", "0.05"]
    assert main([*argv, "--goal-tolerance", "0.01", "--goal-time", "0.5"]) == 0
    doc = yaml.load(goal.read_text(), Loader=LOADER)
    assert {t["position"] for t in doc["path_tolerance"]} == {0.05}
    assert {t["position"] for t in doc["goal_tolerance"]} == {0.01}
    assert doc["goal_time_tolerance"] == {"sec": 0, "nanosec": 500_000_000}
    # only the path tolerance given: the goal keeps the plan's bounds
    other = tmp_path / "other.yaml"
    assert main(["export", str(plan_file), "--goal", str(other), "--path-tolerance", "0"]) == 0
    doc = yaml.load(other.read_text(), Loader=LOADER)
    assert {t["position"] for t in doc["path_tolerance"]} == {0.0}
    assert 0 < max(t["position"] for t in doc["goal_tolerance"]) < 0.01
    capsys.readouterr()
    for extra, needle in [
        (["--path-tolerance", "nan"], "field '--path-tolerance': must be in [0, 3.14159]"),
        (["--goal-tolerance", "-0.1"], "field '--goal-tolerance'"),
        (["--goal-time", "3601"], "field '--goal-time'"),
    ]:
        assert main(["export", str(plan_file), "--goal", str(tmp_path / "x.yaml"), *extra]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and needle in err, err
    bag = ["export", str(plan_file), "--ros2-bag", str(tmp_path / "b"), "--goal-time", "1"]
    assert main(bag) == 2
    assert "apply to --goal, not to --ros2-bag" in capsys.readouterr().err
    assert not (tmp_path / "x.yaml").exists() and not (tmp_path / "b").exists()
