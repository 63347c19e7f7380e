"""JointTrajectory and its plan files: exact format, round trip, byte determinism, errors."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from planner.errors import InvalidConfig
from planner.trajectory import (
    PLAN_FORMAT,
    JointTrajectory,
    load_plan_json,
    plan_csv_columns,
    save_plan_csv,
    save_plan_json,
)

NAMES = (
    "r_shoulder_pan_joint",
    "r_shoulder_lift_joint",
    "r_upper_arm_roll_joint",
    "r_elbow_flex_joint",
    "r_forearm_roll_joint",
    "r_wrist_flex_joint",
    "r_wrist_roll_joint",
)
ROBOT = {
    "urdf": "example-robot-data:pr2_description/urdf/pr2.urdf",
    "base_pose": [0, 0, 0],
    "fixed_joints": {"torso_lift_joint": 0.15},
}
TOOL = {
    "name": "sponge",
    "frame": "r_gripper_tool_frame",
    "offset": [0.12, 0.0, 0.0, 0.0, -0.7071068, 0.0, 0.7071068],
    "width": 0.09,
}
SURFACE = {"size": [0.45, 0.3], "origin": [0.4, -0.55, 0.72], "yaw": 0.0}
LIMITS = {"velocity": [2.0] * 7, "acceleration": [1.5] * 7, "jerk": [15.0] * 7}
REPORT = {"coverage": 0.97, "timings": {"strokes": [{"optimum": 1.23456789012}]}}


def make_traj(k: int = 50, seed: int = 0) -> JointTrajectory:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(k, 7))
    q[0, 0] = -0.0  # negative zero must be written as 0.0
    return JointTrajectory(
        joint_names=NAMES,
        time=np.arange(k) * 0.01,
        positions=q,
        velocities=rng.normal(size=(k, 7)),
        accelerations=rng.normal(size=(k, 7)),
        contact=rng.random(k) > 0.5,
    )


def save(traj, path):
    save_plan_json(
        traj, path, robot=ROBOT, tool=TOOL, surface=SURFACE, limits=LIMITS, report=REPORT
    )


def test_json_has_exactly_the_design_format(tmp_path):
    traj = make_traj()
    save(traj, tmp_path / "plan.json")
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert list(plan) == [
        "format",
        "joint_names",
        "points",
        "robot",
        "tool",
        "surface",
        "limits",
        "report",
    ]
    assert plan["format"] == PLAN_FORMAT
    assert plan["joint_names"] == list(NAMES)
    assert set(plan["points"][0]) == {
        "time_from_start",
        "positions",
        "velocities",
        "accelerations",
        "contact",
    }
    assert len(plan["points"]) == len(traj)
    assert plan["report"]["duration"] == pytest.approx(traj.duration)
    assert plan["report"]["coverage"] == 0.97
    assert plan["report"]["timings"]["strokes"][0]["optimum"] == 1.23456789
    assert plan["limits"] == LIMITS and plan["robot"] == ROBOT and plan["tool"] == TOOL
    assert plan["points"][0]["positions"][0] == 0.0
    assert not re.search(r"-0\.0[,\]]", (tmp_path / "plan.json").read_text())


def test_json_round_trip(tmp_path):
    traj = make_traj()
    save(traj, tmp_path / "plan.json")
    back, header = load_plan_json(tmp_path / "plan.json")
    assert back.joint_names == NAMES
    for key in ("time", "positions", "velocities", "accelerations"):
        np.testing.assert_allclose(getattr(back, key), getattr(traj, key), rtol=0, atol=5e-10)
    assert np.array_equal(back.contact, traj.contact)
    assert header["surface"] == SURFACE and "points" not in header


def test_json_is_byte_deterministic(tmp_path):
    save(make_traj(), tmp_path / "a.json")
    save(make_traj(), tmp_path / "b.json")
    a = (tmp_path / "a.json").read_bytes()
    assert a == (tmp_path / "b.json").read_bytes()
    back, header = load_plan_json(tmp_path / "a.json")
    save_plan_json(
        back,
        tmp_path / "c.json",
        robot=header["robot"],
        tool=header["tool"],
        surface=header["surface"],
        limits=header["limits"],
        report={k: v for k, v in header["report"].items() if k != "duration"},
    )
    assert (tmp_path / "c.json").read_bytes() == a
    assert not list(tmp_path.glob(".*.tmp"))


def test_csv_header_and_rows(tmp_path):
    traj = make_traj(10)
    save_plan_csv(traj, tmp_path / "plan.csv")
    lines = (tmp_path / "plan.csv").read_text().splitlines()
    cols = plan_csv_columns(NAMES)
    assert lines[0].split(",") == cols
    assert cols[:3] == ["time_from_start", "contact", "r_shoulder_pan_joint_pos"]
    assert cols[-1] == "r_wrist_roll_joint_acc" and len(cols) == 2 + 21
    assert len(lines) == 11
    row = lines[3].split(",")
    assert float(row[0]) == pytest.approx(0.02) and row[1] in ("0", "1")
    assert float(row[2 + 7 + 2]) == pytest.approx(traj.velocities[2, 2], abs=1e-9)
    save_plan_csv(traj, tmp_path / "again.csv")
    assert (tmp_path / "again.csv").read_bytes() == (tmp_path / "plan.csv").read_bytes()


def test_to_plan_dict_names_a_missing_key():
    with pytest.raises(InvalidConfig, match="report.coverage"):
        make_traj().to_plan_dict(ROBOT, TOOL, SURFACE, LIMITS, {"timings": {}})
    with pytest.raises(InvalidConfig, match="limits.jerk"):
        make_traj().to_plan_dict(ROBOT, TOOL, SURFACE, {**LIMITS, "jerk": [1.0]}, REPORT)


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda p: p.pop("tool"), "tool"),
        (lambda p: p.update(format="other/1"), "format"),
        (lambda p: p["points"][3].pop("velocities"), "points[3].velocities"),
        (lambda p: p["points"][2].update(positions=[0.0] * 6), "points[2].positions"),
        (lambda p: p["points"][1].update(contact=1), "points[1].contact"),
        (lambda p: p["points"][4].update(time_from_start=0.0), "points.time_from_start"),
        (lambda p: p["limits"].update(velocity=[1.0] * 3), "limits.velocity"),
        (lambda p: p["surface"].pop("yaw"), "surface.yaw"),
    ],
)
def test_load_rejects_malformed_plans_naming_file_and_key(tmp_path, mutate, field):
    save(make_traj(), tmp_path / "plan.json")
    plan = json.loads((tmp_path / "plan.json").read_text())
    mutate(plan)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(plan))
    with pytest.raises(InvalidConfig) as err:
        load_plan_json(bad)
    assert err.value.source == str(bad) and err.value.field == field
    assert str(bad) in str(err.value)


def test_load_rejects_missing_and_non_json_files(tmp_path):
    with pytest.raises(InvalidConfig, match="not found"):
        load_plan_json(tmp_path / "nope.json")
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(InvalidConfig, match="not JSON"):
        load_plan_json(tmp_path / "x.json")


def test_trajectory_validates_shapes():
    t = make_traj(5)
    with pytest.raises(InvalidConfig, match="positions"):
        JointTrajectory(NAMES, t.time, t.positions[:, :6], t.velocities, t.accelerations, t.contact)
    with pytest.raises(InvalidConfig, match="time"):
        JointTrajectory(NAMES, t.time[::-1], t.positions, t.velocities, t.accelerations, t.contact)
