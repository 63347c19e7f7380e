"""``cleanplan export`` outputs: checked before the plan is read, never created in a
missing folder, never replacing what exists (a FIFO, a link); plain numbers in messages."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import pytest

from conftest import _sponge_plan_json
from planner.cli import main


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    (tmp_path / "plan.json").write_text(_sponge_plan_json())
    os.mkfifo(tmp_path / "fifo")
    os.symlink("fifo", tmp_path / "to-fifo")
    os.symlink("fifo", tmp_path / "to-fifo.bag")
    return tmp_path


def _snapshot(folder: Path) -> dict[str, tuple[int, str | None]]:
    return {
        p.name: (
            stat.S_IFMT(os.lstat(p).st_mode),
            os.readlink(p) if p.is_symlink() else None,
        )
        for p in sorted(folder.rglob("*"))
    }


def _write_plan(path: Path, plan: dict, multi: bool) -> Path:
    """``plan`` written to ``path``, as the one segment of a multi-segment file when
    ``multi``."""
    if multi:
        plan = {
            "format": "cleanplan.multi_plan/1",
            "segments": [{"base_pose": plan["robot"]["base_pose"], "trajectory": plan}],
        }
    path.write_text(json.dumps(plan))
    return path


def _one_line(code: int, err: str, *words: str) -> None:
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, err


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (["--ros2-bag", "nodir/bag"], "does not exist"),
        (["--ros2-bag", "nodir/deeper/bag"], "does not exist"),
        (["--ros1-bag", "nodir/a.bag"], "does not exist"),
        (["--goal", "nodir/g.yaml"], "does not exist"),
        (["--ros2-bag", "fifo"], "exists"),
        (["--ros2-bag", "to-fifo"], "exists"),
        (["--ros1-bag", "to-fifo.bag"], "exists"),
        (["--goal", "fifo"], "exists"),
        (["--goal", "to-fifo"], "exists"),
    ],
)
def test_a_bad_output_is_refused_and_nothing_is_made_or_lost(
    folder, capsys, monkeypatch, args, said
):
    """A missing output folder is refused, not created; an existing FIFO or link is
    refused and kept."""
    monkeypatch.chdir(folder)
    before = _snapshot(folder)
    code = main(["export", "plan.json", *args])
    _one_line(code, capsys.readouterr().err, args[0], args[1], said)
    assert _snapshot(folder) == before
    assert not (folder / "nodir").exists()


def test_the_output_is_checked_before_the_plan_is_read(folder, capsys, monkeypatch):
    monkeypatch.chdir(folder)
    (folder / "bad.json").write_text("not json")
    code = main(["export", "bad.json", "--goal", "nodir/g.yaml"])
    _one_line(code, capsys.readouterr().err, "--goal", "does not exist")


@pytest.mark.parametrize("multi", [False, True])
@pytest.mark.parametrize("value", [-1.0, float("nan")])
def test_a_bad_time_is_printed_as_a_plain_number(tmp_path, capsys, multi, value):
    plan = json.loads(_sponge_plan_json())
    plan["points"][3]["time_from_start"] = value
    path = _write_plan(tmp_path / "bad.plan.json", plan, multi)
    for kind, out in (("--goal", "g.yaml"), ("--ros2-bag", "b"), ("--ros1-bag", "b.bag")):
        code = main(["export", str(path), kind, str(tmp_path / out)])
        err = capsys.readouterr().err
        _one_line(code, err, "points[3].time_from_start", f"time_from_start {value!r} ")
        assert "np." not in err and "float64" not in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.plan.json"]


def test_a_long_output_name_that_can_be_written_is_staged(tmp_path):
    """A 240-character name passes the check and is staged under a cut name (the staging
    folder's name once took the whole name and went past the 255-byte limit)."""
    from planner.export.outputs import check_new_output, staged_output

    path = tmp_path / ("g" * 235 + ".yaml")
    check_new_output(path)
    with staged_output(path) as staged:
        staged.write_text("x\n")
    assert path.read_text() == "x\n"
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def _swap_times(plan: dict) -> None:
    p = plan["points"]
    p[5]["time_from_start"], p[6]["time_from_start"] = (
        p[6]["time_from_start"],
        p[5]["time_from_start"],
    )


def _repeat_time(plan: dict) -> None:
    plan["points"][6]["time_from_start"] = plan["points"][5]["time_from_start"]


def _set(path: str, value: float):
    def change(plan: dict) -> None:
        *keys, last = path.split(".")
        node = plan
        for key in keys:
            node = node[int(key)] if isinstance(node, list) else node[key]
        node[int(last) if isinstance(node, list) else last] = value

    return change


@pytest.mark.parametrize("multi", [False, True])
@pytest.mark.parametrize(
    ("change", "field", "said"),
    [
        (_set("points.10.positions.0", float("nan")), "points[10].positions[0]", "nan"),
        (_set("points.4.velocities.6", float("inf")), "points[4].velocities[6]", "inf"),
        (_set("points.7.accelerations.2", float("-inf")), "points[7].accelerations[2]", "-inf"),
        (_set("surface.origin.1", float("nan")), "surface.origin", "nan"),
        (_set("robot.base_pose.2", float("inf")), "robot.base_pose", "inf"),
        (_swap_times, "points[6].time_from_start", "increase"),
        (_repeat_time, "points[6].time_from_start", "increase"),
    ],
)
def test_a_plan_no_controller_can_execute_is_refused(tmp_path, capsys, multi, change, field, said):
    """Non-finite numbers and times that do not increase (a check failure, not malformed
    for `cleanplan check`) are refused by export with exit 2, naming the point and field:
    they went into bags and goals."""
    plan = json.loads(_sponge_plan_json())
    change(plan)
    path = _write_plan(tmp_path / "bad.plan.json", plan, multi)
    prefix = "segments[0].trajectory." if multi else ""
    for kind, out in (("--goal", "g.yaml"), ("--ros2-bag", "b"), ("--ros1-bag", "b.bag")):
        code = main(["export", str(path), kind, str(tmp_path / out)])
        _one_line(code, capsys.readouterr().err, str(path), f"'{prefix}{field}'", said)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.plan.json"]


def test_a_plan_outside_the_joint_limits_is_exported(tmp_path, capsys):
    """Joint limits are a check (`cleanplan check`), not a property of the file: export
    writes the plan as it is."""
    plan = json.loads(_sponge_plan_json())
    plan["points"][10]["positions"][0] = 50.0
    path = tmp_path / "wide.plan.json"
    path.write_text(json.dumps(plan))
    assert main(["export", str(path), "--goal", str(tmp_path / "g.yaml")]) == 0
    assert (tmp_path / "g.yaml").is_file()


@pytest.mark.parametrize(
    ("topic", "said"),
    [
        ("//a", "repeats '/'"),
        ("/a//b", "repeats '/'"),
        ("/", "ends with '/'"),
        ("/a/", "ends with '/'"),
        ("/1abc", "starts with a digit"),
        ("/a/2b", "starts with a digit"),
        ("/a b", "character 2"),
        ("/a-b", "character 2"),
        ("/a~", "character 2"),
        ("/é", "character 1"),
        ("a/b", "does not start with '/'"),
        ("/" + "a" * 247, "248 characters"),
        ("/cleanplan/contact", "side topic"),
    ],
)
@pytest.mark.parametrize("kind", ["--ros2-bag", "--ros1-bag"])
def test_a_topic_that_ros_refuses_is_refused(folder, capsys, monkeypatch, topic, said, kind):
    """The trajectory topic must be a fully qualified ROS 2 topic name (rmw's
    validate_full_topic_name rules), checked before the plan is read."""
    monkeypatch.chdir(folder)
    before = _snapshot(folder)
    out = "out.bag" if kind == "--ros1-bag" else "out"
    code = main(["export", "missing.json", kind, out, "--topic", topic])
    _one_line(code, capsys.readouterr().err, "--topic", said)
    assert _snapshot(folder) == before


@pytest.mark.parametrize(
    "topic", ["/a", "/_a/b1", "/r_arm_controller/command", "/cleanplan/other", "/" + "a" * 246]
)
def test_a_fully_qualified_topic_name_is_accepted(topic):
    from planner.export.bags import _check_topic, topic_name_problem

    assert topic_name_problem(topic) is None
    _check_topic(topic)


@pytest.mark.parametrize(
    ("kind", "out", "error", "said"),
    [
        ("--ros2-bag", "b", "sqlite", "database or disk is full"),
        ("--ros2-bag", "b", "enospc", "No space left on device"),
        ("--ros1-bag", "b.bag", "enospc", "No space left on device"),
        ("--goal", "g.yaml", "enospc", "No space left on device"),
        ("--goal", "g.yaml", "erofs", "Read-only file system"),
    ],
)
def test_a_full_disk_is_a_usage_error_and_leaves_nothing(
    folder, capsys, monkeypatch, kind, out, error, said
):
    """A bag or goal that cannot be written for want of room (an OSError, or sqlite's
    "database or disk is full", which was an internal error) exits 2 naming the option
    and the output, with nothing left behind."""
    import errno
    import pathlib
    import sqlite3

    import planner.export.bags as bags

    def fail(*args, **kwargs):
        if error == "sqlite":
            raise sqlite3.OperationalError("database or disk is full")
        code = errno.EROFS if error == "erofs" else errno.ENOSPC
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(bags, "_write_all", fail)
    monkeypatch.setattr(pathlib.Path, "write_text", fail)
    monkeypatch.chdir(folder)
    before = _snapshot(folder)
    code = main(["export", "plan.json", kind, out])
    _one_line(code, capsys.readouterr().err, f"{kind} {out}", "cannot write it", said)
    assert _snapshot(folder) == before
