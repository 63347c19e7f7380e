"""The URDF's ``<safety_controller>`` soft limits as the planner and the check read them:
continuous joints have none, a one-sided or reversed range is refused (exit 2), a joint
left at its neutral outside them is refused, the plan records ``limits.soft_limits`` and
the check's ``robot_match`` compares it, and ``torso="auto"`` stays inside the range."""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from planner.check import check_plan
from planner.checks.replay import soft_limits as check_soft_limits
from planner.errors import InvalidConfig
from planner.reach.run import _torso_candidates
from planner.robot import load_robot
from planner.urdf_file import soft_limits as planner_soft_limits

PR2_YAML = Path(__file__).resolve().parents[1] / "robots" / "pr2.yaml"


def _pr2_with(tmp_path: Path, monkeypatch, joint: str, safety: str, edit=None) -> Path:
    """A robot YAML whose URDF is the PR2's with ``joint``'s ``<safety_controller .../>``
    replaced by ``safety`` (the meshes found through ROS_PACKAGE_PATH)."""
    urdf = load_robot("pr2").urdf_path
    text = urdf.read_text()
    start = text.index(f'<joint name="{joint}"')
    end = text.index("</joint>", start)
    block = re.sub(r"<safety_controller[^>]*/>", safety, text[start:end], count=1)
    (tmp_path / "pr2.urdf").write_text(text[:start] + block + text[end:])
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(urdf.parents[2]))
    data = yaml.safe_load(PR2_YAML.read_text())
    data["urdf"] = "pr2.urdf"
    if edit is not None:
        edit(data)
    out = tmp_path / "robot.yaml"
    out.write_text(yaml.safe_dump(data))
    return out


def test_a_continuous_joint_has_no_soft_range(tmp_path, monkeypatch):
    """ROS's controllers bound only joints with position limits: soft limits written on a
    continuous joint are read by neither the planner nor the check."""
    path = _pr2_with(
        tmp_path,
        monkeypatch,
        "r_forearm_roll_joint",
        '<safety_controller k_velocity="1" soft_lower_limit="-0.5" soft_upper_limit="0.5"/>',
    )
    robot = load_robot(path)
    i = robot.joint_names.index("r_forearm_roll_joint")
    assert robot.continuous[i] and robot.lower[i] == -np.inf
    assert "r_forearm_roll_joint" not in robot.soft_limits
    assert "r_forearm_roll_joint" not in check_soft_limits(tmp_path / "pr2.urdf")
    assert "r_shoulder_lift_joint" in planner_soft_limits(tmp_path / "pr2.urdf")


@pytest.mark.parametrize(
    ("safety", "needle"),
    [
        (
            '<safety_controller k_velocity="10" soft_upper_limit="1.2963"/>',
            "gives soft_upper_limit but not soft_lower_limit",
        ),
        (
            '<safety_controller k_velocity="10" soft_lower_limit="-0.3536"/>',
            "gives soft_lower_limit but not soft_upper_limit",
        ),
        (
            '<safety_controller k_velocity="10" soft_lower_limit="1.2963" soft_upper_limit="-0.3536"/>',
            "soft_lower_limit 1.2963 is not under soft_upper_limit -0.3536",
        ),
    ],
)
def test_a_one_sided_or_reversed_soft_range_is_refused(tmp_path, monkeypatch, safety, needle):
    """urdfdom reads a missing soft limit as 0, which would push the PR2's shoulder lift
    into [0, 1.2963]: refused, naming the URDF and the joint (both readers)."""
    path = _pr2_with(tmp_path, monkeypatch, "r_shoulder_lift_joint", safety)
    with pytest.raises(InvalidConfig, match=needle) as exc:
        load_robot(path)
    assert exc.value.field == "urdf" and str(path) in str(exc.value)
    assert "r_shoulder_lift_joint" in str(exc.value) and "pr2.urdf" in str(exc.value)
    with pytest.raises(InvalidConfig, match="r_shoulder_lift_joint"):
        check_soft_limits(tmp_path / "pr2.urdf")
    # without the soft limits, the URDF is only <limit>s
    off = _pr2_with(
        tmp_path,
        monkeypatch,
        "r_shoulder_lift_joint",
        safety,
        lambda d: (d["limits"].update(soft_limits=False), d["rest"].__setitem__(1, -0.4)),
    )
    assert not load_robot(off).soft_limits


def test_a_joint_left_at_its_neutral_outside_its_soft_limits_is_refused(tmp_path):
    """The PR2's left elbow flex at its neutral 0 is past its soft upper limit -0.15."""
    data = yaml.safe_load(PR2_YAML.read_text())
    del data["fixed_joints"]["l_elbow_flex_joint"]
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(InvalidConfig, match=r"'l_elbow_flex_joint' is left at its neutral 0"):
        load_robot(path)
    data["limits"]["soft_limits"] = False
    data["rest"][1] = -0.4
    path.write_text(yaml.safe_dump(data))
    assert load_robot(path).fixed_joints.keys() == {
        k for k in yaml.safe_load(PR2_YAML.read_text())["fixed_joints"] if k != "l_elbow_flex_joint"
    }


def test_the_plan_records_the_setting_and_the_check_compares_it(real_plan, tmp_path):
    assert real_plan["robot"]["soft_limits"] is True
    assert check_plan(real_plan)["robot_match"].passed
    real_plan["robot"]["soft_limits"] = False
    item = check_plan(real_plan)["robot_match"]
    assert not item.passed and "robot.soft_limits false, robot file true" in item.detail
    data = yaml.safe_load(PR2_YAML.read_text())
    data["limits"]["soft_limits"] = False
    (tmp_path / "hard.yaml").write_text(yaml.safe_dump(data))
    report = check_plan(real_plan, robot=tmp_path / "hard.yaml")
    assert report["robot_match"].passed and report["soft_limits"].info
    real_plan["robot"]["soft_limits"] = "yes"
    with pytest.raises(InvalidConfig, match="true or false") as exc:
        check_plan(real_plan)
    assert exc.value.field == "robot.soft_limits"


def test_auto_torso_heights_stay_inside_a_soft_range_that_rounding_would_leave():
    """Heights lie on a 1 µm grid inside the range (its ends rounded inward), so the
    reach JSON's 7-decimal torso and its candidates' keys are heights the robot takes."""
    robot = load_robot("pr2")
    for lo, hi in ((0.0115004, 0.3049996), (0.01154321, 0.30499996)):
        odd = dataclasses.replace(
            robot, soft_limits=dict(robot.soft_limits, torso_lift_joint=(lo, hi))
        )
        heights = _torso_candidates(odd)
        assert all(lo <= h <= hi and round(h, 7) == h for h in heights)
        assert heights[0] - lo < 1e-6 and hi - heights[-1] < 1e-6
    assert _torso_candidates(robot) == (0.0115, 0.109333, 0.207167, 0.305)


def test_a_changed_urdf_is_read_again(tmp_path, monkeypatch):
    """Both readers key their caches on the file's stamp: a long-lived process (a Dask
    worker across batch reruns) sees an edited URDF's soft limits."""
    wide = (
        '<safety_controller k_velocity="10" soft_lower_limit="-0.3536" soft_upper_limit="1.2963"/>'
    )
    path = _pr2_with(tmp_path, monkeypatch, "r_shoulder_lift_joint", wide)
    urdf = tmp_path / "pr2.urdf"
    assert planner_soft_limits(urdf)["r_shoulder_lift_joint"] == (-0.3536, 1.2963)
    assert check_soft_limits(urdf)["r_shoulder_lift_joint"] == (-0.3536, 1.2963)
    before = urdf.stat().st_mtime_ns
    narrow = wide.replace("-0.3536", "-0.3400")
    _pr2_with(tmp_path, monkeypatch, "r_shoulder_lift_joint", narrow)
    os.utime(urdf, ns=(before + 1_000_000, before + 1_000_000))  # a later stamp, surely
    assert planner_soft_limits(urdf)["r_shoulder_lift_joint"] == (-0.34, 1.2963)
    assert check_soft_limits(urdf)["r_shoulder_lift_joint"] == (-0.34, 1.2963)
    with pytest.raises(InvalidConfig, match=r"soft limits \[-0.34, 1.2963\]"):
        load_robot(path)  # the rest pose's -0.33 is now within the margin of -0.34
